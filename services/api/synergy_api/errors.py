"""Errors as JSON a person can act on: ``{"detail": ..., "message": "..."}``. ``detail``
keeps FastAPI's shape for clients; ``message`` is one line naming the field and the bound.
Anything unexpected becomes a JSON 500 without a traceback (and is logged)."""

from __future__ import annotations

import logging
from typing import Any

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

log = logging.getLogger("synergy.api")


class ApiError(Exception):
    def __init__(self, status: int, message: str, detail: Any = None, headers: dict[str, str] | None = None):
        self.status, self.message, self.detail = status, message, detail if detail is not None else message
        self.headers = headers


def not_found(what: str, ident: object) -> ApiError:
    return ApiError(404, f"no {what} with id {ident}")


def invalid(loc: list[str | int], message: str) -> ApiError:
    """A 422 in FastAPI's own shape, for checks the models cannot do (references)."""
    return ApiError(422, f"{'.'.join(map(str, loc))}: {message}", [{"loc": loc, "msg": message, "type": "value_error"}])


def _describe(err: dict[str, Any]) -> str:
    loc = ".".join(str(p) for p in err.get("loc", ()))
    msg = err.get("msg", "invalid")
    ctx = err.get("ctx") or {}
    bounds = ", ".join(f"{k}={v}" for k, v in ctx.items() if k in ("ge", "gt", "le", "lt", "min_length", "max_length"))
    return f"{loc}: {msg}" + (f" ({bounds})" if bounds and str(next(iter(ctx.values()), "")) not in msg else "")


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
    async def _http(_: Request, exc: StarletteHTTPException) -> JSONResponse:
        msg = exc.detail if isinstance(exc.detail, str) else "error"
        return JSONResponse({"detail": exc.detail, "message": msg}, status_code=exc.status_code, headers=exc.headers)

    @app.exception_handler(Exception)
    async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
        log.exception("unhandled error on %s %s", request.method, request.url.path)
        return JSONResponse({"detail": "internal error", "message": f"internal error ({type(exc).__name__})"}, status_code=500)
