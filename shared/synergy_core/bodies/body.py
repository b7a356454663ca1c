"""A body: a compiled MuJoCo model and the parts of it the method uses.

Everything downstream sizes itself from a ``Body``: the observation (the body's joint
positions and velocities, the target, the phase), the action (one value per driven
actuator, in [-1, 1] for signed torques or [0, 1] for excitations), the rows of X (2MT for
signed controls, MT for excitations), the CMA-ES dimension and the figures' labels.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import mujoco
import numpy as np

from ..kinematics import HandKinematics
from ..params import ArmParams, ControlKind

CONTROL_RANGES: dict[str, tuple[float, float]] = {"signed": (-1.0, 1.0), "excitation": (0.0, 1.0)}
# Joints whose position and velocity are one number each; a ball or free joint in the
# effector's chain has no place in the hinge/slide kinematics.
_SCALAR_JOINTS = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))


class BodyError(ValueError):
    """A body declaration that does not fit its model (a name it lacks, a wrong size)."""


def refuse_link_lengths(arm: ArmParams, body: str) -> None:
    """A body with its own geometry takes no arm name or link lengths (table 4 is the authors')."""
    if not arm.sized_by_default():
        raise BodyError(f"arm: the link lengths and arm names (shorter, longer) size the authors' skeleton; body {body!r} has its own geometry")


def _index(values: list[int]) -> slice | np.ndarray:
    """A slice where the indices run contiguously (a view, as for the authors' arm), else an array."""
    if values and values == list(range(values[0], values[0] + len(values))):
        return slice(values[0], values[0] + len(values))
    return np.array(values, dtype=int)


def _names(model: mujoco.MjModel, obj: mujoco.mjtObj, count: int) -> list[str]:
    return [mujoco.mj_id2name(model, obj, i) or "" for i in range(count)]


@dataclass(frozen=True, eq=False)
class Body:
    """The model, its driven actuators (in order), its effector, its own joints, its start
    pose and its control kind; ``home_point`` is q_initial, the effector at the start pose.

    ``home_point`` may be given where a closed form exists (the authors' arm: shoulder +
    (fore + hand, 0, -upper)), so its numbers stay those every committed result used.
    """

    name: str
    mjcf: str
    model: mujoco.MjModel = field(repr=False)
    actuators: tuple[str, ...]
    effector: str
    joints: tuple[str, ...]
    control: ControlKind
    home: tuple[float, ...] | None = None
    given_home_point: tuple[float, float, float] | None = field(default=None, repr=False)
    link_lengths: bool = False  # ArmParams' name and lengths size it (the authors' skeleton)

    def __post_init__(self) -> None:
        m = self.model
        for kind, names, have in (
            ("actuator", self.actuators, _names(m, mujoco.mjtObj.mjOBJ_ACTUATOR, m.nu)),
            ("joint", self.joints, _names(m, mujoco.mjtObj.mjOBJ_JOINT, m.njnt)),
        ):
            missing = [n for n in names if n not in have]
            if missing:
                raise BodyError(f"{kind} {missing[0]!r} is not in the model (it has: {', '.join(n for n in have if n) or 'none'})")
        if len(set(self.actuators)) != len(self.actuators) or len(set(self.joints)) != len(self.joints):
            raise BodyError("actuators and joints must each be named once")
        if not self.actuators:
            raise BodyError("a body drives at least one actuator")
        for j in self.joints:
            if int(m.jnt_type[self._joint_id(j)]) not in _SCALAR_JOINTS:
                raise BodyError(f"joint {j!r} is a ball or free joint: a body's joints must be hinges or slides")
        if self.home is not None and len(self.home) != len(self.joints):
            raise BodyError(f"home has {len(self.home)} positions for {len(self.joints)} joints")
        if self.control not in CONTROL_RANGES:
            raise BodyError(f"control must be one of {sorted(CONTROL_RANGES)}, got {self.control!r}")
        if m.opt.timestep <= 0:
            raise BodyError(f"the timestep must be positive, got {m.opt.timestep:g}")
        self.kinematics  # noqa: B018  resolves the effector and its chain, raising early

    def _joint_id(self, name: str) -> int:
        out: int = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, name)
        return out

    @property
    def n_actions(self) -> int:
        return len(self.actuators)

    @property
    def n_joints(self) -> int:
        return len(self.joints)

    @property
    def obs_dim(self) -> int:
        """s = [theta, theta_dot, q_target, phi]: 2 per body joint, 3 and 1."""
        return 2 * self.n_joints + 3 + 1

    @property
    def control_range(self) -> tuple[float, float]:
        return CONTROL_RANGES[self.control]

    @property
    def split(self) -> bool:
        """Whether X stacks the +/- split of the controls (2MT rows) or the controls (MT)."""
        return self.control == "signed"

    @property
    def labels(self) -> tuple[str, ...]:
        """What each action is, for figures: the driven actuators' names."""
        return self.actuators

    @cached_property
    def actuator_ids(self) -> np.ndarray:
        return np.array([mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in self.actuators], dtype=int)

    @cached_property
    def drives_all_actuators(self) -> bool:
        """Actions are the model's controls as they are (no scatter into a wider vector)."""
        return bool(np.array_equal(self.actuator_ids, np.arange(self.model.nu)))

    @cached_property
    def qpos_index(self) -> slice | np.ndarray:
        """Where the body's joint positions sit in ``qpos``."""
        return _index([int(self.model.jnt_qposadr[self._joint_id(j)]) for j in self.joints])

    @cached_property
    def qvel_index(self) -> slice | np.ndarray:
        return _index([int(self.model.jnt_dofadr[self._joint_id(j)]) for j in self.joints])

    @cached_property
    def home_qpos(self) -> np.ndarray:
        """The whole model's qpos at the start pose: qpos0 with the body's joints at ``home``."""
        q: np.ndarray = np.array(self.model.qpos0, dtype=float)
        if self.home is not None:
            q[self.qpos_index] = self.home
        return q

    @cached_property
    def kinematics(self) -> HandKinematics:
        return HandKinematics.from_model(self.model, self.effector)

    @cached_property
    def home_point(self) -> np.ndarray:
        """q_initial: the effector at the start pose."""
        if self.given_home_point is not None:
            return np.array(self.given_home_point)
        out: np.ndarray = self.kinematics.hand_position(self.home_qpos[None])[0]
        return out

    def controls(self, actions: np.ndarray) -> np.ndarray:
        """The model's controls (..., nu) for actions (..., n_actions): the same array when
        the body drives every actuator in order, else the actions scattered, others at 0."""
        if self.drives_all_actuators:
            return actions
        out = np.zeros((*actions.shape[:-1], self.model.nu))
        out[..., self.actuator_ids] = actions
        return out

    def describe(self) -> dict[str, object]:
        """What a reader checks a body by: sizes, names, the effector and where it starts."""
        m = self.model
        return {
            "name": self.name,
            "control": self.control,
            "actuators": list(self.actuators),
            "joints": list(self.joints),
            "effector": self.effector,
            "home": [float(x) for x in self.home_qpos[self.qpos_index]],
            "home_point": [float(x) for x in self.home_point],
            "n_bodies": int(m.nbody),
            "n_joints_in_model": int(m.njnt),
            "mass_kg": float(m.body_mass.sum()),
            "timestep": float(m.opt.timestep),
            "other_joints": [n for n in _names(m, mujoco.mjtObj.mjOBJ_JOINT, m.njnt) if n not in self.joints],
        }
