"""Service tests: SQLite in a temporary folder, Celery's in-memory broker, and a worker
thread started the way ``celery.contrib.pytest``'s ``celery_worker`` fixture does
(``celery.contrib.testing.worker.start_worker``). The plugin itself is not loaded:
``pytest_plugins`` is refused outside the top-level conftest, which is not ours."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from synergy_store import migrate
from synergy_store.db import dispose_all
from synergy_store.settings import Settings


FINISHED = ("succeeded", "failed", "cancelled")
LOCAL = "http://127.0.0.1"


def make_settings(tmp: Path, **kw: Any) -> Settings:
    base: dict[str, Any] = dict(data_dir=tmp, broker_url="memory://", heartbeat_seconds=0.2, lease_seconds=30.0)
    return Settings(**{**base, **kw})


@pytest.fixture
def settings(tmp_path: Path) -> Iterator[Settings]:
    s = make_settings(tmp_path)
    migrate.upgrade(s.database_url)
    yield s
    dispose_all()


@pytest.fixture
def celery_app(settings: Settings) -> Any:
    """Our worker app, pointed at this test's store; the in-memory queues start empty."""
    from synergy_worker import app as worker

    worker.configure(settings)
    with worker.app.connection_for_write() as conn:
        for q in ("train", "compute"):
            try:
                conn.default_channel.queue_purge(q)
            except Exception:
                pass
    return worker.app


@pytest.fixture
def celery_worker_parameters() -> dict[str, Any]:
    return {"perform_ping_check": False, "queues": ["train", "compute"], "shutdown_timeout": 30.0}


# Celery's consumer loop waits up to 2 s for a message before it looks at the stop flag,
# and the in-memory transport sleeps a poll interval on top: 3-4 s to stop each worker
# thread. Waits of a tenth of a second stop it in one; messages are delivered as before.
DRAIN_SECONDS = 0.1


@pytest.fixture
def celery_worker(celery_app: Any, celery_worker_parameters: dict[str, Any], monkeypatch: pytest.MonkeyPatch) -> Iterator[Any]:
    from celery.contrib.testing.worker import start_worker
    from kombu.transport.virtual import Transport

    drain = Transport.drain_events

    def drain_briefly(self: Transport, connection: Any, timeout: float | None = None) -> Any:
        return drain(self, connection, timeout=DRAIN_SECONDS if timeout is None else min(timeout, DRAIN_SECONDS))

    monkeypatch.setattr(Transport, "drain_events", drain_briefly)
    with start_worker(celery_app, pool="solo", **celery_worker_parameters) as w:
        yield w


@pytest.fixture
def client(settings: Settings, celery_app: Any) -> Iterator[TestClient]:
    from synergy_api.main import create_app

    # A loopback Host: the open API answers no other (DNS rebinding).
    with TestClient(create_app(settings, celery=celery_app), base_url=LOCAL) as c:
        yield c


def wait_for(client: TestClient, job_id: str, timeout: float = 120.0, until: Callable[[dict], bool] | None = None) -> dict:
    """Long-poll GET /jobs/{id} until the job finishes (or ``until`` holds)."""
    until = until or (lambda j: j["status"] in FINISHED)
    deadline = time.monotonic() + timeout
    job: dict = {}
    while time.monotonic() < deadline:
        job = client.get(f"/jobs/{job_id}", params={"wait": 2}).json()
        if until(job):
            return job
    raise AssertionError(f"job {job_id} did not get there in {timeout} s: {job.get('status')} {job.get('message')}")
