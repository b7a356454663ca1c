"""`synergy serve` keeps its embedded worker alive, as a user runs it (real processes, the
SQLite store and broker): a worker killed with SIGKILL is replaced within seconds and the
next job runs; `/readyz` is 503 only while no worker is alive; a worker that keeps dying
at once stops the service with a readable error instead of a service nobody serves."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import httpx
import pytest

from synergy_client import Client

from integration.test_faults import poll

from .test_serve import ROOT, _alive, free_port

pytestmark = pytest.mark.slow

PIDS = re.compile(r"worker: embedded, pid (\d+)")


@dataclass
class Served:
    proc: subprocess.Popen[bytes]
    base: str
    log: Path

    def text(self) -> str:
        return self.log.read_text(errors="replace")

    def worker_pids(self) -> list[int]:
        return [int(p) for p in PIDS.findall(self.text())]


def start_serve(tmp_path: Path, **env: str) -> Served:
    port = free_port()
    clean = {k: v for k, v in os.environ.items() if not k.startswith("SYNERGY_")}
    clean |= {"SYNERGY_DATA_DIR": str(tmp_path), "SYNERGY_PORT": str(port), **env}
    log = tmp_path / "serve.log"
    proc = subprocess.Popen([sys.executable, "-m", "synergy_cli", "serve"], env=clean, cwd=ROOT, stdout=log.open("wb"), stderr=subprocess.STDOUT, start_new_session=True)
    return Served(proc, f"http://127.0.0.1:{port}", log)


def stop_serve(served: Served) -> None:
    if served.proc.poll() is None:
        served.proc.send_signal(signal.SIGTERM)
        served.proc.wait(timeout=60)


def ready(base: str) -> bool:
    try:
        return httpx.get(f"{base}/readyz", timeout=2).status_code == 200
    except httpx.HTTPError:
        return False


@dataclass
class ReadyLog:
    """/readyz sampled from a thread: (time, status code, the workers check)."""

    base: str
    samples: list[tuple[float, int, str]] = field(default_factory=list)
    halt: threading.Event = field(default_factory=threading.Event)

    def run(self) -> None:
        with httpx.Client(base_url=self.base, timeout=5) as c:
            while not self.halt.is_set():
                try:
                    r = c.get("/readyz")
                    self.samples.append((time.monotonic(), r.status_code, r.json()["checks"].get("workers", "")))
                except httpx.HTTPError:
                    pass
                self.halt.wait(0.1)


@pytest.fixture
def served(tmp_path: Path) -> Iterator[Served]:
    # The default beat: serve removes a dead worker's row itself, so readiness turns at the
    # death, not two beats later; and a job's long SQLite write can hold a beat up seconds.
    s = start_serve(tmp_path)
    try:
        poll(lambda: ready(s.base), 120, "serve to be ready (its worker alive)", every=0.3)
        yield s
    finally:
        stop_serve(s)


def test_a_killed_embedded_worker_is_replaced_and_the_next_job_runs(served: Served) -> None:
    (first,) = served.worker_pids()
    probe = ReadyLog(served.base)
    sampler = threading.Thread(target=probe.run, daemon=True)
    sampler.start()
    time.sleep(1.0)  # some samples while the worker lives

    killed_at = time.monotonic()
    os.kill(first, signal.SIGKILL)
    job = Client(served.base).submit("train", {"shipped": True})  # just after: nobody to take it yet
    second = poll(lambda: next((p for p in served.worker_pids() if p != first), None), 10, "a new embedded worker", every=0.05)
    restarted_after = time.monotonic() - killed_at
    assert restarted_after < 5, served.text()[-3000:]
    assert "the embedded worker (pid %d) was killed by SIGKILL" % first in served.text()

    done = Client(served.base).wait(job.id, timeout=180)
    assert done.status == "succeeded"
    poll(lambda: probe.samples and probe.samples[-1][1] == 200, 30, "ready again", every=0.05)
    time.sleep(1.0)
    probe.halt.set()
    sampler.join(10)

    before = [s for s in probe.samples if s[0] < killed_at]
    after = [s for s in probe.samples if s[0] >= killed_at]
    assert before and all(code == 200 for _, code, _ in before)
    down = [i for i, (_, code, _) in enumerate(after) if code == 503]
    # 503 from the death until the new worker's first beat, in one stretch; 200 ever after.
    assert down, "no 503 while no worker was alive"
    assert down == list(range(down[0], down[-1] + 1)) and all(code == 200 for _, code, _ in after[down[-1] + 1 :])
    assert all(after[i][2].startswith("no live worker on queue train, compute") for i in down)
    assert _alive(second) and not _alive(first)
    print(f"restart {restarted_after:.2f} s after SIGKILL; 503 for {after[down[-1]][0] - after[down[0]][0]:.2f} s "
          f"({len(down)} of {len(after)} samples after the kill)")


def test_a_worker_that_keeps_dying_at_once_stops_serve_with_a_readable_error(tmp_path: Path) -> None:
    s = start_serve(tmp_path)
    killed: set[int] = set()
    try:
        def kill_new() -> bool:
            for pid in s.worker_pids():
                if pid not in killed:
                    try:
                        os.kill(pid, signal.SIGKILL)
                    except ProcessLookupError:
                        pass
                    killed.add(pid)
            return s.proc.poll() is not None

        poll(kill_new, 120, "serve to give up", every=0.05)
    finally:
        stop_serve(s)
    out = s.text()
    assert s.proc.returncode == 1, out[-3000:]
    assert len(killed) == 5 and "starting another in 0.5 s" in out and "starting another in 4 s" in out
    last = out.strip().splitlines()[-1]
    assert last.startswith("synergy serve: stopped: the embedded worker (pid ") and "died 5 times in a row, each within 30 s of starting" in last
    assert not any(_alive(p) for p in killed)
