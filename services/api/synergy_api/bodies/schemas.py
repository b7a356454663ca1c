"""Request and response bodies of /bodies. The request is the core's own
``BodyDeclaration``, so OpenAPI shows its bounds (the MJCF text's length among them)."""

from __future__ import annotations

import uuid
from datetime import datetime
from typing import Any

from pydantic import BaseModel, Field

from synergy_core.params import MAX_MJCF_CHARS, BodyDeclaration, ControlKind

ARM_MJCF = """<mujoco model="two-link">
  <option timestep="0.005"/>
  <worldbody>
    <body name="upper">
      <joint name="shoulder" type="hinge" axis="0 0 1"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" mass="1"/>
      <body name="fore" pos="0.3 0 0">
        <joint name="elbow" type="hinge" axis="0 0 1"/>
        <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.02" mass="0.5"/>
        <site name="tip" pos="0.25 0 0"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="shoulder" joint="shoulder" ctrlrange="-1 1"/>
    <motor name="elbow" joint="elbow" ctrlrange="-1 1"/>
  </actuator>
</mujoco>"""
UPLOAD_EXAMPLES: dict[str, dict[str, Any]] = {
    "two_link": {"summary": "A planar two-link arm: two motors, its tip a site", "value": {"name": "two-link", "mjcf": ARM_MJCF, "effector": "tip"}},
}
UPLOAD_DESCRIPTION = f"""Check a body of one's own and store it; answers 201 with what the check found and
`Location: /bodies/{{id}}`. A job then names it by id wherever it takes a body:
`{{"kind": "train", "params": {{"arm": {{"body": "<body id>"}}}}}}` (the service puts the
declaration in the job's params, so the job keeps it whatever happens to the upload).

The MJCF is compiled in a child process with bounded memory and time (SYNERGY_BODY_CHECK_MEMORY_MB,
SYNERGY_BODY_CHECK_SECONDS). It must be one self-contained text of at most {MAX_MJCF_CHARS:,}
characters: no `<include>`, no files (meshes, textures, height fields, skins), no DOCTYPE; at
most 256 bodies, `<replicate>` copies counted. A model MuJoCo refuses is a 422 with MuJoCo's
own message; so is a name the declaration gives that the model lacks."""


class BodySummary(BaseModel):
    """A stored body and what its check found."""

    id: uuid.UUID
    url: str
    name: str
    created_at: datetime
    control: ControlKind = Field(description="signed: torques in [-1, 1]; excitation: muscle excitations in [0, 1].")
    actuators: list[str] = Field(description="The actuators the policy drives, in order: one action each.")
    joints: list[str] = Field(description="The body's own joints: the policy observes their positions and velocities.")
    effector: str = Field(description="The site or body that reaches the targets.")
    home: list[float] = Field(description="The start pose: one position per joint (rad or m).")
    home_point: list[float] = Field(description="q_initial: the effector at the start pose (m, world frame); the targets lie around it.")
    n_bodies: int | None = Field(default=None, description="Bodies in the model, the world included.")
    n_joints_in_model: int | None = Field(default=None, description="Joints in the model, the body's own and any others.")
    mass_kg: float | None = Field(default=None, description="The model's total mass.")
    timestep: float | None = Field(default=None, description="The simulation's timestep (s).")
    other_joints: list[str] = Field(default_factory=list, description="Joints simulated but neither observed nor driven (an object's slides).")


class BodyOut(BodySummary):
    declaration: BodyDeclaration = Field(description="The declaration as uploaded, the MJCF text with it.")


class BodyPage(BaseModel):
    items: list[BodySummary] = Field(description="Newest first.")
    next_cursor: uuid.UUID | None = Field(description="Pass as ?cursor= for the next (older) page (the id of this page's last body); null on the last page.")
