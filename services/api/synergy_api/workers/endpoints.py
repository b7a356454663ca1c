"""/workers: the workers alive now, from their heartbeat rows in the store."""

from __future__ import annotations

from fastapi import APIRouter

from ..deps import ReadSession, SettingsDep
from . import service
from .schemas import WorkerList

router = APIRouter(prefix="/workers", tags=["workers"])


@router.get("", response_model=WorkerList, responses={200: {"description": "The live workers, with their queues and the jobs they run"}})
def list_workers(session: ReadSession, settings: SettingsDep) -> WorkerList:
    return service.listing(session, settings)
