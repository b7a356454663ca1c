"""The results routes' bodies, mirrored, with every array as a numpy array (JSON ``null``,
e.g. a sweep cell with L' = 0, becomes NaN)."""

from __future__ import annotations

import uuid
from dataclasses import dataclass
from datetime import datetime
from typing import Annotated, Any

import numpy as np
from pydantic import ConfigDict, PlainSerializer, PlainValidator, WithJsonSchema

from .models import Model


def _as_array(value: Any) -> np.ndarray:
    return value if isinstance(value, np.ndarray) else np.asarray(value, dtype=float)


def _nan_to_none(a: np.ndarray) -> Any:
    return np.where(np.isfinite(a), a, None).tolist() if a.dtype.kind == "f" else a.tolist()  # type: ignore[call-overload]


Array = Annotated[np.ndarray, PlainValidator(_as_array), PlainSerializer(_nan_to_none), WithJsonSchema({"type": "array"})]


class _Arrays(Model):
    model_config = ConfigDict(arbitrary_types_allowed=True)


class Figure(Model):
    name: str
    url: str


class MeanStd(Model):
    """cm; None only in the paper's rows, where it reports no figure."""

    mean: float | None
    std: float | None


class ErrorSummary(Model):
    target_error_cm: MeanStd
    initial_error_cm: MeanStd


class Resource(_Arrays):
    id: uuid.UUID
    url: str
    job_id: uuid.UUID
    job_url: str
    created_at: datetime
    figures: list[Figure]


class Policy(Resource):
    download_url: str
    size_bytes: int
    config: dict[str, Any]
    arm: dict[str, Any]
    target_set: str
    steps: int
    snapshot_steps: int = 0  # N > 0: the run's weights after N steps, beside its result (0)
    wall_time_s: float
    learning_curve: list[dict[str, Any]]


class Evaluation(Resource):
    policy_id: uuid.UUID | None
    arm: dict[str, Any]
    task: dict[str, Any]
    summary: ErrorSummary
    targets: Array
    actions: Array
    hand: Array
    target_error_cm: Array
    home_error_cm: Array


class SynergyMatrices(_Arrays):
    n_synergies: int
    r2: float | None
    W: Array
    H: Array


class SynergySet(Resource):
    """``GET /synergies/{id}`` as JSON (``synergies`` holds the L asked for)."""

    policy_id: uuid.UUID | None
    evaluation_id: uuid.UUID | None
    max_synergies: int
    r2_curve: list[float | None]
    X_shape: list[int] | None
    synergies: dict[str, SynergyMatrices]


@dataclass(frozen=True)
class Synergies:
    """Every L of a synergy set: ``W[L]`` (2MT x L), ``H[L]`` (L x N) and ``r2`` (R^2 for
    L = 1..max), the matrices downloaded as .npy."""

    info: SynergySet
    W: dict[int, np.ndarray]
    H: dict[int, np.ndarray]
    r2: np.ndarray

    @property
    def id(self) -> uuid.UUID:
        return self.info.id


class Generalization(Resource):
    n_synergies: list[int]
    generations: int
    summary: ErrorSummary
    targets: Array
    h: Array
    torques: Array
    hand: Array
    target_error_cm: Array
    home_error_cm: Array
    fitness_history: Array
    error_history_cm: Array
    mean_snapshots: Array


class Cell(Model):
    L_h: int
    L_s: int


class SweepCell(Model):
    target_error_mean: float
    target_error_std: float
    home_error_mean: float
    home_error_std: float


class Sweep(Resource):
    """Error maps over (L_h, L_s): rows follow ``lh_values``, columns ``ls_values``; NaN where L' = 0."""

    lh_values: list[int]
    ls_values: list[int]
    best_cell: Cell | None
    target_error_mean: Array
    target_error_std: Array
    home_error_mean: Array
    home_error_std: Array
    cell_errors_cm: Array
    cell_home_errors_cm: Array

    def cell(self, L_h: int, L_s: int) -> SweepCell | None:
        """One cell's errors (cm); None where L' = L_h + L_s = 0, which has no synergy."""
        i, j = self.lh_values.index(L_h), self.ls_values.index(L_s)
        if not np.isfinite(self.target_error_mean[i, j]):
            return None
        maps = (self.target_error_mean, self.target_error_std, self.home_error_mean, self.home_error_std)
        return SweepCell(**{k: float(m[i, j]) for k, m in zip(SweepCell.model_fields, maps)})


class PaperRow(Model):
    """A row of table 3: the errors at the target and back home (cm)."""

    target_set: str
    method: str
    source: str
    L_h: int | None
    L_s: int | None
    target_error_cm: MeanStd
    initial_error_cm: MeanStd
    arm: str = "original"


class Table3Row(PaperRow):
    """A row of an experiment's table 3, with the cell it came from and its trajectories."""

    cell: str | None = None
    trajectories: str | None = None


class Paper(Model):
    """The paper's own figures (``GET /paper``): table 3 and the arm transfer of §3.3."""

    table3: list[PaperRow]
    combined_cells: dict[str, tuple[int, int]]

    def row(self, target_set: str, method: str, source: str, L_h: int | None, L_s: int | None, arm: str = "original") -> PaperRow | None:
        """The paper's row for one of ours, if it has one."""
        key = (target_set, method, source, L_h, L_s, arm)
        return next((r for r in self.table3 if (r.target_set, r.method, r.source, r.L_h, r.L_s, r.arm) == key), None)


class Experiment(Resource):
    rows: list[Table3Row]
    meta: dict[str, Any]

    def to_markdown(self) -> str:
        """Table 3 as a Markdown table: errors in cm, mean ± s.d."""
        head = "| target set | method | source | L_h | L_s | error at target (cm) | error at home (cm) |"
        lines = [head, "|---|---|---|---:|---:|---:|---:|"]
        for r in self.rows:
            source = r.source if r.arm == "original" else f"{r.arm} arm"
            cells = [r.target_set, r.method, source, _blank(r.L_h), _blank(r.L_s), _pm(r.target_error_cm), _pm(r.initial_error_cm)]
            lines.append("| " + " | ".join(cells) + " |")
        return "\n".join(lines) + "\n"


def _blank(v: int | None) -> str:
    return "" if v is None else str(v)


def _pm(v: MeanStd) -> str:
    return "–" if v.mean is None else f"{v.mean:.3f} ± {v.std:.3f}"


class ChosenPair(Model):
    horizontal: str
    sagittal: str


class SelectionCandidate(Model):
    """A candidate policy: its own-plane errors (cm) and whether it qualified."""

    name: str
    plane: str
    own_error_cm: float
    own_home_cm: float
    qualified: bool
    policy_id: uuid.UUID | None = None
    steps: int | None = None


class ScoredPair(Model):
    """A pair's validation score (cm): the mean over the validation sets of its mean target error."""

    horizontal: str
    sagittal: str
    score_cm: float
    per_set_cm: dict[str, float]
    per_set_std_cm: dict[str, float]
    round: str


class Selection(Resource):
    """A ``select`` job's result: the chosen pair and every score behind the choice."""

    chosen: ChosenPair
    candidates: list[SelectionCandidate]
    pairs: list[ScoredPair]
    bounds_cm: dict[str, float]
    rule: dict[str, Any]
    searches: int
    search_wall_s: float
