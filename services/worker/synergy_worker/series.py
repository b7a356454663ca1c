"""What a job appends to its series (``GET /jobs/{id}/series``) as it runs.

train: one point per PPO update, from the row the training callback reports; generalize:
one per reported CMA-ES generation; sweep: one per finished cell, written by the cell's (or
its chunk's) job into its parent's series with the cell's outputs; experiment: one per
stage it starts and one when it finishes.
"""

from __future__ import annotations

import uuid
from typing import Any

from sqlalchemy.orm import Session

from synergy_store import series as store
from synergy_store.models import Job

# The training callback's row keys and their names in the series.
TRAIN_RENAMES = {"mean_return": "return"}


def point_of(kind: str, metrics: dict[str, Any] | None) -> dict[str, Any] | None:
    """The series point a progress report carries for a job of ``kind``, if any."""
    if not metrics:
        return None
    if kind == "train" and "steps" in metrics:
        return {TRAIN_RENAMES.get(k, k): v for k, v in metrics.items()}
    if kind == "generalize" and "generation" in metrics:
        # best / mean: the latest generation's best sample's G and its population's mean G,
        # averaged over the searches; error_cm: the best sample's mean target error.
        return {"generation": metrics["generation"], "best": metrics.get("best"), "mean": metrics.get("mean"), "error_cm": metrics.get("error_cm", metrics.get("mean_best_error_cm"))}
    return None


def append(s: Session, job_id: uuid.UUID, points: list[dict[str, Any]]) -> None:
    if points:  # most heartbeats carry none: no query for them
        store.append(s, job_id, points)


def append_cell(s: Session, cell_job_id: uuid.UUID, generalization_id: uuid.UUID, point: dict[str, Any]) -> None:
    """A finished sweep cell, into its sweep's series (links to the job that searched it and
    the cell's result)."""
    parent = s.get(Job, cell_job_id).parent_id  # type: ignore[union-attr]
    if parent is not None:
        store.append(s, parent, [{**point, "job_id": str(cell_job_id), "generalization_id": str(generalization_id)}])


def append_stage(s: Session, ctx: Any, stage: str, message: str, children: list[tuple[str, uuid.UUID]], span: tuple[float, float]) -> None:
    """An experiment starting a stage: which children it handed out."""
    if ctx.kind == "experiment":
        kids = [{"role": role, "job_id": str(jid)} for role, jid in children]
        store.append(s, ctx.job_id, [{"stage": stage, "message": message, "children": kids, "progress": list(span)}])
