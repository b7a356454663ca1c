"""The experiment's figures (the paper's figures), written as PNG files."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from .. import figures
from ..bodies import body_of
from ..generalize import Simulators, combine
from ..params import TaskParams
from ..results import EvaluationResult, ExtractionResult, GeneralizationResult, SweepResult
from ..simulate import simulate_controls
from ..task import ReachingTask
from .files import file_stem
from .plan import ALL_SETS, NEW_SETS, PAPER_CELLS, TRAINED_SETS, ExperimentPlan
from .summary import reported_cells

if TYPE_CHECKING:
    import numpy as np

# The paper's synergy counts per policy for the waveform and activity figures.
SHOWN_SYNERGIES = {"horizontal": 5, "sagittal": 4}


def _best_synergy_paths(plan: ExperimentPlan, sweeps: dict[str, tuple[SweepResult, dict[tuple[int, int], GeneralizationResult]]]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Hand paths of the first reported cell on each new set (the paper's cell, clipped);
    a partial map (``saved_cells_only``) that lacks that cell has no path to draw."""
    out = {}
    for target_set in NEW_SETS:
        if target_set in sweeps:
            sweep, cells = sweeps[target_set]
            (lh, ls), _ = reported_cells(plan, target_set, sweep)[0]
            if (lh, ls) in cells:
                r = cells[(lh, ls)]
                out[f"{target_set} (synergies L_h={lh}, L_s={ls})"] = (r.hand[0], r.targets)
    return out


def make_figures(
    plan: ExperimentPlan,
    sidecars: dict[str, dict[str, Any]],
    evaluations: dict[tuple[str, str], EvaluationResult],
    directions32: dict[str, EvaluationResult],
    extractions: dict[str, ExtractionResult],
    sweeps: dict[str, tuple[SweepResult, dict[tuple[int, int], GeneralizationResult]]],
    searched: GeneralizationResult,
    rows: list[dict[str, Any]],
) -> dict[str, bytes]:
    """Every figure of the experiment, by file stem: {name: PNG bytes}."""
    body = body_of(plan.arm())
    home = body.home_point
    pngs: dict[str, bytes] = {}
    curves = {k: s.get("learning_curve", []) for k, s in sidecars.items() if s.get("learning_curve")}
    if curves:
        pngs["learning_curves"] = figures.learning_curve_png(curves)
    pngs["r2_curves"] = figures.r2_curve_png({k: ex.r2_curve for k, ex in extractions.items()})
    for source in TRAINED_SETS:
        ex = extractions[source]
        n = min(SHOWN_SYNERGIES[source], max(ex.synergies))
        pngs[f"synergies_{source}_L{n}"] = figures.synergy_waveforms_png(ex.synergies[n].W, f"{source} policy: {n} synergies", joint_names=body.labels, split=body.split)
        pngs[f"activity_{source}_L{n}"] = figures.activity_vs_direction_png(ex.synergies[n].H, f"{source} policy: synergy activity")
        pngs[f"trajectories_32_{source}"] = figures.hand_trajectories_png(directions32[source].hand, directions32[source].targets, home, f"{source} policy, 32 directions")
        pngs[f"trajectories_policy_{source}"] = figures.hand_trajectories_sets_png(
            {s: (evaluations[(source, s)].hand, evaluations[(source, s)].targets) for s in ALL_SETS},
            home,
            f"The {source} policy on every target plane",
        )
    planes = {f"{s} ({s} policy)": (evaluations[(s, s)].hand, evaluations[(s, s)].targets) for s in TRAINED_SETS}
    planes |= _best_synergy_paths(plan, sweeps)
    pngs["trajectories_all_planes"] = figures.hand_trajectories_sets_png(planes, home)
    maps: dict[str, SweepResult] = {s: sweeps[s][0] for s in ALL_SETS if s in sweeps}
    pngs["error_maps"] = figures.error_maps_png(maps, paper_cells={s: PAPER_CELLS[s][0] for s in NEW_SETS})
    for s, m in maps.items():
        pngs[f"error_map_{s}"] = figures.error_map_png(m, f"{s} targets: mean error (cm)", PAPER_CELLS.get(s, [None])[0])
    pngs["cma_progress"] = _cma_progress(plan, extractions, searched)
    pngs["table3"] = figures.table_png(rows)
    return {file_stem(name): data for name, data in pngs.items()}


def write_figures(directory: Path, pngs: dict[str, bytes]) -> list[Path]:
    directory.mkdir(parents=True, exist_ok=True)
    paths = [directory / f"{name}.png" for name in pngs]
    for path, data in zip(paths, pngs.values()):
        path.write_bytes(data)
    return paths


def _cma_progress(plan: ExperimentPlan, extractions: dict[str, ExtractionResult], searched: GeneralizationResult) -> bytes:
    gp = plan.progress_params()
    W = combine([extractions[r.source].repertory(r.n_synergies) for r in gp.repertories])
    body = body_of(plan.arm())
    sims = Simulators.build(body, ReachingTask.from_params(TaskParams(target_set="frontal"), body))
    try:
        return figures.cma_progress_png(searched, W, lambda torques: simulate_controls(sims.sim, sims.kin, torques).hand, (0, 2), home=body.home_point, split=body.split)
    finally:
        sims.close()
