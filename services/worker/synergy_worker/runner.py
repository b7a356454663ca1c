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
import traceback
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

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
    """A readable one-paragraph error for the job row (the traceback goes to the log)."""
    text = f"{type(exc).__name__}: {exc}".strip()
    return text[:4000]


def run_claimed(
    ctx: JobContext,
    writes: sessionmaker[Session],
    step: Callable[[JobContext], Writer],
    on_done: Callable[[Session, str], None] | None = None,
) -> str:
    """Run ``step`` for a job this worker holds and record how it ended. Returns the status."""
    hb = Heartbeat(ctx, writes)
    hb.start()
    status, error, writer = "failed", None, None
    try:
        writer = step(ctx)
        status = "succeeded"
    except Cancelled:
        status = "cancelled"
    except Exception as e:
        log.error("job %s (%s) failed:\n%s", ctx.job_id, ctx.kind, traceback.format_exc())
        error = describe(e)
    finally:
        hb.stop.set()
        hb.join()
    if ctx._lost.is_set():
        log.warning("job %s: lease lost to another worker; results dropped", ctx.job_id)
        return "lost"
    try:
        with writes() as s, s.begin():
            if writer is not None:
                writer(s)
            message = {"succeeded": "done", "cancelled": "cancelled on request"}.get(status, "failed")
            if not store.finish(s, ctx.job_id, ctx.owner, status, message=message, error=error):
                raise LeaseLost(ctx.job_id)
            if on_done is not None:
                on_done(s, status)
    except LeaseLost:
        log.warning("job %s: no longer ours at the end; results dropped", ctx.job_id)
        return "lost"
    except Exception as e:  # writing the outputs failed: record that, readable
        log.error("job %s: storing results failed:\n%s", ctx.job_id, traceback.format_exc())
        with writes() as s, s.begin():
            store.finish(s, ctx.job_id, ctx.owner, "failed", message="failed", error=f"storing results failed: {describe(e)}")
        return "failed"
    return status


def claim(settings: Settings, job_id: uuid.UUID) -> JobContext | None:
    writes = session_factory(settings.database_url, write=True)
    owner = worker_id()
    with writes() as s, s.begin():
        if not store.claim(s, job_id, owner, settings.lease_seconds):
            return None
        job = s.get(Job, job_id)
        assert job is not None
        return JobContext(
            job_id=job.id, kind=job.kind, params=dict(job.params), settings=settings, owner=owner,
            reads=session_factory(settings.database_url), state=dict(job.state or {}),
        )
