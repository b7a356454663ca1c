"""Bodies of one's own over HTTP: ``POST /bodies`` checks an MJCF in a child process with
bounded memory and time and stores it; ``GET /bodies/{id}`` and ``GET /bodies`` read it
back; a job that names a stored body by id gets its declaration in its params. Every
hostile or broken upload gets a clear 4xx naming the problem (MuJoCo's own message where
MuJoCo refuses the model), the API lives on, and nothing is stored. The real app, SQLite
and the in-memory broker; no worker (jobs only queue)."""

from __future__ import annotations

import os
import time
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from synergy_core.params import MAX_MJCF_CHARS, ArmParams, BodyDeclaration, TrainParams

from .conftest import LOCAL

ARM = """<mujoco model="two-link">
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
    <motor name="m_shoulder" joint="shoulder" ctrlrange="-1 1"/>
    <motor name="m_elbow" joint="elbow" ctrlrange="-1 1"/>
  </actuator>
</mujoco>"""


def declaration(mjcf: str = ARM, **kw: Any) -> dict[str, Any]:
    return {"name": "two-link", "mjcf": mjcf, "effector": "tip", **kw}


def with_asset(asset: str) -> str:
    return ARM.replace("<worldbody>", f"<asset>{asset}</asset>\n  <worldbody>")


def in_world(xml: str) -> str:
    return ARM.replace("</worldbody>", f"{xml}\n  </worldbody>")


def api(settings: Any, celery_app: Any, **changes: Any) -> TestClient:
    from synergy_api.main import create_app

    return TestClient(create_app(settings.model_copy(update=changes), celery=celery_app), base_url=LOCAL)


@pytest.fixture
def pipe(tmp_path: Path) -> Iterator[str]:
    """A FIFO: anything that opened it to read would block there (and the check would run
    out of time), so a refusal naming the file shows nobody tried."""
    path = tmp_path / "pipe.stl"
    os.mkfifo(path)
    yield str(path)


def test_a_body_uploads_reads_back_and_lists(client: TestClient) -> None:
    r = client.post("/bodies", json=declaration())
    assert r.status_code == 201, r.text
    body = r.json()
    assert r.headers["location"] == f"/bodies/{body['id']}" == body["url"]
    assert body["name"] == "two-link" and body["control"] == "signed"
    assert body["actuators"] == ["m_shoulder", "m_elbow"] and body["joints"] == ["shoulder", "elbow"]
    assert body["effector"] == "tip" and body["home"] == [0.0, 0.0]
    assert body["home_point"] == pytest.approx([0.55, 0.0, 0.0])
    assert body["n_bodies"] == 3 and body["mass_kg"] == pytest.approx(1.5) and body["timestep"] == 0.005
    assert body["declaration"]["mjcf"] == ARM

    got = client.get(body["url"])
    assert got.status_code == 200 and got.json() == body
    second = client.post("/bodies", json=declaration(name="again", home=[0.5, -0.5])).json()
    assert second["home"] == [0.5, -0.5] and second["home_point"] != body["home_point"]
    listed = client.get("/bodies").json()
    assert [b["id"] for b in listed["items"]] == [second["id"], body["id"]] and listed["next_cursor"] is None
    assert "declaration" not in listed["items"][0]
    first_page = client.get("/bodies", params={"limit": 1}).json()
    assert [b["id"] for b in first_page["items"]] == [second["id"]] and first_page["next_cursor"] == second["id"]
    older = client.get("/bodies", params={"limit": 1, "cursor": first_page["next_cursor"]}).json()
    assert [b["id"] for b in older["items"]] == [body["id"]] and older["next_cursor"] is None


def test_unknown_ids_are_404(client: TestClient) -> None:
    missing = uuid.uuid4()
    r = client.get(f"/bodies/{missing}")
    assert r.status_code == 404 and r.json()["message"] == f"no body with id {missing}"
    assert client.get("/bodies", params={"cursor": str(missing)}).status_code == 404
    assert client.get("/bodies/not-an-id").status_code == 422


def hostile(pipe: str) -> dict[str, tuple[dict[str, Any], str]]:
    """Upload -> what its refusal says (a part of the message)."""
    replicated = '<replicate count="1000" offset="0.01 0 0"><replicate count="1000" offset="0 0.01 0"><body><joint/><geom size="0.01"/></body></replicate></replicate>'
    many = "".join(f'<body pos="{i} 0 0"><joint/><geom size="0.1"/></body>' for i in range(300))
    laughs = '<?xml version="1.0"?>\n<!DOCTYPE lolz [<!ENTITY lol "lol"><!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">' + \
        '<!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">]>\n' + ARM.replace("two-link", "&lol3;")
    return {
        "include": (declaration(ARM.replace("<worldbody>", f'<include file="{pipe}"/><worldbody>')), "<include> is not allowed"),
        "mesh file": (declaration(with_asset(f'<mesh name="m" file="{pipe}"/>')), "<mesh file=...> names a file"),
        "mesh of the server's own": (declaration(with_asset('<mesh name="m" file="/etc/passwd"/>')), "<mesh file=...> names a file"),
        "texture file": (declaration(with_asset(f'<texture name="t" type="2d" file="{pipe}"/>')), "<texture file=...> names a file"),
        "cube texture faces": (declaration(with_asset(f'<texture name="t" type="cube" fileright="{pipe}"/>')), "<texture fileright=...> names a file"),
        "height field file": (declaration(with_asset(f'<hfield name="h" file="{pipe}"/>')), "<hfield file=...> names a file"),
        "mesh folder": (declaration(ARM.replace("<option", '<compiler meshdir="/etc"/>\n  <option')), "<compiler meshdir=...> names a file"),
        "a plugin": (declaration(ARM.replace("<option", '<extension><plugin plugin="mujoco.elasticity.solid"/></extension>\n  <option')), "is not allowed"),
        "DOCTYPE, billion laughs": (declaration(laughs), "DOCTYPE or ENTITY declaration is not allowed"),
        "malformed XML": (declaration(ARM[:-30]), "malformed XML"),
        "not XML": (declaration("just text"), "not XML"),
        "not MJCF": (declaration("<html><body/></html>"), "the root element must be <mujoco>"),
        "zero mass, moving": (declaration(ARM.replace('mass="0.5"', 'mass="0"')), "MuJoCo refused the model: Error: mass and inertia of moving bodies must be larger than mjMINVAL"),
        "negative mass": (declaration(ARM.replace('mass="0.5"', 'mass="-1"')), "MuJoCo refused the model: Error: mass, inertia or density are negative"),
        "zero timestep": (declaration(ARM.replace('timestep="0.005"', 'timestep="0"')), "the timestep must be positive"),
        "a million bodies, replicated": (declaration(in_world(replicated)), "1000003 bodies (counting <replicate> copies and grid points), at most 256"),
        "300 bodies": (declaration(in_world(many)), "bodies (counting <replicate> copies and grid points), at most 256"),
        "MuJoCo's own refusal": (declaration(ARM.replace('joint="elbow"', 'joint="wrist"')), "MuJoCo refused the model: Error: unknown transmission target 'wrist'"),
        "no such effector": (declaration(effector="hand"), "'hand' is neither a site nor a body of the model"),
        "no such actuator": (declaration(actuators=["m_shoulder", "m_wrist"]), "'m_wrist' is not an actuator of the model (it has: m_shoulder, m_elbow)"),
        "no such joint": (declaration(joints=["shoulder", "wrist"]), "'wrist' is not in the model"),
        "a home of the wrong size": (declaration(home=[0.1]), "home has 1 positions for 2 joints"),
    }


def test_hostile_and_broken_uploads_are_refused_clearly_and_nothing_is_stored(client: TestClient, pipe: str) -> None:
    for case, (body, says) in hostile(pipe).items():
        started = time.monotonic()
        r = client.post("/bodies", json=body)
        assert r.status_code == 422, (case, r.status_code, r.text)
        answer = r.json()
        assert says in answer["message"], (case, answer["message"])
        assert answer["message"].startswith("body"), (case, answer["message"])
        assert "\n" not in answer["message"]
        assert answer["detail"][0]["loc"][0] == "body", case
        assert time.monotonic() - started < 15, case  # refused, not timed out (the FIFO was never opened)
        assert client.get("/healthz").status_code == 200, case  # the API lives on
    listed = client.get("/bodies").json()
    assert listed["items"] == []


def test_mujocos_message_and_the_field_are_in_the_answer(client: TestClient) -> None:
    r = client.post("/bodies", json=declaration(ARM.replace('mass="0.5"', 'mass="0"'))).json()
    (err,) = r["detail"]
    assert err["loc"] == ["body", "mjcf"] and err["type"] == "body_refused"
    # MuJoCo's own words, as it wrote them (its element and line on the next line).
    assert err["msg"].startswith("MuJoCo refused the model: Error: mass and inertia of moving bodies must be larger than mjMINVAL\nElement name 'fore'")
    assert r["message"].startswith("body.mjcf: MuJoCo refused the model: Error: mass and inertia")
    r = client.post("/bodies", json=declaration(effector="hand")).json()
    assert r["detail"][0]["loc"] == ["body", "effector"] and r["message"] == "body.effector: 'hand' is neither a site nor a body of the model"


def test_the_size_limits_name_the_field_and_the_bound(client: TestClient) -> None:
    r = client.post("/bodies", json=declaration("<mujoco>" + " " * MAX_MJCF_CHARS + "</mujoco>"))
    assert r.status_code == 422
    assert r.json()["message"].startswith(f"body.mjcf: String should have at most {MAX_MJCF_CHARS} characters")
    # A huge one is stopped by the request cap as it streams, before any of it is parsed.
    huge = "<mujoco>" + "<body/>" * 300_000 + "</mujoco>"
    r = client.post("/bodies", json=declaration(huge))
    assert r.status_code == 413 and "SYNERGY_MAX_REQUEST_BYTES" in r.json()["message"]
    assert client.get("/bodies").json()["items"] == []


def test_the_checks_memory_and_time_limits_refuse_and_the_api_lives_on(settings: Any, celery_app: Any) -> None:
    # 20000 x 20000 heights: 1.6 GB, past the child's address space.
    huge_field = declaration(with_asset('<hfield name="h" nrow="20000" ncol="20000" size="1 1 1 0.1"/>').replace("<body name=\"upper\">", '<geom type="hfield" hfield="h"/>\n    <body name="upper">'))
    with api(settings, celery_app, body_check_memory_mb=512) as c:
        r = c.post("/bodies", json=huge_field)
        assert r.status_code == 422 and r.json()["message"].startswith("body.mjcf: checking the body ran out of memory (limit 512 MB)"), r.text
        assert c.post("/bodies", json=declaration()).status_code == 201
    with api(settings, celery_app, body_check_seconds=0.05) as c:
        started = time.monotonic()
        r = c.post("/bodies", json=declaration())
        assert r.status_code == 422 and r.json()["message"] == "body.mjcf: checking the body took longer than 0.05 s", r.text
        assert time.monotonic() - started < 10
        assert len(c.get("/bodies").json()["items"]) == 1


def test_the_api_process_never_compiles_the_mjcf(client: TestClient, monkeypatch: pytest.MonkeyPatch) -> None:
    from synergy_core.bodies import declared

    def refuse(*_: Any, **__: Any) -> Any:
        raise AssertionError("the API process compiled an MJCF")

    monkeypatch.setattr(declared, "compile_mjcf", refuse)
    monkeypatch.setattr(declared, "declared_body", refuse)
    r = client.post("/bodies", json=declaration())
    assert r.status_code == 201 and r.json()["actuators"] == ["m_shoulder", "m_elbow"]


# --- bodies in jobs ---------------------------------------------------------------------------


def test_a_job_naming_a_stored_body_keeps_its_declaration(client: TestClient) -> None:
    from synergy_core.bodies import body_of

    stored = client.post("/bodies", json=declaration()).json()
    r = client.post("/jobs", json={"kind": "train", "params": {"preset": "smoke", "arm": {"body": stored["id"]}}})
    assert r.status_code == 202, r.text
    job = client.get(r.json()["url"]).json()
    assert job["params"]["arm"]["body"] == stored["declaration"]
    # Self-contained: what a worker reads builds the body without the service.
    arm = TrainParams.model_validate(job["params"]).arm
    assert isinstance(arm.body, BodyDeclaration) and body_of(arm).actuators == ("m_shoulder", "m_elbow")
    # The id in another spelling (no dashes, capitals) is the same body, and the same request.
    again = client.post("/jobs", json={"kind": "train", "params": {"preset": "smoke", "arm": {"body": uuid.UUID(stored["id"]).hex.upper()}}}).json()
    assert client.get(again["url"]).json()["params"] == job["params"]


def test_an_experiment_naming_a_stored_body_keeps_its_declaration(client: TestClient) -> None:
    stored = client.post("/bodies", json=declaration()).json()
    r = client.post("/jobs", json={"kind": "experiment", "params": {"preset": "smoke", "body": stored["id"]}})
    assert r.status_code == 202, r.text
    assert client.get(r.json()["url"]).json()["params"]["body"] == stored["declaration"]


def test_an_unknown_body_id_in_a_job_is_a_404_naming_the_field(client: TestClient) -> None:
    """As any id in params that names nothing (a policy, a synergy set)."""
    missing = str(uuid.uuid4())
    r = client.post("/jobs", json={"kind": "train", "params": {"preset": "smoke", "arm": {"body": missing}}})
    assert r.status_code == 404, r.text
    assert r.json()["message"] == f"body.train.params.arm.body: no stored body with id {missing} (upload one with POST /bodies)"
    assert r.json()["detail"][0]["loc"] == ["body", "train", "params", "arm", "body"]
    r = client.post("/jobs", json={"kind": "experiment", "params": {"preset": "smoke", "body": missing}})
    assert r.status_code == 404 and r.json()["message"].startswith("body.experiment.params.body: no stored body with id")
    assert client.get("/jobs").json()["items"] == []


def test_a_body_declared_inline_in_a_job_is_checked_too(client: TestClient, pipe: str) -> None:
    bad = {"kind": "train", "params": {"preset": "smoke", "arm": {"body": declaration(ARM.replace('mass="0.5"', 'mass="0"'))}}}
    r = client.post("/jobs", json=bad)
    assert r.status_code == 422
    assert r.json()["message"].startswith("body.train.params.arm.body.mjcf: MuJoCo refused the model: Error: mass and inertia of moving bodies")
    sneaky = {"kind": "train", "params": {"preset": "smoke", "arm": {"body": declaration(with_asset(f'<mesh name="m" file="{pipe}"/>'))}}}
    r = client.post("/jobs", json=sneaky)
    assert r.status_code == 422 and "names a file" in r.json()["message"]
    assert client.get("/jobs").json()["items"] == []
    good = client.post("/jobs", json={"kind": "train", "params": {"preset": "smoke", "arm": {"body": declaration()}}})
    assert good.status_code == 202
    assert client.get(good.json()["url"]).json()["params"]["arm"]["body"]["mjcf"] == ARM


def test_builtin_bodies_pass_through_untouched(client: TestClient) -> None:
    r = client.post("/jobs", json={"kind": "train", "params": {"preset": "smoke", "arm": {"body": "pusher"}}})
    assert r.status_code == 202
    assert client.get(r.json()["url"]).json()["params"]["arm"]["body"] == "pusher"
    r = client.post("/jobs", json={"kind": "train", "params": {"preset": "smoke"}})
    assert "body" not in client.get(r.json()["url"]).json()["params"]["arm"]
    assert ArmParams().model_dump(mode="json") == client.get(r.json()["url"]).json()["params"]["arm"]


# --- keys --------------------------------------------------------------------------------------


def test_uploading_needs_submit_and_reading_needs_read(tmp_path: Path) -> None:
    from synergy_api.main import create_app
    from synergy_store import keys, migrate
    from synergy_store.db import dispose_all, session_scope

    from .conftest import make_settings

    s = make_settings(tmp_path, auth="required")
    migrate.upgrade(s.database_url)
    with session_scope(s.database_url) as db:
        reader = keys.create_key(db, ["read"], name="r")[1]
        submitter = keys.create_key(db, ["submit"], name="s")[1]
    try:
        with TestClient(create_app(s)) as c:
            assert c.post("/bodies", json=declaration()).status_code == 401
            assert c.post("/bodies", json=declaration(), headers={"Authorization": f"Bearer {reader}"}).status_code == 403
            made = c.post("/bodies", json=declaration(), headers={"Authorization": f"Bearer {submitter}"})
            assert made.status_code == 201
            assert c.get(made.json()["url"]).status_code == 401
            assert c.get(made.json()["url"], headers={"Authorization": f"Bearer {reader}"}).status_code == 200
            assert c.get("/bodies", headers={"Authorization": f"Bearer {submitter}"}).status_code == 403
    finally:
        dispose_all()


def test_the_dashboard_has_a_page_for_the_bodies_and_one_for_each(client: TestClient) -> None:
    stored = client.post("/bodies", json=declaration()).json()
    listing = client.get("/ui/bodies")
    assert listing.status_code == 200 and "/ui/static/js/bodies.js" in listing.text
    page = client.get(f"/ui/bodies/{stored['id']}")
    assert page.status_code == 200 and f'data-body-id="{stored["id"]}"' in page.text and "/ui/static/js/body.js" in page.text
    assert client.get("/ui/static/js/body.js").status_code == 200
    assert 'href="/ui/bodies"' in client.get("/ui/").text


def test_a_checker_that_cannot_run_is_the_services_error_not_the_uploads(settings: Any, celery_app: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    import sys

    from synergy_api.main import create_app
    from synergy_core.bodies.sandbox import CheckerError, inspect_declaration

    monkeypatch.setattr(sys, "executable", "/bin/false")
    with pytest.raises(CheckerError):
        inspect_declaration(BodyDeclaration.model_validate(declaration()))
    with TestClient(create_app(settings, celery=celery_app), base_url=LOCAL, raise_server_exceptions=False) as c:
        r = c.post("/bodies", json=declaration())
        assert r.status_code == 500 and r.json()["message"] == "internal error (CheckerError)"
        monkeypatch.undo()
        assert c.post("/bodies", json=declaration()).status_code == 201
