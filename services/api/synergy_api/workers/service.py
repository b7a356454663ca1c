"""Who is alive, as the rest of the API asks it: the list, readiness, and what a queued
job tells its reader when nobody could take it."""

from __future__ import annotations

from datetime import timedelta
from typing import Any

from sqlalchemy import Connection
from sqlalchemy.orm import Session

from synergy_store import workers as store
from synergy_store.jobs import db_now
from synergy_store.kinds import QUEUES
from synergy_store.settings import Settings

from .schemas import WorkerList, WorkerOut


def listing(s: Session, settings: Settings) -> WorkerList:
    rows = store.live(s, settings.worker_live_seconds)
    items = [WorkerOut.model_validate(r, from_attributes=True) for r in rows]
    return WorkerList(items=items, heartbeat_seconds=settings.worker_heartbeat_seconds)


def unserved_queues(s: Session | Connection, settings: Settings) -> list[str]:
    """The queues the API sends to that no live worker consumes."""
    served = store.live_queues(s, settings.worker_live_seconds)
    return [q for q in QUEUES if q not in served]


def waiting_message(queue: str) -> str:
    return f"waiting for a worker on queue {queue}"


class QueueWatch:
    """For one read: which queued jobs wait with no live worker on their queue. The store
    is asked once, and only when some job has been queued longer than a heartbeat (a
    fresh job has not given any worker the chance to take it yet)."""

    def __init__(self, conn: Session | Connection, settings: Settings):
        self.conn, self.settings = conn, settings
        self._now: Any = None
        self._served: set[str] | None = None

    def message_for(self, job: Any) -> str | None:
        if job.status != "queued":
            return None
        if self._now is None:
            self._now = db_now(self.conn)
        if self._now - job.created_at < timedelta(seconds=self.settings.worker_heartbeat_seconds):
            return None
        if self._served is None:
            self._served = store.live_queues(self.conn, self.settings.worker_live_seconds)
        return None if job.queue in self._served else waiting_message(job.queue)
