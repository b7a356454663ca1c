"""``GET /jobs/{id}/series``: the points a job appended as it ran, from a sequence number on.

The series only grows, so the body for a given ``since`` is fixed by the last seq it holds:
that pair is the ETag, and a client polling with ``If-None-Match`` gets 304 until a new
point arrives. Auth is the jobs router's: scope ``read``, like ``GET /jobs/{id}``."""

from __future__ import annotations

import json
import uuid
from typing import Annotated, Any

from fastapi import APIRouter, Header, Query, Response
from pydantic import BaseModel, ConfigDict, Field

from synergy_store import jobs as store
from synergy_store import series

from ..deps import ReadSession
from ..errors import not_found

router = APIRouter(tags=["jobs"])

MAX_LIMIT = 5000


class _Point(BaseModel):
    model_config = ConfigDict(extra="allow")
    seq: int = Field(ge=1, description="1, 2, ... per job, without gaps")
    at: str = Field(description="When the worker wrote it (ISO 8601, UTC)")


class TrainPoint(_Point):
    """One PPO update (train jobs); PPO statistics (``action_std``, ``approx_kl``,
    ``clip_fraction``, ...) and the deterministic policy's ``eval_target_error_cm`` /
    ``eval_home_error_cm`` on the updates where it was evaluated come as extra fields."""

    steps: int
    return_: float | None = Field(alias="return")
    target_error_cm: float | None
    home_error_cm: float | None


class GenerationPoint(_Point):
    """One reported CMA-ES generation (generalize jobs), averaged over every search: the
    best sample's G, the population's mean G and the best sample's target error."""

    generation: int
    best: float | None
    mean: float | None
    error_cm: float | None


class MeanStd(BaseModel):
    mean: float | None
    std: float | None


class CellPoint(_Point):
    """One finished (L_h, L_s) cell (sweep jobs), over every repeat and target."""

    L_h: int
    L_s: int
    target_error_cm: MeanStd
    home_error_cm: MeanStd
    job_id: uuid.UUID = Field(description="The cell's own job")
    generalization_id: uuid.UUID = Field(description="The cell's result: /generalizations/{id}")


class StagePoint(_Point):
    """A stage an experiment started (its children) or ``finished`` (its experiment id)."""

    stage: str
    message: str
    progress: list[float] = Field(description="The stage's share of the job's progress, [start, end]")
    children: list[dict[str, str]] = Field(default_factory=list, description="[{role, job_id}]")
    experiment_id: uuid.UUID | None = None


class SeriesPage(BaseModel):
    items: list[TrainPoint | GenerationPoint | CellPoint | StagePoint]
    next: int = Field(description="Pass as ?since= to get only the points after these")


@router.get(
    "/{job_id}/series",
    response_model=SeriesPage,
    responses={304: {"description": "Not modified (If-None-Match)"}, 404: {"description": "No such job"}, 422: {"description": "Malformed id or query"}},
)
def get_series(
    job_id: uuid.UUID,
    session: ReadSession,
    since: Annotated[int, Query(ge=0, le=2**31 - 1, description="Only points with seq > since (seq is a 32-bit integer column)")] = 0,
    limit: Annotated[int, Query(ge=1, le=MAX_LIMIT)] = 1000,
    if_none_match: Annotated[str | None, Header(max_length=200)] = None,
) -> Any:
    """The job's series (one point per PPO update, CMA-ES generation, sweep cell or
    experiment stage), oldest first, written by the worker as the job runs."""
    if store.get_job(session, job_id) is None:
        raise not_found("job", job_id)
    items = series.read(session, job_id, since, limit)
    nxt = items[-1]["seq"] if items else since
    tag = f'"series-{since}-{nxt}"'
    if if_none_match and tag in {t.strip() for t in if_none_match.split(",")}:
        return Response(status_code=304, headers={"ETag": tag})
    body = json.dumps({"items": items, "next": nxt}, separators=(",", ":"))
    return Response(body, media_type="application/json", headers={"ETag": tag, "Cache-Control": "no-cache"})
