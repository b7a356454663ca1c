"""`synergy serve` on the embedded default, as a user runs it: one command gives a
migrated SQLite store, the SQLite-backed broker and a worker process, and jobs run."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

from synergy_client import Client
from synergy_store.db import dispose_all, session_scope
from synergy_store.settings import Settings

from .fakes import add_synergy_set

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_serve_embedded_runs_jobs_across_processes(tmp_path: Path) -> None:
    port = free_port()
    env = {k: v for k, v in os.environ.items() if not k.startswith("SYNERGY_")}
    env |= {"SYNERGY_DATA_DIR": str(tmp_path), "SYNERGY_PORT": str(port), "SYNERGY_HEARTBEAT_SECONDS": "0.5"}
    log = tmp_path / "serve.log"
    proc = subprocess.Popen([sys.executable, "-m", "synergy_cli", "serve"], env=env, cwd=ROOT, stdout=log.open("wb"), stderr=subprocess.STDOUT, start_new_session=True)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                if httpx.get(f"{base}/readyz", timeout=2).status_code == 200:
                    break
            except httpx.HTTPError:
                time.sleep(0.3)
        else:
            raise AssertionError(log.read_text())
        settings = Settings(data_dir=tmp_path)
        with session_scope(settings.database_url) as s:  # migrations were applied by serve
            src = str(add_synergy_set(s, seed=3, max_l=2))
        dispose_all()
        body = {"kind": "generalize", "params": {"repertories": [{"source": src, "n_synergies": 2}], "cma": {"generations": 2}}}
        client = Client(base)
        seen: list[str] = []
        job = client.wait(client.submit("generalize", body["params"]).id, timeout=90, on_change=lambda j: seen.append(j.status))
        assert job.status == "succeeded", (job, log.read_text()[-3000:])
        assert seen[-1] == "succeeded" and client.generalization(job).n_synergies == [2]
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=60)
    out = log.read_text()
    assert f"listening on http://127.0.0.1:{port}" in out and f"store: sqlite:///{tmp_path}" in out and "broker: sqla+sqlite:///" in out
    assert "worker: embedded, pid" in out
    pid = int(out.split("worker: embedded, pid ")[1].split()[0])
    assert not _alive(pid), "the embedded worker outlived the server"


def _alive(pid: int) -> bool:
    """Running, not merely a zombie waiting for a reaper (PID 1 of a container may never reap)."""
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
        except (FileNotFoundError, ProcessLookupError):
            return False
        if state in ("Z", "X"):
            return False
        time.sleep(0.2)
    return True


def test_serve_with_several_api_processes_serves_the_store_and_stops_them_all(tmp_path: Path) -> None:
    """`--workers 2`: two uvicorn processes, each building the app from the environment,
    share the port and the store; SIGTERM stops them all."""
    port, pids = free_port(), set()
    env = {k: v for k, v in os.environ.items() if not k.startswith("SYNERGY_")} | {"SYNERGY_DATA_DIR": str(tmp_path), "SYNERGY_PORT": str(port)}
    log = tmp_path / "serve.log"
    proc = subprocess.Popen([sys.executable, "-m", "synergy_cli", "serve", "--no-worker", "--workers", "2"], env=env, cwd=ROOT,
                            stdout=log.open("wb"), stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + 90  # both processes up, not merely the first (they start one after the other)
        while time.monotonic() < deadline and log.read_text().count("Application startup complete") < 2:
            time.sleep(0.3)
        jid = str(Client(f"http://127.0.0.1:{port}").submit("experiment", {"preset": "smoke"}).id)  # auth off: embedded, localhost
        with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=10) as c:
            for _ in range(20):
                r = c.get(f"/jobs/{jid}", headers={"Connection": "close"})
                assert r.status_code == 200 and r.json()["id"] == jid
            text = log.read_text()
        pids = {line.split("[")[1].split("]")[0] for line in text.splitlines() if "Started server process" in line}
        assert "API processes: 2" in text and len(pids) == 2, text[-2000:]
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=60)
    assert not any(_alive(int(p)) for p in pids)
