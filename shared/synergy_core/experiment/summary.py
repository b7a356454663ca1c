"""Table 3 (the paper's table 3) as ``summary.json`` rows, and the trajectories behind each row.

Row: {"target_set", "method" ("policy" | "synergies"), "source", "L_h", "L_s",
"target_error_cm": {"mean", "std"}, "initial_error_cm": {"mean", "std"}} plus, as
extensions, "arm" (whose synergies), "cell" (why this row is reported) and "trajectories"
(the .npz file name). Errors are mean and s.d. over repeats x targets.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..results import EvaluationResult, GeneralizationResult, SweepResult, mean_std
from .plan import ALL_SETS, NEW_SETS, TRAINED_SETS, TRANSFER_ARMS, ExperimentPlan


@dataclass
class RowTrajectories:
    """What ``trajectories/<name>.npz`` holds: targets (N,3), torques (N,T,7), hand (N,T+1,3),
    the first repeat; the ``*_all_repeats`` arrays keep every repeat (R,N,...)."""

    name: str
    arrays: dict[str, np.ndarray]


def _source(lh: int, ls: int) -> str:
    return "+".join(s for s, n in zip(TRAINED_SETS, (lh, ls)) if n > 0)


def _synergy_row(target_set: str, lh: int, ls: int, r: GeneralizationResult, cell: str, arm: str = "original") -> tuple[dict[str, Any], RowTrajectories]:
    name = f"{target_set}__Lh{lh}_Ls{ls}" + ("" if arm == "original" else f"__{arm}_arm")
    row = {
        "target_set": target_set,
        "method": "synergies",
        "source": _source(lh, ls),
        "L_h": lh,
        "L_s": ls,
        "target_error_cm": mean_std(r.target_error_cm),
        "initial_error_cm": mean_std(r.home_error_cm),
        "arm": arm,
        "cell": cell,
        "trajectories": f"{name}.npz",
    }
    arrays = {
        "targets": r.targets,
        "torques": r.torques[0],
        "hand": r.hand[0],
        "torques_all_repeats": r.torques,
        "hand_all_repeats": r.hand,
        "target_error_cm": r.target_error_cm,
        "home_error_cm": r.home_error_cm,
    }
    return row, RowTrajectories(name, arrays)


def policy_rows(evaluations: dict[tuple[str, str], EvaluationResult]) -> tuple[list[dict[str, Any]], list[RowTrajectories]]:
    """Each original-arm policy on each target set it was evaluated on."""
    rows, trajs = [], []
    for target_set in ALL_SETS:
        for source in TRAINED_SETS:
            ev = evaluations.get((source, target_set))
            if ev is None:
                continue
            name = f"{target_set}__policy_{source}"
            rows.append(
                {
                    "target_set": target_set,
                    "method": "policy",
                    "source": source,
                    "L_h": None,
                    "L_s": None,
                    **ev.summary(),
                    "arm": "original",
                    "cell": None,
                    "trajectories": f"{name}.npz",
                }
            )
            trajs.append(RowTrajectories(name, {"targets": ev.targets, "torques": ev.actions, "hand": ev.hand, "target_error_cm": ev.target_error_cm, "home_error_cm": ev.home_error_cm}))
    return rows, trajs


def _best(sweep: SweepResult, keep: Callable[[int, int], bool]) -> tuple[int, int] | None:
    i: int | np.intp  # the loops' ints, then unravel_index's
    j: int | np.intp
    m = np.array(sweep.target_error_mean, dtype=float)
    for i, lh in enumerate(sweep.lh_values):
        for j, ls in enumerate(sweep.ls_values):
            if not keep(lh, ls):
                m[i, j] = np.nan
    if np.all(np.isnan(m)):
        return None
    i, j = np.unravel_index(np.nanargmin(m), m.shape)
    return sweep.lh_values[i], sweep.ls_values[j]


def reported_cells(plan: ExperimentPlan, target_set: str, sweep: SweepResult) -> list[tuple[tuple[int, int], str]]:
    """The paper's cells, then the map's best combined and best single-repertory cells."""
    picks = [(c, "paper") for c in plan.reported_cells(target_set)]
    for label, keep in (
        ("best combined", lambda lh, ls: lh > 0 and ls > 0),
        ("best horizontal only", lambda lh, ls: ls == 0),
        ("best sagittal only", lambda lh, ls: lh == 0),
    ):
        c = _best(sweep, keep)
        if c is not None and c not in [p for p, _ in picks]:
            picks.append((c, label))
    return [(c, label) for c, label in picks if c != (0, 0)]


def synergy_rows(plan: ExperimentPlan, sweeps: dict[str, tuple[SweepResult, dict[tuple[int, int], GeneralizationResult]]]) -> tuple[list[dict[str, Any]], list[RowTrajectories]]:
    rows, trajs = [], []
    for target_set in NEW_SETS:
        if target_set not in sweeps:
            continue
        sweep, cells = sweeps[target_set]
        for (lh, ls), label in reported_cells(plan, target_set, sweep):
            if (lh, ls) in cells:
                row, traj = _synergy_row(target_set, lh, ls, cells[(lh, ls)], label)
                rows.append(row)
                trajs.append(traj)
    return rows, trajs


def transfer_rows(plan: ExperimentPlan, transfers: dict[str, GeneralizationResult]) -> tuple[list[dict[str, Any]], list[RowTrajectories]]:
    rows, trajs = [], []
    for arm in TRANSFER_ARMS:
        if arm in transfers:
            lh, ls = transfers[arm].n_synergies
            row, traj = _synergy_row("frontal", lh, ls, transfers[arm], "arm transfer", arm=arm)
            rows.append(row)
            trajs.append(traj)
    return rows, trajs


def summary_rows(
    plan: ExperimentPlan,
    evaluations: dict[tuple[str, str], EvaluationResult],
    sweeps: dict[str, tuple[SweepResult, dict[tuple[int, int], GeneralizationResult]]],
    transfers: dict[str, GeneralizationResult],
) -> tuple[list[dict[str, Any]], list[RowTrajectories]]:
    """Table 3 and the arm-transfer rows, in the paper's order, with their trajectories."""
    rows, trajs = [], []
    for part in (policy_rows(evaluations), synergy_rows(plan, sweeps), transfer_rows(plan, transfers)):
        rows += part[0]
        trajs += part[1]
    order = {s: i for i, s in enumerate(ALL_SETS)}
    paired = sorted(zip(rows, trajs), key=lambda p: (order[p[0]["target_set"]], p[0]["method"] == "policy"))
    return [p[0] for p in paired], [p[1] for p in paired]
