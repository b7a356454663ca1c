"""Generalisation by combining synergy repertories (paper §2.4, eqs 2.15-2.18).

W' = [W_1 ... W_k] (2MT x L'). Per target, CMA-ES searches x in R^L' maximising the return
G of the open-loop torques decoded from h = |x|: pycma's default CMA-ES, run for many
searches at once as stacked arrays by ``cma_batch.BatchedCMA`` (pycma's numbers exactly;
pycma itself with ``engine="pycma"`` and for populations below 6). The searches of a call
(all targets, repeats and, for sweeps, all cells) are shared out over the cores; on each
core its searches advance one generation together, their candidates in one native rollout.
"""

from __future__ import annotations

import threading
from concurrent.futures import FIRST_EXCEPTION, ThreadPoolExecutor, wait
from dataclasses import dataclass

import cma
import numpy as np
from threadpoolctl import threadpool_limits

from . import choices, cma_batch
from .arm import ArmSpec, build_model
from .kinematics import HandKinematics
from .params import CMAParams, GeneralizeParams
from .progress import Reporter
from .results import GeneralizationResult
from .simulate import BatchSimulator, reach_errors_cm, score_open_loop, simulate_controls
from .synergies import decode
from .task import ReachingTask

SNAPSHOT_GENERATIONS = (1, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000)


@dataclass
class SearchGroup:
    """Searches sharing one W': R repeats x N targets."""

    W: np.ndarray
    targets: np.ndarray
    repeats: int

    @property
    def n_synergies(self) -> int:
        return int(self.W.shape[1])

    @property
    def n_searches(self) -> int:
        return self.repeats * len(self.targets)


@dataclass
class Arena:
    """The simulated arm and the task every search of a call is scored on.

    ``sim`` rolls a batch out on all cores; ``lanes`` are one single-thread simulator per
    core, on which the searches' populations run side by side (``_search_in_lanes``).
    """

    sim: BatchSimulator
    kin: HandKinematics
    task: ReachingTask
    lanes: list[BatchSimulator]

    @classmethod
    def build(cls, arm: ArmSpec, task: ReachingTask, nthread: int | None = None) -> "Arena":
        model = build_model(arm)
        sim = BatchSimulator(model, nthread)
        lanes = [BatchSimulator(model, 1) for _ in range(sim.nthread)]
        return cls(sim, HandKinematics.from_model(model), task, lanes)

    def close(self) -> None:
        for sim in (self.sim, *self.lanes):
            sim.close()


def search_seed(seed: int, repeat: int, target: int) -> np.random.Generator:
    """One independent stream per (seed, repeat, target), whatever else runs beside it."""
    return np.random.default_rng(np.random.SeedSequence([seed, repeat, target]))


def make_strategy(n_synergies: int, rng: np.random.Generator, params: CMAParams) -> cma.CMAEvolutionStrategy:
    """Mean 0, sigma0, popsize 4 + floor(3 ln L'); L' = 1 searches in 2-D (choices)."""
    dim = max(n_synergies, choices.CMA_MIN_DIMENSION)
    opts = cma_batch.reference_options(population_size(n_synergies, params), rng)
    return cma.CMAEvolutionStrategy(np.zeros(dim), params.sigma0, opts)


def population_size(n_synergies: int, params: CMAParams) -> int:
    return params.popsize or choices.cma_population_size(n_synergies)


def activations(x: np.ndarray, n_synergies: int) -> np.ndarray:
    """h = |x| on the first L' coordinates (the extra one of a 1-D search is unused)."""
    return np.abs(np.asarray(x)[..., :n_synergies])


class _PycmaSearches:
    """The reference: one pycma object per search, behind BatchedCMA's interface."""

    def __init__(self, strategies: list[cma.CMAEvolutionStrategy]):
        self.strategies = strategies

    def ask(self) -> np.ndarray:
        return np.array([es.ask() for es in self.strategies])

    def tell(self, candidates: np.ndarray, fitness: np.ndarray) -> None:
        for es, xs, f in zip(self.strategies, candidates, fitness):
            es.tell(list(xs), list(f))

    @property
    def mean(self) -> np.ndarray:
        return np.array([es.mean for es in self.strategies])


Engine = cma_batch.BatchedCMA | _PycmaSearches


def _engine(n_synergies: int, seeds: list[tuple[int, int]], params: CMAParams) -> Engine:
    """Searches sharing (dimension, popsize); ``seeds`` holds each one's (repeat, target)."""
    rngs = [search_seed(params.seed, r, n) for r, n in seeds]
    dim, lam = max(n_synergies, choices.CMA_MIN_DIMENSION), population_size(n_synergies, params)
    if params.engine == "batched" and cma_batch.supports(lam):
        return cma_batch.BatchedCMA(len(rngs), dim, lam, params.sigma0, rngs)
    return _PycmaSearches([make_strategy(n_synergies, rng, params) for rng in rngs])


@dataclass
class _Run:
    """A run of consecutive searches of one group, rows ``rows`` of one engine."""

    group: int
    targets: np.ndarray  # (S,) target index of each search
    engine: int
    rows: slice
    positions: slice  # where its searches sit in the population


class _Population:
    """Searches (group, repeat, target) that ask, decode and tell one generation at a time.

    Searches of equal (dimension, popsize) share one engine, so the bookkeeping of a
    generation is a few stacked array operations whatever the number of searches.
    """

    def __init__(self, searches: list[tuple[int, int, int]], groups: list[SearchGroup], params: CMAParams, n_gen: int, snapshots: list[int]):
        self.groups, self.snapshots = groups, snapshots
        keys: dict[tuple[int, int], list[tuple[int, int]]] = {}
        members: dict[tuple[int, int], list[tuple[int, int, int]]] = {}
        for k, r, n in searches:
            g = groups[k]
            key = (max(g.n_synergies, choices.CMA_MIN_DIMENSION), population_size(g.n_synergies, params))
            keys.setdefault(key, []).append((r, n))
            members.setdefault(key, []).append((k, r, n))
        order = list(keys)
        self.engines: list[Engine] = [_engine(groups[members[key][0][0]].n_synergies, keys[key], params) for key in order]
        row_of = {s: (order.index(key), i) for key in order for i, s in enumerate(members[key])}
        self.runs: list[_Run] = []
        i = 0
        while i < len(searches):  # maximal runs of one group (one engine, consecutive rows)
            k, e, row = searches[i][0], *row_of[searches[i]]
            j = i + 1
            while j < len(searches) and searches[j][0] == k and row_of[searches[j]] == (e, row + j - i):
                j += 1
            targets = np.array([n for _, _, n in searches[i:j]])
            self.runs.append(_Run(k, targets, e, slice(row, row + j - i), slice(i, j)))
            i = j
        P = len(searches)
        self.fitness, self.errors = np.zeros((P, n_gen)), np.zeros((P, n_gen))
        self.best_g = np.full(P, -np.inf)
        self.best_x = [np.zeros((run.rows.stop - run.rows.start, self._dim(run))) for run in self.runs]
        self.means = [np.zeros((run.rows.stop - run.rows.start, len(snapshots), groups[run.group].n_synergies)) for run in self.runs]
        self._asked: list[np.ndarray] = []

    def _dim(self, run: _Run) -> int:
        return max(self.groups[run.group].n_synergies, choices.CMA_MIN_DIMENSION)

    def ask(self) -> tuple[np.ndarray, np.ndarray]:
        """Candidates of every search, decoded: controls (C,T,7) and each one's target (C,3)."""
        self._asked = [e.ask() for e in self.engines]
        controls, goals = [], []
        for run in self.runs:
            g = self.groups[run.group]
            X = self._asked[run.engine][run.rows]
            controls.append(decode(g.W, activations(X.reshape(-1, X.shape[-1]), g.n_synergies)))
            goals.append(np.repeat(g.targets[run.targets], X.shape[1], axis=0))
        return np.concatenate(controls), np.concatenate(goals)

    def tell(self, scored: tuple[np.ndarray, np.ndarray, np.ndarray], gen: int) -> None:
        G, err, _ = scored
        fitness = [np.zeros(X.shape[:2]) for X in self._asked]
        offset = 0
        for i, run in enumerate(self.runs):
            X = self._asked[run.engine][run.rows]
            n = X.shape[0] * X.shape[1]
            g, e = G[offset : offset + n].reshape(X.shape[:2]), err[offset : offset + n].reshape(X.shape[:2])
            offset += n
            fitness[run.engine][run.rows] = -g  # the engines minimise; we maximise G
            j = np.argmax(g, axis=1)
            rows = np.arange(len(j))
            self.fitness[run.positions, gen], self.errors[run.positions, gen] = g[rows, j], e[rows, j]
            better = g[rows, j] > self.best_g[run.positions]
            self.best_g[run.positions] = np.where(better, g[rows, j], self.best_g[run.positions])
            self.best_x[i][better] = X[rows[better], j[better]]
        for engine, X, f in zip(self.engines, self._asked, fitness):
            engine.tell(X, f)
        if gen + 1 in self.snapshots:
            s = self.snapshots.index(gen + 1)
            means = [e.mean for e in self.engines]
            for i, run in enumerate(self.runs):
                self.means[i][:, s] = activations(means[run.engine][run.rows], self.groups[run.group].n_synergies)

    def answers(self, answer: str) -> list[np.ndarray]:
        """Per search: the final mean ("mean") or the best sample seen ("best")."""
        if answer == "best":
            return [x for xs in self.best_x for x in xs]
        means = [e.mean for e in self.engines]
        return [x for run in self.runs for x in means[run.engine][run.rows]]

    def mean_snapshots(self) -> list[np.ndarray]:
        return [m for ms in self.means for m in ms]


def run_searches(
    groups: list[SearchGroup], arena: Arena, params: CMAParams, reporter: Reporter | None = None, keep_history: bool = True
) -> list[GeneralizationResult]:
    """Run every search of every group for ``params.generations`` generations, in lock step.

    Searches sharing (dimension, popsize) advance as one stacked CMA-ES
    (``cma_batch.BatchedCMA``, pycma's numbers to the bit) unless ``params.engine`` is
    "pycma" or the population is below 6 (pycma then mirrors): those run pycma itself.
    Each search draws from its own stream (seed, repeat, target), so a search gives the
    same numbers whatever runs beside it, and the searches are split into one population
    per core (``_search_in_lanes``).
    """
    reporter = reporter or Reporter()
    n_gen = params.generations
    snapshots = [s for s in SNAPSHOT_GENERATIONS if s <= n_gen] or [n_gen]
    searches = [(k, r, n) for k, g in enumerate(groups) for r in range(g.repeats) for n in range(len(g.targets))]
    k = min(len(arena.lanes), len(searches))
    bounds = [len(searches) * i // k for i in range(k + 1)]
    parts = [_Population(searches[a:b], groups, params, n_gen, snapshots) for a, b in zip(bounds, bounds[1:])]
    _search_in_lanes(parts, arena, n_gen, reporter)
    answers = [x for p in parts for x in p.answers(params.answer)]
    means = [m for p in parts for m in p.mean_snapshots()]
    fitness, errors = (np.concatenate([getattr(p, a) for p in parts]) for a in ("fitness", "errors"))
    results, start = [], 0
    for g in groups:
        sl = slice(start, start + g.n_searches)
        start += g.n_searches
        xs, snaps = np.array(answers[sl]), np.array(means[sl])
        h = activations(xs, g.n_synergies)
        results.append(_final_result(g, h, arena, fitness[sl], errors[sl], snaps, snapshots, keep_history))
    return results


def _search_in_lanes(parts: list[_Population], arena: Arena, n_gen: int, reporter: Reporter) -> None:
    """Advance each population on its own core for ``n_gen`` generations.

    Population i lives in thread i, which asks, rolls out on lane i (a single-thread
    rollout, without the GIL), scores and tells, generation after generation; this thread
    only reports progress and passes on a cancel. The populations are independent, so
    running them side by side changes no number. Compared with one population split over
    MuJoCo's pool, no core waits for another's bookkeeping, for the slowest chunk of a
    call or for the pool's hand-off (docs/performance.md).
    """
    done = [0] * len(parts)
    stop = threading.Event()

    def advance(i: int) -> None:
        population, lane = parts[i], arena.lanes[i]
        states: np.ndarray | None = None
        for gen in range(n_gen):
            if stop.is_set():
                return
            controls, goals = population.ask()
            controls = np.clip(controls, -1.0, 1.0)
            if states is None or states.shape[:2] != controls.shape[:2]:
                states = np.empty((*controls.shape[:2], lane.nstate))
            lane.run(lane.home_states(len(controls)), controls, states)
            population.tell(score_open_loop(lane, arena.kin, controls, states, goals, arena.task), gen)
            done[i] = gen + 1

    # Idle BLAS threads would spin on the cores the rollouts need.
    with threadpool_limits(1), ThreadPoolExecutor(len(parts), thread_name_prefix="lane") as workers:
        running = [workers.submit(advance, i) for i in range(len(parts))]
        reported = 0
        try:
            while reported < n_gen:
                wait(running, timeout=0.05, return_when=FIRST_EXCEPTION)
                for future in running:
                    if future.done():
                        future.result()  # a lane's error (e.g. PhysicsError) ends the search
                reporter.check()
                while reported < min(done):
                    gen, reported = reported, reported + 1
                    if gen % 5 == 0 or gen == n_gen - 1:
                        e = np.concatenate([p.errors[:, gen] for p in parts])
                        reporter(
                            (gen + 1) / n_gen,
                            f"CMA-ES generation {gen + 1}/{n_gen}, best-sample error {e.mean():.2f} cm",
                            {"generation": gen + 1, "mean_best_error_cm": float(e.mean())},
                        )
        finally:
            stop.set()


def _per_repeat(a: np.ndarray, repeats: int) -> np.ndarray:
    """Rows ordered (repeat, target) -> (R, N, ...)."""
    return a.reshape(repeats, -1, *a.shape[1:])


def _final_result(g, h, arena, fitness, errors, means, snapshots, keep_history) -> GeneralizationResult:
    """Decode the answers, simulate them once more and package them per repeat."""
    r, n = g.repeats, len(g.targets)
    torques = np.clip(decode(g.W, h), -1.0, 1.0)
    traj = simulate_controls(arena.sim, arena.kin, torques)
    target_err, home_err = reach_errors_cm(traj.hand, np.tile(g.targets, (r, 1)), arena.task)
    if keep_history:
        history = [np.swapaxes(_per_repeat(a, r), 1, 2) for a in (fitness, errors)]
        snaps = _per_repeat(means, r)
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
    )


def replay_searches(group: SearchGroup, h: np.ndarray, arena: Arena, generations: int) -> GeneralizationResult:
    """Answers found before, h (R*N, L'), decoded and simulated again (no search history):
    how an interrupted sweep resumes, exactly, from the activations it saved."""
    nothing = np.zeros((group.n_searches, generations))
    return _final_result(group, np.asarray(h, dtype=float), arena, nothing, nothing, None, [], keep_history=False)


def combine(repertories: list[np.ndarray]) -> np.ndarray:
    """W' = [W_1 ... W_k]."""
    return np.concatenate(repertories, axis=1)


def generalize(
    repertories: list[np.ndarray], params: GeneralizeParams, reporter: Reporter | None = None, arena: Arena | None = None
) -> GeneralizationResult:
    """Tune activations of the combined repertories for every target of ``params.task``."""
    arm = ArmSpec.from_params(params.arm)
    own = arena is None
    arena = arena or Arena.build(arm, ReachingTask.from_params(params.task, arm))
    try:
        group = SearchGroup(W=combine(repertories), targets=arena.task.targets, repeats=params.cma.repeats)
        result = run_searches([group], arena, params.cma, reporter)[0]
    finally:
        if own:
            arena.close()
    result.n_synergies = [int(w.shape[1]) for w in repertories]
    return result
