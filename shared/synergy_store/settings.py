"""Service settings, read from the environment (prefix ``SYNERGY_``) with pydantic-settings.

The defaults are the *embedded* configuration: a SQLite file and a broker kept in another
SQLite file (kombu's SQLAlchemy transport), both under ``data_dir``, so the whole service
runs on a fresh machine with nothing but Python. Production sets PostgreSQL and Redis URLs.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Literal

from pydantic import Field, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict


HOUR = 3600.0
DAY = 24 * HOUR


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="SYNERGY_", extra="ignore")

    data_dir: Path = Field(default=Path("runs/service"), description="Embedded databases and training checkpoints.")
    database_url: str = Field(default="", description="SQLAlchemy URL; default: SQLite file in data_dir.")
    broker_url: str = Field(default="", description="Celery broker; default: SQLite-backed broker in data_dir.")
    result_backend: str | None = Field(default=None, description="Celery result backend; unused by the service itself.")
    host: str = "127.0.0.1"
    port: int = Field(default=8000, ge=1, le=65535)
    embedded_worker: bool | None = Field(default=None, description="`synergy serve` also starts a worker; default: on for the embedded broker.")
    worker_concurrency: int = Field(default=1, ge=1, le=64)
    sweep_chunks: int = Field(
        default=0,
        ge=0,
        le=10_000,
        description=(
            "Jobs a sweep's cells run in, each searching its cells batched as `synergy sweep` does: 0 one per worker slot "
            "(worker_concurrency; set it to the slots of all workers for a cluster). A job of one cell is that cell's "
            "`sweep_cell` job, so a number at least the map's cells runs every cell as its own job. A map whose searches "
            "start from their neighbours' answers (cma.init='neighbour') is always one job."
        ),
    )
    worker_nice: int = Field(default=10, ge=0, le=19, description="`synergy worker` lowers its CPU priority by this much (0: not at all).")
    api_workers: int = Field(default=1, ge=1, le=64, description="API processes `synergy serve` starts (uvicorn workers).")
    lease_seconds: float = Field(default=60.0, gt=1.0, description="A worker's claim on a job lapses after this without a heartbeat.")
    heartbeat_seconds: float = Field(default=1.0, gt=0.0, description="Progress writes, lease renewals and cancel checks.")
    worker_heartbeat_seconds: float = Field(
        default=5.0,
        gt=0.0,
        le=3600.0,
        description="Each worker rewrites its row in `workers` this often; one silent for two intervals counts as gone.",
    )
    require_workers: bool = Field(
        default=False,
        description="/readyz is 503 unless a live worker serves every queue the API sends to (`synergy serve` sets it for its embedded worker).",
    )
    max_attempts: int = Field(
        default=3,
        ge=1,
        le=100,
        description="Runs a job gets: once the worker of its last one stops renewing the lease (killed, OOM), it ends failed.",
    )
    # Per kind: a running job older than this ends failed (a hung step, a lost orchestration).
    job_deadline_train: float = Field(default=3 * DAY, gt=0, description="Seconds a train job may run.")
    job_deadline_evaluate: float = Field(default=HOUR, gt=0, description="Seconds an evaluate job may run.")
    job_deadline_extract: float = Field(default=2 * HOUR, gt=0, description="Seconds an extract job may run.")
    job_deadline_generalize: float = Field(default=DAY, gt=0, description="Seconds a generalize job may run.")
    job_deadline_sweep_cell: float = Field(default=DAY, gt=0, description="Seconds one cell of a sweep may run.")
    job_deadline_sweep_chunk: float = Field(default=7 * DAY, gt=0, description="Seconds one chunk of a sweep's cells may run.")
    job_deadline_sweep: float = Field(default=7 * DAY, gt=0, description="Seconds a sweep, all its cells, may run.")
    job_deadline_experiment: float = Field(default=14 * DAY, gt=0, description="Seconds an experiment, all its steps, may run.")
    visibility_timeout: int = Field(default=7 * 24 * 3600, description="Redis redelivery delay; longer than any task.")
    max_wait_seconds: float = Field(default=30.0, ge=0.0, le=300.0, description="Bound on GET /jobs/{id}?wait=.")
    max_request_bytes: int = Field(default=1_000_000, ge=1_000)
    max_job_cost: int = Field(
        default=10_000_000_000,
        ge=1,
        description="Simulated control steps one job may cost, its children included (the paper preset: 3.8e9).",
    )
    max_job_memory: int = Field(
        default=4 * 2**30,
        ge=2**20,
        description="Bytes of memory one worker process may need for a step of a job (synergy_core.cost's estimate; the paper preset: about 0.7 GB); past it: 422.",
    )
    body_check_seconds: float = Field(
        default=20.0,
        gt=0.0,
        le=600.0,
        description="Wall-clock (and CPU) seconds the child process that checks an uploaded body (POST /bodies, or one inline in a job) may take; past it: 422.",
    )
    body_check_memory_mb: int = Field(
        default=1024,
        ge=256,
        le=65_536,
        description="Address space (MB, RLIMIT_AS) of the child process that checks an uploaded body; a model that needs more is refused (422).",
    )
    body_checks: int = Field(default=2, ge=1, le=64, description="Body checks one API process runs at once; more wait for a turn.")
    max_active_jobs_per_key: int = Field(default=20, ge=1, description="Queued and running jobs one API key may have; past it: 429.")
    cors_origins: list[str] = Field(default_factory=list, description="Origins allowed for browser dashboards (CORS).")
    allowed_hosts: list[str] = Field(
        default_factory=list,
        description="Host names the API answers to besides the loopback ones (`Host` header; against DNS rebinding). Checked whenever the API runs open, and whenever this is set.",
    )
    auth: Literal["auto", "required", "off"] = Field(
        default="auto",
        description="API keys: required, off (localhost only), or auto (off on the embedded default bound to localhost).",
    )

    @model_validator(mode="after")
    def _embedded_defaults(self) -> "Settings":
        if not self.database_url:
            self.database_url = f"sqlite:///{(self.data_dir / 'synergy.sqlite').resolve()}"
        if not self.broker_url:
            self.broker_url = f"sqla+sqlite:///{(self.data_dir / 'broker.sqlite').resolve()}"
        return self

    @property
    def is_sqlite(self) -> bool:
        return self.database_url.startswith("sqlite")

    @property
    def embedded_broker(self) -> bool:
        """A broker that needs no server (SQLite-backed or in-memory)."""
        return self.broker_url.startswith(("sqla+sqlite", "memory", "filesystem"))

    @property
    def embedded_store(self) -> bool:
        """The embedded default: a SQLite store and a server-less broker."""
        return self.is_sqlite and self.embedded_broker

    @property
    def loopback_host(self) -> bool:
        return is_loopback(self.host)

    @property
    def auth_required(self) -> bool:
        """Whether requests need an API key. ``auto`` runs open only on the embedded
        default bound to localhost; anything reachable from elsewhere needs keys."""
        if self.auth == "auto":
            return not (self.embedded_store and self.loopback_host)
        return self.auth == "required"

    def check_auth(self) -> None:
        """Refuse to serve open to other machines."""
        if not self.auth_required and not self.loopback_host:
            raise ValueError(
                f"refusing to run without API keys on {self.host}, which is not a loopback address: set SYNERGY_AUTH=required (and create a key with `synergy keys create`) or bind to 127.0.0.1"
            )

    def auth_description(self) -> str:
        if self.auth_required:
            return "auth: required (bearer API keys; create one with `synergy keys create --scope read --scope submit`)"
        if self.auth == "off":
            return "auth: off (SYNERGY_AUTH=off, bound to localhost only)"
        return "auth: off (embedded default, bound to localhost only)"

    def sweep_chunk_count(self) -> int:
        return self.sweep_chunks or self.worker_concurrency

    def job_deadlines(self) -> dict[str, float]:
        """Kind -> seconds a running job of that kind may run (``SYNERGY_JOB_DEADLINE_<KIND>``)."""
        prefix = "job_deadline_"
        return {name.removeprefix(prefix): float(getattr(self, name)) for name in type(self).model_fields if name.startswith(prefix)}

    def trusted_hosts(self) -> list[str] | None:
        """The ``Host`` names to accept, or None for any: an API that needs keys is safe
        from a rebound page (it has no key), so the list applies there only when set."""
        if self.auth_required and not self.allowed_hosts:
            return None
        return [*LOOPBACK_NAMES, *self.allowed_hosts]

    @property
    def runs_embedded_worker(self) -> bool:
        return self.embedded_broker if self.embedded_worker is None else self.embedded_worker

    @property
    def worker_live_seconds(self) -> float:
        """A worker whose last beat is older than this is not counted as alive."""
        return 2 * self.worker_heartbeat_seconds

    @property
    def checkpoint_dir(self) -> Path:
        return self.data_dir / "checkpoints"

    def ensure_dirs(self) -> None:
        self.data_dir.mkdir(parents=True, exist_ok=True)
        self.checkpoint_dir.mkdir(parents=True, exist_ok=True)


@lru_cache(maxsize=1)
def get_settings() -> Settings:
    return Settings()


LOOPBACK_NAMES = ("localhost", "127.0.0.1", "::1", "[::1]", "localhost.localdomain")


def is_loopback(host: str) -> bool:
    import ipaddress

    if host.lower() in ("localhost", "localhost.localdomain"):
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def redact(url: str) -> str:
    """A URL without its password, for log lines."""
    from sqlalchemy.engine import make_url

    try:
        return make_url(url).render_as_string(hide_password=True)
    except Exception:  # not a SQLAlchemy URL (redis://, memory://): hide what follows ':' before '@'
        if "@" in url and "://" in url:
            scheme, rest = url.split("://", 1)
            creds, host = rest.rsplit("@", 1)
            return f"{scheme}://{creds.split(':', 1)[0]}:***@{host}"
        return url
