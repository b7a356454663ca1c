"""Bearer API keys. Every router but health's is included with ``Depends(authorize)``:
GET (and HEAD) need scope ``read``, anything else ``submit``; ``admin`` implies both.
With auth off (the embedded default on localhost) requests pass unchecked. Keys are never
logged: errors name the key's prefix at most.

The hottest endpoint (``GET /jobs/{id}``, polled by every dashboard) checks its key itself,
in the statement that reads the job (``jobs.reads``), so a poll costs one round trip for
both. A request without a key is refused by ``authorize`` all the same; only the lookup of
a presented key moves, which means a malformed id or query there is answered 422 before
a bad key is found out."""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated, Any, NamedTuple, TypeVar

from fastapi import Depends, Request
from fastapi.concurrency import run_in_threadpool
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from synergy_store import keys

from .errors import ApiError

bearer = HTTPBearer(auto_error=False, description="An API key from `synergy keys create`.")
CHALLENGE = {"WWW-Authenticate": "Bearer"}
MISSING = "an API key is required: send `Authorization: Bearer <key>` (create one with `synergy keys create`)"

F = TypeVar("F", bound=Callable[..., Any])
_CHECKS_ITSELF: set[Callable[..., Any]] = set()


def checks_key_itself(endpoint: F) -> F:
    """Mark an endpoint that looks the presented key up itself (``presented``, ``judge``)."""
    _CHECKS_ITSELF.add(endpoint)
    return endpoint


def needed_scope(method: str) -> str:
    return "read" if method in ("GET", "HEAD") else "submit"


async def authorize(request: Request, creds: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer)]) -> None:
    if not request.app.state.settings.auth_required:
        return
    if getattr(request.state, "api_key", None) is not None:
        return  # checked by middleware.RequestGate before the body was read
    if creds is None or not creds.credentials:
        raise ApiError(401, MISSING, headers=CHALLENGE)
    if request.scope.get("endpoint") in _CHECKS_ITSELF:
        request.state.presented_key = creds.credentials
        return
    engine = request.app.state.engine

    def lookup() -> keys.Grant | None:
        with engine.connect() as conn:
            return keys.verify(conn, creds.credentials)

    grant = await run_in_threadpool(lookup)
    request.state.api_key = judge(grant, request.method)
    request.state.api_scopes = tuple(grant.scopes) if grant else ()


class Caller(NamedTuple):
    prefix: str
    scopes: tuple[str, ...]


def caller(request: Request) -> Caller | None:
    """The key a request was let through with (None when auth is off)."""
    prefix = getattr(request.state, "api_key", None)
    if prefix is None:
        return None
    return Caller(prefix, tuple(getattr(request.state, "api_scopes", ())))


def presented(request: Request) -> str | None:
    """For a ``checks_key_itself`` endpoint: the key ``authorize`` let through unchecked
    (None when auth is off); the endpoint looks it up and calls ``judge``."""
    return getattr(request.state, "presented_key", None)


def judge(found: keys.Grant | None, method: str) -> str:
    """The key's prefix, or the 401/403 it earns."""
    if found is None:
        raise ApiError(401, "invalid or revoked API key", headers={"WWW-Authenticate": 'Bearer error="invalid_token"'})
    scope = needed_scope(method)
    if not keys.allows(found.scopes, scope):
        raise ApiError(403, f"API key {found.prefix} lacks scope '{scope}' (it has: {', '.join(found.scopes)})", headers={"WWW-Authenticate": f'Bearer error="insufficient_scope", scope="{scope}"'})
    return found.prefix
