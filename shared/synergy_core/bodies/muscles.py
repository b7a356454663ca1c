"""``authors_muscles``: the authors' skeleton and hand, each joint driven by an antagonist
pair of MuJoCo muscles instead of its motor.

Each muscle acts on its joint directly (joint transmission, moment arm 1 m), so its length
is the joint angle and its force a torque. MuJoCo's muscle model gives activation dynamics
and force-length-velocity curves; a pair's peak force is the motor's gear, so at optimal
length and rest the pair's net torque spans the motor's range, [-gear, +gear] N m. The
policy drives 14 excitations in [0, 1].
"""

from __future__ import annotations

import mujoco

from .. import constants
from ..arm import HAND_SITE, ArmSpec, arm_mjcf
from ..params import ArmParams
from .body import Body

# Ours: activation and deactivation time constants (s). MuJoCo scales them by
# (0.5 + 1.5 act); at these values the fastest, 0.01 s, is no shorter than the 10 ms Euler
# step, so the activation cannot overshoot.
MUSCLE_TIMECONST = (0.02, 0.08)
# Ours: the names of a joint's two muscles, the one that turns it positive first.
SIDES = (("plus", -1.0), ("minus", 1.0))  # (suffix, gear): a muscle pulls, so gear -1 turns the joint positive


def muscle_names() -> tuple[str, ...]:
    return tuple(f"{j}_{side}" for j in constants.JOINT_NAMES for side, _ in SIDES)


def muscles_mjcf() -> str:
    """Two muscles per joint; each one's length range is its joint's range (gear x angle),
    given so MuJoCo need not search for it at compile time."""
    act, deact = MUSCLE_TIMECONST
    lines = []
    for j, (lo, hi), peak in zip(constants.JOINT_NAMES, constants.JOINT_RANGES, constants.MOTOR_GEARS):
        for side, gear in SIDES:
            a, b = sorted((gear * lo, gear * hi))
            lines.append(f'<muscle name="{j}_{side}" joint="{j}" gear="{gear:g}" force="{peak:g}" lengthrange="{a:g} {b:g}" timeconst="{act:g} {deact:g}" ctrlrange="0 1" ctrllimited="true"/>')
    return "\n    ".join(lines)


def authors_muscles_body(arm: ArmParams) -> Body:
    spec = ArmSpec.from_params(arm)
    mjcf = arm_mjcf(spec, actuators=muscles_mjcf(), generator="synergy_core.bodies.muscles")
    return Body(
        name="authors_muscles",
        mjcf=mjcf,
        model=mujoco.MjModel.from_xml_string(mjcf),
        actuators=muscle_names(),
        effector=HAND_SITE,
        joints=constants.JOINT_NAMES,
        control="excitation",
        given_home_point=tuple(float(x) for x in spec.hand_home),  # type: ignore[arg-type]
        link_lengths=True,
    )
