"""The worker through the API, on the in-memory broker with a worker thread: real core
steps on synthetic synergies (no training), failures, cancel, duplicates, fan-out."""

from __future__ import annotations

import time
import uuid
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient
from sqlalchemy import func, select

from synergy_store.broker import send_run
from synergy_store.db import session_scope
from synergy_store.models import Generalization
from synergy_store.settings import Settings

from .conftest import wait_for
from .fakes import ROWS, add_policy, add_synergy_set

CMA = {"generations": 2, "repeats": 1}


@pytest.fixture
def synergies(settings: Settings) -> list[str]:
    with session_scope(settings.database_url) as s:
        return [str(add_synergy_set(s, seed=i, max_l=2)) for i in range(2)]


def test_generalize_runs_and_reads_back(client: TestClient, celery_worker: Any, synergies: list[str]) -> None:
    body = {"kind": "generalize", "params": {"repertories": [{"source": synergies[0], "n_synergies": 2}, {"source": synergies[1], "n_synergies": 1}], "cma": CMA}}
    job = wait_for(client, client.post("/jobs", json=body).json()["id"])
    assert job["status"] == "succeeded" and job["progress"] == 1.0 and job["error"] is None, job
    assert job["started_at"] and job["finished_at"] and job["attempts"] == 1
    (out,) = job["outputs"]
    g = client.get(out["url"]).json()
    assert g["n_synergies"] == [2, 1] and np.array(g["h"]).shape == (1, 8, 3)
    assert np.array(g["torques"]).shape == (1, 8, 100, 7) and np.isfinite(np.array(g["target_error_cm"])).all()


def test_sweep_fans_cells_out_as_child_jobs(client: TestClient, celery_worker: Any, settings: Settings, synergies: list[str]) -> None:
    settings.sweep_chunks = 1000  # every cell its own job (test_sweep_chunks: cells in chunks)
    body = {"kind": "sweep", "params": {"sources": synergies, "lh_values": [0, 1], "ls_values": [0, 1], "cma": CMA}}
    job = wait_for(client, client.post("/jobs", json=body).json()["id"])
    assert job["status"] == "succeeded", job
    roles = sorted(c["role"] for c in job["children"])
    assert roles == ["cell:0:1", "cell:1:0", "cell:1:1"] and all(c["status"] == "succeeded" for c in job["children"])
    child = client.get(job["children"][0]["url"]).json()
    assert child["parent"]["id"] == job["id"] and child["kind"] == "sweep_cell"
    sweep = client.get(job["outputs"][0]["url"]).json()
    mean = sweep["target_error_mean"]
    assert mean[0][0] is None and all(v is not None for v in (mean[0][1], mean[1][0], mean[1][1]))
    assert sweep["best_cell"] is not None


def test_a_failing_job_is_readable_and_the_worker_lives_on(client: TestClient, celery_worker: Any, settings: Settings, synergies: list[str]) -> None:
    with session_scope(settings.database_url) as s:
        junk = str(add_policy(s, junk=True))  # weights that are no state_dict
    bad = wait_for(client, client.post("/jobs", json={"kind": "evaluate", "params": {"policy": junk}}).json()["id"])
    assert bad["status"] == "failed" and bad["error"] and "Traceback" not in bad["error"]
    body = {"kind": "generalize", "params": {"repertories": [{"source": synergies[0], "n_synergies": 1}], "cma": CMA}}
    assert wait_for(client, client.post("/jobs", json=body).json()["id"])["status"] == "succeeded"


def _slow_step(ctx: Any) -> Any:
    """Stands in for PPO: reports often and checks for cancel, as the core's loops do."""
    rep = ctx.reporter
    for i in range(600):
        rep(i / 600, f"update {i}", {"reach_cm": 10.0 - i * 0.01, "nan": float("nan")})
        rep.check()
        time.sleep(0.05)
    return lambda s: None


def test_cancel_stops_a_running_job_within_seconds(client: TestClient, celery_worker: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    from synergy_worker import steps

    monkeypatch.setitem(steps.STEPS, "train", _slow_step)
    jid = client.post("/jobs", json={"kind": "train", "params": {"preset": "smoke"}}).json()["id"]
    running = wait_for(client, jid, until=lambda j: j["status"] == "running" and j["progress"] > 0)
    assert running["message"].startswith("update") and running["metrics"]["reach_cm"] < 10 and running["metrics"]["nan"] is None
    t0 = time.monotonic()
    assert client.post(f"/jobs/{jid}/cancel").status_code == 202
    done = wait_for(client, jid, timeout=15)
    assert done["status"] == "cancelled" and time.monotonic() - t0 < 5
    assert client.post(f"/jobs/{jid}/cancel").status_code == 409


def test_progress_is_written_at_most_every_heartbeat(client: TestClient, celery_worker: Any, monkeypatch: pytest.MonkeyPatch, settings: Settings) -> None:
    from synergy_store import jobs as store
    from synergy_worker import steps

    calls: list[float] = []
    real = store.heartbeat

    def counting(*a: Any, **kw: Any) -> Any:
        calls.append(time.monotonic())
        return real(*a, **kw)

    monkeypatch.setattr(store, "heartbeat", counting)
    monkeypatch.setitem(steps.STEPS, "train", _slow_step)
    jid = client.post("/jobs", json={"kind": "train", "params": {"preset": "smoke"}}).json()["id"]
    wait_for(client, jid, until=lambda j: j["progress"] > 0.05)
    client.post(f"/jobs/{jid}/cancel")
    wait_for(client, jid)
    gaps = np.diff(calls)
    assert len(calls) >= 3 and gaps.min() >= settings.heartbeat_seconds * 0.8  # ~60 reports/s, 5 writes/s


def test_a_duplicate_message_runs_the_job_once(client: TestClient, celery_worker: Any, celery_app: Any, settings: Settings, synergies: list[str]) -> None:
    body = {"kind": "generalize", "params": {"repertories": [{"source": synergies[0], "n_synergies": 2}], "cma": CMA}}
    jid = client.post("/jobs", json=body).json()["id"]
    send_run(celery_app, uuid.UUID(jid), "compute")
    send_run(celery_app, uuid.UUID(jid), "compute")
    job = wait_for(client, jid)
    time.sleep(1.0)  # let the duplicates be consumed
    assert job["status"] == "succeeded" and client.get(f"/jobs/{jid}").json()["attempts"] == 1
    with session_scope(settings.database_url, write=False) as s:
        assert s.scalar(select(func.count()).select_from(Generalization).where(Generalization.job_id == uuid.UUID(jid))) == 1


def test_a_failing_cell_fails_the_sweep_with_the_reason(client: TestClient, celery_worker: Any, monkeypatch: pytest.MonkeyPatch, synergies: list[str]) -> None:
    from synergy_worker import steps

    def boom(ctx: Any) -> Any:
        raise FloatingPointError("physics blew up: NaN in qacc")

    monkeypatch.setitem(steps.STEPS, "sweep_cell", boom)
    body = {"kind": "sweep", "params": {"sources": synergies, "lh_values": [1], "ls_values": [1], "cma": CMA}}
    job = wait_for(client, client.post("/jobs", json=body).json()["id"])
    assert job["status"] == "failed" and "cell:1:1" in job["error"] and "NaN in qacc" in job["error"]


def test_a_real_divergence_fails_the_job_readably_and_the_worker_runs_the_next(
    client: TestClient, celery_worker: Any, monkeypatch: pytest.MonkeyPatch, tmp_path: Any, synergies: list[str]
) -> None:
    """No raised stand-in: the worker thread runs the real generalize step on an arm whose
    motors are 1e9 times too strong for its inertia (built by the real ``arm_mjcf``), so
    MuJoCo's accelerations run away, it resets the arm and the core raises PhysicsError.
    No request parameter can do this (torques are clipped, link lengths bounded), hence the
    patched gear table; tests/integration/test_physics_blowup.py gets a blow-up from a
    stored input instead, with nothing patched."""
    from synergy_core import bodies, constants

    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT into the working folder
    body = {"kind": "generalize", "params": {"repertories": [{"source": synergies[0], "n_synergies": 2}], "cma": CMA}}
    # Bodies are built once per params and kept: build the patched arm, then forget it.
    bodies._body.cache_clear()
    with monkeypatch.context() as m:
        m.setattr(constants, "MOTOR_GEARS", tuple(g * 1e9 for g in constants.MOTOR_GEARS))
        bad = wait_for(client, client.post("/jobs", json=body).json()["id"])
    bodies._body.cache_clear()
    assert bad["status"] == "failed" and bad["outputs"] == [], bad
    assert bad["error"].startswith("PhysicsError: the simulation diverged") and "Traceback" not in bad["error"]
    assert "QACC" in (tmp_path / "MUJOCO_LOG.TXT").read_text()  # MuJoCo's own report of the runaway
    nxt = wait_for(client, client.post("/jobs", json=body).json()["id"])
    assert nxt["status"] == "succeeded" and len(nxt["outputs"]) == 1, nxt


def test_synergy_rows_are_1400_by_l(synergies: list[str], client: TestClient) -> None:
    W = np.array(client.get(f"/synergies/{synergies[0]}", params={"n": 2}).json()["synergies"]["2"]["W"])
    assert W.shape == (ROWS, 2)


def test_a_failed_step_ends_the_parent_at_once_and_stops_its_siblings(client: TestClient, celery_app: Any, settings: Settings, monkeypatch: pytest.MonkeyPatch, synergies: list[str]) -> None:
    from celery.contrib.testing.worker import start_worker

    from synergy_worker import steps

    def cell(ctx: Any) -> Any:
        if ctx.params["L_s"] == 0:
            time.sleep(0.5)
            raise ValueError("bad cell")
        return _slow_step(ctx)

    monkeypatch.setitem(steps.STEPS, "sweep_cell", cell)
    settings.sweep_chunks = 1000  # every cell its own job, side by side
    body = {"kind": "sweep", "params": {"sources": synergies, "lh_values": [1], "ls_values": [0, 1], "cma": CMA}}
    with start_worker(celery_app, pool="threads", concurrency=3, perform_ping_check=False, queues=["train", "compute"], shutdown_timeout=30.0):
        t0 = time.monotonic()
        job = wait_for(client, client.post("/jobs", json=body).json()["id"], timeout=30)
        assert job["status"] == "failed" and "bad cell" in job["error"] and time.monotonic() - t0 < 15
        slow = next(c for c in job["children"] if c["role"] == "cell:1:1")
        assert wait_for(client, slow["id"], timeout=15)["status"] == "cancelled"


def test_a_job_whose_worker_died_is_taken_over(client: TestClient, settings: Settings, synergies: list[str], celery_app: Any, celery_worker_parameters: dict) -> None:
    """A worker claimed the job and vanished (no message left): once its lease lapses the
    reaper re-sends the job and a live worker runs it, once."""
    from celery.contrib.testing.worker import start_worker

    from synergy_core.params import GeneralizeParams
    from synergy_store import jobs as store

    settings.lease_seconds = 1.5  # the reaper looks every half lease
    params = GeneralizeParams.model_validate({"repertories": [{"source": synergies[0], "n_synergies": 1}], "cma": CMA}).model_dump(mode="json")
    with session_scope(settings.database_url) as s:
        jid = store.create_job(s, "generalize", params).id
        assert store.claim(s, jid, "dead-worker", 1.0)
    from synergy_worker import app as worker

    with start_worker(celery_app, pool="solo", **celery_worker_parameters):
        worker._recover()  # what worker_ready does in `synergy worker` (the test controller sends no signal)
        try:
            job = wait_for(client, str(jid), timeout=30)
        finally:
            worker._stop_reaper()
    assert job["status"] == "succeeded" and job["attempts"] == 2 and len(job["outputs"]) == 1
