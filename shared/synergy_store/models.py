"""The SQL schema. The store is the one source of truth: the broker only says "run job X".

Outputs carry a unique ``job_id``: a job delivered twice can write its outputs once only,
and they commit in the same transaction as the job's final status. Arrays live in
``arrays`` as ``.npy`` bytes with dtype and shape beside them, never as pickles.
"""

from __future__ import annotations

import uuid
from datetime import UTC, datetime
from typing import Any

from sqlalchemy import (
    JSON,
    Boolean,
    DateTime,
    Float,
    ForeignKey,
    Index,
    Integer,
    LargeBinary,
    MetaData,
    String,
    Text,
    TypeDecorator,
    UniqueConstraint,
    Uuid,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column

JOB_STATUSES = ("queued", "running", "succeeded", "failed", "cancelled")
FINISHED = ("succeeded", "failed", "cancelled")


def utcnow() -> datetime:
    return datetime.now(UTC)


class UTCDateTime(TypeDecorator[datetime]):
    """Timezone-aware UTC on the way in and out (SQLite keeps no zone)."""

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect: Any) -> datetime | None:
        if value is not None and value.tzinfo is None:
            value = value.replace(tzinfo=UTC)
        return value.astimezone(UTC) if value is not None else None

    def process_result_value(self, value: datetime | None, dialect: Any) -> datetime | None:
        if value is not None and value.tzinfo is None:
            value = value.replace(tzinfo=UTC)
        return value


NAMING = {
    "ix": "ix_%(column_0_label)s",
    "uq": "uq_%(table_name)s_%(column_0_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}


class Base(DeclarativeBase):
    metadata = MetaData(naming_convention=NAMING)
    type_annotation_map = {datetime: UTCDateTime(), dict[str, Any]: JSON, list[Any]: JSON, uuid.UUID: Uuid}


def _id() -> Mapped[uuid.UUID]:
    return mapped_column(Uuid, primary_key=True, default=uuid.uuid4)


class Job(Base):
    __tablename__ = "jobs"

    id: Mapped[uuid.UUID] = _id()
    kind: Mapped[str] = mapped_column(String(32), index=True)
    params: Mapped[dict[str, Any]] = mapped_column(JSON)
    status: Mapped[str] = mapped_column(String(16), default="queued", index=True)
    progress: Mapped[float] = mapped_column(Float, default=0.0)
    message: Mapped[str] = mapped_column(Text, default="")
    metrics: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    error: Mapped[str | None] = mapped_column(Text, nullable=True)
    created_at: Mapped[datetime] = mapped_column(default=utcnow, index=True)
    updated_at: Mapped[datetime] = mapped_column(default=utcnow)
    started_at: Mapped[datetime | None] = mapped_column(nullable=True)
    finished_at: Mapped[datetime | None] = mapped_column(nullable=True)
    parent_id: Mapped[uuid.UUID | None] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), nullable=True, index=True)
    # What this child is to its parent ("train:horizontal", "cell:2:3"), so the parent's
    # continuation can find its inputs without guessing.
    role: Mapped[str | None] = mapped_column(String(64), nullable=True)
    queue: Mapped[str] = mapped_column(String(16), default="compute")
    idempotency_key: Mapped[str | None] = mapped_column(String(255), nullable=True, unique=True)
    request_hash: Mapped[str | None] = mapped_column(String(64), nullable=True)
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    lease_owner: Mapped[str | None] = mapped_column(String(255), nullable=True)
    lease_expires_at: Mapped[datetime | None] = mapped_column(nullable=True, index=True)
    cancel_requested: Mapped[bool] = mapped_column(Boolean, default=False)
    # Orchestrating jobs (experiment, sweep) advance stage by stage; the stage moves by a
    # conditional update so exactly one of several finishing children advances it.
    stage: Mapped[str | None] = mapped_column(String(32), nullable=True)
    state: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    # The API key that submitted it; free text so the store needs no key table.
    submitted_by: Mapped[str | None] = mapped_column(String(64), nullable=True)

    __table_args__ = (Index("ix_jobs_created_id", "created_at", "id"),)


class _Output:
    id: Mapped[uuid.UUID] = _id()
    job_id: Mapped[uuid.UUID] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), unique=True)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)


class Policy(_Output, Base):
    __tablename__ = "policies"
    # A train job stores its result (snapshot_steps 0) and, asked for (TrainParams.snapshot_every),
    # its weights along the run, each once.
    __table_args__ = (UniqueConstraint("job_id", "snapshot_steps", name="uq_policies_job_id_snapshot_steps"),)

    job_id: Mapped[uuid.UUID] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), index=True)
    # 0: the run's result; N > 0: the weights after N steps along the run (a selection's candidate).
    snapshot_steps: Mapped[int] = mapped_column(Integer, default=0, server_default="0")

    # The network's state_dict (torch.save; read with weights_only=True) beside the JSON
    # config that rebuilds the model: no pickle is stored. The SB3 zip is made on demand.
    weights: Mapped[bytes] = mapped_column(LargeBinary)
    download_bytes: Mapped[int] = mapped_column(Integer)  # the size of the SB3 zip a download makes
    config: Mapped[dict[str, Any]] = mapped_column(JSON)
    arm: Mapped[dict[str, Any]] = mapped_column(JSON)
    target_set: Mapped[str] = mapped_column(String(32))
    learning_curve: Mapped[list[Any]] = mapped_column(JSON)
    steps: Mapped[int] = mapped_column(Integer)
    wall_time_s: Mapped[float] = mapped_column(Float)


class Evaluation(_Output, Base):
    __tablename__ = "evaluations"

    policy_id: Mapped[uuid.UUID | None] = mapped_column(ForeignKey("policies.id"), nullable=True)
    arm: Mapped[dict[str, Any]] = mapped_column(JSON)
    task: Mapped[dict[str, Any]] = mapped_column(JSON)
    summary: Mapped[dict[str, Any]] = mapped_column(JSON)


class SynergySetRow(_Output, Base):
    """One extraction: X, the R^2 curve and W, H for L = 1..max_synergies."""

    __tablename__ = "synergy_sets"

    policy_id: Mapped[uuid.UUID | None] = mapped_column(ForeignKey("policies.id"), nullable=True)
    evaluation_id: Mapped[uuid.UUID | None] = mapped_column(ForeignKey("evaluations.id"), nullable=True)
    max_synergies: Mapped[int] = mapped_column(Integer)
    r2_curve: Mapped[list[Any]] = mapped_column(JSON)


class Generalization(_Output, Base):
    __tablename__ = "generalizations"

    # A sweep's chunk job stores one row per cell it searched.
    job_id: Mapped[uuid.UUID] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), index=True)

    # Columns per repertory (a sweep cell is [L_h, L_s]).
    n_synergies: Mapped[list[Any]] = mapped_column(JSON)
    generations: Mapped[int] = mapped_column(Integer)
    summary: Mapped[dict[str, Any]] = mapped_column(JSON)
    meta: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)


class Sweep(_Output, Base):
    __tablename__ = "sweeps"

    lh_values: Mapped[list[Any]] = mapped_column(JSON)
    ls_values: Mapped[list[Any]] = mapped_column(JSON)
    best_cell: Mapped[list[Any] | None] = mapped_column(JSON, nullable=True)
    meta: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)


class Experiment(_Output, Base):
    __tablename__ = "experiments"

    rows: Mapped[list[Any]] = mapped_column(JSON)
    meta: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)


class Selection(_Output, Base):
    """A choice among candidate repertories on the validation planes: the chosen pair (by
    policy id), every candidate's own-plane errors and every pair's validation scores."""

    __tablename__ = "selections"

    chosen: Mapped[dict[str, Any]] = mapped_column(JSON)
    record: Mapped[dict[str, Any]] = mapped_column(JSON)


class ArrayBlob(Base):
    """One named numpy array of one output, as ``np.save`` bytes."""

    __tablename__ = "arrays"

    id: Mapped[uuid.UUID] = _id()
    owner_type: Mapped[str] = mapped_column(String(32))
    owner_id: Mapped[uuid.UUID] = mapped_column(Uuid)
    name: Mapped[str] = mapped_column(String(64))
    dtype: Mapped[str] = mapped_column(String(32))
    shape: Mapped[list[Any]] = mapped_column(JSON)
    data: Mapped[bytes] = mapped_column(LargeBinary)

    __table_args__ = (UniqueConstraint("owner_type", "owner_id", "name", name="uq_arrays_owner_name"),)


class Figure(Base):
    __tablename__ = "figures"

    id: Mapped[uuid.UUID] = _id()
    owner_type: Mapped[str] = mapped_column(String(32))
    owner_id: Mapped[uuid.UUID] = mapped_column(Uuid)
    name: Mapped[str] = mapped_column(String(64))
    png: Mapped[bytes] = mapped_column(LargeBinary)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)

    __table_args__ = (UniqueConstraint("owner_type", "owner_id", "name", name="uq_figures_owner_name"),)


class SeriesPoint(Base):
    """One point of a job's series, appended as the job runs (a PPO update, a CMA-ES
    generation, a finished sweep cell, an experiment stage). ``seq`` counts 1, 2, ... per
    job with no gaps, so a reader that has seen ``seq`` N has seen every point up to N."""

    __tablename__ = "job_series"

    job_id: Mapped[uuid.UUID] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), primary_key=True)
    seq: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=False)
    item: Mapped[dict[str, Any]] = mapped_column(JSON)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)


class ApiKey(Base):
    """An API key: only its sha256 is stored, with a short non-secret prefix
    that names it in `synergy keys list` and in ``jobs.submitted_by``."""

    __tablename__ = "api_keys"

    id: Mapped[uuid.UUID] = _id()
    prefix: Mapped[str] = mapped_column(String(16), unique=True)
    key_hash: Mapped[str] = mapped_column(String(64), unique=True)
    name: Mapped[str | None] = mapped_column(String(100), nullable=True)
    scopes: Mapped[list[Any]] = mapped_column(JSON)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    revoked_at: Mapped[datetime | None] = mapped_column(nullable=True)


class WorkerRow(Base):
    """A worker process as it last reported itself. It rewrites its row every
    ``worker_heartbeat_seconds``; readers count it alive only while ``last_beat`` is recent,
    so a worker killed without a goodbye drops out on its own."""

    __tablename__ = "workers"

    name: Mapped[str] = mapped_column(String(255), primary_key=True)  # Celery's node name
    host: Mapped[str] = mapped_column(String(255))
    pid: Mapped[int] = mapped_column(Integer)
    queues: Mapped[list[Any]] = mapped_column(JSON)
    concurrency: Mapped[int] = mapped_column(Integer)
    current_job: Mapped[uuid.UUID | None] = mapped_column(Uuid, nullable=True)
    running_jobs: Mapped[list[Any]] = mapped_column(JSON)
    started_at: Mapped[datetime] = mapped_column(default=utcnow)
    last_beat: Mapped[datetime] = mapped_column(default=utcnow, index=True)


class StoredBody(Base):
    """A user's body (``POST /bodies``): its declaration as given (the MJCF text with it)
    and what the checker described of it. Jobs name it by id; the API puts the declaration
    in their params, so a worker never reads this table."""

    __tablename__ = "bodies"

    id: Mapped[uuid.UUID] = _id()
    name: Mapped[str] = mapped_column(String(64))
    declaration: Mapped[dict[str, Any]] = mapped_column(JSON)
    description: Mapped[dict[str, Any]] = mapped_column(JSON)
    submitted_by: Mapped[str | None] = mapped_column(String(64), nullable=True)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)

    __table_args__ = (Index("ix_bodies_created_id", "created_at", "id"),)


OUTPUT_TABLES: dict[str, type[_Output]] = {
    "policy": Policy,
    "evaluation": Evaluation,
    "synergy_set": SynergySetRow,
    "generalization": Generalization,
    "sweep": Sweep,
    "experiment": Experiment,
    "selection": Selection,
}
