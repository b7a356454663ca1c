"""A job's series: points appended as it runs, read back from a sequence number on.

``seq`` is per job and gapless (1, 2, ...): each append takes the next number inside a
savepoint, and two writers that race for the same number (two sweep cells finishing at
once) collide on the primary key, so the loser retries with the one after. A reader
therefore never sees N + 1 before N.
"""

from __future__ import annotations

import uuid
from typing import Any

from sqlalchemy import func, insert, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from .models import SeriesPoint, utcnow
from .outputs import _jsonable

APPEND_TRIES = 20


def last_seq(s: Session, job_id: uuid.UUID) -> int:
    return int(s.scalar(select(func.coalesce(func.max(SeriesPoint.seq), 0)).where(SeriesPoint.job_id == job_id)) or 0)


def append(s: Session, job_id: uuid.UUID, items: list[dict[str, Any]]) -> int:
    """Append ``items`` (JSON-able; NaN becomes null) in order; returns the last seq."""
    if not items:
        return last_seq(s, job_id)
    rows = [_jsonable(item) for item in items]
    for _ in range(APPEND_TRIES):
        start = last_seq(s, job_id) + 1
        try:
            with s.begin_nested():
                s.execute(insert(SeriesPoint), [{"job_id": job_id, "seq": start + i, "item": row, "created_at": utcnow()} for i, row in enumerate(rows)])
            return start + len(rows) - 1
        except IntegrityError:
            continue
    raise RuntimeError(f"series of job {job_id}: no free sequence number after {APPEND_TRIES} tries")


def read(s: Session, job_id: uuid.UUID, since: int, limit: int) -> list[dict[str, Any]]:
    """Points with seq > ``since``, oldest first, at most ``limit``; each carries its seq."""
    q = select(SeriesPoint.seq, SeriesPoint.item, SeriesPoint.created_at).where(SeriesPoint.job_id == job_id, SeriesPoint.seq > since).order_by(SeriesPoint.seq).limit(limit)
    return [{**item, "seq": seq, "at": at.isoformat()} for seq, item, at in s.execute(q)]
