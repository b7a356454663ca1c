"""/bodies: upload a body of one's own (checked in a child process), read it back, list them."""

from __future__ import annotations

import uuid
from typing import Annotated

from anyio import to_thread
from fastapi import APIRouter, Body, Depends, Query, Request, Response
from pydantic import TypeAdapter

from synergy_core.params import MAX_MJCF_CHARS, BodyDeclaration

from ..deps import ReadSession, SettingsDep, WriteSessions
from ..errors import error_responses
from ..links import link
from ..strict import strict_json
from . import service
from .schemas import UPLOAD_DESCRIPTION, UPLOAD_EXAMPLES, BodyOut, BodyPage

router = APIRouter(prefix="/bodies", tags=["bodies"])

LOCATION = {"Location": {"description": "`/bodies/{id}` of the stored body", "schema": {"type": "string"}}}
BODY_LINKS = {"body": link("/bodies/{body_id}", "Read the body back", body_id="$response.body#/id")}
UPLOAD_ERRORS = error_responses(
    400,
    403,
    413,
    415,
    422,
    descriptions={
        403: "A cross-origin POST (an origin neither the API's own nor in SYNERGY_CORS_ORIGINS)",
        422: f"Invalid input (the MJCF text is at most {MAX_MJCF_CHARS:,} characters), or a model the check refuses: "
        "`message` names the field and says why (MuJoCo's own message for a model it refuses, or the check's time or memory limit)",
    },
)


@router.post(
    "",
    status_code=201,
    response_model=BodyOut,
    description=UPLOAD_DESCRIPTION,
    dependencies=[Depends(strict_json(TypeAdapter(BodyDeclaration)))],
    responses={201: {"description": "The stored body, as GET /bodies/{id} shows it", "headers": LOCATION, "links": BODY_LINKS}, **UPLOAD_ERRORS},
)
async def upload_body(
    declaration: Annotated[BodyDeclaration, Body(openapi_examples=UPLOAD_EXAMPLES)],
    writer: WriteSessions,
    settings: SettingsDep,
    request: Request,
    response: Response,
) -> BodyOut:
    # The check spawns a child and waits seconds for it: never on the event loop.
    described = await to_thread.run_sync(service.inspect, declaration, settings, ["body"])
    out = await to_thread.run_sync(service.upload, writer, declaration, described, getattr(request.state, "api_key", None))
    response.headers["Location"] = out.url
    return out


@router.get(
    "",
    response_model=BodyPage,
    responses={
        200: {"description": "A page of stored bodies, newest first", "links": {"newest": link("/bodies/{body_id}", "The newest body on the page", body_id="$response.body#/items/0/id")}},
        **error_responses(404, 422, descriptions={404: "The cursor names no body"}),
    },
)
def list_bodies(
    session: ReadSession,
    limit: Annotated[int, Query(ge=1, le=200)] = 50,
    cursor: Annotated[uuid.UUID | None, Query(description="`next_cursor` of the previous page: the id of the last body on it.")] = None,
) -> BodyPage:
    return service.page(session, limit, cursor)


@router.get("/{body_id}", response_model=BodyOut, responses={200: {"description": "The body, its declaration with it"}, **error_responses(404, 422, descriptions={404: "No such body"})})
def get_body(body_id: uuid.UUID, session: ReadSession) -> BodyOut:
    return service.detail(session, body_id)
