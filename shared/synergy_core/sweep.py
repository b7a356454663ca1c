"""Error maps over (L_h, L_s) grids (paper figures 4b, 4e, 5a, 6a).

Each cell combines the first L_h synergies of one extraction with the first L_s of the
other and runs CMA-ES for every target and repeat. Cells run together, a chunk at a time,
so each generation's candidates of many cells share one batched rollout. Seeds depend only
on (seed, repeat, target), so a cell gives the same numbers alone (``sweep_cell``, as the
service fans cells out) as inside a whole sweep.
"""

from __future__ import annotations

import warnings
from typing import Callable

import numpy as np

from .arm import ArmSpec
from .generalize import Arena, SearchGroup, combine, replay_searches, run_searches
from .params import SweepParams
from .progress import Reporter
from .results import ExtractionResult, GeneralizationResult, SweepResult
from .task import ReachingTask

# Searches per chunk of cells: big enough to fill the rollout threads, small enough that
# progress and cancel checks come every few seconds and memory stays in tens of MB.
SEARCHES_PER_CHUNK = 256


def cells(params: SweepParams) -> list[tuple[int, int]]:
    """The grid's (L_h, L_s) pairs with at least one synergy (L' = 0 has nothing to tune)."""
    return [(lh, ls) for lh in params.lh_values for ls in params.ls_values if lh + ls > 0]


def cell_group(sources: list[ExtractionResult], lh: int, ls: int, targets: np.ndarray, repeats: int) -> SearchGroup:
    W = combine([sources[0].repertory(lh), sources[1].repertory(ls)])
    return SearchGroup(W=W, targets=targets, repeats=repeats)


def _arena(params: SweepParams) -> Arena:
    arm = ArmSpec.from_params(params.arm)
    return Arena.build(arm, ReachingTask.from_params(params.task, arm))


def sweep_cell(
    sources: list[ExtractionResult], lh: int, ls: int, params: SweepParams, reporter: Reporter | None = None
) -> GeneralizationResult:
    """One cell of the map on its own."""
    arena = _arena(params)
    try:
        group = cell_group(sources, lh, ls, arena.task.targets, params.cma.repeats)
        result = run_searches([group], arena, params.cma, reporter, keep_history=False)[0]
    finally:
        arena.close()
    result.n_synergies = [lh, ls]
    return result


def assemble(params: SweepParams, results: dict[tuple[int, int], GeneralizationResult]) -> SweepResult:
    """Error maps from per-cell results (cells missing from ``results`` stay NaN)."""
    shape = (len(params.lh_values), len(params.ls_values))
    n_targets = next(iter(results.values())).targets.shape[0] if results else 0
    cell_errors = np.full((*shape, params.cma.repeats, n_targets), np.nan)
    home_errors = np.full_like(cell_errors, np.nan)
    for (lh, ls), r in results.items():
        i, j = params.lh_values.index(lh), params.ls_values.index(ls)
        cell_errors[i, j], home_errors[i, j] = r.target_error_cm, r.home_error_cm
    flat = lambda a: a.reshape(*shape, -1)  # noqa: E731
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the all-NaN cell L' = 0
        return SweepResult(
            lh_values=list(params.lh_values),
            ls_values=list(params.ls_values),
            target_error_mean=np.nanmean(flat(cell_errors), -1),
            target_error_std=np.nanstd(flat(cell_errors), -1),
            home_error_mean=np.nanmean(flat(home_errors), -1),
            home_error_std=np.nanstd(flat(home_errors), -1),
            cell_errors_cm=cell_errors,
            cell_home_errors_cm=home_errors,
        )


Cell = tuple[int, int]


def sweep(
    sources: list[ExtractionResult],
    params: SweepParams,
    reporter: Reporter | None = None,
    done: dict[Cell, np.ndarray] | None = None,
    on_chunk: Callable[[dict[Cell, GeneralizationResult]], None] | None = None,
    search: bool = True,
) -> tuple[SweepResult, dict[Cell, GeneralizationResult]]:
    """The whole map, and each cell's result (torques and trajectories, no search history).

    ``done`` holds the activations h (R, N, L') of cells searched before with these same
    params and sources: they are replayed, not searched again. ``on_chunk`` receives every
    result so far after each chunk, so a caller can save them and resume after a crash.
    ``search=False`` replays ``done`` only and leaves the other cells NaN.
    """
    reporter = reporter or Reporter()
    arena = _arena(params)
    n_targets = len(arena.task.targets)
    per_chunk = max(1, SEARCHES_PER_CHUNK // (n_targets * params.cma.repeats))
    results: dict[Cell, GeneralizationResult] = {}
    for (lh, ls), h in (done or {}).items():
        group = cell_group(sources, lh, ls, arena.task.targets, params.cma.repeats)
        results[(lh, ls)] = replay_searches(group, np.reshape(h, (-1, lh + ls)), arena, params.cma.generations)
        results[(lh, ls)].n_synergies = [lh, ls]
    grid = [c for c in cells(params) if c not in results] if search else []
    try:
        for start in range(0, len(grid), per_chunk):
            chunk = grid[start : start + per_chunk]
            groups = [cell_group(sources, lh, ls, arena.task.targets, params.cma.repeats) for lh, ls in chunk]
            part = reporter.sub(start / len(grid), (start + len(chunk)) / len(grid))
            for (lh, ls), r in zip(chunk, run_searches(groups, arena, params.cma, part, keep_history=False)):
                r.n_synergies = [lh, ls]
                results[(lh, ls)] = r
            if on_chunk is not None:
                on_chunk(results)
            reporter((start + len(chunk)) / len(grid), f"sweep: {len(results)}/{len(results) + len(grid) - start - len(chunk)} cells done")
    finally:
        arena.close()
    return assemble(params, results), results
