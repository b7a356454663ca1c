"""A worker's row in the store: written when it is ready, rewritten every
``worker_heartbeat_seconds`` with the jobs it runs, removed when it stops cleanly. The API
reads who is alive from these rows, whatever the broker: Redis keeps no such list, and
the SQLite broker none at all."""

from __future__ import annotations

import logging
import os
import socket
import threading
import time
import uuid
from collections.abc import Callable
from typing import Any

from synergy_store import workers as store
from synergy_store.broker import ADVANCE_JOB, RUN_JOB
from synergy_store.db import session_factory
from synergy_store.settings import Settings

log = logging.getLogger("synergy.worker")

JOB_TASKS = (RUN_JOB, ADVANCE_JOB)


def presence_of(consumer: Any) -> store.Presence:
    """Who this worker is, from the Celery consumer that just became ready."""
    queues = sorted(q.name for q in getattr(consumer.task_consumer, "queues", []) or [])
    controller = getattr(consumer, "controller", None)
    concurrency = int(getattr(controller, "concurrency", None) or 1)
    return store.Presence(name=str(consumer.hostname), host=socket.gethostname(), pid=os.getpid(), queues=queues, concurrency=concurrency)


def running_jobs() -> list[uuid.UUID]:
    """The jobs this process's pool runs now, the earliest started first. The main process
    tracks every request its pool accepted (prefork included), so no pool process is asked."""
    from celery.worker import state

    found: list[tuple[float, uuid.UUID]] = []
    for request in list(state.active_requests):
        if getattr(request, "task_name", None) not in JOB_TASKS:
            continue
        try:
            found.append((float(request.time_start or 0.0), uuid.UUID(str(request.args[0]))))
        except (IndexError, TypeError, ValueError):
            continue
    return [job for _, job in sorted(found, key=lambda pair: pair[0])]


class WorkerBeat(threading.Thread):
    """Beats on a fixed schedule (not "interval after the last write"), so a slow write does
    not push every later beat back and make a live worker look gone."""

    def __init__(self, settings: Settings, me: store.Presence, running: Callable[[], list[uuid.UUID]] = running_jobs):
        super().__init__(name="synergy-presence", daemon=True)
        self.settings, self.me, self.running = settings, me, running
        self.halt = threading.Event()

    def beat(self) -> None:
        began = time.monotonic()
        try:
            with session_factory(self.settings.database_url, write=True)() as s, s.begin():
                store.beat(s, self.me, self.running())
        except Exception as e:  # one missed beat is within the window readers allow
            log.warning("worker heartbeat failed: %s", type(e).__name__)
            return
        # A beat held up (a starved CPU, a SQLite file another writer holds) is how a live
        # worker comes to look gone: say so, with what the readers allow.
        took = time.monotonic() - began
        if took > self.settings.worker_heartbeat_seconds / 2:
            log.warning("worker heartbeat took %.1f s (readers count a worker gone after %g s without one)", took, self.settings.worker_live_seconds)

    def run(self) -> None:
        """Beats after the first (which ``start_beating`` writes before the thread starts)."""
        interval = self.settings.worker_heartbeat_seconds
        due = time.monotonic()
        while True:
            due = max(due + interval, time.monotonic())
            if self.halt.wait(due - time.monotonic()):
                return
            self.beat()

    def start_beating(self) -> None:
        self.beat()
        self.start()

    def stop(self) -> None:
        """Stop beating and remove the row (a clean shutdown)."""
        self.halt.set()
        self.join(timeout=10)
        try:
            with session_factory(self.settings.database_url, write=True)() as s, s.begin():
                store.forget(s, self.me.name)
        except Exception as e:
            log.warning("could not remove this worker's row: %s", type(e).__name__)
