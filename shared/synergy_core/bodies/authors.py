"""``authors``: the authors' 7-joint arm, one torque motor per joint (the default body)."""

from __future__ import annotations

import mujoco

from .. import constants
from ..arm import HAND_SITE, ArmSpec, arm_mjcf
from ..params import ArmParams
from .body import Body


def authors_body(arm: ArmParams) -> Body:
    """The arm of ``arm``'s link lengths and hand; q_initial in closed form, as every
    committed number has it."""
    spec = ArmSpec.from_params(arm)
    mjcf = arm_mjcf(spec)
    return Body(
        name="authors",
        mjcf=mjcf,
        model=mujoco.MjModel.from_xml_string(mjcf),
        actuators=constants.JOINT_NAMES,
        effector=HAND_SITE,
        joints=constants.JOINT_NAMES,
        control="signed",
        given_home_point=tuple(float(x) for x in spec.hand_home),  # type: ignore[arg-type]
        link_lengths=True,
    )
