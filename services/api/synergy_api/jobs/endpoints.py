"""/jobs: submit, list, read (with ETag and long-poll), cancel."""

from __future__ import annotations

import asyncio
import hashlib
import time
import uuid
from typing import Annotated, Literal

from anyio import to_thread
from fastapi import APIRouter, Body, Depends, Header, Query, Request, Response
from pydantic import TypeAdapter

from synergy_store.models import FINISHED

from .. import auth
from ..bodies import service as bodies
from ..deps import CeleryDep, ReadSession, SettingsDep, WriteSessions
from ..errors import error_responses
from ..links import link, output_links
from ..strict import strict_json
from . import admission, reads, series, service
from .schemas import SUBMIT_DESCRIPTION, SUBMIT_EXAMPLES, JobCreate, JobKind, JobOut, JobPage, JobStatus

router = APIRouter(prefix="/jobs", tags=["jobs"])

MAX_WAIT_S = 30.0
POLL_S = 0.25

SUBMIT_ERRORS = error_responses(
    400,
    403,
    404,
    409,
    413,
    415,
    422,
    429,
    descriptions={
        403: "A cross-origin POST (an origin neither the API's own nor in SYNERGY_CORS_ORIGINS)",
        404: "An id in `params` names no output, nor a finished job that made one, nor a stored body (POST /bodies); `message` names the field",
        409: "Idempotency-Key already used with another body",
        422: "Invalid input, a job over SYNERGY_MAX_JOB_COST, or a body declared inline that its check refuses; `message` names the field and the bound",
    },
)
LOCATION = {"Location": {"description": "`/jobs/{id}` of the job", "schema": {"type": "string"}}}
JOB_LINKS = {"job": link("/jobs/{job_id}", "Watch the job", job_id="$response.body#/id")}
ETAG = {"ETag": {"description": "The job's current version; send it back in If-None-Match", "schema": {"type": "string"}}}


strict_json_types = strict_json(TypeAdapter(JobCreate))


@router.post(
    "",
    status_code=202,
    response_model=JobOut,
    description=SUBMIT_DESCRIPTION,
    dependencies=[Depends(strict_json_types)],
    responses={202: {"description": "The job, as GET /jobs/{id} shows it", "headers": LOCATION, "links": JOB_LINKS}, **SUBMIT_ERRORS},
)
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
    # A stored body's id becomes its declaration; a declaration given inline is checked.
    params = bodies.resolve_params(session, body.kind, body.params, settings)
    job, created = service.submit(writer, celery, body.kind, params, idempotency_key, getattr(request.state, "api_key", None), settings)
    response.headers["Location"] = f"/jobs/{job.id}"
    if not created:
        response.headers["Idempotent-Replayed"] = "true"
    return service.detail(session, job.id, settings)


@router.get(
    "",
    response_model=JobPage,
    responses={
        200: {"description": "A page of jobs", "headers": ETAG, "links": {"newest": link("/jobs/{job_id}", "The newest job on the page", job_id="$response.body#/items/0/id")}},
        304: {"description": "Not modified: the page is still the one whose ETag was given in If-None-Match", "headers": ETAG},
        **error_responses(404, 422, descriptions={404: "The cursor names no job"}),
    },
)
def list_jobs(
    session: ReadSession,
    settings: SettingsDep,
    status: JobStatus | None = None,
    kind: JobKind | None = None,
    limit: Annotated[int, Query(ge=1, le=200)] = 50,
    cursor: Annotated[uuid.UUID | None, Query(description="`next_cursor` of the previous page: the id of the last job on it.")] = None,
    parent: Annotated[uuid.UUID | Literal["none"] | None, Query(description="A job id: only its children; `none`: only jobs without a parent.")] = None,
    if_none_match: Annotated[str | None, Header(max_length=200)] = None,
) -> Response:
    page = service.page(session, status, kind, limit, cursor, parent=parent if isinstance(parent, uuid.UUID) else None, top_level=parent == "none", settings=settings)
    body = page.model_dump_json().encode()
    return reads.respond("", body, f'"{hashlib.sha256(body).hexdigest()[:32]}"', if_none_match)


@router.get(
    "/{job_id}",
    response_model=JobOut,
    responses={
        200: {"description": "The job", "headers": ETAG, "links": output_links("/outputs/0/id")},
        304: {"description": "Not modified: the job still has an ETag given in If-None-Match", "headers": ETAG},
        **error_responses(404, 422, descriptions={404: "No such job"}),
    },
)
@auth.checks_key_itself
async def get_job(
    job_id: uuid.UUID,
    request: Request,
    wait: Annotated[float, Query(ge=0.0, le=MAX_WAIT_S, description="Long-poll: answer as soon as the job changes, or after this many seconds (at most SYNERGY_MAX_WAIT_SECONDS).")] = 0.0,
    if_none_match: Annotated[str | None, Header(max_length=reads.MAX_HEADER, description="ETags from earlier answers, comma-separated; any text up to the bound.")] = None,
) -> Response:
    engine, settings = request.app.state.read_engine, request.app.state.settings
    bound = min(wait, settings.max_wait_seconds)
    key = auth.presented(request)
    status, body, tag = await to_thread.run_sync(reads.load, engine, job_id, key, key is not None, settings, limiter=reads.limiter())
    # Wait for a change against what the client has (If-None-Match) or, without one,
    # against the state when it asked.
    seen = if_none_match or tag
    deadline = time.monotonic() + bound
    while tag == seen and status not in FINISHED and time.monotonic() < deadline:
        await asyncio.sleep(POLL_S)
        status, body, tag = await to_thread.run_sync(reads.load, engine, job_id, None, False, settings, limiter=reads.limiter())
    return reads.respond(status, body, tag, if_none_match)


@router.post(
    "/{job_id}/cancel",
    status_code=202,
    response_model=JobOut,
    responses=error_responses(
        403, 404, 409, 413, 415, 422, descriptions={403: "A `submit` key cancels only its own jobs (`admin`: any), or a cross-origin POST", 404: "No such job", 409: "The job already finished"}
    ),
)
def cancel_job(job_id: uuid.UUID, session: ReadSession, writer: WriteSessions, settings: SettingsDep, request: Request) -> JobOut:
    service.cancel(writer, job_id, auth.caller(request))
    return service.detail(session, job_id, settings)


router.include_router(series.router)
