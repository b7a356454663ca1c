"""Batched forward kinematics of the hand point, in numpy, read off the MjModel.

The closed-loop vector environment needs the hand position of every environment after every
step. ``mj_kinematics`` per ``MjData`` would be a Python loop; for a serial chain of hinges
and slides the same transform is a handful of batched matrix products (tested equal to
MuJoCo's). The effector is a site, or a body's frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from .arm import HAND_SITE


def _quat_to_mat(q: np.ndarray) -> np.ndarray:
    m = np.zeros(9)
    mujoco.mju_quat2Mat(m, q)
    return m.reshape(3, 3)


def _axis_rotations(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rodrigues: (B,3) unit axes and (B,) angles -> (B,3,3) rotation matrices.

    Each product is formed once and written in place (no stacking): the scoring of every
    CMA-ES generation runs this per joint, and the numbers stay those of the textbook
    expressions, e.g. R[0,1] = (t x) y - s z.
    """
    x, y, z = axis[:, 0], axis[:, 1], axis[:, 2]
    c, s = np.cos(angle), np.sin(angle)
    t = 1 - c
    tx, ty = t * x, t * y
    txy, txz, tyz = tx * y, tx * z, ty * z
    sx, sy, sz = s * x, s * y, s * z
    r = np.empty((len(angle), 3, 3))
    r[:, 0, 0], r[:, 0, 1], r[:, 0, 2] = tx * x + c, txy - sz, txz + sy
    r[:, 1, 0], r[:, 1, 1], r[:, 1, 2] = txy + sz, ty * y + c, tyz - sx
    r[:, 2, 0], r[:, 2, 1], r[:, 2, 2] = txz - sy, tyz + sx, t * z * z + c
    return r


@dataclass(frozen=True)
class HandKinematics:
    """The chain world -> effector as constant offsets and hinge or slide joints (each
    joint: qpos address, anchor, axis, whether it slides)."""

    bodies: tuple[tuple[np.ndarray, np.ndarray, tuple[tuple[int, np.ndarray, np.ndarray, bool], ...]], ...]
    site_pos: np.ndarray

    @classmethod
    def from_model(cls, model: mujoco.MjModel, effector: str = HAND_SITE) -> "HandKinematics":
        """The chain to ``effector``: a site's name, else a body's (its frame's origin)."""
        site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, effector)
        if site >= 0:
            b, offset = int(model.site_bodyid[site]), model.site_pos[site].copy()
        else:
            b, offset = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, effector), np.zeros(3)
            if b < 0:
                raise ValueError(f"effector {effector!r} is neither a site nor a body of the model")
        chain = []
        while b != 0:
            chain.append(b)
            b = int(model.body_parentid[b])
        bodies = []
        for b in reversed(chain):
            joints = []
            for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]):
                kind = int(model.jnt_type[j])
                if kind not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
                    raise ValueError(f"the effector {effector!r} hangs from a ball or free joint ({mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j)!r}): only hinges and slides are supported")
                joints.append((int(model.jnt_qposadr[j]), model.jnt_pos[j].copy(), model.jnt_axis[j].copy(), kind == int(mujoco.mjtJoint.mjJNT_SLIDE)))
            bodies.append((model.body_pos[b].copy(), _quat_to_mat(model.body_quat[b]), tuple(joints)))
        return cls(tuple(bodies), offset)

    def hand_position(self, qpos: np.ndarray) -> np.ndarray:
        """Hand point (B,3) for joint angles qpos (B,nq), as mj_kinematics computes it."""
        qpos = np.atleast_2d(qpos)
        n = qpos.shape[0]
        pos = np.zeros((n, 3))
        rot = np.broadcast_to(np.eye(3), (n, 3, 3))
        for body_pos, body_rot, joints in self.bodies:
            pos = pos + rot @ body_pos
            rot = rot @ body_rot
            for adr, jpos, jaxis, slides in joints:
                if slides:
                    pos = pos + (rot @ jaxis) * qpos[:, adr, None]
                    continue
                anchor = pos + rot @ jpos
                r = _axis_rotations(rot @ jaxis, qpos[:, adr])
                pos = anchor + np.einsum("bij,bj->bi", r, pos - anchor)
                rot = r @ rot
        out: np.ndarray = pos + rot @ self.site_pos
        return out

    def hand_velocity(self, qpos: np.ndarray, qvel: np.ndarray, eps: float = 1e-6) -> np.ndarray:
        """Hand velocity J(q) qdot by a central difference along qdot (hinges only: nq == nv)."""
        out: np.ndarray = (self.hand_position(qpos + eps * qvel) - self.hand_position(qpos - eps * qvel)) / (2 * eps)
        return out
