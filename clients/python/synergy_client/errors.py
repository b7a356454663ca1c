"""Typed errors: one class per way a request can go wrong, each with the server's message."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import httpx

    from .models import Job


class SynergyError(Exception):
    """Anything the client raises on purpose."""


class ApiError(SynergyError):
    """The service answered with an error status. ``message`` is its one-line reason;
    ``field`` is the first field the server named (e.g. ``body.train.params.total_steps``,
    or the id in ``params`` that names nothing), ``errors`` every (field, message) pair."""

    def __init__(self, status_code: int, message: str, detail: Any = None, response: "httpx.Response | None" = None):
        super().__init__(f"{status_code}: {message}")
        self.status_code, self.message, self.detail, self.response = status_code, message, detail, response
        self.errors = _field_errors(detail)
        self.field = self.errors[0][0] if self.errors else None


class InvalidRequest(ApiError):
    """400, 413, 415 or 422: the request itself is wrong (``field`` names where)."""


class Unauthorized(ApiError):
    """401: no key, or not a live one."""


class Forbidden(ApiError):
    """403: the key lacks the scope."""


class NotFound(ApiError):
    """404: no such id (in the path, or, with ``field``, an id the params name)."""


class Conflict(ApiError):
    """409: an Idempotency-Key reused for another body, or cancelling a finished job."""


class ServerError(ApiError):
    """5xx (after the retries, where the request was safe to repeat)."""


class JobError(SynergyError):
    """A job that ended other than succeeded; ``job`` is its final state."""

    def __init__(self, job: "Job", message: str):
        super().__init__(message)
        self.job = job


class JobFailed(JobError):
    def __init__(self, job: "Job"):
        super().__init__(job, f"job {job.id} ({job.kind}) failed: {job.error or job.message}")


class JobCancelled(JobError):
    def __init__(self, job: "Job"):
        super().__init__(job, f"job {job.id} ({job.kind}) was cancelled")


class WaitTimeout(SynergyError, TimeoutError):
    """``wait`` ran out of time; ``job`` is the last state seen (None if none was)."""

    def __init__(self, job_id: str, timeout: float, job: "Job | None"):
        super().__init__(f"job {job_id} still not finished after {timeout:g} s")
        self.job = job


class NoWorkerWarning(UserWarning):
    """``wait`` found the job queued where no live worker consumes its queue: it waits
    until one starts (``synergy worker --queues <queue>``), maybe for ever."""


_BY_STATUS: dict[int, type[ApiError]] = {
    400: InvalidRequest,
    401: Unauthorized,
    403: Forbidden,
    404: NotFound,
    409: Conflict,
    413: InvalidRequest,
    415: InvalidRequest,
    422: InvalidRequest,
}


def error_for(response: "httpx.Response") -> ApiError:
    """The typed error of an error response; the service's JSON is ``{"detail", "message"}``."""
    try:
        body = response.json()
    except ValueError:
        body = None
    if isinstance(body, dict):
        message, detail = str(body.get("message") or body.get("detail") or response.reason_phrase), body.get("detail")
    else:
        message, detail = response.text.strip()[:500] or response.reason_phrase, None
    status = response.status_code
    cls = _BY_STATUS.get(status) or (ServerError if status >= 500 else ApiError)
    return cls(status, message, detail, response)


def _field_errors(detail: Any) -> list[tuple[str, str]]:
    if not isinstance(detail, list):
        return []
    return [(".".join(str(p) for p in e.get("loc", ())), str(e.get("msg", ""))) for e in detail if isinstance(e, dict)]
