"""A stored body's page in headless Chromium: its control kind, the actuators in action
order, its joints with their start positions, the effector, and the MJCF it came as."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import httpx
import pytest

from .conftest import Watch, service

pytestmark = pytest.mark.slow

MJCF = """<mujoco model="two_link">
  <worldbody>
    <body name="upper"><joint name="shoulder" axis="0 0 1"/><geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" mass="0.5"/>
      <body name="fore" pos="0.3 0 0"><joint name="elbow" axis="0 0 1"/><geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.02" mass="0.3"/>
        <site name="tip" pos="0.25 0 0"/></body></body>
  </worldbody>
  <actuator><motor name="shoulder_motor" joint="shoulder"/><motor name="elbow_motor" joint="elbow"/></actuator>
</mujoco>"""


def test_a_body_page_shows_what_the_check_found(page: Any, tmp_path: Path) -> None:
    with service(tmp_path) as (base, _):
        r = httpx.post(f"{base}/bodies", json={"name": "two_link", "mjcf": MJCF, "effector": "tip", "home": [0.3, 1.2]}, timeout=60)
        assert r.status_code == 201, r.text
        body = r.json()
        watch = Watch(page, base)
        page.goto(f"{base}/ui/bodies/{body['id']}")
        page.locator("#actuators li.actuator").first.wait_for()
        assert page.locator("#actuators li.actuator").all_inner_texts() == ["shoulder_motor", "elbow_motor"]
        assert page.locator("#joints tr.joint td code").all_inner_texts() == ["shoulder", "elbow"]
        assert page.locator("#control").inner_text() == "signed"
        assert "tip" in page.locator("#facts").inner_text()
        assert "two_link" in page.locator("#mjcf").text_content()
        page.goto(f"{base}/ui/bodies")
        page.get_by_text("two_link").first.wait_for()
        assert watch.errors == [] and watch.foreign == []
