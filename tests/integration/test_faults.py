"""Faults against the real PostgreSQL + Redis and real `synergy worker` subprocesses:
a worker killed with SIGKILL mid-training, Redis restarted (no persistence) while jobs are
queued and one is running, and two workers racing for one job.

Jobs are written to the store and announced with the same `send_run` the API uses after
its commit. The Redis restart uses a private `redis-server` on a free loopback port, so
the machine's shared Redis (and whoever else uses it) is never touched."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from sqlalchemy import func, select

from synergy_store import jobs
from synergy_store.broker import make_celery, send_run
from synergy_store.db import session_scope
from synergy_store.models import Generalization, Job, Policy
from synergy_store.settings import Settings

from service.fakes import add_synergy_set

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
LEASE_S = 4.0  # short, so a dead worker's job is taken over within seconds
N_ENVS = 4  # the smoke recipe on 4 envs: a fraction of a second per PPO update on a busy box
STEPS_PER_UPDATE = N_ENVS * 100  # n_envs x n_steps (one episode per env per update)
CMA = {"generations": 2, "repeats": 1}


def spawn_worker(settings: Settings, log: Path, *, queues: str = "train,compute", loglevel: str = "INFO") -> subprocess.Popen[bytes]:
    """`synergy worker` in its own process group (so SIGKILL takes its pool children too)."""
    env = {**os.environ, "SYNERGY_DATABASE_URL": settings.database_url, "SYNERGY_BROKER_URL": settings.broker_url,
           "SYNERGY_DATA_DIR": str(settings.data_dir), "SYNERGY_HEARTBEAT_SECONDS": "0.5", "SYNERGY_LEASE_SECONDS": str(LEASE_S)}
    cmd = [sys.executable, "-m", "synergy_cli", "worker", "--queues", queues, "--concurrency", "1", "--loglevel", loglevel]
    return subprocess.Popen(cmd, env=env, cwd=ROOT, stdout=log.open("ab"), stderr=subprocess.STDOUT, start_new_session=True)


def kill9(proc: subprocess.Popen[bytes]) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait(timeout=30)


def stop(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            pass
    kill9(proc)  # whatever is left of the group


@pytest.fixture
def procs() -> Iterator[list[subprocess.Popen[bytes]]]:
    started: list[subprocess.Popen[bytes]] = []
    yield started
    for p in started:
        stop(p)


def job_row(settings: Settings, jid: uuid.UUID) -> dict[str, Any]:
    with session_scope(settings.database_url) as s:
        j = s.get(Job, jid)
        assert j is not None
        return {"status": j.status, "attempts": j.attempts, "metrics": dict(j.metrics or {}), "error": j.error, "message": j.message}


def poll(fn: Callable[[], Any], timeout: float, what: str, every: float = 0.2) -> Any:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        got = fn()
        if got:
            return got
        time.sleep(every)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def all_finished(settings: Settings, ids: list[uuid.UUID]) -> list[dict[str, Any]] | None:
    rows = [job_row(settings, j) for j in ids]
    return rows if all(r["status"] in ("succeeded", "failed", "cancelled") for r in rows) else None


def submit(settings: Settings, celery: Any, kind: str, params: dict[str, Any], send: bool = True) -> uuid.UUID:
    with session_scope(settings.database_url) as s:
        job = jobs.create_job(s, kind, params)
        jid, queue = job.id, job.queue
    if send:
        send_run(celery, jid, queue)
    return jid


def checkpoint_steps(settings: Settings, jid: uuid.UUID) -> list[int]:
    d = settings.checkpoint_dir / str(jid)
    return sorted(int(p.name.split("-")[1]) for p in d.glob("step-*") if (p / "state.json").is_file()) if d.is_dir() else []


def test_sigkill_mid_training_resumes_from_checkpoint_and_finishes_once(settings: Settings, procs: list, tmp_path: Path) -> None:
    settings = settings.model_copy(update={"lease_seconds": LEASE_S})
    celery = make_celery(settings)
    total, every = 50 * STEPS_PER_UPDATE, 2
    jid = submit(settings, celery, "train", {"preset": "smoke", "total_steps": total, "n_envs": N_ENVS, "torch_threads": 1, "checkpoint_every": every, "task": {"target_set": "horizontal"}})
    procs.append(spawn_worker(settings, tmp_path / "w1.log", queues="train"))

    # Kill once a few checkpoints exist and the job is well into training.
    def far_enough() -> Any:
        row = job_row(settings, jid)
        ck = checkpoint_steps(settings, jid)
        return row if row["status"] == "running" and ck and ck[-1] >= 12 * STEPS_PER_UPDATE else None

    poll(far_enough, 180, "the first worker to train past a few checkpoints")
    kill9(procs[0])
    before = job_row(settings, jid)
    seen_before = int(before["metrics"].get("steps", 0))
    resume_point = checkpoint_steps(settings, jid)[-1]
    assert before["status"] == "running" and before["attempts"] == 1
    assert seen_before - resume_point <= every * STEPS_PER_UPDATE, (seen_before, resume_point)
    assert resume_point < total

    procs.append(spawn_worker(settings, tmp_path / "w2.log", queues="train"))
    steps_seen: list[int] = []

    def finished() -> Any:
        row = job_row(settings, jid)
        # Rows the second worker wrote (the first one's last row stays until it writes its own).
        if row["attempts"] >= 2 and "steps" in row["metrics"] and int(row["metrics"]["steps"]) != seen_before:
            steps_seen.append(int(row["metrics"]["steps"]))
        return row if row["status"] in ("succeeded", "failed", "cancelled") else None

    end = poll(finished, 240, "the second worker to take the job over and finish it", every=0.1)
    logs = (tmp_path / "w1.log").read_text() + (tmp_path / "w2.log").read_text()
    assert end["status"] == "succeeded", (end, logs[-3000:])
    assert end["attempts"] >= 2
    # Resumed, not restarted: every progress row the second worker wrote is past the checkpoint.
    assert steps_seen and min(steps_seen) >= resume_point, (resume_point, steps_seen[:10])
    with session_scope(settings.database_url) as s:
        policies = list(s.scalars(select(Policy).where(Policy.job_id == jid)))
        assert len(policies) == 1
        curve = [int(r["steps"]) for r in policies[0].learning_curve]
        assert policies[0].steps == total and curve[-1] == total
        assert curve == sorted(set(curve)) and len(curve) == total // STEPS_PER_UPDATE  # one row per update, none twice
    assert not (settings.checkpoint_dir / str(jid)).exists()  # cleaned up once stored


class PrivateRedis:
    """A throw-away redis-server on a free loopback port, restartable without persistence."""

    def __init__(self, workdir: Path):
        with socket.socket() as sock:
            sock.bind(("127.0.0.1", 0))
            self.port = sock.getsockname()[1]
        self.workdir, self.proc = workdir, None
        self.url = f"redis://127.0.0.1:{self.port}/0"

    def start(self) -> None:
        cmd = [shutil.which("redis-server") or "redis-server", "--bind", "127.0.0.1", "--port", str(self.port), "--save", "",
               "--appendonly", "no", "--dir", str(self.workdir)]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        poll(self.ping, 20, "the private redis-server to answer", every=0.05)

    def ping(self) -> bool:
        import redis

        try:
            return bool(redis.Redis(port=self.port, socket_connect_timeout=0.5).ping())
        except Exception:
            return False

    def llen(self, queue: str) -> int:
        import redis

        return int(redis.Redis(port=self.port).llen(queue))

    def stop(self) -> None:
        if self.proc is not None:
            self.proc.kill()  # like `shutdown nosave`: every message is gone
            self.proc.wait(timeout=10)
            self.proc = None


@pytest.fixture
def private_redis(tmp_path: Path, redis_url: str) -> Iterator[PrivateRedis]:
    if shutil.which("redis-server") is None:
        pytest.skip("redis-server not on PATH: cannot restart a private Redis")
    r = PrivateRedis(tmp_path)
    r.start()
    yield r
    r.stop()


def test_redis_restart_loses_no_job(settings: Settings, procs: list, private_redis: PrivateRedis, tmp_path: Path) -> None:
    settings = settings.model_copy(update={"lease_seconds": LEASE_S, "broker_url": private_redis.url})
    celery = make_celery(settings)
    with session_scope(settings.database_url) as s:
        src = [str(add_synergy_set(s, seed=i, max_l=2)) for i in range(2)]
    gen = {"repertories": [{"source": src[0], "n_synergies": 2}, {"source": src[1], "n_synergies": 1}], "cma": CMA}
    procs.append(spawn_worker(settings, tmp_path / "w.log"))
    train = submit(settings, celery, "train", {"preset": "smoke", "total_steps": 40 * STEPS_PER_UPDATE, "n_envs": N_ENVS, "torch_threads": 1, "task": {"target_set": "horizontal"}})
    poll(lambda: job_row(settings, train)["status"] == "running", 120, "the train job to start")
    queued = [submit(settings, celery, "generalize", gen) for _ in range(3)]
    assert private_redis.llen("compute") == 3  # waiting behind the training (one job at a time)

    private_redis.stop()
    # While the broker is down a job commits but its message cannot be sent.
    unsent = submit(settings, celery, "generalize", gen, send=False)
    time.sleep(1.0)
    private_redis.start()
    assert private_redis.llen("compute") == 0  # the messages are gone
    assert job_row(settings, train)["status"] == "running"

    ids = [train, *queued, unsent]
    rows = poll(lambda: all_finished(settings, ids), 240, "every job to finish after the Redis restart", every=0.5)
    log = (tmp_path / "w.log").read_text()
    assert [r["status"] for r in rows] == ["succeeded"] * len(ids), (rows, log[-3000:])
    assert all(r["attempts"] == 1 for r in rows), rows  # nothing ran twice
    with session_scope(settings.database_url) as s:
        assert s.scalar(select(func.count()).select_from(Policy).where(Policy.job_id == train)) == 1
        for j in [*queued, unsent]:
            assert s.scalar(select(func.count()).select_from(Generalization).where(Generalization.job_id == j)) == 1


def test_two_worker_processes_race_for_one_job_it_runs_once(settings: Settings, procs: list, tmp_path: Path) -> None:
    """The process-level twin of test_postgres_redis.py::test_claim_race_on_postgres: the
    job's message is delivered three times, two live workers take copies, one runs it."""
    settings = settings.model_copy(update={"lease_seconds": LEASE_S})
    celery = make_celery(settings)
    with session_scope(settings.database_url) as s:
        src = [str(add_synergy_set(s, seed=i, max_l=2)) for i in range(2)]
    logs = [tmp_path / "a.log", tmp_path / "b.log"]
    procs.extend(spawn_worker(settings, p, queues="compute") for p in logs)
    poll(lambda: all("ready" in p.read_text() for p in logs), 120, "both workers to be ready", every=0.5)
    body = {"repertories": [{"source": src[0], "n_synergies": 2}, {"source": src[1], "n_synergies": 1}], "cma": {"generations": 6, "repeats": 1}}
    jid = submit(settings, celery, "generalize", body)
    send_run(celery, jid, "compute")
    send_run(celery, jid, "compute")
    (end,) = poll(lambda: all_finished(settings, [jid]), 120, "the job to finish")
    text = "".join(p.read_text() for p in logs)
    assert end["status"] == "succeeded" and end["attempts"] == 1, (end, text[-3000:])
    # Both workers received a copy (each runs one task at a time, so the duplicates spread).
    poll(lambda: sum("synergy.run_job" in p.read_text() and "received" in p.read_text().lower() for p in logs) == 2, 30,
         "both workers to have received a copy", every=0.5)
    time.sleep(1.0)
    with session_scope(settings.database_url) as s:
        assert s.scalar(select(func.count()).select_from(Generalization).where(Generalization.job_id == jid)) == 1
    assert job_row(settings, jid)["attempts"] == 1
