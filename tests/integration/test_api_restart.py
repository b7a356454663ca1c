"""The API killed mid-run and started again, as real processes on PostgreSQL + Redis:
`synergy serve --no-worker` (keys required) and a real `synergy worker` training a job.
The API keeps no state of its own, so the job trains on while no API runs, finishes once
with one set of outputs, and the new process serves it: progress, ETag and 304, the
long-poll, the Idempotency-Key replay, the key made before the restart, the outputs."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import uuid
from pathlib import Path
from typing import Any

import httpx
import pytest
from sqlalchemy import func, select

from synergy_store import keys
from synergy_store.db import session_scope
from synergy_store.models import Policy
from synergy_store.settings import Settings

from .test_faults import LEASE_S, N_ENVS, STEPS_PER_UPDATE, job_row, kill9, poll, procs, spawn_worker  # noqa: F401  (procs: fixture)

pytestmark = pytest.mark.slow

UPDATES = 40
TRAIN = {"kind": "train", "params": {"preset": "smoke", "total_steps": UPDATES * STEPS_PER_UPDATE, "n_envs": N_ENVS, "torch_threads": 1,
                                     "task": {"target_set": "horizontal"}}}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def spawn_api(settings: Settings, port: int, log: Path) -> subprocess.Popen[bytes]:
    env = {**os.environ, "SYNERGY_DATABASE_URL": settings.database_url, "SYNERGY_BROKER_URL": settings.broker_url,
           "SYNERGY_DATA_DIR": str(settings.data_dir), "SYNERGY_AUTH": "required", "SYNERGY_HOST": "127.0.0.1", "SYNERGY_PORT": str(port)}
    cmd = [sys.executable, "-m", "synergy_cli", "serve", "--no-worker", "--loglevel", "warning"]
    return subprocess.Popen(cmd, env=env, cwd=log.parent, stdout=log.open("ab"), stderr=subprocess.STDOUT, start_new_session=True)


def up(api: httpx.Client) -> bool:
    try:
        return api.get("/healthz").status_code == 200
    except httpx.TransportError:
        return False


def get(api: httpx.Client, jid: str, **kw: Any) -> httpx.Response:
    r = api.get(f"/jobs/{jid}", **kw)
    assert r.status_code in (200, 304), r.text
    return r


def test_api_killed_mid_run_and_restarted_serves_the_job_that_finished_once(settings: Settings, procs: list, tmp_path: Path) -> None:  # noqa: F811
    settings = settings.model_copy(update={"lease_seconds": LEASE_S})
    with session_scope(settings.database_url) as s:
        _, key = keys.create_key(s, ["read", "submit"], name="restart test")
    port = free_port()
    api = httpx.Client(base_url=f"http://127.0.0.1:{port}", headers={"Authorization": f"Bearer {key}"}, timeout=30.0)
    procs.append(spawn_worker(settings, tmp_path / "worker.log", queues="train"))
    first = spawn_api(settings, port, tmp_path / "api1.log")
    procs.append(first)
    poll(lambda: up(api), 60, "the first API process to answer", every=0.2)

    r = api.post("/jobs", json=TRAIN, headers={"Idempotency-Key": "restart-1"})
    assert r.status_code == 202, r.text
    jid = r.json()["id"]
    running = poll(lambda: (j := get(api, jid, params={"wait": 2}).json())["status"] == "running" and j["progress"] > 0 and j, 180,
                   "the job to be training, seen through the first API")
    assert running["attempts"] == 1

    kill9(first)  # SIGKILL, mid-run: no shutdown of any kind
    assert not up(api)
    seen = int(job_row(settings, jid)["metrics"].get("steps", 0))
    # No API process exists now; the worker trains on and writes its progress to the store.
    row = poll(lambda: (r := job_row(settings, jid))["status"] != "running" or int(r["metrics"].get("steps", 0)) > seen and r, 120,
               "progress while no API runs")
    assert row["attempts"] == 1

    second = spawn_api(settings, port, tmp_path / "api2.log")  # same store, same address
    procs.append(second)
    poll(lambda: up(api), 60, "the second API process to answer", every=0.2)
    now = get(api, jid)
    tag = now.headers["etag"]
    assert now.json()["attempts"] == 1 and now.json()["progress"] > 0
    if now.json()["status"] == "running":
        # The long-poll on the new process wakes on the next progress the worker writes.
        changed = get(api, jid, params={"wait": 20}, headers={"If-None-Match": tag})
        assert changed.status_code == 200 and changed.headers["etag"] != tag
        assert changed.json()["updated_at"] > now.json()["updated_at"]

    replay = api.post("/jobs", json=TRAIN, headers={"Idempotency-Key": "restart-1"})
    assert replay.status_code == 202 and replay.json()["id"] == jid and replay.headers["idempotent-replayed"] == "true"
    assert httpx.get(f"http://127.0.0.1:{port}/jobs/{jid}").status_code == 401  # keys still required

    end = poll(lambda: (j := get(api, jid, params={"wait": 5}).json())["status"] in ("succeeded", "failed", "cancelled") and j, 240,
               "the job to finish, seen through the second API")
    logs = "".join((tmp_path / n).read_text() for n in ("worker.log", "api1.log", "api2.log"))
    assert end["status"] == "succeeded" and end["attempts"] == 1 and end["progress"] == 1.0, (end, logs[-3000:])
    (out,) = end["outputs"]
    assert out["type"] == "policy"
    policy = api.get(out["url"])
    assert policy.status_code == 200 and len(policy.json()["learning_curve"]) == UPDATES  # one row per update, none twice
    assert api.get(f"{out['url']}/download").content[:2] == b"PK"
    with session_scope(settings.database_url, write=False) as s:
        assert s.scalar(select(func.count()).select_from(Policy).where(Policy.job_id == uuid.UUID(jid))) == 1

    final = get(api, jid)
    assert get(api, jid, headers={"If-None-Match": final.headers["etag"]}).status_code == 304
    # A finished job does not hold a long-poll: the unchanged answer comes at once.
    assert get(api, jid, params={"wait": 20}, headers={"If-None-Match": final.headers["etag"]}).status_code == 304
    assert second.poll() is None
