"""Worker rows: each worker process upserts its own as it heartbeats, and everyone else
reads who is alive from ``last_beat`` (on the database's clock, as leases are)."""

from __future__ import annotations

import uuid
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import timedelta
from typing import Any, cast

from sqlalchemy import Connection, CursorResult, delete, select, update
from sqlalchemy.orm import Session

from .jobs import db_now
from .models import WorkerRow

# A row silent for this long is not a worker that may still come back: it is removed.
FORGET_AFTER_S = 24 * 3600.0


@dataclass(frozen=True)
class Presence:
    """What a worker says about itself on every beat."""

    name: str
    host: str
    pid: int
    queues: Sequence[str]
    concurrency: int


def beat(s: Session, me: Presence, running: Sequence[uuid.UUID]) -> None:
    """Write (or create) the worker's row: its queues, the jobs it runs, the time now."""
    now = db_now(s)
    values = {
        "host": me.host,
        "pid": me.pid,
        "queues": list(me.queues),
        "concurrency": me.concurrency,
        "current_job": running[0] if running else None,
        "running_jobs": [str(j) for j in running],
        "last_beat": now,
    }
    # Each row has one writer, its own worker, so update-then-insert cannot race.
    res = cast(CursorResult[Any], s.execute(update(WorkerRow).where(WorkerRow.name == me.name).values(**values).execution_options(synchronize_session=False)))
    if res.rowcount == 0:
        s.add(WorkerRow(name=me.name, started_at=now, **values))
        s.flush()
    s.execute(delete(WorkerRow).where(WorkerRow.last_beat < now - timedelta(seconds=FORGET_AFTER_S)))


def forget(s: Session, name: str) -> None:
    """A worker going away cleanly removes its row, so nobody counts on it meanwhile."""
    s.execute(delete(WorkerRow).where(WorkerRow.name == name))


def forget_process(s: Session, host: str, pid: int) -> int:
    """Remove the rows of a process known to be dead (``synergy serve`` saw its worker exit)."""
    res = cast(CursorResult[Any], s.execute(delete(WorkerRow).where(WorkerRow.host == host, WorkerRow.pid == pid)))
    return int(res.rowcount)


def live(s: Session, within_s: float) -> list[WorkerRow]:
    """The workers that beat within the last ``within_s`` seconds, by name."""
    cutoff = db_now(s) - timedelta(seconds=within_s)
    return list(s.scalars(select(WorkerRow).where(WorkerRow.last_beat >= cutoff).order_by(WorkerRow.name)))


def live_queues(s: Session | Connection, within_s: float) -> set[str]:
    """Every queue at least one live worker consumes."""
    cutoff = db_now(s) - timedelta(seconds=within_s)
    rows = s.execute(select(WorkerRow.queues).where(WorkerRow.last_beat >= cutoff))
    return {str(q) for (queues,) in rows for q in queues or []}
