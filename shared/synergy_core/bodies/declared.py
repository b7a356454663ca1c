"""A user's own body: an MJCF text checked to be self-contained, compiled, and bounded.

The text may name no file (an ``<include>``, a mesh, texture, height field or skin file, a
directory for them, a model to attach) and carry no DTD (entity expansion), so compiling
it reads nothing of the machine it runs on. Bounds on the model's size keep one upload
from costing a year of compute; MuJoCo's own message explains a model it refuses.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import Any

import mujoco

from ..params import MAX_ACTUATORS, BodyDeclaration
from .body import Body, BodyError

MAX_BODIES = 256
MAX_JOINTS = 256
MAX_GEOMS = 2048
# Everything in <worldbody> (sites, cameras, lights, frames, grid points ...), copies counted.
MAX_ELEMENTS = 16_384
# Elements that bring in other files or code; attributes that name files or folders.
FORBIDDEN_ELEMENTS = frozenset({"include", "plugin", "extension", "instance", "model"})
FORBIDDEN_ATTRIBUTES = frozenset({"file", "meshdir", "texturedir", "assetdir", "fileright", "fileleft", "fileup", "filedown", "filefront", "fileback", "content_type"})


def check_plain_text(mjcf: str) -> None:
    """Refuse a text that is not XML at all, or carries a DTD, by looking at it as a string
    (nothing parses it): cheap enough for the process that received it to run first."""
    upper = mjcf.upper()
    if "<!DOCTYPE" in upper or "<!ENTITY" in upper:
        raise BodyError("mjcf: a DOCTYPE or ENTITY declaration is not allowed")
    if mjcf.lstrip()[:1] != "<":
        raise BodyError("mjcf: not XML (it must start with '<')")


def check_self_contained(mjcf: str) -> None:
    """Refuse XML that names a file, a plugin or a DTD, before MuJoCo parses it."""
    check_plain_text(mjcf)
    try:
        root = ET.fromstring(mjcf)
    except ET.ParseError as e:
        raise BodyError(f"mjcf: malformed XML: {e}") from None
    if root.tag != "mujoco":
        raise BodyError(f"mjcf: the root element must be <mujoco>, got <{root.tag}>")
    for el in root.iter():
        if el.tag in FORBIDDEN_ELEMENTS:
            raise BodyError(f"mjcf: <{el.tag}> is not allowed: a body must be one self-contained text, without other files or plugins")
        named = FORBIDDEN_ATTRIBUTES.intersection(el.attrib)
        if named:
            raise BodyError(f"mjcf: <{el.tag} {sorted(named)[0]}=...> names a file; give meshes inline (vertex, face) and use builtin textures")


def _points(element: Any) -> int:
    """The points a ``<composite>`` or ``<flexcomp>`` grid makes (each may be a body)."""
    n = 1
    for part in (element.get("count") or "1").split():
        try:
            n *= max(int(part), 0)
        except ValueError:
            return 1  # MuJoCo names the bad attribute itself
    return n


def _count(element: Any, copies: int, tags: dict[str, int]) -> None:
    """What the compiled ``<worldbody>`` would hold, each ``<replicate>`` copy counted."""
    for child in element:
        if child.tag == "replicate":
            try:
                n = int(child.get("count", "1"))
            except ValueError:
                n = 1  # MuJoCo names the bad attribute itself
            _count(child, copies * max(n, 0), tags)
            continue
        tags["elements"] += copies * (_points(child) if child.tag in ("composite", "flexcomp") else 1)
        if child.tag in tags:
            tags[child.tag] += copies
        _count(child, copies, tags)


def check_expanded_size(mjcf: str) -> None:
    """Refuse a model whose ``<replicate>`` copies (or grids of points) pass the bounds on
    bodies, joints, geoms and elements, before compiling it (the text itself is checked by
    ``check_self_contained``)."""
    tags = {"body": 0, "joint": 0, "freejoint": 0, "geom": 0, "elements": 0}
    for world in ET.fromstring(mjcf).iter("worldbody"):
        _count(world, 1, tags)
    for what, n, bound in (
        ("bodies", tags["body"] + 1, MAX_BODIES),
        ("joints", tags["joint"] + tags["freejoint"], MAX_JOINTS),
        ("geoms", tags["geom"], MAX_GEOMS),
        ("elements in <worldbody>", tags["elements"], MAX_ELEMENTS),
    ):
        if n > bound:
            raise BodyError(f"mjcf: {n} {what} (counting <replicate> copies and grid points), at most {bound}")


def compile_mjcf(mjcf: str) -> mujoco.MjModel:
    check_self_contained(mjcf)
    check_expanded_size(mjcf)
    try:
        model = mujoco.MjModel.from_xml_string(mjcf)
    except ValueError as e:  # MuJoCo's parser and compiler
        raise BodyError(f"mjcf: MuJoCo refused the model: {e}") from None
    for what, n, bound in (("bodies", model.nbody, MAX_BODIES), ("joints", model.njnt, MAX_JOINTS), ("geoms", model.ngeom, MAX_GEOMS), ("actuators", model.nu, MAX_ACTUATORS)):
        if n > bound:
            raise BodyError(f"mjcf: {n} {what}, at most {bound}")
    if (model.body_mass < 0).any():
        raise BodyError("mjcf: a body has a negative mass")
    moving = model.body_dofnum[1:] > 0
    if (model.body_mass[1:][moving] <= 0).any() and model.nv:
        raise BodyError("mjcf: a moving body has zero mass")
    if not model.opt.timestep > 0:
        raise BodyError(f"mjcf: the timestep must be positive, got {model.opt.timestep:g}")
    return model


def _default_joints(model: mujoco.MjModel, actuator_ids: list[int]) -> tuple[str, ...]:
    """The joints the actuators drive directly (joint transmissions), in actuator order."""
    out: list[str] = []
    for a in actuator_ids:
        if int(model.actuator_trntype[a]) in (int(mujoco.mjtTrn.mjTRN_JOINT), int(mujoco.mjtTrn.mjTRN_JOINTINPARENT)):
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, int(model.actuator_trnid[a, 0])) or ""
            if name and name not in out:
                out.append(name)
    if not out:
        raise BodyError("joints: the actuators drive no named joint directly; name the body's joints")
    return tuple(out)


def declared_body(decl: BodyDeclaration) -> Body:
    model = compile_mjcf(decl.mjcf)
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, i) or "" for i in range(model.nu)]
    if decl.actuators is None and not all(names):
        raise BodyError("actuators: the model has unnamed actuators; name them, or list the ones the policy drives")
    actuators = tuple(decl.actuators or names)
    missing = [a for a in actuators if a not in names]
    if missing:
        raise BodyError(f"actuators: {missing[0]!r} is not an actuator of the model (it has: {', '.join(n for n in names if n) or 'none'})")
    ids = [names.index(a) for a in actuators]
    muscle = int(mujoco.mjtDyn.mjDYN_MUSCLE)
    control = decl.control or ("excitation" if all(int(model.actuator_dyntype[i]) == muscle for i in ids) else "signed")
    effector_is_site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, decl.effector) >= 0
    if not effector_is_site and mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, decl.effector) < 0:
        raise BodyError(f"effector: {decl.effector!r} is neither a site nor a body of the model")
    try:
        return Body(
            name=decl.name,
            mjcf=decl.mjcf,
            model=model,
            actuators=actuators,
            effector=decl.effector,
            joints=tuple(decl.joints or _default_joints(model, ids)),
            control=control,
            home=tuple(decl.home) if decl.home is not None else None,
        )
    except ValueError as e:  # the kinematics' own refusals read as the body's
        raise BodyError(str(e)) from None
