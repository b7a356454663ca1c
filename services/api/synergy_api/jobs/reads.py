"""Reading one job, the hottest request there is: every client polls ``GET /jobs/{id}``.

``load`` does it in two prebuilt statements on a connection that is neither pinged nor
wrapped in BEGIN/ROLLBACK (the job and the presented key in one, its children and outputs
in the other; see ``service.read``) and serialises once for both the body and the ETag.

``FastJobRead`` answers the plain form of that request (no query string) in front of
FastAPI: routing, dependency solving and parameter validation cost more than the read
itself. It gives the same answers as the FastAPI route, which still serves everything
else: long-polls (``?wait=``), malformed ids (422) and the OpenAPI."""

from __future__ import annotations

import asyncio
import re
import uuid
import weakref
from typing import Any

from anyio import CapacityLimiter, to_thread
from fastapi.responses import JSONResponse
from sqlalchemy import Engine
from sqlalchemy.exc import DBAPIError
from starlette.responses import Response

from synergy_store.settings import Settings

from .. import auth
from ..errors import ApiError, not_found
from . import service

READ_THREADS = 4  # fewer than the pool's 5 connections, so a read never waits for one
_limiters: weakref.WeakKeyDictionary[asyncio.AbstractEventLoop, CapacityLimiter] = weakref.WeakKeyDictionary()


def limiter() -> CapacityLimiter:
    """Job reads get a few threads of their own, not anyio's shared 40: under a burst of
    polls, 40 threads trading the GIL after every round trip to the database stretch each
    request; a few busy threads and a queue on the event loop do not. One per event loop
    (tests run several)."""
    loop = asyncio.get_running_loop()
    if loop not in _limiters:
        _limiters[loop] = CapacityLimiter(READ_THREADS)
    return _limiters[loop]


def load(engine: Engine, job_id: uuid.UUID, key: str | None, check_key: bool, settings: Settings) -> tuple[str, bytes, str]:
    """(status, JSON body, ETag) of a job; 401/403 for ``key`` when ``check_key``, then 404."""
    for attempt in (1, 2):
        try:
            with engine.connect() as conn:
                out, grant = service.read(conn, job_id, key if check_key else None, settings)
            break
        except DBAPIError as e:
            # The connection is not pinged before use: one the server dropped (a restart,
            # an idle timeout) fails once, is replaced, and the read runs again.
            if attempt == 2 or not e.connection_invalidated:
                raise
    if check_key:
        auth.judge(grant, "GET")
    if out is None:
        raise not_found("job", job_id)
    return (out.status, *service.render(out))


def respond(status: str, body: bytes, tag: str, if_none_match: str | None) -> Response:
    if if_none_match and tag in {t.strip() for t in if_none_match.split(",")}:
        return Response(status_code=304, headers={"ETag": tag})
    return Response(body, media_type="application/json", headers={"ETag": tag, "Cache-Control": "no-cache"})


# The two usual spellings of an id; any other goes to the route, which decides.
_PATH = re.compile(r"/jobs/([0-9A-Fa-f]{32}|[0-9A-Fa-f]{8}-[0-9A-Fa-f]{4}-[0-9A-Fa-f]{4}-[0-9A-Fa-f]{4}-[0-9A-Fa-f]{12})")
MAX_HEADER = 200  # the route's own bound on If-None-Match; longer ones go to it (422)


class FastJobRead:
    """Plain ASGI: ``GET /jobs/<uuid>`` without a query string; anything else passes on."""

    def __init__(self, app: Any, settings: Settings, engine: Engine):
        self.app, self.settings, self.engine = app, settings, engine

    async def __call__(self, scope: dict[str, Any], receive: Any, send: Any) -> None:
        m = _PATH.fullmatch(scope["path"]) if scope["type"] == "http" and scope["method"] == "GET" and not scope["query_string"] else None
        job_id = _uuid(m[1]) if m else None
        headers = {k: v for k, v in scope["headers"] if k in (b"authorization", b"if-none-match")} if job_id else {}
        if job_id is None or len(headers.get(b"if-none-match", b"")) > MAX_HEADER:
            await self.app(scope, receive, send)
            return
        inm = headers[b"if-none-match"].decode("latin-1") if b"if-none-match" in headers else None
        try:
            key = None
            if self.settings.auth_required:
                # As HTTPBearer reads the header: the scheme, one space, the credentials.
                scheme, _, key = headers.get(b"authorization", b"").decode("latin-1").partition(" ")
                if scheme.lower() != "bearer" or not key:
                    raise ApiError(401, auth.MISSING, headers=auth.CHALLENGE)
            answer = await to_thread.run_sync(load, self.engine, job_id, key, key is not None, self.settings, limiter=limiter())
            response = respond(*answer, inm)
        except ApiError as e:
            response = JSONResponse({"detail": e.detail, "message": e.message}, status_code=e.status, headers=e.headers)
        await response(scope, receive, send)


def _uuid(text: str) -> uuid.UUID | None:
    try:
        return uuid.UUID(text)
    except ValueError:
        return None
