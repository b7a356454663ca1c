"""Workers the store can see, on PostgreSQL + Redis with two real `synergy worker`
processes: `GET /workers` lists both with their queues and the job one of them trains;
after that one is killed with SIGKILL it drops off the list within two heartbeat
intervals, and its job is taken over (lease lapse, re-sent by the survivor's reaper)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from synergy_store.broker import make_celery
from synergy_store.settings import Settings

from .test_faults import LEASE_S, N_ENVS, STEPS_PER_UPDATE, job_row, kill9, poll, procs, spawn_worker  # noqa: F401  (procs: fixture)

pytestmark = pytest.mark.slow

BEAT_S = 1.0


def listed(c: TestClient) -> list[dict[str, Any]]:
    r = c.get("/workers")
    assert r.status_code == 200
    return list(r.json()["items"])


def test_two_workers_are_listed_and_a_killed_one_drops_off_and_its_job_is_taken_over(
    settings: Settings, procs: list, tmp_path: Path, monkeypatch: pytest.MonkeyPatch  # noqa: F811
) -> None:
    from synergy_api.main import create_app

    settings = settings.model_copy(update={"lease_seconds": LEASE_S, "worker_heartbeat_seconds": BEAT_S, "require_workers": True})
    monkeypatch.setenv("SYNERGY_WORKER_HEARTBEAT_SECONDS", str(BEAT_S))  # spawn_worker passes the environment on
    procs.extend(spawn_worker(settings, tmp_path / f"w{i}.log") for i in (1, 2))
    with TestClient(create_app(settings, celery=make_celery(settings)), base_url="http://127.0.0.1") as c:
        both = poll(lambda: w if len(w := listed(c)) == 2 else None, 120, "both workers to heartbeat")
        assert sorted(w["pid"] for w in both) == sorted(p.pid for p in procs)
        assert all(w["queues"] == ["compute", "train"] and w["concurrency"] == 1 for w in both)
        assert c.get("/readyz").json()["checks"]["workers"] == "ok"

        total = 40 * STEPS_PER_UPDATE
        params = {"preset": "smoke", "total_steps": total, "n_envs": N_ENVS, "torch_threads": 1, "checkpoint_every": 2, "task": {"target_set": "horizontal"}}
        jid = c.post("/jobs", json={"kind": "train", "params": params}).json()["id"]
        victim = poll(lambda: next((w for w in listed(c) if w["current_job"] == jid), None), 120, "a worker to show the job it trains")
        assert victim["running_jobs"] == [jid]

        kill9(next(p for p in procs if p.pid == victim["pid"]))
        killed_at = time.monotonic()
        poll(lambda: victim["name"] not in {w["name"] for w in listed(c)}, 10, "the killed worker to drop off", every=0.05)
        gone_after = time.monotonic() - killed_at
        assert gone_after <= 2 * BEAT_S + 0.25, gone_after  # the poll's own step and one request of slack
        (survivor,) = listed(c)
        assert survivor["pid"] != victim["pid"] and c.get("/readyz").status_code == 200

        end = poll(lambda: (r := job_row(settings, jid))["status"] in ("succeeded", "failed", "cancelled") and r, 300, "the survivor to finish the job")
        logs = "".join((tmp_path / f"w{i}.log").read_text() for i in (1, 2))
        assert end["status"] == "succeeded" and end["attempts"] >= 2, (end, logs[-3000:])
        print(f"killed worker dropped off the list {gone_after:.2f} s after SIGKILL (beat {BEAT_S:g} s)")


def test_db_upgrade_declares_every_queue_on_a_server_broker(settings: Settings, redis_url: str, tmp_path: Path) -> None:
    """Before any worker or API has run, every queue is bound (Redis keeps the bindings of
    an exchange in a set; Celery routes both queues through its default exchange)."""
    import os
    import subprocess
    import sys

    import redis

    from .test_faults import ROOT

    r = redis.Redis.from_url(redis_url)
    table = f"_kombu.binding.{make_celery(settings).conf.task_default_queue}"
    r.delete(table)
    env = {**os.environ, "SYNERGY_DATABASE_URL": settings.database_url, "SYNERGY_BROKER_URL": redis_url, "SYNERGY_DATA_DIR": str(tmp_path)}
    run = subprocess.run([sys.executable, "-m", "synergy_cli", "db", "upgrade"], env=env, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    bound = {m.decode().split("\x06\x16")[-1] for m in r.smembers(table)}
    assert {"train", "compute"} <= bound, bound
