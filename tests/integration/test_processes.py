"""A real `synergy worker` process (prefork pool) on PostgreSQL + Redis runs a job the API
submitted and says which store and broker it uses."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

from fastapi.testclient import TestClient

from synergy_store.db import session_scope
from synergy_store.settings import Settings

from service.conftest import wait_for
from service.fakes import add_synergy_set

ROOT = Path(__file__).resolve().parents[2]


def start_worker(settings: Settings, log: Path) -> subprocess.Popen[bytes]:
    env = {**os.environ, "SYNERGY_DATABASE_URL": settings.database_url, "SYNERGY_BROKER_URL": settings.broker_url,
           "SYNERGY_DATA_DIR": str(settings.data_dir), "SYNERGY_HEARTBEAT_SECONDS": "0.5"}
    cmd = [sys.executable, "-m", "synergy_cli", "worker", "--concurrency", "1", "--loglevel", "WARNING"]
    return subprocess.Popen(cmd, env=env, cwd=ROOT, stdout=log.open("wb"), stderr=subprocess.STDOUT)


def test_worker_process_runs_jobs_from_the_api(settings: Settings, client: TestClient, tmp_path: Path) -> None:
    with session_scope(settings.database_url) as s:
        src = [str(add_synergy_set(s, seed=i, max_l=2)) for i in range(2)]
    log = tmp_path / "worker.log"
    proc = start_worker(settings, log)
    try:
        body = {"kind": "sweep", "params": {"sources": src, "lh_values": [1], "ls_values": [0, 1], "cma": {"generations": 2}}}
        job = wait_for(client, client.post("/jobs", json=body).json()["id"], timeout=120)
        assert job["status"] == "succeeded", (job, log.read_text()[-2000:])
        (chunk,) = job["children"]  # the worker's one slot: both cells in one chunk job
        assert chunk["kind"] == "sweep_chunk" and len(client.get(chunk["url"]).json()["outputs"]) == 2
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=60)
    out = log.read_text()
    assert "synergy worker: queues train,compute" in out and "store: postgresql+psycopg://" in out and "broker: redis://" in out
