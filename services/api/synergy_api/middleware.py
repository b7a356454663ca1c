"""What every request passes before FastAPI sees it, as plain ASGI (``@app.middleware``
would wrap each request in a task group and streams, a large share of a ``GET /jobs/{id}``).

Outermost first, as ``main.create_app`` stacks them:

- ``TrustedHostMiddleware`` (Starlette's) while the API runs open: a page that rebinds its
  own DNS name to 127.0.0.1 sends its own ``Host``, which is not on the list (400).
- ``OpenOnLoopbackOnly``: open mode is allowed by the socket a request came in on, not by
  a setting; ``uvicorn --factory ... --host 0.0.0.0`` on open settings answers 403.
- ``RequestGate``: the body's size is counted as it streams (``413`` past the cap, before
  the rest is read, chunked or not); a ``POST`` with a body or a ``Content-Type`` must be
  ``application/json`` (``415``), so no cross-site form or ``sendBeacon`` reaches a handler
  without a CORS preflight, and a ``POST`` from another origin that CORS does not list is
  refused (``403``; a bodiless no-cors ``fetch`` needs no preflight); the API key of a
  ``POST`` is checked before a byte of its body is read (``401``/``403``).
"""

from __future__ import annotations

import ipaddress
import os
import socket
from collections.abc import Awaitable, Callable, Iterator
from functools import lru_cache
from typing import Any

from fastapi.concurrency import run_in_threadpool
from starlette.exceptions import HTTPException
from starlette.responses import JSONResponse

from synergy_store import keys
from synergy_store.settings import Settings

from . import auth
from .errors import ApiError

Scope = dict[str, Any]
Receive = Callable[[], Awaitable[dict[str, Any]]]
Send = Callable[[dict[str, Any]], Awaitable[None]]

OPEN_PATHS = ("/healthz", "/readyz", "/docs", "/openapi.json", "/docs/oauth2-redirect", "/redoc")
BODY_METHODS = (b"POST", b"PUT", b"PATCH", b"DELETE")


def _error(status: int, message: str, headers: dict[str, str] | None = None) -> JSONResponse:
    return JSONResponse({"detail": message, "message": message}, status_code=status, headers=headers)


class BodyTooLarge(HTTPException):
    """Raised from ``receive()`` once a body passes the cap; FastAPI's body parsing lets
    an ``HTTPException`` through as it is, so the client gets this 413."""

    def __init__(self, limit: int):
        super().__init__(413, f"request body over {limit} bytes (SYNERGY_MAX_REQUEST_BYTES)")


def _is_json(content_type: str) -> bool:
    media = content_type.split(";", 1)[0].strip().lower()
    return media == "application/json" or (media.startswith("application/") and media.endswith("+json"))


class RequestGate:
    """Body cap, JSON-only POSTs and auth before the body, for every route."""

    def __init__(self, app: Any, settings: Settings, engine: Any):
        self.app, self.settings, self.engine, self.limit = app, settings, engine, settings.max_request_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = dict(scope["headers"])
        refusal = self._refusal(scope, headers)
        if refusal is None and scope["method"].encode() in BODY_METHODS and self.settings.auth_required and scope["path"] not in OPEN_PATHS:
            refusal = await self._check_key(scope, headers)
        if refusal is not None:
            await refusal(scope, receive, send)
            return
        await self._capped(scope, receive, send)

    def _refusal(self, scope: Scope, headers: dict[bytes, bytes]) -> JSONResponse | None:
        length = headers.get(b"content-length")
        if length is not None and (not length.isdigit() or int(length) > self.limit):
            return _error(413, f"request body over {self.limit} bytes (SYNERGY_MAX_REQUEST_BYTES)")
        if scope["method"] != "POST":
            return None
        origin = headers.get(b"origin", b"").decode("latin-1")
        if origin and not self._same_or_listed(origin, headers.get(b"host", b"").decode("latin-1")):
            return _error(403, f"cross-origin POST from {origin} refused: list the origin in SYNERGY_CORS_ORIGINS to allow it")
        ctype = headers.get(b"content-type", b"").decode("latin-1")
        has_body = (length is not None and length != b"0") or b"transfer-encoding" in headers
        if (ctype or has_body) and not _is_json(ctype):
            return _error(415, f"POST bodies must be JSON: send `Content-Type: application/json` (got {ctype or 'none'!r})")
        return None

    def _same_or_listed(self, origin: str, host: str) -> bool:
        """A bodiless POST needs no Content-Type, so a no-cors ``fetch`` from any page could
        send one: its Origin must be this API's own or one CORS allows."""
        return origin in self.settings.cors_origins or origin.split("://", 1)[-1] == host

    async def _check_key(self, scope: Scope, headers: dict[bytes, bytes]) -> JSONResponse | None:
        """The whole key check of ``auth.authorize``, done here so a request without a
        valid key is answered before its body is read; the dependency then trusts it."""
        scheme, _, key = headers.get(b"authorization", b"").decode("latin-1").partition(" ")
        if scheme.lower() != "bearer" or not key.strip():
            return _error(401, auth.MISSING, auth.CHALLENGE)

        def lookup() -> keys.Grant | None:
            with self.engine.connect() as conn:
                return keys.verify(conn, key.strip())

        grant = await run_in_threadpool(lookup)
        try:
            prefix = auth.judge(grant, scope["method"])
        except ApiError as e:
            return _error(e.status, e.message, e.headers)
        state = scope.setdefault("state", {})
        state["api_key"], state["api_scopes"] = prefix, tuple(grant.scopes if grant else ())
        return None

    async def _capped(self, scope: Scope, receive: Receive, send: Send) -> None:
        seen, started = 0, False

        async def counting_receive() -> dict[str, Any]:
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.limit:
                    raise BodyTooLarge(self.limit)
            return message

        async def watching_send(message: dict[str, Any]) -> None:
            nonlocal started
            started = started or message["type"] == "http.response.start"
            await send(message)

        try:
            await self.app(scope, counting_receive, watching_send)
        except BodyTooLarge as e:  # read outside a route (no handler turned it into a 413)
            if not started:
                await _error(413, str(e.detail))(scope, receive, send)


class OpenOnLoopbackOnly:
    """With keys off, serve only a request that came in on a loopback socket of a server
    listening on loopback addresses only. Settings cannot say where uvicorn bound."""

    def __init__(self, app: Any, settings: Settings):
        self.app, self.settings = app, settings

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "http" and not self.settings.auth_required and scope["path"] != "/healthz":
            exposed = reachable_from_elsewhere(scope.get("server"))
            if exposed:
                message = (
                    f"this API runs without API keys but listens on {exposed}, which other machines can reach: "
                    "set SYNERGY_AUTH=required (and create a key with `synergy keys create`) or bind to 127.0.0.1"
                )
                await _error(403, message)(scope, receive, send)
                return
        await self.app(scope, receive, send)


def reachable_from_elsewhere(server: tuple[str, int | None] | list[Any] | None) -> str | None:
    """The non-loopback address a request's server socket has, or that a listening socket
    of this process on the same port is bound to; None if every one is loopback. A server
    that is not an address (an in-process test client's "testserver") has no socket."""
    if not server:
        return None
    host, port = server[0], server[1] if len(server) > 1 else None
    if _non_loopback_address(host):
        return host
    if port is not None:
        for bound in listening_hosts(int(port)):
            if _non_loopback_address(bound):
                return bound
    return None


def _non_loopback_address(host: str) -> bool:
    try:
        return not ipaddress.ip_address(host.strip("[]").split("%", 1)[0]).is_loopback
    except ValueError:
        return False


@lru_cache(maxsize=16)
def listening_hosts(port: int) -> tuple[str, ...]:
    """The addresses this process listens on at ``port`` (its own file descriptors: uvicorn
    binds before the app sees a request, and ``--workers`` children inherit the socket)."""
    return tuple(sorted({addr for addr, p in _listening_sockets() if p == port}))


def _listening_sockets() -> Iterator[tuple[str, int]]:
    fd_dir = "/proc/self/fd" if os.path.isdir("/proc/self/fd") else "/dev/fd"
    try:
        fds = [int(name) for name in os.listdir(fd_dir)]
    except OSError:
        return
    for fd in fds:
        try:
            sock = socket.socket(fileno=fd)
        except OSError:  # not a socket (or already closed)
            continue
        try:
            if sock.family in (socket.AF_INET, socket.AF_INET6) and sock.getsockopt(socket.SOL_SOCKET, socket.SO_ACCEPTCONN):
                name = sock.getsockname()
                yield str(name[0]), int(name[1])
        except OSError:
            pass
        finally:
            sock.detach()  # the descriptor stays the server's
