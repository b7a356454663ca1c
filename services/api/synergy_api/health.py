"""/healthz (the process answers) and /readyz (database and broker reachable)."""

from __future__ import annotations

from typing import Any, Literal

from fastapi import APIRouter
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import JSONResponse
from pydantic import BaseModel, Field
from synergy_store.broker import broker_reachable
from synergy_store.jobs import ping

from .deps import CeleryDep, ReadSession

router = APIRouter(tags=["health"])


class Readiness(BaseModel):
    status: Literal["ready", "not ready"]
    checks: dict[str, str] = Field(description="`ok`, or why not, for `database` and `broker`.")


@router.get("/healthz")
def healthz() -> dict[str, str]:
    return {"status": "ok"}


@router.get("/readyz", response_model=Readiness, responses={503: {"model": Readiness, "description": "Database or broker unreachable"}})
async def readyz(session: ReadSession, celery: CeleryDep) -> JSONResponse:
    checks: dict[str, Any] = {}
    try:
        await run_in_threadpool(ping, session)
        checks["database"] = "ok"
    except Exception as e:
        checks["database"] = f"{type(e).__name__}"
    ok, why = await run_in_threadpool(broker_reachable, celery)
    checks["broker"] = "ok" if ok else why
    ready = all(v == "ok" for v in checks.values())
    return JSONResponse({"status": "ready" if ready else "not ready", "checks": checks}, status_code=200 if ready else 503)
