"""Synthetic outputs put straight into the store, so read-back and orchestration tests
need no training: non-negative random synergies of the real shape (1400 x L)."""

from __future__ import annotations

import uuid

import numpy as np
from sqlalchemy.orm import Session

from synergy_core.results import EvaluationResult, ExtractionResult, GeneralizationResult, SynergySet, TrainResult
from synergy_core.training.shipped import SHIPPED_POLICY_DIR, load_shipped_policy
from synergy_store import jobs, outputs
from synergy_store.models import Policy

ROWS = 1400  # 2 x 7 joints x 100 steps


def extraction(seed: int, n_trials: int = 8, max_l: int = 3) -> ExtractionResult:
    rng = np.random.default_rng(seed)
    X = rng.random((ROWS, n_trials)) * 0.01
    sets = {n: SynergySet(W=rng.random((ROWS, n)) * 0.01, H=rng.random((n, n_trials)), r2=0.5 + 0.1 * n) for n in range(1, max_l + 1)}
    return ExtractionResult(X=X, r2_curve=np.array([0.5 + 0.1 * n for n in range(1, max_l + 1)]), synergies=sets)


def evaluation(seed: int) -> EvaluationResult:
    rng = np.random.default_rng(seed)
    return EvaluationResult(
        targets=rng.random((8, 3)), actions=rng.uniform(-1, 1, (8, 100, 7)), hand=rng.random((8, 101, 3)),
        target_error_cm=rng.random(8), home_error_cm=rng.random(8),
    )


def finished_job(s: Session, kind: str, params: dict | None = None) -> uuid.UUID:
    job = jobs.create_job(s, kind, params or {})
    job.status = "succeeded"
    s.flush()
    return job.id


def add_synergy_set(s: Session, seed: int = 0, max_l: int = 3) -> uuid.UUID:
    jid = finished_job(s, "extract", {"policy": "synthetic"})
    return outputs.save_extraction(s, jid, extraction(seed, max_l=max_l), None, None).id


def add_policy(s: Session, junk: bool = False) -> uuid.UUID:
    """A policy row holding a real network (the shipped horizontal one's weights and
    config), or with ``junk`` weights that are no state_dict and a config that builds nothing."""
    jid = finished_job(s, "train")
    if junk:
        row = Policy(id=uuid.uuid4(), job_id=jid, weights=b"not a state_dict", download_bytes=0, config={"params": {}}, arm={"name": "original"},
                     target_set="horizontal", learning_curve=[], steps=0, wall_time_s=0.0)
        s.add(row)
        s.flush()
        return row.id
    shipped = load_shipped_policy(SHIPPED_POLICY_DIR / "original_horizontal.pt")
    tr = TrainResult(policy_zip=shipped.policy_zip, config=shipped.config, learning_curve=[{"steps": 1.0}], steps=1000, wall_time_s=1.0)
    return outputs.save_policy(s, jid, tr, {"name": "original"}, "horizontal").id


def generalization_result(n_synergies: list[int], seed: int = 0) -> GeneralizationResult:
    """A stand-in cell result of the stored shapes (1 repeat, 8 targets, 100 steps)."""
    rng = np.random.default_rng(seed)
    lp = sum(n_synergies)
    return GeneralizationResult(
        targets=rng.random((8, 3)), h=rng.random((1, 8, lp)), torques=rng.uniform(-1, 1, (1, 8, 100, 7)), hand=rng.random((1, 8, 101, 3)),
        target_error_cm=rng.random((1, 8)), home_error_cm=rng.random((1, 8)), fitness_history=rng.random((1, 2, 8)), error_history_cm=rng.random((1, 2, 8)),
        mean_snapshots=rng.random((1, 8, 1, lp)), snapshot_generations=[1], n_synergies=list(n_synergies), generations=2,
    )
