"""The Celery application: ``celery -A synergy_worker.app worker -Q train,compute``.

Two tasks, each carrying only a job id. Everything else is read from the store.
On start a worker re-sends what the store says should be running but may have no message
(queued jobs, lapsed leases, orchestrating jobs whose children all finished): duplicates
are harmless because every run starts with a conditional claim.
"""

from __future__ import annotations

import logging
import threading
import uuid
from typing import Any

from celery import signals

from synergy_store.broker import ADVANCE_JOB, RUN_JOB, make_celery
from synergy_store.settings import Settings, get_settings

from . import engine, presence

log = logging.getLogger("synergy.worker")

_settings: dict[str, Settings] = {}


def settings() -> Settings:
    return _settings.get("current") or get_settings()


def configure(new: Settings) -> None:
    """Point this process's app at other settings (tests, ``synergy worker``)."""
    _settings["current"] = new
    app.conf.broker_url = new.broker_url
    app.conf.broker_transport_options = make_celery(new).conf.broker_transport_options
    # Connections made for the old broker are pooled on the app: forget them (not close:
    # kombu's registry hands the same producer pool back if this broker comes again).
    app._pool = None
    if "amqp" in app.__dict__:
        app.amqp._producer_pool = None


app = make_celery(settings())


@app.task(name=RUN_JOB, acks_late=True, reject_on_worker_lost=True, ignore_result=True)
def run_job(job_id: str) -> str:
    return engine.run_job(settings(), app, uuid.UUID(job_id))


@app.task(name=ADVANCE_JOB, acks_late=True, reject_on_worker_lost=True, ignore_result=True)
def advance_job(job_id: str) -> str:
    return engine.advance_job(settings(), app, uuid.UUID(job_id))


_reaper: dict[str, threading.Event] = {}
_beat: dict[str, presence.WorkerBeat] = {}


@signals.worker_ready.connect
def _recover(sender: Any = None, **_: Any) -> None:
    if sender is not None:
        _start_beat(sender)
    try:
        n = engine.recover(settings(), app)
        if n:
            log.info("re-sent %d jobs found waiting in the store", n)
    except Exception as e:  # recovery is best effort; the worker still serves new messages
        log.warning("recovery sweep failed: %s", e)
    stop = threading.Event()
    _reaper["stop"] = stop
    threading.Thread(target=_reap_loop, args=(stop,), name="synergy-reaper", daemon=True).start()


def _reap_loop(stop: threading.Event) -> None:
    """Every half lease, re-send jobs whose worker died (claims make duplicates harmless)."""
    while not stop.wait(max(settings().lease_seconds / 2, 0.5)):
        try:
            engine.reap_lapsed(settings(), app)
        except Exception as e:
            log.warning("lease reaper: %s", e)


def _start_beat(consumer: Any) -> None:
    """The worker's row, first written now: readiness and waiting jobs see it at once."""
    beat = presence.WorkerBeat(settings(), presence.presence_of(consumer))
    beat.start_beating()
    _beat["current"] = beat


@signals.worker_shutdown.connect
def _stop_reaper(**_: Any) -> None:
    stop = _reaper.pop("stop", None)
    if stop is not None:
        stop.set()
    beat = _beat.pop("current", None)
    if beat is not None:
        beat.stop()


@signals.worker_process_init.connect
def _fresh_connections(**_: Any) -> None:
    # A forked pool process must not reuse the parent's database connections.
    from synergy_store.db import dispose_all

    dispose_all()
