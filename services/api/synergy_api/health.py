"""/healthz (the process answers) and /readyz (database and broker reachable)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import JSONResponse
from sqlalchemy import text

from synergy_store.broker import broker_reachable

from .deps import CeleryDep, ReadSession

router = APIRouter(tags=["health"])


@router.get("/healthz")
def healthz() -> dict[str, str]:
    return {"status": "ok"}


@router.get("/readyz", responses={503: {"description": "Database or broker unreachable"}})
async def readyz(session: ReadSession, celery: CeleryDep) -> JSONResponse:
    checks: dict[str, Any] = {}
    try:
        await run_in_threadpool(lambda: session.execute(text("SELECT 1")).scalar())
        checks["database"] = "ok"
    except Exception as e:
        checks["database"] = f"{type(e).__name__}"
    ok, why = await run_in_threadpool(broker_reachable, celery)
    checks["broker"] = "ok" if ok else why
    ready = all(v == "ok" for v in checks.values())
    return JSONResponse({"status": "ready" if ready else "not ready", "checks": checks}, status_code=200 if ready else 503)
