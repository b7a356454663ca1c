"""Response bodies of /workers."""

from __future__ import annotations

import uuid
from datetime import datetime

from pydantic import BaseModel, Field


class WorkerOut(BaseModel):
    name: str = Field(description="Celery's node name, `synergy-<pid>@<host>` for `synergy worker`.")
    host: str
    pid: int
    queues: list[str] = Field(description="The queues it consumes.")
    concurrency: int = Field(description="Jobs it runs at once (pool processes).")
    current_job: uuid.UUID | None = Field(description="The job it runs (the earliest started, with several); null when idle.")
    running_jobs: list[uuid.UUID] = Field(description="Every job it runs now.")
    started_at: datetime
    last_beat: datetime = Field(description="Its latest heartbeat, on the database's clock.")


class WorkerList(BaseModel):
    items: list[WorkerOut] = Field(description="The live workers (a heartbeat within the last two intervals), by name.")
    heartbeat_seconds: float = Field(description="How often a worker beats (SYNERGY_WORKER_HEARTBEAT_SECONDS).")
