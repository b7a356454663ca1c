"""A real MuJoCo blow-up through a whole job, on PostgreSQL + Redis with a real
`synergy worker` process: the job ends `failed` with a readable reason, nothing is
stored for it, and the same worker process runs the next job.

Why the blow-up comes from a stored input and not from a request's parameters: no
parameter within its bounds can make this arm diverge. Every torque reaches MuJoCo through
``np.clip(..., -1, 1)`` (policy actions and decoded synergies alike) and the link lengths
are bounded; the four corner arms (upper 0.15/0.6 m x forearm 0.1/0.5 m) under 256
bang-bang torque sequences of 1000 steps each stay below 30 rad/s. What a job reads from
the store is not bounded that way: a synergy set holding a non-finite entry (what a
diverged NMF or a damaged row would leave) passes the API's checks (the id exists,
n_synergies is in range), is decoded into NaN torques (``np.clip`` keeps NaN), MuJoCo
meets them, warns "simulation is unstable" and resets the arm, and the core's check
raises ``PhysicsError``. Nothing is patched or raised by the test: the API, the worker,
CMA-ES and MuJoCo are the real ones, and MuJoCo's own warning file is checked to show the
instability happened inside MuJoCo. (``tests/service/test_worker.py`` also drives a model
whose motors are too strong for its inertia to a real divergence, in a worker thread.)"""

from __future__ import annotations

import os
import subprocess
import sys
import uuid
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient
from sqlalchemy import func, select

from synergy_store import outputs
from synergy_store.db import session_scope
from synergy_store.models import Generalization
from synergy_store.settings import Settings

from service.conftest import wait_for
from service.fakes import add_synergy_set, extraction, finished_job

from .test_faults import procs  # noqa: F401  (a fixture)

pytestmark = pytest.mark.slow

CMA = {"generations": 2, "repeats": 1}


def spawn_worker_in(settings: Settings, workdir: Path) -> subprocess.Popen[bytes]:
    """`synergy worker` with its working folder in the test's tmp dir, where MuJoCo writes
    MUJOCO_LOG.TXT (never into the checkout)."""
    env = {**os.environ, "SYNERGY_DATABASE_URL": settings.database_url, "SYNERGY_BROKER_URL": settings.broker_url,
           "SYNERGY_DATA_DIR": str(settings.data_dir), "SYNERGY_HEARTBEAT_SECONDS": "0.5"}
    cmd = [sys.executable, "-m", "synergy_cli", "worker", "--queues", "compute", "--concurrency", "1", "--loglevel", "INFO"]
    return subprocess.Popen(cmd, env=env, cwd=workdir, stdout=(workdir / "worker.log").open("ab"), stderr=subprocess.STDOUT, start_new_session=True)


def add_damaged_synergy_set(settings: Settings) -> str:
    """Synergies of the real shape with one non-finite entry in every W."""
    result = extraction(seed=7, max_l=2)
    for syn in result.synergies.values():
        syn.W[3, 0] = np.nan
    with session_scope(settings.database_url) as s:
        return str(outputs.save_extraction(s, finished_job(s, "extract", {"policy": "synthetic"}), result, None, None).id)


def generalizations(settings: Settings, job_id: str) -> int:
    with session_scope(settings.database_url, write=False) as s:
        return int(s.scalar(select(func.count()).select_from(Generalization).where(Generalization.job_id == uuid.UUID(job_id))) or 0)


def test_a_real_blow_up_fails_its_job_readably_and_the_worker_runs_the_next(
    settings: Settings, client: TestClient, procs: list, tmp_path: Path  # noqa: F811
) -> None:
    with session_scope(settings.database_url) as s:
        good = [str(add_synergy_set(s, seed=i, max_l=2)) for i in range(2)]
    damaged = add_damaged_synergy_set(settings)
    worker = spawn_worker_in(settings, tmp_path)
    procs.append(worker)

    body = lambda a, b: {"kind": "generalize", "params": {"repertories": [{"source": a, "n_synergies": 2}, {"source": b, "n_synergies": 1}], "cma": CMA}}  # noqa: E731
    r = client.post("/jobs", json=body(damaged, good[1]))
    assert r.status_code == 202, r.text  # every parameter is within its bounds
    bad_id = r.json()["id"]
    next_id = client.post("/jobs", json=body(good[0], good[1])).json()["id"]  # queued behind it

    bad = wait_for(client, bad_id, timeout=180)
    log = (tmp_path / "worker.log").read_text()
    assert bad["status"] == "failed", (bad, log[-3000:])
    assert bad["error"].startswith("PhysicsError: the simulation diverged in "), bad["error"]
    assert "reset the arm" in bad["error"] and "Traceback" not in bad["error"] and len(bad["error"]) < 1000
    assert bad["outputs"] == [] and generalizations(settings, bad_id) == 0
    mujoco_log = (tmp_path / "MUJOCO_LOG.TXT").read_text()
    assert "simulation is unstable" in mujoco_log  # MuJoCo itself met the divergence

    nxt = wait_for(client, next_id, timeout=180)
    assert worker.poll() is None  # the same process, still alive, ran the next job
    assert nxt["status"] == "succeeded" and nxt["attempts"] == 1, (nxt, (tmp_path / "worker.log").read_text()[-3000:])
    assert generalizations(settings, next_id) == 1
    g = client.get(nxt["outputs"][0]["url"]).json()
    assert np.isfinite(np.array(g["target_error_cm"])).all()
