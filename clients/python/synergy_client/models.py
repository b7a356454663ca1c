"""The service's job schemas, mirrored (a test compares them with the OpenAPI)."""

from __future__ import annotations

import uuid
from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

JobStatus = Literal["queued", "running", "succeeded", "failed", "cancelled"]
FINISHED: tuple[JobStatus, ...] = ("succeeded", "failed", "cancelled")


class Model(BaseModel):
    # Fields the client does not know yet are ignored, so an older client keeps working.
    model_config = ConfigDict(extra="ignore", frozen=True)


class Link(Model):
    id: uuid.UUID
    url: str


class OutputLink(Link):
    type: str


class ChildJob(Link):
    kind: str
    role: str | None
    status: JobStatus
    progress: float


class JobSummary(Model):
    id: uuid.UUID
    url: str
    kind: str
    status: JobStatus
    progress: float = Field(ge=0.0, le=1.0)
    message: str
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    parent_id: uuid.UUID | None

    @property
    def finished(self) -> bool:
        return self.status in FINISHED


class Job(JobSummary):
    params: dict[str, Any]
    role: str | None
    queue: str
    metrics: dict[str, Any] | None
    error: str | None
    updated_at: datetime
    attempts: int
    cancel_requested: bool
    parent: Link | None
    children: list[ChildJob]
    outputs: list[OutputLink]

    def output(self, type: str) -> OutputLink:
        """The job's output of this type (``policy``, ``synergy_set``, ``experiment``, ...)."""
        for o in self.outputs:
            if o.type == type:
                return o
        raise LookupError(f"job {self.id} ({self.kind}, {self.status}) has no {type} output; it has {[o.type for o in self.outputs]}")


class JobPage(Model):
    items: list[JobSummary]
    next_cursor: uuid.UUID | None


class SeriesItem(Model):
    """One point of a job's live series; the fields besides ``seq`` depend on the kind
    (a PPO update, a CMA-ES generation, a sweep cell, an experiment stage)."""

    model_config = ConfigDict(extra="allow", frozen=True)
    seq: int


class SeriesPage(Model):
    items: list[SeriesItem]
    next: int


class Health(Model):
    status: str


class Readiness(Model):
    status: Literal["ready", "not ready"]
    checks: dict[str, str]


class Worker(Model):
    """A live worker, as its latest heartbeat in the store has it."""

    name: str
    host: str
    pid: int
    queues: list[str]
    concurrency: int
    current_job: uuid.UUID | None
    running_jobs: list[uuid.UUID]
    started_at: datetime
    last_beat: datetime


class WorkerList(Model):
    items: list[Worker]
    heartbeat_seconds: float


class BodyDeclaration(Model):
    """A body of one's own, as uploaded: the MJCF text and the parts of it the method uses."""

    name: str
    mjcf: str
    effector: str
    actuators: list[str] | None = None
    joints: list[str] | None = None
    home: list[float] | None = None
    control: Literal["signed", "excitation"] | None = None


class BodySummary(Model):
    """A stored body (``POST /bodies``) and what the service's check of it found; a job
    names it by id wherever it takes a body (``{"arm": {"body": str(body.id)}}``)."""

    id: uuid.UUID
    url: str
    name: str
    created_at: datetime
    control: Literal["signed", "excitation"]
    actuators: list[str]
    joints: list[str]
    effector: str
    home: list[float]
    home_point: list[float]
    n_bodies: int | None = None
    n_joints_in_model: int | None = None
    mass_kg: float | None = None
    timestep: float | None = None
    other_joints: list[str] = Field(default_factory=list)


class Body(BodySummary):
    declaration: BodyDeclaration


class BodyPage(Model):
    items: list[BodySummary]
    next_cursor: uuid.UUID | None
