"""What ``Client`` and ``AsyncClient`` share: headers, the retry decision, error mapping,
and stepping an operation's generator."""

from __future__ import annotations

import os
from collections.abc import Generator
from typing import Any

import httpx

from . import __version__
from ._ops import Call, Emit
from .errors import ApiError, error_for
from .retry import Retry

DEFAULT_TIMEOUT = 30.0


def default_headers(api_key: str | None) -> dict[str, str]:
    key = api_key if api_key is not None else os.environ.get("SYNERGY_API_KEY", "")
    return {"User-Agent": f"synergy-client/{__version__}"} | ({"Authorization": f"Bearer {key}"} if key else {})


def request_kwargs(call: Call) -> dict[str, Any]:
    kwargs: dict[str, Any] = {"params": call.params, "content": call.content(), "headers": call.request_headers()}
    if call.timeout is not None:
        kwargs["timeout"] = call.timeout
    return kwargs


def retry_after(retry: Retry, call: Call, response: httpx.Response, attempt: int) -> float | None:
    """Seconds to wait before sending ``call`` again after this answer, or None to keep it."""
    if response.status_code in call.accept or not retry.retries_status(response.status_code, call.idempotent, attempt):
        return None
    return retry.delay(attempt, response.headers.get("retry-after"))


def outcome(call: Call, response: httpx.Response) -> tuple[httpx.Response | None, ApiError | None]:
    """The response to hand the operation, or the typed error to throw into it."""
    if response.status_code >= 400 and response.status_code not in call.accept:
        return None, error_for(response)
    return response, None


def step(op: Generator[Any, Any, Any], value: httpx.Response | None, error: ApiError | None) -> Any:
    """Resume the operation with the answer to its last request (raises StopIteration at its end)."""
    return op.throw(error) if error is not None else op.send(value)


def not_a_stream(out: Call | Emit) -> Call:
    if isinstance(out, Emit):
        raise TypeError("this operation streams; iterate over it instead")
    return out
