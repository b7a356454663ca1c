"""Error maps over (L_h, L_s) grids (paper figures 4b, 4e, 5a, 6a).

Each cell combines the first L_h synergies of one extraction with the first L_s of the
other and runs CMA-ES for every target and repeat. The searches of all cells share the
cores, each generation's candidates of many cells in one batched rollout, each core taking
new searches as its own end. Seeds depend only on (seed, repeat, target), so with searches
from 0 a cell gives the same numbers alone (``sweep_cell``) or in any chunk of the grid
(``chunks``, as the service hands cells out) as inside a whole sweep. With
``init="neighbour"`` a cell's searches start from the answers of its neighbours
(``neighbours``: one synergy fewer of either kind), each search from the one that scores
best in the cell's own repertory: cells then run in order of L' and a cell alone needs its
neighbours' answers.
"""

from __future__ import annotations

import warnings
from typing import Any, Callable, cast

import numpy as np

from . import constants
from .bodies import body_of
from .generalize import Simulators, SearchGroup, WarmStart, combine, replay_searches, run_searches
from .params import SweepParams
from .progress import Reporter
from .results import ExtractionResult, GeneralizationResult, SweepResult
from .task import ReachingTask

# Searches running at once, all cores together (constants.SEARCHES_PER_CHUNK); a module
# attribute, so a test can run another schedule.
SEARCHES_PER_CHUNK = constants.SEARCHES_PER_CHUNK


Cell = tuple[int, int]


def cells(params: SweepParams) -> list[Cell]:
    """The grid's (L_h, L_s) pairs with at least one synergy (L' = 0 has nothing to tune);
    with neighbour starts in order of L' (then L_h), so every neighbour comes first."""
    grid = [(lh, ls) for lh in params.lh_values for ls in params.ls_values if lh + ls > 0]
    return sorted(grid, key=lambda c: (c[0] + c[1], c[0])) if params.cma.init == "neighbour" else grid


def chunks(params: SweepParams, n: int) -> list[list[Cell]]:
    """The grid's cells dealt into at most ``n`` chunks of about equal cost, each to be
    searched by one ``sweep(..., only=chunk)``: largest L' first, round robin, so every chunk
    gets as many of the dear cells. A search from 0 does not depend on the cells beside it,
    so the chunks give the map the whole sweep gives; with ``init="neighbour"`` every cell
    depends on its neighbours, and the map is one chunk."""
    grid = cells(params)
    if params.cma.init == "neighbour" or n <= 1:
        return [grid] if grid else []
    by_cost = sorted(grid, key=lambda c: (-(c[0] + c[1]), c))
    dealt = [by_cost[k::n] for k in range(min(n, len(grid)))]
    return [sorted(chunk, key=grid.index) for chunk in dealt]


def neighbours(lh: int, ls: int, params: SweepParams) -> list[Cell]:
    """The cells a warm-started (lh, ls) starts from: the next smaller L_h of the grid with
    this L_s and the next smaller L_s with this L_h (each with at least one synergy); none
    for the cells that start from 0."""
    smaller_h = [v for v in params.lh_values if v < lh and v + ls > 0]
    smaller_s = [v for v in params.ls_values if v < ls and lh + v > 0]
    return ([(max(smaller_h), ls)] if smaller_h else []) + ([(lh, max(smaller_s))] if smaller_s else [])


def warm_start(lh: int, ls: int, parent: Cell, h: np.ndarray | None = None, group: int | None = None) -> WarmStart:
    """Zeros for the synergies (lh, ls) has beyond ``parent``: after the L_h block when the
    parent has fewer L_h, at the end when it has fewer L_s."""
    plh, pls = parent
    if plh < lh:
        return WarmStart(insert_at=plh, n_new=lh - plh, h=h, group=group)
    return WarmStart(insert_at=lh + pls, n_new=ls - pls, h=h, group=group)


def cell_group(sources: list[ExtractionResult], lh: int, ls: int, targets: np.ndarray, repeats: int, starts: tuple[WarmStart, ...] = ()) -> SearchGroup:
    W = combine([sources[0].repertory(lh), sources[1].repertory(ls)])
    return SearchGroup(W=W, targets=targets, repeats=repeats, starts=starts)


def _simulators(params: SweepParams) -> Simulators:
    body = body_of(params.arm)
    return Simulators.build(body, ReachingTask.from_params(params.task, body))


def sweep_cell(
    sources: list[ExtractionResult],
    lh: int,
    ls: int,
    params: SweepParams,
    reporter: Reporter | None = None,
    neighbour_h: dict[Cell, np.ndarray] | None = None,
) -> GeneralizationResult:
    """One cell of the map on its own; with ``init="neighbour"`` it needs the answers h
    (R, N, L') of each of its ``neighbours``, unless it has none."""
    parents = neighbours(lh, ls, params) if params.cma.init == "neighbour" else []
    missing = [c for c in parents if c not in (neighbour_h or {})]
    if missing:
        raise ValueError(f"cma.init='neighbour': cell ({lh}, {ls}) starts from the answers of cells {parents}; sweep the map as a whole or pass the h of {missing}")
    # every parent is in neighbour_h here (missing is empty), so it is not None
    starts = tuple(warm_start(lh, ls, c, h=np.reshape(cast("dict[Cell, np.ndarray]", neighbour_h)[c], (-1, sum(c)))) for c in parents)
    sims = _simulators(params)
    try:
        group = cell_group(sources, lh, ls, sims.task.targets, params.cma.repeats, starts)
        result = run_searches([group], sims, params.cma, reporter, keep_history=False)[0]
    finally:
        sims.close()
    result.n_synergies = [lh, ls]
    return result


def cell_point(lh: int, ls: int, result: GeneralizationResult) -> dict[str, Any]:
    """One finished cell as a point of the sweep's series: its errors over every repeat and
    target, as ``assemble`` puts them in the map."""
    t, h = np.asarray(result.target_error_cm, float), np.asarray(result.home_error_cm, float)
    return {
        "L_h": lh,
        "L_s": ls,
        "target_error_cm": {"mean": float(t.mean()), "std": float(t.std())},
        "home_error_cm": {"mean": float(h.mean()), "std": float(h.std())},
    }


def assemble(params: SweepParams, results: dict[tuple[int, int], GeneralizationResult]) -> SweepResult:
    """Error maps from per-cell results (cells missing from ``results`` stay NaN)."""
    shape = (len(params.lh_values), len(params.ls_values))
    n_targets = next(iter(results.values())).targets.shape[0] if results else 0
    cell_errors = np.full((*shape, params.cma.repeats, n_targets), np.nan)
    home_errors = np.full_like(cell_errors, np.nan)
    generations = np.full_like(cell_errors, np.nan)
    for (lh, ls), r in results.items():
        i, j = params.lh_values.index(lh), params.ls_values.index(ls)
        cell_errors[i, j], home_errors[i, j] = r.target_error_cm, r.home_error_cm
        if r.search_generations.size:
            generations[i, j] = r.search_generations
    flat: Callable[[np.ndarray], np.ndarray] = lambda a: a.reshape(*shape, -1)  # noqa: E731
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
            cell_generations=generations,
        )


def sweep(
    sources: list[ExtractionResult],
    params: SweepParams,
    reporter: Reporter | None = None,
    done: dict[Cell, np.ndarray] | None = None,
    on_chunk: Callable[[dict[Cell, GeneralizationResult]], object] | None = None,
    search: bool = True,
    only: list[Cell] | None = None,
    on_cell: Callable[[Cell, GeneralizationResult], object] | None = None,
) -> tuple[SweepResult, dict[Cell, GeneralizationResult]]:
    """The whole map, and each cell's result (torques and trajectories, no search history).

    ``done`` holds the activations h (R, N, L') of cells searched before with these same
    params and sources: they are replayed, not searched again. ``on_chunk`` receives every
    result so far each time another ``SEARCHES_PER_CHUNK`` searches' worth of cells has
    ended, and at the end, so a caller can save them and resume after a crash.
    ``search=False`` replays ``done`` only and leaves the other cells NaN. ``only`` searches
    just those cells of the grid (one chunk of a map, batched as the whole map is; with
    ``init="neighbour"`` every neighbour must be among them or in ``done``); ``on_cell``
    receives each searched cell's result as it ends.
    """
    reporter = reporter or Reporter()
    in_grid = set(cells(params))
    unknown = [c for c in (only or []) if c not in in_grid]
    if unknown:
        raise ValueError(f"cells {unknown} are not in the grid of lh_values {params.lh_values} and ls_values {params.ls_values} (with L' > 0)")
    sims = _simulators(params)
    targets, repeats = sims.task.targets, params.cma.repeats
    per_chunk = max(1, SEARCHES_PER_CHUNK // (len(targets) * repeats))
    results: dict[Cell, GeneralizationResult] = {}
    for (lh, ls), h in (done or {}).items():
        results[(lh, ls)] = replay_searches(cell_group(sources, lh, ls, targets, repeats), np.reshape(h, (-1, lh + ls)), sims, params.cma)
        results[(lh, ls)].n_synergies = [lh, ls]
    wanted = set(only) if only is not None else None
    grid = [c for c in cells(params) if c not in results and (wanted is None or c in wanted)] if search else []
    index = {c: k for k, c in enumerate(grid)}
    if params.cma.init == "neighbour":
        orphans = sorted({p for c in grid for p in neighbours(*c, params) if p not in results and p not in index})
        if orphans:
            sims.close()
            raise ValueError(f"cma.init='neighbour': the cells searched start from the answers of cells {orphans}, which are neither searched with them nor done")
    groups = []
    for lh, ls in grid:
        parents = neighbours(lh, ls, params) if params.cma.init == "neighbour" else []
        starts = tuple(warm_start(lh, ls, c, h=np.reshape(results[c].h, (-1, sum(c)))) if c in results else warm_start(lh, ls, c, group=index[c]) for c in parents)
        groups.append(cell_group(sources, lh, ls, targets, repeats, starts))
    unsaved: list[Cell] = []

    def cell_done(k: int, r: GeneralizationResult) -> None:
        r.n_synergies = list(grid[k])
        results[grid[k]] = r
        if on_cell is not None:
            on_cell(grid[k], r)
        unsaved.append(grid[k])
        if on_chunk is not None and (len(unsaved) >= per_chunk or all(c in results for c in grid)):
            on_chunk(results)
            unsaved.clear()

    try:
        if groups:
            capacity = max(1, SEARCHES_PER_CHUNK // max(1, len(sims.cores)))
            run_searches(groups, sims, params.cma, reporter, keep_history=False, capacity=capacity, on_result=cell_done)
    finally:
        sims.close()
    return assemble(params, results), results
