"""Bearer API keys. Every router but health's is included with ``Depends(authorize)``:
GET (and HEAD) need scope ``read``, anything else ``submit``; ``admin`` implies both.
With auth off (the embedded default on localhost) requests pass unchecked. Keys are never
logged: errors name the key's prefix at most."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request
from fastapi.concurrency import run_in_threadpool
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from synergy_store import keys

from .errors import ApiError

bearer = HTTPBearer(auto_error=False, description="An API key from `synergy keys create`.")
CHALLENGE = {"WWW-Authenticate": "Bearer"}


def needed_scope(method: str) -> str:
    return "read" if method in ("GET", "HEAD") else "submit"


async def authorize(request: Request, creds: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer)]) -> None:
    if not request.app.state.settings.auth_required:
        return
    if creds is None or not creds.credentials:
        raise ApiError(401, "an API key is required: send `Authorization: Bearer <key>` (create one with `synergy keys create`)", headers=CHALLENGE)
    factory = request.app.state.read_sessions

    def lookup() -> tuple[str, list[str]] | None:
        with factory() as s:
            row = keys.verify(s, creds.credentials)
            return (row.prefix, list(row.scopes)) if row is not None else None

    found = await run_in_threadpool(lookup)
    if found is None:
        raise ApiError(401, "invalid or revoked API key", headers={"WWW-Authenticate": 'Bearer error="invalid_token"'})
    prefix, scopes = found
    scope = needed_scope(request.method)
    if not keys.allows(scopes, scope):
        raise ApiError(403, f"API key {prefix} lacks scope '{scope}' (it has: {', '.join(scopes)})",
                       headers={"WWW-Authenticate": f'Bearer error="insufficient_scope", scope="{scope}"'})
    request.state.api_key = prefix
