"""Submitting, reading and cancelling jobs: the rules between HTTP and the store."""

from __future__ import annotations

import hashlib
import logging
import uuid
from typing import TYPE_CHECKING, Any

from sqlalchemy import Connection
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, sessionmaker

from synergy_store import jobs as store
from synergy_store import keys, listing
from synergy_store.broker import send_run
from synergy_store.kinds import KINDS, OUTPUTS, referenced
from synergy_store.models import FINISHED, Job
from synergy_store.outputs import resolve

from synergy_store.settings import Settings

from .. import auth
from ..errors import ApiError, invalid, missing, not_found
from ..workers.service import QueueWatch
from . import admission
from .schemas import ChildJob, JobOut, JobPage, JobSummary, Link, OutputLink

if TYPE_CHECKING:
    from celery import Celery

log = logging.getLogger("synergy.api")


def check_references(s: Session, kind: str, params: dict[str, Any]) -> None:
    """Every id a request names must exist now, so a typo is a 404 naming the field and not
    a failed job. (Any text is a well-formed reference, so naming nothing is not a 422.)
    What names what is declared with the kind (``synergy_store.kinds``)."""
    for reference in KINDS[kind].references:
        output = OUTPUTS[reference.output]
        for named in referenced(params, reference):
            row = resolve(s, output.table, named.ref)
            if row is None:
                raise missing(["body", kind, "params", *named.loc], f"no {output.noun} with id {named.ref!r} (give its id or the id of the job that made it)")
            if named.bound_loc is None:
                continue
            asked = max(named.bound) if isinstance(named.bound, list) else named.bound
            if asked is not None and asked > row.max_synergies:
                what = "values must" if isinstance(named.bound, list) else "must"
                raise invalid(["body", kind, "params", *named.bound_loc], f"{what} be at most {row.max_synergies}, the synergies extracted in {row.id}")


def scoped_idempotency_key(key: str | None, submitted_by: str | None) -> str | None:
    """Idempotency keys are per API key: two keys using the same string get two jobs."""
    if not key or submitted_by is None:
        return key
    scoped = f"{submitted_by}:{key}"
    return scoped if len(scoped) <= 255 else f"{submitted_by}:sha256:{hashlib.sha256(key.encode()).hexdigest()}"


def submit(
    writer: sessionmaker[Session],
    celery: "Celery",
    kind: str,
    params: dict[str, Any],
    idempotency_key: str | None,
    submitted_by: str | None = None,
    settings: Settings | None = None,
) -> tuple[Job, bool]:
    """Write the job, commit, and only then enqueue it (a worker must find the row).
    Returns (job, created); a replayed Idempotency-Key gives the first job back. With
    ``settings``, a key holding its cap of unfinished jobs gets 429 (a replay does not)."""
    digest = store.request_hash(kind, params)
    idempotency_key = scoped_idempotency_key(idempotency_key, submitted_by)
    try:
        with writer() as s, s.begin():
            if idempotency_key:
                old = store.by_idempotency_key(s, idempotency_key)
                if old is not None:
                    return _replay(old, digest), False
            if settings is not None:
                admission.check_active(s, submitted_by, settings)
            check_references(s, kind, params)
            job = store.create_job(s, kind, params, idempotency_key=idempotency_key, submitted_by=submitted_by)
    except IntegrityError:
        # Two requests with one new key raced; the other won. Answer as a replay.
        with writer() as s:
            old = store.by_idempotency_key(s, idempotency_key or "")
            if old is None:
                raise
            return _replay(old, digest), False
    try:
        send_run(celery, job.id, job.queue)
    except Exception as e:  # the row is the truth; a worker's recovery sweep re-sends it
        log.error("could not enqueue job %s: %s", job.id, type(e).__name__)
    return job, True


def _replay(old: Job, digest: str) -> Job:
    if old.request_hash != digest:
        raise ApiError(409, f"Idempotency-Key already used for another request (job {old.id}); use a new key for a new request")
    return old


def page(
    s: Session,
    status: str | None,
    kind: str | None,
    limit: int,
    cursor: uuid.UUID | None,
    parent: uuid.UUID | None = None,
    top_level: bool = False,
    settings: Settings | None = None,
) -> JobPage:
    """One page, newest first, after the job ``cursor`` names (the last of the page before).
    With ``settings``, a job queued where no live worker serves its queue says so."""
    after = None
    if cursor is not None:
        last = store.get_job(s, cursor)
        if last is None:
            raise missing(["query", "cursor"], f"no job with id {cursor}")
        after = listing.encode_cursor(last)
    rows, more = listing.list_jobs(s, status=status, kind=kind, limit=limit, cursor=after, parent=parent, top_level=top_level)
    watch = QueueWatch(s, settings) if settings is not None else None
    return JobPage(items=[summary(j, watch) for j in rows], next_cursor=rows[-1].id if more else None)


def summary(job: Any, watch: QueueWatch | None = None) -> JobSummary:
    """From a Job or a row with the same columns."""
    return JobSummary(
        id=job.id,
        url=f"/jobs/{job.id}",
        kind=job.kind,
        status=job.status,  # type: ignore[arg-type]
        progress=min(max(job.progress, 0.0), 1.0),
        message=(watch.message_for(job) if watch is not None else None) or job.message,
        created_at=job.created_at,
        started_at=job.started_at,
        finished_at=job.finished_at,
        parent_id=job.parent_id,
    )


def read(conn: Connection, job_id: uuid.UUID, key: str | None = None, settings: Settings | None = None) -> tuple[JobOut | None, keys.Grant | None]:
    """The job (None if there is none) and the grant of ``key`` (None if no key was given
    or it is not a live key). With ``settings``, a job queued where no live worker serves
    its queue says so in its message."""
    job = listing.job_and_key(conn, job_id, keys.prefix_of(key) if key else None)
    grant = keys.judge_row(key, job.key_hash, job.key_scopes, job.key_revoked_at) if key else None
    if job.id is None:
        return None, grant
    rows = listing.children_and_outputs(conn, job_id)
    kids = [r for r in rows if r.output is None]
    base = summary(job, QueueWatch(conn, settings) if settings is not None else None)
    span = (job.state or {}).get("span")
    if job.status == "running" and job.lease_owner is None and span and kids:
        # A job waiting on its children shows their mean progress within its stage's span.
        mine = set((job.state or {}).get("_stage_children", [])) or {str(k.id) for k in kids}
        stage = [k for k in kids if str(k.id) in mine] or kids
        done = sum(1.0 if k.status in FINISHED else min(max(k.progress, 0.0), 1.0) for k in stage) / len(stage)
        base.progress = min(max(span[0] + (span[1] - span[0]) * done, 0.0), 1.0)
        base.message = f"{job.message} ({sum(k.status in FINISHED for k in stage)}/{len(stage)} steps done)"
    return JobOut(
        **base.model_dump(),
        params=job.params,
        role=job.role,
        queue=job.queue,
        metrics=job.metrics,
        error=job.error,
        updated_at=job.updated_at,
        attempts=job.attempts,
        cancel_requested=job.cancel_requested,
        parent=Link(id=job.parent_id, url=f"/jobs/{job.parent_id}") if job.parent_id else None,
        children=[
            ChildJob(id=k.id, url=f"/jobs/{k.id}", kind=k.kind, role=k.role, status=k.status, progress=k.progress)  # type: ignore[arg-type]
            for k in kids
        ],
        outputs=[OutputLink(type=r.output, id=r.id, url=OUTPUTS[r.output].url(r.id)) for r in rows if r.output is not None],
    ), grant


def detail(s: Session | Connection, job_id: uuid.UUID, settings: Settings | None = None) -> JobOut:
    out, _ = read(s.connection() if isinstance(s, Session) else s, job_id, settings=settings)
    if out is None:
        raise not_found("job", job_id)
    return out


def render(out: JobOut) -> tuple[bytes, str]:
    """The JSON body and its ETag, from one serialisation (the ETag is over those bytes, so
    any process serving the same row gives the same tag)."""
    body = out.__pydantic_serializer__.to_json(out)
    return body, '"' + hashlib.sha256(body).hexdigest()[:32] + '"'


def cancel(writer: sessionmaker[Session], job_id: uuid.UUID, caller: auth.Caller | None = None) -> None:
    """Cancel a job and its subtree. With keys, a ``submit`` key cancels only what it
    submitted (a child belongs to its root's submitter); ``admin`` cancels any."""
    with writer() as s, s.begin():
        if caller is not None and "admin" not in caller.scopes:
            owner = store.root_submitter(s, job_id)
            if owner is not None and owner != caller.prefix:
                raise ApiError(403, f"job {job_id} was submitted by another API key; only that key or an admin key may cancel it")
        try:
            store.request_cancel(s, job_id)
        except KeyError:
            raise not_found("job", job_id) from None
        except store.Conflict as e:
            raise ApiError(409, str(e)) from None
