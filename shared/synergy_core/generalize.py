"""Generalisation by combining synergy repertories (paper §2.4, eqs 2.15-2.18).

W' = [W_1 ... W_k] (2MT x L'). Per target, CMA-ES (pycma) searches x in R^L' maximising
the return G of the open-loop torques decoded from h = |x|. Every search of a call (all
targets, repeats and, for sweeps, all cells) advances one generation together, and the
whole generation's candidates run as one batched native rollout.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import cma
import numpy as np
from threadpoolctl import threadpool_limits

from . import choices
from .arm import ArmSpec, build_model
from .kinematics import HandKinematics
from .params import CMAParams, GeneralizeParams
from .progress import Reporter
from .results import GeneralizationResult
from .simulate import BatchSimulator, open_loop_returns, reach_errors_cm, simulate_controls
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
    """The simulated arm and the task every search of a call is scored on."""

    sim: BatchSimulator
    kin: HandKinematics
    task: ReachingTask

    @classmethod
    def build(cls, arm: ArmSpec, task: ReachingTask, nthread: int | None = None) -> "Arena":
        model = build_model(arm)
        return cls(BatchSimulator(model, nthread), HandKinematics.from_model(model), task)


def search_seed(seed: int, repeat: int, target: int) -> np.random.Generator:
    """One independent stream per (seed, repeat, target), whatever else runs beside it."""
    return np.random.default_rng(np.random.SeedSequence([seed, repeat, target]))


def make_strategy(n_synergies: int, rng: np.random.Generator, params: CMAParams) -> cma.CMAEvolutionStrategy:
    """Mean 0, sigma0, popsize 4 + floor(3 ln L'); L' = 1 searches in 2-D (choices)."""
    dim = max(n_synergies, choices.CMA_MIN_DIMENSION)
    opts = {
        "popsize": params.popsize or choices.cma_population_size(n_synergies),
        "randn": lambda *shape: rng.standard_normal(shape),
        "seed": np.nan,  # randomness comes from ``randn``; pycma must not reseed np.random
        "verbose": -9,
        "verb_log": 0,
        "verb_disp": 0,
    }
    return cma.CMAEvolutionStrategy(np.zeros(dim), params.sigma0, opts)


def activations(x: np.ndarray, n_synergies: int) -> np.ndarray:
    """h = |x| on the first L' coordinates (the extra one of a 1-D search is unused)."""
    return np.abs(np.asarray(x)[..., :n_synergies])


class _Half:
    """A contiguous slice of all searches: asks, decodes and tells one generation at a time."""

    def __init__(self, searches: list[tuple[int, int, cma.CMAEvolutionStrategy]], groups: list[SearchGroup], n_gen: int, snapshots: list[int]):
        self.searches, self.groups, self.snapshots = searches, groups, snapshots
        self.fitness = np.zeros((len(searches), n_gen))
        self.errors = np.zeros((len(searches), n_gen))
        self.best_g = np.full(len(searches), -np.inf)
        self.best_x: list[np.ndarray] = [np.zeros(0)] * len(searches)
        self.means = [np.zeros((len(snapshots), groups[k].n_synergies)) for k, _, _ in searches]
        self._asked: list[np.ndarray] = []

    def ask(self) -> tuple[np.ndarray, np.ndarray]:
        """Candidates of every search, decoded: controls (C,T,7) and each one's target (C,3)."""
        self._asked = [np.asarray(es.ask()) for _, _, es in self.searches]
        controls, goals = [], []
        i = 0
        while i < len(self.searches):  # decode each run of searches sharing a W' at once
            k = self.searches[i][0]
            j = i
            while j < len(self.searches) and self.searches[j][0] == k:
                j += 1
            g = self.groups[k]
            controls.append(decode(g.W, activations(np.concatenate(self._asked[i:j]), g.n_synergies)))
            goals += [np.broadcast_to(g.targets[t], (len(x), 3)) for (_, t, _), x in zip(self.searches[i:j], self._asked[i:j])]
            i = j
        return np.concatenate(controls), np.concatenate(goals)

    def tell(self, scored: tuple[np.ndarray, np.ndarray, np.ndarray], gen: int) -> None:
        G, err, _ = scored
        offset = 0
        for i, (k, _, es) in enumerate(self.searches):
            xs = self._asked[i]
            g, e = G[offset : offset + len(xs)], err[offset : offset + len(xs)]
            offset += len(xs)
            es.tell(list(xs), list(-g))  # pycma minimises; we maximise G
            j = int(np.argmax(g))
            self.fitness[i, gen], self.errors[i, gen] = g[j], e[j]
            if g[j] > self.best_g[i]:
                self.best_g[i], self.best_x[i] = g[j], xs[j].copy()
            if gen + 1 in self.snapshots:
                self.means[i][self.snapshots.index(gen + 1)] = activations(es.mean, self.groups[k].n_synergies)


def run_searches(
    groups: list[SearchGroup], arena: Arena, params: CMAParams, reporter: Reporter | None = None, keep_history: bool = True
) -> list[GeneralizationResult]:
    """Run every search of every group for ``params.generations`` generations, in lock step.

    The searches are cut in two halves that take turns: while one half's candidates run
    in the rollout's native threads (which release the GIL), Python tells and asks the
    other, so pycma's bookkeeping hides behind the physics.
    """
    reporter = reporter or Reporter()
    n_gen = params.generations
    snapshots = [s for s in SNAPSHOT_GENERATIONS if s <= n_gen] or [n_gen]
    searches = [
        (k, n, make_strategy(g.n_synergies, search_seed(params.seed, r, n), params))
        for k, g in enumerate(groups)
        for r in range(g.repeats)
        for n in range(len(g.targets))
    ]
    cut = len(searches) // 2
    first, second = _Half(searches[:cut], groups, n_gen, snapshots), _Half(searches[cut:], groups, n_gen, snapshots)
    score = lambda candidates: open_loop_returns(arena.sim, arena.kin, *candidates, arena.task)  # noqa: E731
    # Idle BLAS threads would spin on the cores the rollout needs.
    with threadpool_limits(1), ThreadPoolExecutor(1) as pool:
        pending = pool.submit(score, first.ask()) if first.searches else None
        for gen in range(n_gen):
            reporter.check()
            if pending is None:  # a single search: nothing to overlap
                second.tell(score(second.ask()), gen)
            else:
                candidates = second.ask()
                scored, pending = pending.result(), pool.submit(score, candidates)
                first.tell(scored, gen)
                candidates = first.ask() if gen + 1 < n_gen else None
                scored = pending.result()
                pending = pool.submit(score, candidates) if candidates is not None else None
                second.tell(scored, gen)
            if gen % 5 == 0 or gen == n_gen - 1:
                e = np.concatenate([first.errors[:, gen], second.errors[:, gen]])
                reporter(
                    (gen + 1) / n_gen,
                    f"CMA-ES generation {gen + 1}/{n_gen}, best-sample error {e.mean():.2f} cm",
                    {"generation": gen + 1, "mean_best_error_cm": float(e.mean())},
                )
    fitness, errors = np.concatenate([first.fitness, second.fitness]), np.concatenate([first.errors, second.errors])
    best_x, means = first.best_x + second.best_x, first.means + second.means
    results, start = [], 0
    for g in groups:
        sl = slice(start, start + g.n_searches)
        start += g.n_searches
        xs = np.array([es.mean for _, _, es in searches[sl]]) if params.answer == "mean" else np.array(best_x[sl])
        snaps = np.array(means[sl])
        results.append(_final_result(g, activations(xs, g.n_synergies), arena, fitness[sl], errors[sl], snaps, snapshots, keep_history))
    return results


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
            arena.sim.close()
    result.n_synergies = [int(w.shape[1]) for w in repertories]
    return result
