"""How long steps report progress and learn they should stop, without knowing who asks.

The command line passes a tqdm bar, the worker a throttled database write; both pass
``should_cancel`` so a running PPO or CMA-ES step stops at its next check.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol


class Cancelled(Exception):
    """Raised inside a step when its cancel check says stop."""


class ProgressFn(Protocol):
    def __call__(self, fraction: float, message: str, metrics: dict[str, Any] | None = None) -> None: ...


CancelFn = Callable[[], bool]


def no_progress(fraction: float, message: str, metrics: dict[str, Any] | None = None) -> None:
    return None


def never_cancel() -> bool:
    return False


class Reporter:
    """Progress and cancel for one step, scaled into [start, end] of a larger job."""

    def __init__(
        self,
        progress: ProgressFn | None = None,
        should_cancel: CancelFn | None = None,
        start: float = 0.0,
        end: float = 1.0,
    ):
        self._progress = progress or no_progress
        self._cancel = should_cancel or never_cancel
        self.start, self.end = start, end

    def __call__(self, fraction: float, message: str, metrics: dict[str, Any] | None = None) -> None:
        f = min(max(fraction, 0.0), 1.0)
        self._progress(self.start + (self.end - self.start) * f, message, metrics)

    def check(self) -> None:
        if self._cancel():
            raise Cancelled("cancelled on request")

    def sub(self, start: float, end: float) -> "Reporter":
        """A reporter for a part of this step: fractions [0, 1] map onto [start, end] here."""
        span = self.end - self.start
        return Reporter(self._progress, self._cancel, self.start + span * start, self.start + span * end)
