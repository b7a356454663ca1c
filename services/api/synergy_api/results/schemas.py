"""Response bodies of the results routes. Arrays are nested JSON lists of numbers, ``null``
where the value is not a number (e.g. the cells of a sweep with L' = 0); each field says
its shape (N targets, T steps, R repeats, G generations, S snapshots, L' synergies)."""

from __future__ import annotations

import uuid
from datetime import datetime
from typing import Any

from pydantic import BaseModel, Field

Number = float | None
Vector = list[Number]
Matrix = list[Vector]
Tensor3 = list[Matrix]
Tensor4 = list[Tensor3]


class FigureLink(BaseModel):
    name: str = Field(description="The figure's name; GET its url for the PNG.")
    url: str


class ResultOut(BaseModel):
    """What every result has: where it is, the job that made it, its figures."""

    id: uuid.UUID
    url: str
    job_id: uuid.UUID
    job_url: str
    created_at: datetime
    figures: list[FigureLink]


class PolicyOut(ResultOut):
    download_url: str = Field(description="The stable-baselines3 zip, made on demand from the stored weights.")
    size_bytes: int = Field(ge=0, description="The size of the zip a download makes.")
    config: dict[str, Any] = Field(description="The resolved training parameters.")
    arm: dict[str, Any]
    target_set: str
    steps: int = Field(ge=0)
    snapshot_steps: int = Field(ge=0, description="0: the training's result; N: its weights after N steps along the run (TrainParams.snapshot_every), a candidate for a selection.")
    wall_time_s: float
    learning_curve: list[dict[str, Any]] = Field(description="One entry per PPO update: steps, return, losses.")


class EvaluationOut(ResultOut):
    policy_id: uuid.UUID | None
    arm: dict[str, Any]
    task: dict[str, Any]
    summary: dict[str, Any] = Field(description="Mean and s.d. of the target and initial-posture errors (cm).")
    targets: Matrix = Field(description="(N, 3) target positions (m).")
    actions: Tensor3 = Field(description="(N, T, 7) joint torques.")
    hand: Tensor3 = Field(description="(N, T+1, 3) hand positions (m).")
    target_error_cm: Vector = Field(description="(N,)")
    home_error_cm: Vector = Field(description="(N,) at the initial posture after t_finish.")


class SynergiesOfL(BaseModel):
    n_synergies: int = Field(ge=1)
    r2: Number
    W: Matrix = Field(description="(1400, L) spatiotemporal synergies.")
    H: Matrix = Field(description="(L, N) activations.")


class SynergySetOut(ResultOut):
    policy_id: uuid.UUID | None
    evaluation_id: uuid.UUID | None
    max_synergies: int = Field(ge=1)
    r2_curve: list[Number] = Field(description="R^2 of X ~ W H for L = 1..max_synergies.")
    X_shape: list[int] | None = Field(description="Shape of X (1400, N); download it with ?format=npy&matrix=X.")
    synergies: dict[str, SynergiesOfL] = Field(description="By L (as a string): every L, or only ?n=.")


class GeneralizationOut(ResultOut):
    n_synergies: list[int] = Field(description="L of each repertory combined.")
    generations: int
    summary: dict[str, Any] = Field(description="Mean and s.d. of the target and initial-posture errors (cm).")
    targets: Matrix = Field(description="(N, 3)")
    h: Tensor3 = Field(description="(R, N, L') activations found.")
    torques: Tensor4 = Field(description="(R, N, T, 7) decoded torques.")
    hand: Tensor4 = Field(description="(R, N, T+1, 3)")
    target_error_cm: Matrix = Field(description="(R, N)")
    home_error_cm: Matrix = Field(description="(R, N)")
    fitness_history: Tensor3 = Field(description="(R, G, N) the best sample's return per generation.")
    error_history_cm: Tensor3 = Field(description="(R, G, N) its target error.")
    mean_snapshots: Tensor4 = Field(description="(R, N, S, L') h of the search's mean at a few generations.")


class Cell(BaseModel):
    L_h: int
    L_s: int


class SweepOut(ResultOut):
    lh_values: list[int]
    ls_values: list[int]
    best_cell: Cell | None = Field(description="Lowest mean target error; null when every cell is empty.")
    target_error_mean: Matrix = Field(description="(len lh_values, len ls_values), cm; null where L' = 0.")
    target_error_std: Matrix
    home_error_mean: Matrix
    home_error_std: Matrix
    cell_errors_cm: Tensor4 = Field(description="(len lh, len ls, R, N) target errors.")
    cell_home_errors_cm: Tensor4 = Field(description="(len lh, len ls, R, N) initial-posture errors.")


class ExperimentOut(ResultOut):
    rows: list[dict[str, Any]] = Field(description="Table 3, in the shape of the command line's summary.json.")
    meta: dict[str, Any] = Field(
        description="Ids of the policies, synergy sets and sweeps it used, and its budgets; with a selection (candidates, checkpoint_every), each arm's selection id (selections)."
    )


class ChosenPair(BaseModel):
    horizontal: str = Field(description="The chosen horizontal candidate (over HTTP: its policy id).")
    sagittal: str = Field(description="The chosen sagittal candidate (over HTTP: its policy id).")


class SelectionCandidate(BaseModel):
    name: str = Field(description="The candidate (over HTTP: its policy id).")
    plane: str
    own_error_cm: float = Field(description="Its policy's mean target error on its own plane.")
    own_home_cm: float = Field(description="Its policy's mean error back home on its own plane.")
    qualified: bool = Field(description="Within its plane's bound (bounds_cm): only qualified candidates are searched.")
    policy_id: uuid.UUID | None = None
    steps: int | None = Field(default=None, description="Environment steps its policy was trained for.")


class ScoredPair(BaseModel):
    horizontal: str
    sagittal: str
    score_cm: float = Field(description="The validation score: the mean over the validation sets of the mean target error at the cell.")
    per_set_cm: dict[str, float] = Field(description="Mean target error on each validation set (cm).")
    per_set_std_cm: dict[str, float] = Field(description="Its s.d. over repeats x targets (cm).")
    round: str = Field(description="horizontal, sagittal or top: the round that scored it first.")


class SelectionOut(ResultOut):
    chosen: ChosenPair
    candidates: list[SelectionCandidate]
    pairs: list[ScoredPair] = Field(description="Every pair scored, each once.")
    bounds_cm: dict[str, float] = Field(description="Each plane's qualification bound.")
    rule: dict[str, Any] = Field(description="The validation sets, cell, repeats, generations, bounds, top and tie tolerance in force.")
    searches: int = Field(ge=0, description="CMA-ES searches run.")
    search_wall_s: float = Field(description="Their wall time (s).")


class PaperMeanStd(BaseModel):
    mean: float | None = Field(description="cm; null where the paper reports none")
    std: float | None = Field(description="cm, over the targets")


class PaperRowOut(BaseModel):
    target_set: str
    method: str = Field(description="policy or synergies")
    source: str = Field(description="The policy, or the synergy sets combined")
    L_h: int | None
    L_s: int | None
    arm: str
    target_error_cm: PaperMeanStd
    initial_error_cm: PaperMeanStd = Field(description="Back home, after the return movement")


class PaperOut(BaseModel):
    table3: list[PaperRowOut] = Field(description="Table 3 and the arm transfer of §3.3, in the shape of an experiment's rows.")
    combined_cells: dict[str, list[int]] = Field(description="Each new plane's combined cell [L_h, L_s] in table 3.")
