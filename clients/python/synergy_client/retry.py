"""When to send a request again, and how long to wait first."""

from __future__ import annotations

import random
from dataclasses import dataclass
from datetime import datetime, timezone
from email.utils import parsedate_to_datetime

import httpx

RETRY_STATUSES = frozenset({429, 502, 503, 504})
# Errors raised before any byte of the request left: repeating cannot do anything twice.
NOT_SENT = (httpx.ConnectError, httpx.ConnectTimeout, httpx.PoolTimeout)


@dataclass(frozen=True)
class Retry:
    """Up to ``attempts`` tries in all; between them exponential backoff with full jitter
    (``uniform(0, min(max_backoff, backoff * 2**n))``), or the server's ``Retry-After``
    when it sends one (at most ``max_retry_after`` seconds)."""

    attempts: int = 5
    backoff: float = 0.5
    max_backoff: float = 20.0
    max_retry_after: float = 120.0

    def retries_error(self, error: httpx.TransportError, idempotent: bool, attempt: int) -> bool:
        """A request that may have reached the server is repeated only if it is safe to."""
        return attempt + 1 < self.attempts and (idempotent or isinstance(error, NOT_SENT))

    def retries_status(self, status: int, idempotent: bool, attempt: int) -> bool:
        return attempt + 1 < self.attempts and idempotent and status in RETRY_STATUSES

    def delay(self, attempt: int, retry_after: str | None = None) -> float:
        asked = parse_retry_after(retry_after)
        if asked is not None:
            return min(asked, self.max_retry_after)
        return random.uniform(0.0, min(self.max_backoff, self.backoff * 2**attempt))


def parse_retry_after(value: str | None) -> float | None:
    """Seconds from a ``Retry-After`` header: delta-seconds or an HTTP date."""
    if not value:
        return None
    value = value.strip()
    if value.isdigit():
        return float(value)
    try:
        when = parsedate_to_datetime(value)
    except (TypeError, ValueError):
        return None
    if when.tzinfo is None:
        when = when.replace(tzinfo=timezone.utc)
    return max(0.0, (when - datetime.now(timezone.utc)).total_seconds())
