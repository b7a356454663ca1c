"""Request and response bodies of /jobs. The request is a union discriminated by ``kind``
whose ``params`` are the core's own parameter models, so OpenAPI shows every bound and a
422 names the field (``body.train.params.total_steps``) and the limit."""

from __future__ import annotations

import uuid
from datetime import datetime
from typing import Annotated, Any, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, create_model

from synergy_store.kinds import KINDS, PUBLIC_KINDS

JobStatus = Literal["queued", "running", "succeeded", "failed", "cancelled"]
JobKind = Literal[PUBLIC_KINDS]  # type: ignore[valid-type]  # the kinds a client may submit


class _Submit(BaseModel):
    model_config = ConfigDict(extra="forbid")


def _submit_model(name: str) -> type[_Submit]:
    """The request body of one kind: ``{"kind": name, "params": <its parameter model>}``."""
    kind = KINDS[name]
    params = Field(default_factory=kind.params) if kind.params_optional else ...
    model: type[_Submit] = create_model(f"{name.capitalize()}Job", __base__=_Submit, kind=(Literal[name], ...), params=(kind.params, params))  # type: ignore[call-overload]
    return model


SUBMIT_MODELS = {name: _submit_model(name) for name in PUBLIC_KINDS}
JobCreate = Annotated[Union[tuple(SUBMIT_MODELS.values())], Field(discriminator="kind")]  # type: ignore[valid-type]  # noqa: UP007

# Every example is a request the server accepts on an empty store; requests that name
# earlier outputs are in the description instead, since their ids exist only once made.
SUBMIT_EXAMPLES: dict[str, dict[str, Any]] = {
    "experiment": {"summary": "The paper end to end, smoke budget", "value": {"kind": "experiment", "params": {"preset": "smoke"}}},
    "train": {
        "summary": "Train a small horizontal policy",
        "value": {"kind": "train", "params": {"preset": "smoke", "total_steps": 2000, "task": {"target_set": "horizontal"}}},
    },
    "shipped": {"summary": "The shipped horizontal policy (no training)", "value": {"kind": "train", "params": {"shipped": True}}},
}

SUBMIT_DESCRIPTION = """Validate, record and enqueue a job; answers 202 with it and `Location: /jobs/{id}`.
`params` may be left out for `train` and `experiment` (every field then takes its default).

Kinds that read earlier outputs name them by id: the output's own id, or the id of the job
that made it (an id that names neither is a 404 naming the field). With real ids:

* `{"kind": "extract", "params": {"policy": "<policy or train-job id>"}}`
* `{"kind": "generalize", "params": {"repertories": [{"source": "<synergy-set or extract-job id>", "n_synergies": 5},
  {"source": "<another>", "n_synergies": 4}], "task": {"target_set": "frontal"}, "cma": {"generations": 3}}}`
"""


class Link(BaseModel):
    id: uuid.UUID
    url: str


class OutputLink(Link):
    type: str


class ChildJob(Link):
    kind: str
    role: str | None
    status: JobStatus
    progress: float


class JobSummary(BaseModel):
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


class JobOut(JobSummary):
    params: dict[str, Any]
    role: str | None
    queue: str = Field(description="The queue it waits in or ran from (`train`, `compute`); `GET /workers` says who serves it.")
    metrics: dict[str, Any] | None
    error: str | None
    updated_at: datetime
    attempts: int
    cancel_requested: bool
    parent: Link | None
    children: list[ChildJob]
    outputs: list[OutputLink]


class JobPage(BaseModel):
    items: list[JobSummary]
    next_cursor: uuid.UUID | None = Field(description="Pass as ?cursor= for the next (older) page (the id of this page's last job); null on the last page.")
