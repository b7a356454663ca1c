"""/healthz (the process answers) and /readyz (database and broker reachable and, where
the settings ask for it, a live worker on every queue the API sends to)."""

from __future__ import annotations

from typing import Any, Literal

from fastapi import APIRouter
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import JSONResponse
from pydantic import BaseModel, Field
from sqlalchemy.orm import Session
from synergy_store.broker import broker_reachable
from synergy_store.jobs import ping
from synergy_store.settings import Settings

from .deps import CeleryDep, ReadSession, SettingsDep
from .workers.service import unserved_queues

router = APIRouter(tags=["health"])


class Readiness(BaseModel):
    status: Literal["ready", "not ready"]
    checks: dict[str, str] = Field(
        description="`ok`, or why not, for `database` and `broker`; and `workers` where readiness needs a live worker on every queue (the embedded default, or SYNERGY_REQUIRE_WORKERS)."
    )


@router.get("/healthz")
def healthz() -> dict[str, str]:
    return {"status": "ok"}


@router.get("/readyz", response_model=Readiness, responses={503: {"model": Readiness, "description": "Database or broker unreachable, or a queue no live worker serves"}})
async def readyz(session: ReadSession, celery: CeleryDep, settings: SettingsDep) -> JSONResponse:
    checks: dict[str, Any] = {}
    try:
        await run_in_threadpool(ping, session)
        checks["database"] = "ok"
    except Exception as e:
        checks["database"] = f"{type(e).__name__}"
    ok, why = await run_in_threadpool(broker_reachable, celery)
    checks["broker"] = "ok" if ok else why
    if settings.require_workers:
        checks["workers"] = await run_in_threadpool(_workers_check, session, settings) if checks["database"] == "ok" else "unknown: no database"
    ready = all(v == "ok" for v in checks.values())
    return JSONResponse({"status": "ready" if ready else "not ready", "checks": checks}, status_code=200 if ready else 503)


def _workers_check(session: Session, settings: Settings) -> str:
    missing = unserved_queues(session, settings)
    if not missing:
        return "ok"
    return f"no live worker on queue {', '.join(missing)} (none has beaten in the last {settings.worker_live_seconds:g} s)"
