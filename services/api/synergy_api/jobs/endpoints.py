"""/jobs: submit, list, read (with ETag and long-poll), cancel."""

from __future__ import annotations

import asyncio
import time
import uuid
from typing import Annotated

from anyio import to_thread
from fastapi import APIRouter, Body, Header, Query, Request, Response

from synergy_store import jobs as store
from synergy_store.models import FINISHED

from .. import auth
from ..deps import CeleryDep, ReadSession, SettingsDep, WriteSessions
from ..errors import invalid
from . import admission, reads, service
from .schemas import SUBMIT_EXAMPLES, JobCreate, JobKind, JobOut, JobPage, JobStatus

router = APIRouter(prefix="/jobs", tags=["jobs"])

MAX_WAIT_S = 30.0
POLL_S = 0.25

ERRORS = {404: {"description": "No such job"}, 422: {"description": "Invalid input; `message` names the field and the bound"}}


@router.post("", status_code=202, response_model=JobOut, responses={409: {"description": "Idempotency-Key reused with another body"}, 422: ERRORS[422], 429: {"description": "The API key holds its cap of queued and running jobs; see Retry-After"}})
def submit_job(
    body: Annotated[JobCreate, Body(openapi_examples=SUBMIT_EXAMPLES)],
    session: ReadSession,
    writer: WriteSessions,
    celery: CeleryDep,
    settings: SettingsDep,
    request: Request,
    response: Response,
    idempotency_key: Annotated[str | None, Header(max_length=255, description="Same key and body: the same job.")] = None,
) -> JobOut:
    admission.check_cost(body.kind, body.params, settings)
    params = body.params.model_dump(mode="json")
    job, created = service.submit(writer, celery, body.kind, params, idempotency_key, getattr(request.state, "api_key", None), settings)
    response.headers["Location"] = f"/jobs/{job.id}"
    if not created:
        response.headers["Idempotent-Replayed"] = "true"
    return service.detail(session, job.id)


@router.get("", response_model=JobPage, responses={422: ERRORS[422]})
def list_jobs(
    session: ReadSession,
    status: JobStatus | None = None,
    kind: JobKind | None = None,
    limit: Annotated[int, Query(ge=1, le=200)] = 50,
    cursor: Annotated[str | None, Query(max_length=200)] = None,
) -> JobPage:
    try:
        rows, nxt = store.list_jobs(session, status=status, kind=kind, limit=limit, cursor=cursor)
    except ValueError as e:
        raise invalid(["query", "cursor"], str(e)) from None
    return JobPage(items=[service.summary(j) for j in rows], next_cursor=nxt)


@router.get("/{job_id}", response_model=JobOut, responses={304: {"description": "Not modified (If-None-Match)"}, **ERRORS})
@auth.checks_key_itself
async def get_job(
    job_id: uuid.UUID,
    request: Request,
    wait: Annotated[float, Query(ge=0.0, le=MAX_WAIT_S, description="Long-poll: answer as soon as the job changes, or after this many seconds.")] = 0.0,
    if_none_match: Annotated[str | None, Header(max_length=200)] = None,
) -> Response:
    engine = request.app.state.read_engine
    bound = min(wait, request.app.state.settings.max_wait_seconds)
    key = auth.presented(request)
    status, body, tag = await to_thread.run_sync(reads.load, engine, job_id, key, key is not None, limiter=reads.limiter())
    # Wait for a change against what the client has (If-None-Match) or, without one,
    # against the state when it asked.
    seen = if_none_match or tag
    deadline = time.monotonic() + bound
    while tag == seen and status not in FINISHED and time.monotonic() < deadline:
        await asyncio.sleep(POLL_S)
        status, body, tag = await to_thread.run_sync(reads.load, engine, job_id, None, False, limiter=reads.limiter())
    return reads.respond(status, body, tag, if_none_match)


@router.post("/{job_id}/cancel", status_code=202, response_model=JobOut, responses={403: {"description": "A `submit` key cancels only its own jobs (`admin`: any)"}, 409: {"description": "The job already finished"}, **ERRORS})
def cancel_job(job_id: uuid.UUID, session: ReadSession, writer: WriteSessions, request: Request) -> JobOut:
    service.cancel(writer, job_id, auth.caller(request))
    return service.detail(session, job_id)
