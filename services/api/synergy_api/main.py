"""The FastAPI application. ``create_app`` is a factory (``uvicorn --factory``) so tests
and the command line build it on the settings they choose; importing this module starts
nothing and imports no science beyond the parameter models."""

from __future__ import annotations

from typing import Any

from fastapi import Depends, FastAPI
from fastapi.middleware.cors import CORSMiddleware
from starlette.middleware.trustedhost import TrustedHostMiddleware

from synergy_store.broker import make_celery
from synergy_store.db import get_engine, session_factory
from synergy_store.settings import Settings, get_settings

from . import errors, health
from .auth import authorize
from .bodies.endpoints import router as bodies_router
from .errors import error_responses
from .jobs.endpoints import router as jobs_router
from .jobs.reads import FastJobRead
from .middleware import OpenOnLoopbackOnly, RequestGate
from .results.endpoints import router as results_router
from .ui import endpoints as ui
from .workers.endpoints import router as workers_router

DESCRIPTION = """Submit, run, watch and query the motor-synergy pipeline of Kutsuzawa & Hayashibe
(2022): train PPO policies, extract NMF synergies, generalise to new targets by CMA-ES over
combined repertories, sweep (L_h, L_s), or run the whole paper as one `experiment` job.

`POST /jobs` answers 202 with the job; poll `GET /jobs/{id}` (with `?wait=` to long-poll),
then follow its `outputs` links."""


def create_app(settings: Settings | None = None, celery: Any = None) -> FastAPI:
    settings = settings or get_settings()
    settings.check_auth()  # never open to other machines
    app = FastAPI(title="synergy job service", version="0.1.0", description=DESCRIPTION)
    app.state.settings = settings
    app.state.engine = get_engine(settings.database_url)
    app.state.read_engine = get_engine(settings.database_url, autocommit=True)  # GET /jobs/{id}: see jobs.reads
    app.state.read_sessions = session_factory(settings.database_url)
    app.state.write_sessions = session_factory(settings.database_url, write=True)
    app.state.celery = celery if celery is not None else make_celery(settings)
    errors.install(app)
    # Innermost first (see .middleware): everything applies to the fast job read too.
    app.add_middleware(FastJobRead, settings=settings, engine=app.state.read_engine)
    app.add_middleware(RequestGate, settings=settings, engine=app.state.engine)
    if settings.cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_origins,
            allow_methods=["GET", "POST"],
            allow_headers=["Authorization", "Content-Type", "Idempotency-Key", "If-None-Match"],
            expose_headers=["ETag", "Location"],
        )
    app.add_middleware(OpenOnLoopbackOnly, settings=settings)
    if (hosts := settings.trusted_hosts()) is not None:
        app.add_middleware(TrustedHostMiddleware, allowed_hosts=hosts, www_redirect=False)
    app.include_router(health.router)
    # Health stays open (probes carry no key); everything else needs a key when auth is on,
    # and only then declares bearer security and its 401/403, so the OpenAPI matches the mode.
    guard = [Depends(authorize)] if settings.auth_required else []
    refusals = error_responses(401, 403) if settings.auth_required else {}
    app.include_router(jobs_router, dependencies=guard, responses=refusals)
    app.include_router(results_router, dependencies=guard, responses=refusals)
    app.include_router(workers_router, dependencies=guard, responses=refusals)
    app.include_router(bodies_router, dependencies=guard, responses=refusals)
    ui.install(app)  # the dashboard's pages hold no data: they need no key
    return app


def serve_app() -> FastAPI:
    """The app as `synergy serve` runs it (each uvicorn process calls this). Everything
    alive once the app is built lives as long as the process: ``gc.freeze`` takes it out
    of the collector's sweeps, which otherwise walk all of it in a full collection while
    requests wait."""
    import gc

    app = create_app()
    gc.collect()
    gc.freeze()
    return app
