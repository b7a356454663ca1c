"""Generalisation by combining synergy repertories (paper §2.4, eqs 2.15-2.18).

W' = [W_1 ... W_k] (2MT x L'). Per target, CMA-ES searches x in R^L' maximising the return
G of the open-loop torques decoded from h = |x|: pycma's default CMA-ES, run for many
searches at once as stacked arrays by ``cma_batch.BatchedCMA`` (pycma's numbers exactly;
pycma itself with ``engine="pycma"`` and for populations below 6). The searches of a call
(all targets, repeats and, for sweeps, all cells) are shared out over the cores; on each
core its searches advance one generation together, their candidates in one native rollout.
A search runs ``generations`` generations (``stop="paper"``) or ends once converged
(``stop="converged"``, pycma's tolfun/tolfunhist/tolx), from mean 0 or from a warm start
(``search_pool.WarmStart``, the best-scoring of several); ``search_pool`` schedules them.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from concurrent.futures import FIRST_EXCEPTION, ThreadPoolExecutor, wait
from dataclasses import dataclass
from typing import cast

import numpy as np
from threadpoolctl import threadpool_limits

from .bodies import Body, body_of
from .kinematics import HandKinematics
from .params import CMAParams, GeneralizeParams
from .progress import Reporter
from .results import GeneralizationResult
from .search_pool import Job, Ledger, Population, WarmStart, activations, make_strategy, population_size, search_seed
from .simulate import BatchSimulator, clip_controls, reach_errors_cm, simulate_controls
from .synergies import decode
from .task import ReachingTask

__all__ = ["Simulators", "SearchGroup", "WarmStart", "activations", "combine", "decode", "generalize", "make_strategy", "population_size", "replay_searches", "run_searches", "search_seed"]

SNAPSHOT_GENERATIONS = (1, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000)


@dataclass
class SearchGroup:
    """Searches sharing one W': R repeats x N targets, from 0 or from the best of ``starts``."""

    W: np.ndarray
    targets: np.ndarray
    repeats: int
    starts: tuple[WarmStart, ...] = ()

    @property
    def n_synergies(self) -> int:
        return int(self.W.shape[1])

    @property
    def n_searches(self) -> int:
        return self.repeats * len(self.targets)


@dataclass
class Simulators:
    """The simulators of the arm, and the task, that every search of a call is scored on.

    ``sim`` rolls a batch out on all cores; ``cores`` holds one single-thread simulator per
    core, on which the searches' populations run side by side (``_search_on_cores``).
    """

    sim: BatchSimulator
    kin: HandKinematics
    task: ReachingTask
    cores: list[BatchSimulator]

    @classmethod
    def build(cls, body: Body, task: ReachingTask, nthread: int | None = None) -> "Simulators":
        sim = BatchSimulator.of(body, nthread)
        cores = [BatchSimulator.of(body, 1) for _ in range(sim.nthread)]
        return cls(sim, body.kinematics, task, cores)

    @property
    def body(self) -> Body:
        return cast("Body", self.sim.body)

    def decode(self, W: np.ndarray, h: np.ndarray) -> np.ndarray:
        """The body's controls for activations h of W (``synergies.decode``), after checking
        that W's rows fit the body: 2MT for signed controls, MT for excitations."""
        body = self.body
        rows = (2 if body.split else 1) * self.task.t_finish * body.n_actions
        if W.shape[0] != rows:
            raise ValueError(
                f"the repertory has {W.shape[0]} rows; the body {body.name!r} ({body.n_actions} {body.control} controls x {self.task.t_finish} steps) needs {rows}: was it extracted on another body?"
            )
        return decode(W, h, self.task.t_finish, body.split)

    def close(self) -> None:
        for sim in (self.sim, *self.cores):
            sim.close()


def run_searches(
    groups: list[SearchGroup],
    sims: Simulators,
    params: CMAParams,
    reporter: Reporter | None = None,
    keep_history: bool = True,
    capacity: int | None = None,
    on_result: Callable[[int, GeneralizationResult], None] | None = None,
) -> list[GeneralizationResult]:
    """Run every search of every group until its rule ends it (``params.stop``).

    Searches sharing (dimension, popsize) advance as one stacked CMA-ES
    (``cma_batch.BatchedCMA``, pycma's numbers to the bit) unless ``params.engine`` is
    "pycma" or the population is below 6 (pycma then mirrors): those run pycma itself.
    Each search draws from its own stream (seed, repeat, target) and starts at 0 or at the
    best of its group's ``starts`` (``search_pool.WarmStart``), so a search gives the same numbers
    whatever runs beside it; the cores hold at most ``capacity`` searches each (default:
    an equal share of all) and take ready ones as theirs end (``_search_on_cores``).
    ``on_result(k, result)`` receives each group's result as soon as its searches ended.
    """
    reporter = reporter or Reporter()
    n_gen = params.generations
    snapshots = [s for s in SNAPSHOT_GENERATIONS if s <= n_gen] or [n_gen]
    jobs = [Job(g.W, g.targets, g.repeats, g.starts) for g in groups]
    n_searches = sum(g.n_searches for g in groups)
    n_cores = max(1, min(len(sims.cores), n_searches))
    capacity = capacity or math.ceil(n_searches / n_cores)
    ledger = Ledger(jobs, params, keep_history, snapshots, n_cores, capacity)
    results: dict[int, GeneralizationResult] = {}

    def finalize(k: int) -> None:
        results[k] = _group_result(groups[k], ledger, k, sims, keep_history)
        if on_result is not None:
            on_result(k, results[k])

    _search_on_cores(ledger, sims, reporter, finalize)
    for k in range(len(groups)):
        if k not in results:
            finalize(k)
    return [results[k] for k in range(len(groups))]


def _group_result(g: SearchGroup, ledger: Ledger, k: int, sims: Simulators, keep_history: bool) -> GeneralizationResult:
    sl = ledger.group_slice(k)
    h = np.array(ledger.answers[sl])
    n_gen = ledger.n_gen
    fitness = ledger.fitness[sl] if ledger.fitness is not None else np.zeros((g.n_searches, n_gen))
    errors = ledger.errors[sl] if ledger.errors is not None else np.zeros((g.n_searches, n_gen))
    means = np.array(ledger.means[sl]) if ledger.means is not None else None
    return _final_result(g, h, sims, fitness, errors, means, ledger.snapshots, keep_history, ledger.gens[sl])


def _search_on_cores(ledger: Ledger, sims: Simulators, reporter: Reporter, finalize: Callable[[int], None]) -> None:
    """Advance one population per core until every search has ended.

    Lane i's thread takes its share of the ready searches, then asks, rolls out on core i
    (a single-thread rollout, without the GIL), scores and tells, generation after
    generation, dropping searches as they end and taking ready ones in their place; this
    thread reports progress, finalizes the groups whose searches have all ended and passes
    on a cancel. Searches are independent, so which core runs one changes no number.
    Compared with one population split over MuJoCo's pool, no core waits for another's
    bookkeeping, for the slowest chunk of a call or for the pool's hand-off
    (docs/performance.md).
    """
    n_cores, n_gen = ledger.n_cores, ledger.n_gen
    steps = [0] * n_cores
    stop = threading.Event()

    def advance(i: int) -> None:
        population, core = Population(ledger), sims.cores[i]
        while not stop.is_set():
            taken = ledger.take(i, block=population.live == 0, stop=stop)
            if taken is None:
                return
            population.admit(taken, core, sims)
            if population.live:
                ended, answers = population.step(core, sims)
                ledger.finish(i, ended, answers)
                steps[i] += 1

    # Idle BLAS threads would spin on the cores the rollouts need.
    with threadpool_limits(1), ThreadPoolExecutor(n_cores, thread_name_prefix="core") as workers:
        running = [workers.submit(advance, i) for i in range(n_cores)]
        reported = 0
        try:
            while True:
                wait(running, timeout=0.05, return_when=FIRST_EXCEPTION)
                for future in running:
                    if future.done():
                        future.result()  # a core's error (e.g. PhysicsError) ends the search
                reporter.check()
                while ledger.completed:
                    finalize(ledger.completed.popleft())
                finished = all(f.done() for f in running)
                generation = max(steps) if finished else min(steps)
                if generation > reported and (finished or (generation - 1) % 5 == 0 or generation >= n_gen):
                    reported = generation
                    _report(reporter, ledger, generation)
                if finished:
                    break
        finally:
            stop.set()


def _report(reporter: Reporter, ledger: Ledger, generation: int) -> None:
    """The work done so far: generations run over the most a call can run."""
    done = ledger.n_ended
    error = float(np.nanmean(ledger.latest_error))
    best, mean = (float(np.nanmean(a)) for a in (ledger.latest_best_g, ledger.latest_mean_g))
    reporter(
        float(np.sum(ledger.gens)) / (ledger.n_searches * ledger.n_gen) if done < ledger.n_searches else 1.0,
        f"CMA-ES generation {min(generation, ledger.n_gen)}/{ledger.n_gen}, best-sample error {error:.2f} cm"
        + (f", {done}/{ledger.n_searches} searches ended" if ledger.params.stop == "converged" else ""),
        {"generation": min(generation, ledger.n_gen), "mean_best_error_cm": error, "best": best, "mean": mean, "searches_ended": done},
    )


def _per_repeat(a: np.ndarray, repeats: int) -> np.ndarray:
    """Rows ordered (repeat, target) -> (R, N, ...)."""
    return a.reshape(repeats, -1, *a.shape[1:])


def _final_result(
    g: SearchGroup,
    h: np.ndarray,
    sims: Simulators,
    fitness: np.ndarray,
    errors: np.ndarray,
    means: np.ndarray | None,
    snapshots: list[int],
    keep_history: bool,
    gens: np.ndarray,
) -> GeneralizationResult:
    """Decode the answers, simulate them once more and package them per repeat; ``gens``
    holds each search's generation count (NaN where not known)."""
    r, n = g.repeats, len(g.targets)
    torques = clip_controls(sims.sim, sims.decode(g.W, h))
    traj = simulate_controls(sims.sim, sims.kin, torques)
    target_err, home_err = reach_errors_cm(traj.hand, np.tile(g.targets, (r, 1)), sims.task)
    if keep_history:
        history = [np.swapaxes(_per_repeat(a, r), 1, 2) for a in (fitness, errors)]
        snaps = _per_repeat(cast("np.ndarray", means), r)  # kept with the history
    else:
        history = [np.zeros((r, 0, n))] * 2
        snaps, snapshots = np.zeros((r, n, 0, g.n_synergies)), []
    return GeneralizationResult(
        targets=g.targets,
        h=_per_repeat(h, r),
        torques=_per_repeat(torques, r),
        hand=_per_repeat(traj.hand, r),
        target_error_cm=_per_repeat(target_err, r),
        home_error_cm=_per_repeat(home_err, r),
        fitness_history=history[0],
        error_history_cm=history[1],
        mean_snapshots=snaps,
        snapshot_generations=snapshots,
        n_synergies=[g.n_synergies],
        generations=fitness.shape[1],
        search_generations=_per_repeat(np.asarray(gens, dtype=float), r),
    )


def replay_searches(group: SearchGroup, h: np.ndarray, sims: Simulators, params: CMAParams) -> GeneralizationResult:
    """Answers found before, h (R*N, L'), decoded and simulated again (no search history):
    how an interrupted sweep resumes, exactly, from the activations it saved. Under the
    paper rule every search ran ``params.generations``; under another the count is not
    saved with h, so it is NaN."""
    nothing = np.zeros((group.n_searches, params.generations))
    gens = np.full(group.n_searches, params.generations if params.stop == "paper" else np.nan)
    return _final_result(group, np.asarray(h, dtype=float), sims, nothing, nothing, None, [], False, gens)


def combine(repertories: list[np.ndarray]) -> np.ndarray:
    """W' = [W_1 ... W_k]."""
    return np.concatenate(repertories, axis=1)


def generalize(repertories: list[np.ndarray], params: GeneralizeParams, reporter: Reporter | None = None, sims: Simulators | None = None) -> GeneralizationResult:
    """Tune activations of the combined repertories for every target of ``params.task``."""
    body = body_of(params.arm)
    own = sims is None
    sims = sims or Simulators.build(body, ReachingTask.from_params(params.task, body))
    try:
        group = SearchGroup(W=combine(repertories), targets=sims.task.targets, repeats=params.cma.repeats)
        result = run_searches([group], sims, params.cma, reporter)[0]
    finally:
        if own:
            sims.close()
    result.n_synergies = [int(w.shape[1]) for w in repertories]
    return result
