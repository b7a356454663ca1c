"""Reads for listing jobs: keyset-paginated pages and a job's children with its outputs."""

from __future__ import annotations

import base64
import uuid
from datetime import datetime
from typing import Any

from sqlalchemy import Connection, Float, Row, String, and_, bindparam, cast, literal, null, or_, select, union_all
from sqlalchemy.orm import Session

from .models import OUTPUT_TABLES, ApiKey, Job


def encode_cursor(job: Job) -> str:
    raw = f"{job.created_at.isoformat()}|{job.id}"
    return base64.urlsafe_b64encode(raw.encode()).decode().rstrip("=")


def decode_cursor(cursor: str) -> tuple[datetime, uuid.UUID]:
    """Raises ValueError on anything that is not a cursor this API gave out."""
    try:
        raw = base64.urlsafe_b64decode(cursor + "=" * (-len(cursor) % 4)).decode()
        ts, jid = raw.split("|", 1)
        return datetime.fromisoformat(ts), uuid.UUID(jid)
    except Exception as e:
        raise ValueError("cursor is not one this API gave out") from e


def list_jobs(
    s: Session,
    *,
    status: str | None = None,
    kind: str | None = None,
    limit: int = 50,
    cursor: str | None = None,
    parent: uuid.UUID | None = None,
    top_level: bool = False,
) -> tuple[list[Job], str | None]:
    """Newest first; keyset pagination on (created_at, id) so pages stay stable under inserts.
    ``parent``: only that job's children; ``top_level``: only jobs without a parent."""
    q = select(Job)
    if status:
        q = q.where(Job.status == status)
    if kind:
        q = q.where(Job.kind == kind)
    if parent is not None:
        q = q.where(Job.parent_id == parent)
    elif top_level:
        q = q.where(Job.parent_id.is_(None))
    if cursor:
        ts, jid = decode_cursor(cursor)
        q = q.where(or_(Job.created_at < ts, and_(Job.created_at == ts, Job.id < jid)))
    rows = list(s.scalars(q.order_by(Job.created_at.desc(), Job.id.desc()).limit(limit + 1)))
    more = len(rows) > limit
    rows = rows[:limit]
    return rows, (encode_cursor(rows[-1]) if more and rows else None)


def _children_and_outputs_query() -> Any:
    """A job's children (id, kind, role, status, progress; ``output`` null) and outputs
    (``output`` the type, id; the rest null) in one statement, children first in creation
    order. Bind ``job_id``."""
    jid, c = bindparam("job_id"), Job.__table__.c
    kids = select(literal(0).label("part"), c.id, cast(null(), String).label("output"), c.kind, c.role, c.status, c.progress, c.created_at).where(c.parent_id == jid)
    outs = [
        select(literal(1), t.id, literal(name, String), cast(null(), String), cast(null(), String), cast(null(), String), cast(null(), Float), t.created_at).where(t.job_id == jid)
        for name, t in OUTPUT_TABLES.items()
    ]
    u = union_all(kids, *outs).subquery()
    return select(u.c.id, u.c.output, u.c.kind, u.c.role, u.c.status, u.c.progress).order_by(u.c.part, u.c.created_at, u.c.id)


_J, _K = Job.__table__.c, ApiKey.__table__.c
# GET /jobs/{id} is the hottest read: two statements built once (ids bound per call), plain
# rows, which cost a fraction of ORM objects. The first reads the job and the presented API
# key together: a one-row anchor, outer-joined to both, always gives one row.
_JOB_AND_KEY = select(
    _J.id,
    _J.kind,
    _J.params,
    _J.status,
    _J.progress,
    _J.message,
    _J.metrics,
    _J.error,
    _J.created_at,
    _J.updated_at,
    _J.started_at,
    _J.finished_at,
    _J.parent_id,
    _J.role,
    _J.queue,
    _J.attempts,
    _J.lease_owner,
    _J.cancel_requested,
    _J.state,
    _K.key_hash,
    _K.scopes.label("key_scopes"),
    _K.revoked_at.label("key_revoked_at"),
).select_from(select(literal(1).label("one")).subquery("anchor").outerjoin(Job.__table__, _J.id == bindparam("job_id")).outerjoin(ApiKey.__table__, _K.prefix == bindparam("prefix")))
_KIDS_AND_OUTPUTS = _children_and_outputs_query()


def job_and_key(conn: Connection, job_id: uuid.UUID, prefix: str | None) -> Row[Any]:
    """The job's columns (all null if there is none) and the API key of ``prefix``'s
    ``key_hash``, ``key_scopes``, ``key_revoked_at`` (null if none), in one round trip."""
    return conn.execute(_JOB_AND_KEY, {"job_id": job_id, "prefix": prefix}).one()


def children_and_outputs(conn: Connection, job_id: uuid.UUID) -> list[Row[Any]]:
    """A job's children (``output`` null) and outputs (``output`` their type), children
    first, in creation order."""
    return list(conn.execute(_KIDS_AND_OUTPUTS, {"job_id": job_id}).all())
