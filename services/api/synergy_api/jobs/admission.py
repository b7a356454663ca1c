"""Admission control: a job is priced before it is accepted (``synergy_core.cost``, in
simulated control steps, children included, and in the peak memory of the worker process
a step of it runs in) and refused over ``SYNERGY_MAX_JOB_COST`` or
``SYNERGY_MAX_JOB_MEMORY``; an API key may hold ``SYNERGY_MAX_ACTIVE_JOBS_PER_KEY`` queued
and running jobs."""

from __future__ import annotations

from pydantic import BaseModel
from sqlalchemy.orm import Session

from synergy_store import jobs as store
from synergy_store.kinds import KINDS
from synergy_store.settings import Settings

from ..errors import ApiError

RETRY_AFTER_S = 60  # jobs take minutes to hours; a client polling faster learns nothing


def check_cost(kind: str, params: BaseModel, settings: Settings) -> int:
    """The job's cost; 422 naming it, the limit and the fields to lower when over."""
    price = KINDS[kind].price
    assert price is not None, f"{kind} is not a kind clients submit"
    cost = price(params)
    if cost.steps > settings.max_job_cost:
        fields = ", ".join(f"params.{f}" for f in cost.fields)
        message = f"body.{kind}.params: this job costs {cost.steps:,} simulated control steps (children included), over the limit of {settings.max_job_cost:,} (SYNERGY_MAX_JOB_COST); lower {fields}"
        detail = [{"loc": ["body", kind, "params"], "msg": message, "type": "cost_limit", "ctx": {"cost": cost.steps, "limit": settings.max_job_cost, "fields": list(cost.fields)}}]
        raise ApiError(422, message, detail)
    if cost.peak_bytes > settings.max_job_memory:
        fields = ", ".join(f"params.{f}" for f in cost.memory_fields)
        mib = 2**20
        message = (
            f"body.{kind}.params: this job needs about {cost.peak_bytes // mib:,} MiB of memory in one worker process, "
            f"over the limit of {settings.max_job_memory // mib:,} MiB (SYNERGY_MAX_JOB_MEMORY); lower {fields}"
        )
        detail = [
            {"loc": ["body", kind, "params"], "msg": message, "type": "memory_limit", "ctx": {"peak_bytes": cost.peak_bytes, "limit": settings.max_job_memory, "fields": list(cost.memory_fields)}}
        ]
        raise ApiError(422, message, detail)
    return cost.steps


def check_active(s: Session, submitted_by: str | None, settings: Settings) -> None:
    """429 with Retry-After once a key holds its cap of unfinished jobs (open mode has no
    keys, and one local user)."""
    if submitted_by is None:
        return
    active = store.active_jobs_of(s, submitted_by)
    if active >= settings.max_active_jobs_per_key:
        raise ApiError(
            429,
            f"API key {submitted_by} has {active} queued or running jobs, the most allowed (SYNERGY_MAX_ACTIVE_JOBS_PER_KEY={settings.max_active_jobs_per_key}); wait for one to finish or cancel one",
            headers={"Retry-After": str(RETRY_AFTER_S)},
        )
