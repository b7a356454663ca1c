"""``pusher``: gymnasium's 7-joint Pusher arm (``pusher_v5.xml``, installed with gymnasium).

Its motors are named after their joints and rescaled to |ctrl| <= 1 at the same torque
(ctrlrange -2 2 at gear 1 becomes -1 1 at gear 2); a site ``fingertip`` marks the point
between its two tip spheres, where gymnasium reads the fingertip (``tips_arm``'s centre of
mass). The object's and the goal's slides stay in the model, outside the body.
"""

from __future__ import annotations

from importlib import resources

import mujoco

from ..params import ArmParams
from .body import Body, refuse_link_lengths

ARM_JOINTS = (
    "r_shoulder_pan_joint",
    "r_shoulder_lift_joint",
    "r_upper_arm_roll_joint",
    "r_elbow_flex_joint",
    "r_forearm_roll_joint",
    "r_wrist_flex_joint",
    "r_wrist_roll_joint",
)
EFFECTOR = "fingertip"
FINGERTIP_POS = (0.1, 0.0, 0.0)  # in tips_arm's frame: the midpoint of tip_arml and tip_armr
# Ours: the start pose, elbow and wrist bent so that every target set's circle of 15 cm
# around the fingertip lies inside the workspace (at all zeros the arm is straight, the
# elbow at its limit, and half of each circle out of reach).
HOME = (0.0, 0.0, 0.0, -1.2, 0.0, -0.6, 0.0)


def pusher_mjcf() -> str:
    # (the file, not the package: gymnasium.envs.mujoco imports its renderer)
    xml = (resources.files("gymnasium") / "envs" / "mujoco" / "assets" / "pusher_v5.xml").read_text()
    spec = mujoco.MjSpec.from_string(xml)
    for act in spec.actuators:
        act.name = act.target
        low, high = act.ctrlrange
        act.gear[0] *= high
        act.ctrlrange = [low / high, 1.0]
    spec.body("tips_arm").add_site(name=EFFECTOR, pos=list(FINGERTIP_POS), size=[0.01, 0.01, 0.01])
    out: str = spec.to_xml()
    return out


def pusher_body(arm: ArmParams) -> Body:
    refuse_link_lengths(arm, "pusher")
    mjcf = pusher_mjcf()
    return Body(
        name="pusher",
        mjcf=mjcf,
        model=mujoco.MjModel.from_xml_string(mjcf),
        actuators=ARM_JOINTS,
        effector=EFFECTOR,
        joints=ARM_JOINTS,
        control="signed",
        home=HOME,
    )
