"""Errors as JSON a person can act on: ``{"detail": ..., "message": "..."}``. ``detail``
keeps FastAPI's shape for clients; ``message`` is one line naming the field and the bound.
Anything unexpected becomes a JSON 500 without a traceback (and is logged)."""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel, Field
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import compile_path

log = logging.getLogger("synergy.api")


class ErrorBody(BaseModel):
    """Every error answer's body."""

    detail: Any = Field(description="A string, or FastAPI's list of `{loc, msg, type}` for invalid input.")
    message: str = Field(description="One line a person can act on, naming the field and the bound.")


ERROR_DESCRIPTIONS: dict[int, str] = {
    400: "The body is not JSON (it could not be parsed)",
    401: "No API key, or an unknown, malformed or revoked one",
    403: "The API key lacks the scope this operation needs (read for GET, submit otherwise)",
    404: "No such id",
    409: "Conflict with the current state",
    413: "Request body over SYNERGY_MAX_REQUEST_BYTES (counted as it streams)",
    415: "A POST body that is not application/json",
    422: "Invalid input; `message` names the field and the bound",
    429: "The API key holds SYNERGY_MAX_ACTIVE_JOBS_PER_KEY queued and running jobs; retry after Retry-After",
}
_RETRY_AFTER = {"Retry-After": {"description": "Seconds to wait before submitting again", "schema": {"type": "string"}}}
_CHALLENGE = {"WWW-Authenticate": {"description": "`Bearer`, with `error=` for a refused key", "schema": {"type": "string"}}}


def error_responses(*codes: int, descriptions: Mapping[int, str] | None = None) -> dict[int | str, dict[str, Any]]:
    """OpenAPI ``responses`` for error answers, each with the JSON error body: the one
    place every route and router takes them from. ``descriptions`` replace the usual
    wording by code."""
    out: dict[int | str, dict[str, Any]] = {}
    for code in codes:
        entry: dict[str, Any] = {"description": (descriptions or {}).get(code, ERROR_DESCRIPTIONS[code]), "model": ErrorBody}
        if code in (401, 403):
            entry["headers"] = _CHALLENGE
        if code == 429:
            entry["headers"] = _RETRY_AFTER
        out[code] = entry
    return out


class ApiError(Exception):
    def __init__(self, status: int, message: str, detail: Any = None, headers: dict[str, str] | None = None):
        self.status, self.message, self.detail = status, message, detail if detail is not None else message
        self.headers = headers


def not_found(what: str, ident: object) -> ApiError:
    return ApiError(404, f"no {what} with id {ident}")


def invalid(loc: list[str | int], message: str) -> ApiError:
    """A 422 in FastAPI's own shape, for checks the models cannot do (references)."""
    return ApiError(422, f"{'.'.join(map(str, loc))}: {message}", [{"loc": loc, "msg": message, "type": "value_error"}])


def missing(loc: list[str | int], message: str) -> ApiError:
    """A 404 in the same shape, for an id in a body or query that names nothing."""
    return ApiError(404, f"{'.'.join(map(str, loc))}: {message}", [{"loc": loc, "msg": message, "type": "not_found"}])


def _describe(err: dict[str, Any]) -> str:
    loc = ".".join(str(p) for p in err.get("loc", ()))
    msg = err.get("msg", "invalid")
    ctx = err.get("ctx") or {}
    bounds = ", ".join(f"{k}={v}" for k, v in ctx.items() if k in ("ge", "gt", "le", "lt", "min_length", "max_length"))
    return f"{loc}: {msg}" + (f" ({bounds})" if bounds and str(next(iter(ctx.values()), "")) not in msg else "")


def allowed_methods(request: Request) -> list[str]:
    """The methods the OpenAPI documents at this path. Starlette's own 405 names only the
    first route that matched the path (``/jobs`` is two routes, GET and POST)."""
    path = request.scope["path"]
    return sorted(method.upper() for template, operations in request.app.openapi()["paths"].items() if compile_path(template)[0].fullmatch(path) for method in operations)


def install(app: FastAPI) -> None:
    @app.exception_handler(ApiError)
    async def _api_error(_: Request, exc: ApiError) -> JSONResponse:
        return JSONResponse({"detail": exc.detail, "message": exc.message}, status_code=exc.status, headers=exc.headers)

    @app.exception_handler(RequestValidationError)
    async def _validation(_: Request, exc: RequestValidationError) -> JSONResponse:
        errors = exc.errors()
        detail = jsonable_encoder([{k: v for k, v in e.items() if k in ("loc", "msg", "type", "ctx")} for e in errors])
        message = "; ".join(_describe(e) for e in errors[:5]) or "invalid request"
        return JSONResponse({"detail": detail, "message": message}, status_code=422)

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        msg = exc.detail if isinstance(exc.detail, str) else "error"
        headers = dict(exc.headers or {})
        if exc.status_code == 405:
            headers["Allow"] = ", ".join(allowed_methods(request))
        return JSONResponse({"detail": exc.detail, "message": msg}, status_code=exc.status_code, headers=headers)

    @app.exception_handler(Exception)
    async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
        log.exception("unhandled error on %s %s", request.method, request.url.path)
        return JSONResponse({"detail": "internal error", "message": f"internal error ({type(exc).__name__})"}, status_code=500)
