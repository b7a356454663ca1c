"""Job rows: create, claim, heartbeat, finish, cancel (listing: .listing). Every state change is a
conditional UPDATE, so two workers (or a worker and a cancelling client) never both win."""

from __future__ import annotations

import hashlib
import json
import uuid
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from typing import Any

from sqlalchemy import Connection, and_, func, or_, select, update
from sqlalchemy.orm import Session

from .kinds import queue_for
from .models import FINISHED, Job, utcnow


def db_now(s: Session | Connection) -> datetime:
    """The database's clock. Leases are written and compared by many hosts: on one clock,
    a host whose clock runs ahead cannot take a live lease, nor one running behind keep a
    lapsed one. (A SQLite file lives on one host, whose clock that is.)"""
    bind = s.get_bind() if isinstance(s, Session) else s
    if bind.dialect.name == "sqlite":
        return utcnow()
    value = s.scalar(select(func.now()))
    assert isinstance(value, datetime)
    return value.astimezone(UTC) if value.tzinfo else value.replace(tzinfo=UTC)


def request_hash(kind: str, params: dict[str, Any]) -> str:
    """Hash of the validated request, so an Idempotency-Key replay can be compared."""
    body = json.dumps({"kind": kind, "params": params}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(body.encode()).hexdigest()


def create_job(
    s: Session,
    kind: str,
    params: dict[str, Any],
    *,
    parent_id: uuid.UUID | None = None,
    role: str | None = None,
    idempotency_key: str | None = None,
    submitted_by: str | None = None,
) -> Job:
    job = Job(
        id=uuid.uuid4(),
        kind=kind,
        params=params,
        status="queued",
        parent_id=parent_id,
        role=role,
        queue=queue_for(kind),
        idempotency_key=idempotency_key,
        request_hash=request_hash(kind, params),
        submitted_by=submitted_by,
        message="queued",
    )
    s.add(job)
    s.flush()
    return job


def get_job(s: Session, job_id: uuid.UUID) -> Job | None:
    return s.get(Job, job_id)


def by_idempotency_key(s: Session, key: str) -> Job | None:
    return s.scalars(select(Job).where(Job.idempotency_key == key)).first()


def active_jobs_of(s: Session, submitted_by: str) -> int:
    """Queued and running jobs a key submitted (their children are part of them)."""
    q = select(func.count()).select_from(Job).where(Job.submitted_by == submitted_by, Job.parent_id.is_(None), Job.status.in_(("queued", "running")))
    return int(s.scalar(q) or 0)


def root_submitter(s: Session, job_id: uuid.UUID) -> str | None:
    """Who submitted the job at the root of this one's tree (children have no submitter
    of their own); None for a job submitted with no key, or no such job."""
    parent, submitter = job_id, None
    while parent is not None:
        row = s.execute(select(Job.parent_id, Job.submitted_by).where(Job.id == parent)).first()
        if row is None:
            return None
        parent, submitter = row.parent_id, row.submitted_by
    return submitter


def children(s: Session, job_id: uuid.UUID) -> list[Job]:
    return list(s.scalars(select(Job).where(Job.parent_id == job_id).order_by(Job.created_at, Job.id)))


def claim(s: Session, job_id: uuid.UUID, owner: str, lease_seconds: float) -> bool:
    """queued -> running for ``owner``; also takes over a running job whose lease lapsed
    (its worker died). Returns whether this caller now holds the job."""
    now = db_now(s)
    # A job cancelled while its worker was dying has nobody left to notice: end it here.
    s.execute(
        update(Job)
        .where(Job.id == job_id, Job.status == "running", Job.cancel_requested.is_(True), Job.lease_expires_at < now)
        .values(status="cancelled", finished_at=now, updated_at=now, lease_owner=None, lease_expires_at=None, message="cancelled")
        .execution_options(synchronize_session=False)
    )
    res = s.execute(
        update(Job)
        .where(
            Job.id == job_id,
            Job.cancel_requested.is_(False),
            or_(Job.status == "queued", and_(Job.status == "running", Job.lease_owner.is_not(None), Job.lease_expires_at < now)),
        )
        .values(
            status="running",
            lease_owner=owner,
            lease_expires_at=now + timedelta(seconds=lease_seconds),
            attempts=Job.attempts + 1,
            started_at=now,
            updated_at=now,
            message="running",
        )
        .execution_options(synchronize_session=False)
    )
    return res.rowcount == 1


def give_up_exhausted(s: Session, job_id: uuid.UUID, max_attempts: int) -> str | None:
    """A step whose lease lapsed in its last allowed attempt ends failed instead of being
    taken over again (a job that kills its worker would otherwise be re-run forever).
    Returns the error written, or None when the job is not such a one."""
    now = db_now(s)
    cond = [Job.id == job_id, Job.status == "running", Job.lease_owner.is_not(None), Job.lease_expires_at < now, Job.cancel_requested.is_(False), Job.stage.is_(None), Job.attempts >= max_attempts]
    row = s.execute(select(Job.attempts, Job.lease_owner, Job.lease_expires_at).where(*cond)).first()
    if row is None:
        return None
    error = (
        f"gave up after {row.attempts} attempts: the worker of attempt {row.attempts} stopped renewing its lease "
        f"(lapsed {row.lease_expires_at:%Y-%m-%d %H:%M:%S} UTC) without finishing: killed, out of memory, crashed, or its host went away"
    )
    res = s.execute(
        update(Job)
        .where(*cond, Job.attempts == row.attempts, Job.lease_owner == row.lease_owner)
        .values(status="failed", error=error, message=f"gave up after {row.attempts} attempts", finished_at=now, updated_at=now, lease_owner=None, lease_expires_at=None)
        .execution_options(synchronize_session=False)
    )
    return error if res.rowcount == 1 else None


def fail_overdue(s: Session, deadlines: dict[str, float]) -> list[tuple[uuid.UUID, uuid.UUID | None]]:
    """Running jobs past their kind's deadline (counted from their latest start) end
    failed, their unfinished descendants cancelled. Returns (job, parent) of each."""
    now = db_now(s)
    ended: list[tuple[uuid.UUID, uuid.UUID | None]] = []
    for kind, seconds in deadlines.items():
        late = select(Job.id, Job.parent_id, Job.started_at).where(Job.kind == kind, Job.status == "running", Job.started_at < now - timedelta(seconds=seconds))
        for jid, parent, started in s.execute(late).all():
            error = f"deadline exceeded: a {kind} job may run {seconds:g} s (SYNERGY_JOB_DEADLINE_{kind.upper()}); this one started {started:%Y-%m-%d %H:%M:%S} UTC"
            res = s.execute(
                update(Job)
                .where(Job.id == jid, Job.status == "running", Job.started_at == started)
                .values(status="failed", error=error, message="deadline exceeded", finished_at=now, updated_at=now, lease_owner=None, lease_expires_at=None)
                .execution_options(synchronize_session=False)
            )
            if res.rowcount == 1:
                _cancel_descendants(s, jid, now)
                ended.append((jid, parent))
    return ended


def _cancel_descendants(s: Session, job_id: uuid.UUID, now: datetime) -> None:
    ids = descendants(s, job_id)
    if ids:
        _flag_cancelled(s, ids, now)


@dataclass
class Beat:
    owned: bool
    cancel_requested: bool


def heartbeat(
    s: Session,
    job_id: uuid.UUID,
    owner: str,
    lease_seconds: float,
    progress: float | None = None,
    message: str | None = None,
    metrics: dict[str, Any] | None = None,
) -> Beat:
    """Renew the lease and write progress; tell the worker whether it should stop."""
    now = db_now(s)
    # Only a change a client can see moves updated_at (and so the ETag); a bare lease
    # renewal must not wake every long-polling client.
    values: dict[str, Any] = {"lease_expires_at": now + timedelta(seconds=lease_seconds)}
    if progress is not None or message is not None or metrics is not None:
        values["updated_at"] = now
    if progress is not None:
        values["progress"] = min(max(float(progress), 0.0), 1.0)
    if message is not None:
        values["message"] = message[:2000]
    if metrics is not None:
        values["metrics"] = metrics
    res = s.execute(update(Job).where(Job.id == job_id, Job.status == "running", Job.lease_owner == owner).values(**values).execution_options(synchronize_session=False))
    cancel = s.scalar(select(Job.cancel_requested).where(Job.id == job_id))
    return Beat(owned=res.rowcount == 1, cancel_requested=bool(cancel))


def finish(
    s: Session,
    job_id: uuid.UUID,
    owner: str | None,
    status: str,
    *,
    message: str = "",
    error: str | None = None,
) -> bool:
    """running -> a final status, only for the lease holder (``owner`` None: an
    orchestrating job, which no worker holds while its children run)."""
    assert status in FINISHED
    now = db_now(s)
    cond = [Job.id == job_id, Job.status == "running"]
    cond.append(Job.lease_owner == owner if owner is not None else Job.lease_owner.is_(None))
    values: dict[str, Any] = dict(status=status, finished_at=now, updated_at=now, message=message or status, error=error, lease_owner=None, lease_expires_at=None)
    if status == "succeeded":
        values["progress"] = 1.0
    res = s.execute(update(Job).where(*cond).values(**values).execution_options(synchronize_session=False))
    return res.rowcount == 1


def take_for_advance(s: Session, job_id: uuid.UUID, owner: str, stage: str, lease_seconds: float, progress: float | None = None) -> bool:
    """Lease a waiting orchestrator to move it on from ``stage`` (and set its ``progress``:
    the finished stage's end, where readers saw it while its children ran); False if
    another advance holds it, or it moved on, or ended."""
    now = db_now(s)
    values: dict[str, Any] = {"lease_owner": owner, "lease_expires_at": now + timedelta(seconds=lease_seconds), "updated_at": now}
    if progress is not None:
        values["progress"] = progress
    return bool(
        s.execute(
            update(Job)
            .where(Job.id == job_id, Job.status == "running", Job.stage == stage, or_(Job.lease_owner.is_(None), Job.lease_expires_at < now))
            .values(**values)
            .execution_options(synchronize_session=False)
        ).rowcount
    )


def set_progress(s: Session, job_id: uuid.UUID, progress: float) -> None:
    s.execute(update(Job).where(Job.id == job_id).values(progress=progress).execution_options(synchronize_session=False))


def ping(s: Session) -> None:
    """A round trip to the database (readiness)."""
    s.execute(select(1)).scalar()


def release_to_parent(s: Session, job_id: uuid.UUID, owner: str, stage: str, state: dict[str, Any] | None, message: str) -> bool:
    """The worker that started an orchestrating job lets go of it: its children now run,
    and the job waits (running, no lease) for them to finish. False if the job is no
    longer this worker's, or a cancel came in meanwhile (then nothing may be handed out)."""
    res = s.execute(
        update(Job)
        .where(Job.id == job_id, Job.status == "running", Job.lease_owner == owner, Job.cancel_requested.is_(False))
        .values(lease_owner=None, lease_expires_at=None, stage=stage, state=state, message=message, updated_at=db_now(s))
        .execution_options(synchronize_session=False)
    )
    return res.rowcount == 1


class Conflict(Exception):
    pass


def descendants(s: Session, job_id: uuid.UUID) -> list[uuid.UUID]:
    out: list[uuid.UUID] = []
    frontier = [job_id]
    while frontier:
        ids = list(s.scalars(select(Job.id).where(Job.parent_id.in_(frontier))))
        out += ids
        frontier = ids
    return out


def request_cancel(s: Session, job_id: uuid.UUID) -> None:
    """Cooperative cancel of a job and all its descendants: a queued job ends now; a
    running one is flagged and its worker stops at its next check. Raises Conflict on a
    finished job; repeating it on an unfinished one is harmless."""
    # The row lock waits out a stage release of this job in flight (PostgreSQL; SQLite's
    # writers queue anyway), so the children it commits are seen below.
    job = s.get(Job, job_id, with_for_update=True, populate_existing=True)
    if job is None:
        raise KeyError(job_id)
    if job.status in FINISHED:
        raise Conflict(f"job {job_id} already {job.status}; nothing to cancel")
    now = db_now(s)
    flagged: set[uuid.UUID] = set()
    todo = [job_id, *descendants(s, job_id)]
    while todo:
        # Flagging a descendant that is releasing its own stage waits for that release
        # too: look again for children committed meanwhile, until there are none.
        _flag_cancelled(s, todo, now)
        flagged.update(todo)
        todo = [i for i in descendants(s, job_id) if i not in flagged]
    s.expire_all()


def _flag_cancelled(s: Session, ids: list[uuid.UUID], now: datetime) -> None:
    """Queued jobs end cancelled; running ones are asked to stop; an orchestrating job
    that no worker holds has nobody to notice the flag, so it ends here."""
    s.execute(
        update(Job)
        .where(Job.id.in_(ids), Job.status == "queued")
        .values(status="cancelled", cancel_requested=True, finished_at=now, updated_at=now, message="cancelled before it started")
        .execution_options(synchronize_session=False)
    )
    s.execute(update(Job).where(Job.id.in_(ids), Job.status == "running").values(cancel_requested=True, updated_at=now, message="cancel requested").execution_options(synchronize_session=False))
    s.execute(
        update(Job)
        .where(Job.id.in_(ids), Job.status == "running", Job.lease_owner.is_(None), Job.stage.is_not(None))
        .values(status="cancelled", finished_at=now, message="cancelled")
        .execution_options(synchronize_session=False)
    )
