"""Running one job: claim it, keep its lease alive, report progress, honour cancel, and
write outputs with the final status in one transaction.

A background heartbeat thread is the only writer while the step runs: it writes the latest
progress at most every ``heartbeat_seconds``, renews the lease and reads the cancel flag,
so the science code calls ``reporter(...)`` and ``reporter.check()`` as often as it likes
for free.
"""

from __future__ import annotations

import logging
import math
import os
import socket
import threading
import time
import traceback
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from sqlalchemy.exc import DBAPIError, InterfaceError, OperationalError, SQLAlchemyError
from sqlalchemy.orm import Session, sessionmaker

from synergy_core.progress import Cancelled, Reporter
from synergy_store import jobs as store
from synergy_store.db import session_factory
from synergy_store.models import Job
from synergy_store.settings import Settings

from . import series

log = logging.getLogger("synergy.worker")

Writer = Callable[[Session], None]
"""What a step hands back: writes its outputs into the final transaction."""


def worker_id() -> str:
    return f"{socket.gethostname()}:{os.getpid()}:{threading.get_ident()}:{uuid.uuid4().hex[:6]}"


class LeaseLost(Exception):
    """Another worker took the job over (our lease lapsed); drop our results."""


@dataclass
class JobContext:
    """What a step sees: the job's snapshot, the settings, sessions and a reporter."""

    job_id: uuid.UUID
    kind: str
    params: dict[str, Any]
    settings: Settings
    owner: str
    reads: sessionmaker[Session]
    state: dict[str, Any] = field(default_factory=dict)
    # Run once the outputs have committed (never before: a failed write must keep them).
    after_commit: list[Callable[[], None]] = field(default_factory=list)
    _latest: tuple[float, str, dict[str, Any] | None] | None = None
    _points: list[dict[str, Any]] = field(default_factory=list)  # series points not yet written
    _lock: threading.Lock = field(default_factory=threading.Lock)
    _cancel: threading.Event = field(default_factory=threading.Event)
    _lost: threading.Event = field(default_factory=threading.Event)

    def progress(self, fraction: float, message: str, metrics: dict[str, Any] | None = None) -> None:
        point = series.point_of(self.kind, metrics)
        with self._lock:
            self._latest = (fraction, message, metrics)
            if point is not None:
                self._points.append(point)

    def should_cancel(self) -> bool:
        return self._cancel.is_set() or self._lost.is_set()

    @property
    def reporter(self) -> Reporter:
        return Reporter(self.progress, self.should_cancel)

    def take_latest(self) -> tuple[float, str, dict[str, Any] | None] | None:
        with self._lock:
            latest, self._latest = self._latest, None
        return latest

    def take_points(self) -> list[dict[str, Any]]:
        with self._lock:
            points, self._points = self._points, []
        return points

    def give_back_points(self, points: list[dict[str, Any]]) -> None:
        with self._lock:
            self._points = points + self._points


class Heartbeat(threading.Thread):
    def __init__(self, ctx: JobContext, writes: sessionmaker[Session]):
        super().__init__(name=f"heartbeat-{ctx.job_id}", daemon=True)
        self.ctx, self.writes, self.stop = ctx, writes, threading.Event()

    def beat(self) -> None:
        latest = self.ctx.take_latest()
        points = self.ctx.take_points()
        fraction, message, metrics = latest if latest else (None, None, None)
        try:
            with self.writes() as s, s.begin():
                beat = store.heartbeat(s, self.ctx.job_id, self.ctx.owner, self.ctx.settings.lease_seconds, fraction, message, _finite(metrics))
                if beat.owned:
                    series.append(s, self.ctx.job_id, points)
        except Exception as e:  # a missed beat is not fatal; the lease outlives several
            log.warning("heartbeat for %s failed: %s", self.ctx.job_id, e)
            self.ctx.give_back_points(points)
            if latest:
                with self.ctx._lock:
                    self.ctx._latest = self.ctx._latest or latest
            return
        if beat.cancel_requested:
            self.ctx._cancel.set()
        if not beat.owned:
            self.ctx._lost.set()

    def run(self) -> None:
        while not self.stop.wait(self.ctx.settings.heartbeat_seconds):
            self.beat()
        if self.ctx._points:  # the last reports' series points, before the job ends
            self.beat()


def _finite(metrics: dict[str, Any] | None) -> dict[str, Any] | None:
    """JSON columns refuse NaN on PostgreSQL; metrics are advisory, so NaN becomes null."""
    if metrics is None:
        return None
    out: dict[str, Any] = {}
    for k, v in metrics.items():
        if hasattr(v, "item"):  # numpy scalars
            v = v.item()
        if isinstance(v, float) and not math.isfinite(v):
            v = None
        out[str(k)] = v
    return out


def describe(exc: BaseException) -> str:
    """A readable one-paragraph error for the job row; the traceback goes to the log. A
    database error's text holds its SQL and parameters: the row gets its kind only. Any
    traceback a message carries (a subprocess's, say) is cut off."""
    if isinstance(exc, SQLAlchemyError):
        orig = getattr(exc, "orig", None)
        return f"{type(exc).__name__}: database error ({type(orig or exc).__name__}); the worker's log has the details"
    text = f"{type(exc).__name__}: {exc}".split(TRACEBACK, 1)[0].strip()
    return text[:4000]


TRACEBACK = "Traceback (most recent call last)"


def run_claimed(ctx: JobContext, writes: sessionmaker[Session], step: Callable[[JobContext], Writer]) -> str:
    """Run ``step`` for a job this worker holds and record how it ended. Returns the status.
    The heartbeat renews the lease until the final transaction has committed (a big
    output must not let another worker take the job over while it is written)."""
    hb = Heartbeat(ctx, writes)
    hb.start()
    try:
        status, error, writer = "failed", None, None
        try:
            writer = step(ctx)
            status = "succeeded"
        except Cancelled:
            status = "cancelled"
        except Exception as e:
            log.error("job %s (%s) failed:\n%s", ctx.job_id, ctx.kind, traceback.format_exc())
            error = describe(e)
        if ctx._lost.is_set():
            log.warning("job %s: lease lost to another worker; results dropped", ctx.job_id)
            return "lost"
        return _record(ctx, writes, status, error, writer)
    finally:
        hb.stop.set()
        hb.join()


def _record(ctx: JobContext, writes: sessionmaker[Session], status: str, error: str | None, writer: Writer | None) -> str:
    message = {"succeeded": "done", "cancelled": "cancelled on request"}.get(status, "failed")
    # The last reports' series points go with the final transaction: once it commits the
    # job is no longer leased, and a heartbeat after it could not write them.
    points = ctx.take_points()

    def final(s: Session) -> None:
        if writer is not None:
            writer(s)
        series.append(s, ctx.job_id, points)
        if not store.finish(s, ctx.job_id, ctx.owner, status, message=message, error=error):
            raise LeaseLost(ctx.job_id)

    try:
        commit_retrying(writes, final)
    except LeaseLost:
        log.warning("job %s: no longer ours at the end; results dropped", ctx.job_id)
        return "lost"
    except Exception as e:  # writing the outputs failed for good: record that, readable
        log.error("job %s: storing results failed:\n%s", ctx.job_id, traceback.format_exc())
        error = f"storing results failed: {describe(e)}"
        commit_retrying(writes, lambda s: store.finish(s, ctx.job_id, ctx.owner, "failed", message="failed", error=error))
        return "failed"
    for hook in ctx.after_commit:  # e.g. deleting the checkpoints the outputs replace
        hook()
    return status


FINAL_WRITE_TRIES = 5


def transient(exc: BaseException) -> bool:
    """A database error worth another try: a dropped connection, a deadlock or a
    serialization failure, a locked SQLite file. Not a constraint or a programming error."""
    if isinstance(exc, DBAPIError) and exc.connection_invalidated:
        return True
    return isinstance(exc, (OperationalError, InterfaceError))


def commit_retrying(writes: sessionmaker[Session], work: Callable[[Session], Any], tries: int = FINAL_WRITE_TRIES) -> None:
    """Run ``work`` in one transaction, again (in a fresh one) after a transient database
    error: the final write of hours of training must not be lost to a blip."""
    for attempt in range(1, tries + 1):
        try:
            with writes() as s, s.begin():
                work(s)
            return
        except Exception as e:
            if attempt == tries or not transient(e):
                raise
            log.warning("final write failed (%s), try %d of %d", type(e).__name__, attempt, tries)
            time.sleep(min(0.2 * 2**attempt, 5.0))


def give_up(settings: Settings, job_id: uuid.UUID) -> bool:
    """Whether the job's last allowed attempt died (then it now is failed, not re-run)."""
    with session_factory(settings.database_url, write=True)() as s, s.begin():
        error = store.give_up_exhausted(s, job_id, settings.max_attempts)
    if error:
        log.error("job %s: %s", job_id, error)
    return error is not None


def claim(settings: Settings, job_id: uuid.UUID) -> JobContext | None:
    writes = session_factory(settings.database_url, write=True)
    owner = worker_id()
    with writes() as s, s.begin():
        if not store.claim(s, job_id, owner, settings.lease_seconds):
            return None
        job = s.get(Job, job_id)
        assert job is not None
        return JobContext(
            job_id=job.id,
            kind=job.kind,
            params=dict(job.params),
            settings=settings,
            owner=owner,
            reads=session_factory(settings.database_url),
            state=dict(job.state or {}),
        )
