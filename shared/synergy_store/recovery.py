"""What recovery asks of the store: the jobs that should be running or waiting for a
worker, whatever the broker holds (the reaper and ``synergy worker``'s start re-send their
messages; claims drop the duplicates)."""

from __future__ import annotations

import uuid
from datetime import datetime

from sqlalchemy import exists, or_, select
from sqlalchemy.orm import Session

from .jobs import db_now
from .models import FINISHED, Job


def lapsed_leases(s: Session) -> list[tuple[uuid.UUID, str, str | None]]:
    """(id, queue, stage) of the running jobs whose worker stopped renewing its lease."""
    rows = s.execute(select(Job.id, Job.queue, Job.stage).where(Job.status == "running", Job.lease_owner.is_not(None), Job.lease_expires_at < db_now(s)))
    return [(r.id, r.queue, r.stage) for r in rows]


def queued_jobs(s: Session, before: datetime | None = None) -> list[tuple[uuid.UUID, str]]:
    """(id, queue) of the queued jobs, those last touched before ``before`` if given."""
    query = select(Job.id, Job.queue).where(Job.status == "queued")
    if before is not None:
        query = query.where(Job.updated_at < before)
    return [(r.id, r.queue) for r in s.execute(query)]


def waiting_parents(s: Session, idle_since: datetime | None = None) -> list[uuid.UUID]:
    """Orchestrating jobs waiting on their children (running, no lease, a stage). With
    ``idle_since``: only those untouched since then whose children all finished before it,
    so an advance should have come and did not."""
    query = select(Job.id).where(Job.status == "running", Job.lease_owner.is_(None), Job.stage.is_not(None))
    if idle_since is not None:
        kid = Job.__table__.alias("kid")
        query = query.where(
            Job.updated_at < idle_since,
            ~exists().where(kid.c.parent_id == Job.id, or_(kid.c.status.not_in(FINISHED), kid.c.finished_at >= idle_since)),
        )
    return list(s.scalars(query))
