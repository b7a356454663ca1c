"""Outputs in and out of the store, converted from and to the core's result types.

Results come in as ``synergy_core.results`` dataclasses (numpy only, no torch); numeric
parts go to ``arrays`` as .npy blobs, the rest to JSON columns.
"""

from __future__ import annotations

import uuid
from dataclasses import MISSING, dataclass, fields
from typing import Any

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import Session

from synergy_core.results import weights_of
from synergy_core.results import (
    EvaluationResult,
    ExtractionResult,
    GeneralizationResult,
    SweepResult,
    TrainResult,
)

from .blobs import get_arrays, put_arrays
from .models import Evaluation, Experiment, Figure, Generalization, Job, Policy, Selection, Sweep, SynergySetRow


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def _rebuild(cls: type, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> Any:
    """A result dataclass from its stored arrays and meta; fields added to the type after
    the row was written fall back to their defaults (or an empty array)."""
    names = {f.name for f in fields(cls)}
    values = {k: v for k, v in {**meta, **arrays}.items() if k in names}
    for f in fields(cls):
        if f.name not in values and f.default is MISSING and f.default_factory is MISSING:  # type: ignore[misc]
            values[f.name] = np.zeros((0,))
    return cls(**values)


@dataclass(frozen=True)
class StoredPolicy:
    """What the store keeps of a trained policy: its weights (no pickle) and the size of the
    SB3 zip a download makes from them."""

    weights: bytes
    download_bytes: int


def stored_policy(result: TrainResult) -> StoredPolicy:
    """The weights out of the training's SB3 zip and its download's size: torch work, done
    before the final transaction rather than inside it."""
    from synergy_core.training.policy import sb3_zip

    weights = weights_of(result.policy_zip)
    return StoredPolicy(weights=weights, download_bytes=len(sb3_zip(weights, result.config)))


def save_policy(s: Session, job_id: uuid.UUID, result: TrainResult, arm: dict[str, Any], target_set: str, stored: StoredPolicy | None = None, snapshot_steps: int = 0) -> Policy:
    """The policy as its weights and config (no pickle is stored); ``stored`` as made by
    ``stored_policy`` beforehand (made here when not given). ``snapshot_steps`` > 0: not the
    run's result but its weights after that many steps (``result`` then holds the run's
    curve up to there)."""
    stored = stored or stored_policy(result)
    row = Policy(
        id=uuid.uuid4(),
        job_id=job_id,
        snapshot_steps=snapshot_steps,
        weights=stored.weights,
        download_bytes=stored.download_bytes,
        config=_jsonable(result.config),
        arm=arm,
        target_set=target_set,
        learning_curve=_jsonable(result.learning_curve),
        steps=int(result.steps),
        wall_time_s=float(result.wall_time_s),
    )
    s.add(row)
    s.flush()
    return row


def save_evaluation(s: Session, job_id: uuid.UUID, result: EvaluationResult, policy_id: uuid.UUID | None, arm: dict[str, Any], task: dict[str, Any]) -> Evaluation:
    row = Evaluation(id=uuid.uuid4(), job_id=job_id, policy_id=policy_id, arm=arm, task=task, summary=_jsonable(result.summary()))
    s.add(row)
    s.flush()
    put_arrays(s, "evaluation", row.id, result.arrays())
    return row


def load_evaluation(s: Session, row: Evaluation) -> EvaluationResult:
    return EvaluationResult(**get_arrays(s, "evaluation", row.id))


def save_extraction(s: Session, job_id: uuid.UUID, result: ExtractionResult, policy_id: uuid.UUID | None, evaluation_id: uuid.UUID | None) -> SynergySetRow:
    row = SynergySetRow(
        id=uuid.uuid4(),
        job_id=job_id,
        policy_id=policy_id,
        evaluation_id=evaluation_id,
        max_synergies=max(result.synergies) if result.synergies else 0,
        r2_curve=_jsonable(np.asarray(result.r2_curve)),
    )
    s.add(row)
    s.flush()
    put_arrays(s, "synergy_set", row.id, result.arrays())
    return row


def load_extraction(s: Session, row: SynergySetRow) -> ExtractionResult:
    return ExtractionResult.from_arrays(get_arrays(s, "synergy_set", row.id))


def save_generalization(s: Session, job_id: uuid.UUID, result: GeneralizationResult) -> Generalization:
    row = Generalization(
        id=uuid.uuid4(),
        job_id=job_id,
        n_synergies=[int(n) for n in result.n_synergies],
        generations=int(result.generations),
        summary=_jsonable(result.summary()),
        meta=_jsonable(result.meta()),
    )
    s.add(row)
    s.flush()
    put_arrays(s, "generalization", row.id, result.arrays())
    return row


def load_generalization(s: Session, row: Generalization) -> GeneralizationResult:
    return _rebuild(GeneralizationResult, get_arrays(s, "generalization", row.id), row.meta)


def save_sweep(s: Session, job_id: uuid.UUID, result: SweepResult) -> Sweep:
    try:
        best: list[int] | None = list(result.best_cell())
    except ValueError:  # every cell NaN
        best = None
    row = Sweep(id=uuid.uuid4(), job_id=job_id, lh_values=list(result.lh_values), ls_values=list(result.ls_values), best_cell=best, meta=_jsonable(result.meta()))
    s.add(row)
    s.flush()
    put_arrays(s, "sweep", row.id, result.arrays())
    return row


def load_sweep(s: Session, row: Sweep) -> SweepResult:
    return _rebuild(SweepResult, get_arrays(s, "sweep", row.id), row.meta)


def save_experiment(s: Session, job_id: uuid.UUID, rows: list[dict[str, Any]], meta: dict[str, Any]) -> Experiment:
    row = Experiment(id=uuid.uuid4(), job_id=job_id, rows=_jsonable(rows), meta=_jsonable(meta))
    s.add(row)
    s.flush()
    return row


def save_selection(s: Session, job_id: uuid.UUID, record: dict[str, Any]) -> Selection:
    """``record``: ``synergy_core.selection.SelectionResult.record()``."""
    row = Selection(id=uuid.uuid4(), job_id=job_id, chosen=_jsonable(record["chosen"]), record=_jsonable(record))
    s.add(row)
    s.flush()
    return row


def save_figure(s: Session, owner_type: str, owner_id: uuid.UUID, name: str, png: bytes) -> Figure:
    row = Figure(id=uuid.uuid4(), owner_type=owner_type, owner_id=owner_id, name=name, png=png)
    s.add(row)
    s.flush()
    return row


def figure_names(s: Session, owner_type: str, owner_id: uuid.UUID) -> list[str]:
    q = select(Figure.name).where(Figure.owner_type == owner_type, Figure.owner_id == owner_id).order_by(Figure.name)
    return list(s.scalars(q))


def get_figure(s: Session, owner_type: str, owner_id: uuid.UUID, name: str) -> Figure | None:
    q = select(Figure).where(Figure.owner_type == owner_type, Figure.owner_id == owner_id, Figure.name == name)
    return s.scalars(q).first()


def output_of_job(s: Session, table: type, job_id: uuid.UUID) -> Any:
    """The job's output in ``table``; of a train job, its result (not a snapshot along the run)."""
    q = select(table).where(table.job_id == job_id)
    if table is Policy:
        q = q.where(Policy.snapshot_steps == 0)
    return s.scalars(q).first()


def policy_snapshots(s: Session, job_id: uuid.UUID) -> list[Policy]:
    """A train job's policies along the run (``TrainParams.snapshot_every``), by steps."""
    return list(s.scalars(select(Policy).where(Policy.job_id == job_id, Policy.snapshot_steps > 0).order_by(Policy.snapshot_steps)))


def outputs_of_job(s: Session, table: type, job_id: uuid.UUID) -> list[Any]:
    """Every row of ``table`` a job stored, in the order it stored them."""
    return list(s.scalars(select(table).where(table.job_id == job_id).order_by(table.created_at, table.id)))


def resolve(s: Session, table: type, ref: str) -> Any:
    """A reference names an output by its own id or by the id of the job that made it."""
    try:
        rid = uuid.UUID(str(ref))
    except ValueError:
        return None
    row = s.get(table, rid)
    if row is None:
        job = s.get(Job, rid)
        if job is not None:
            row = output_of_job(s, table, rid)
    return row
