"""The searches of one call, scheduled over the cores: who runs when, and when one ends.

Every search (group, repeat, target) has its own random stream, start and stopping test,
so its numbers depend on nothing that runs beside it. That lets the scheduler treat
searches as units of work: each core holds a population of searches that advance
one generation together (stacked engines, one rollout per generation), a search leaves the
population as soon as it ends (``CMAParams.stop``) and the core takes ready searches from
a shared queue to keep its share of the work. A search warm-started from others' answers
(``WarmStart``) becomes ready when they have ended, and begins at the one that scores best.
"""

from __future__ import annotations

import math
import threading
from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import cma
import numpy as np

from . import constants, cma_batch
from .params import CMAParams
from .simulate import BatchSimulator, clip_controls, open_loop_returns, score_open_loop

if TYPE_CHECKING:
    from .generalize import Simulators


def search_seed(seed: int, repeat: int, target: int) -> np.random.Generator:
    """One independent stream per (seed, repeat, target), whatever else runs beside it."""
    return np.random.default_rng(np.random.SeedSequence([seed, repeat, target]))


def population_size(n_synergies: int, params: CMAParams) -> int:
    return params.popsize or constants.cma_population_size(n_synergies)


def search_dimension(n_synergies: int) -> int:
    """L' = 1 searches in 2-D (constants.CMA_MIN_DIMENSION)."""
    return max(n_synergies, constants.CMA_MIN_DIMENSION)


def activations(x: np.ndarray, n_synergies: int) -> np.ndarray:
    """h = |x| on the first L' coordinates (the extra one of a 1-D search is unused)."""
    out: np.ndarray = np.abs(np.asarray(x)[..., :n_synergies])
    return out


# pycma parses its option strings with ast.literal_eval, and CPython 3.11's parser is not
# thread-safe (SystemError "AST constructor recursion depth mismatch" when the cores' threads
# build strategies at once): one strategy is built at a time.
_STRATEGY_BUILD = threading.Lock()


def make_strategy(n_synergies: int, rng: np.random.Generator, params: CMAParams, mean0: np.ndarray | None = None, sigma0: float | None = None) -> cma.CMAEvolutionStrategy:
    """Mean 0 (or ``mean0``), sigma0, popsize 4 + floor(3 ln L'); pycma's tolerances under
    the "converged" rule (they change no number, only what ``stop()`` says)."""
    dim = search_dimension(n_synergies)
    opts = cma_batch.reference_options(population_size(n_synergies, params), rng)
    if params.stop == "converged":
        opts |= params.tolerances().options()
    x0 = np.zeros(dim) if mean0 is None else np.asarray(mean0, dtype=float)
    with _STRATEGY_BUILD:
        return cma.CMAEvolutionStrategy(x0, params.sigma0 if sigma0 is None else sigma0, opts)


class PycmaSearches:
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

    def keep(self, rows: np.ndarray) -> None:
        self.strategies = [self.strategies[i] for i in rows]

    def extend(self, other: "PycmaSearches") -> None:
        self.strategies += other.strategies

    def converged(self, tol: cma_batch.Tolerances) -> np.ndarray:
        """pycma's own ``stop()``, read for the three criteria the batched engine has."""
        del tol  # the strategies were built with these tolerances (make_strategy)
        return np.array([any(k in es.stop() for k in ("tolfun", "tolfunhist", "tolx")) for es in self.strategies], dtype=bool)


Engine = cma_batch.BatchedCMA | PycmaSearches


def new_engine(n_synergies: int, seeds: list[tuple[int, int]], params: CMAParams, means: np.ndarray, sigmas: np.ndarray) -> Engine:
    """Searches sharing (dimension, popsize); ``seeds`` holds each one's (repeat, target)."""
    rngs = [search_seed(params.seed, r, n) for r, n in seeds]
    dim, lam = search_dimension(n_synergies), population_size(n_synergies, params)
    if params.engine == "batched" and cma_batch.supports(lam):
        return cma_batch.BatchedCMA(len(rngs), dim, lam, sigmas, rngs, mean0=means)
    return PycmaSearches([make_strategy(n_synergies, rng, params, m, float(s)) for rng, m, s in zip(rngs, means, sigmas)])


@dataclass(frozen=True)
class WarmStart:
    """Start a group's searches from another group's answers h (R*N, L'_parent), with
    ``n_new`` zeros inserted at column ``insert_at`` for the synergies the parent lacks:
    from ``h`` when known, else from group ``group`` of the same call once it has ended."""

    insert_at: int
    n_new: int
    h: np.ndarray | None = None
    group: int | None = None

    def mean(self, parent_h: np.ndarray, dim: int) -> np.ndarray:
        x = np.insert(np.asarray(parent_h, dtype=float), self.insert_at, np.zeros(self.n_new))
        return np.concatenate([x, np.zeros(dim - x.size)])


@dataclass(frozen=True)
class Job:
    """What a search needs from its group: the repertory W', its targets, its starts (none:
    from 0; several: from the one whose answer scores best in W')."""

    W: np.ndarray
    targets: np.ndarray
    repeats: int
    starts: tuple[WarmStart, ...] = ()

    @property
    def n_synergies(self) -> int:
        return int(self.W.shape[1])


class Ledger:
    """Every search of a call: its state of play, records and answer, shared by the cores.

    Search ``i`` is (group, repeat, target) in the order groups, repeats, targets. A core
    takes searches from ``ready`` (its fair share of the live and ready work, at most
    ``capacity``) and hands finished ones back; their warm-started children become ready.
    """

    def __init__(self, jobs: list[Job], params: CMAParams, keep_history: bool, snapshots: list[int], n_cores: int, capacity: int):
        self.jobs, self.params, self.snapshots = jobs, params, snapshots
        self.n_gen, self.n_cores, self.capacity = params.generations, n_cores, capacity
        self.searches = [(k, r, n) for k, g in enumerate(jobs) for r in range(g.repeats) for n in range(len(g.targets))]
        first = np.cumsum([0] + [g.repeats * len(g.targets) for g in jobs])
        self.first = first  # position of each group's first search
        P = len(self.searches)
        self.gens = np.zeros(P, dtype=int)
        self.best_g = np.full(P, -np.inf)
        self.best_x: list[np.ndarray | None] = [None] * P
        self.answers: list[np.ndarray | None] = [None] * P
        self.latest_error = np.full(P, np.nan)
        # The latest generation's best sample's G and its population's mean G, per search:
        # what a live series shows (GeneralizeParams' reporter), changing no number.
        self.latest_best_g = np.full(P, np.nan)
        self.latest_mean_g = np.full(P, np.nan)
        self.fitness = np.full((P, self.n_gen), np.nan) if keep_history else None
        self.errors = np.full((P, self.n_gen), np.nan) if keep_history else None
        self.means: list[np.ndarray] | None = [np.zeros((len(snapshots), jobs[k].n_synergies)) for k, _, _ in self.searches] if keep_history else None
        self.start_mean: dict[int, np.ndarray] = {}
        # A warm-started search's candidate means, one per start (None until its parent
        # ends); a search with more than one keeps them until a core scores them.
        self.start_options: dict[int, list[np.ndarray | None]] = {}
        self.start_sigma = np.full(P, params.sigma0)
        self.children: dict[int, list[tuple[int, int]]] = {}
        self.ready: deque[int] = deque()
        self.left_in_group = [g.repeats * len(g.targets) for g in jobs]
        self.completed: deque[int] = deque()  # groups whose searches have all ended
        self.live = [0] * n_cores
        self.taken = 0
        self.n_ended = 0
        self.cond = threading.Condition()
        for i, (k, r, n) in enumerate(self.searches):
            self._plan_start(i, k, r * len(jobs[k].targets) + n)

    def _plan_start(self, i: int, k: int, row: int) -> None:
        starts = self.jobs[k].starts
        if not starts:
            self.ready.append(i)
            return
        self.start_sigma[i] = self.params.neighbour_sigma0
        dim = search_dimension(self.jobs[k].n_synergies)
        self.start_options[i] = [s.mean(s.h[row], dim) if s.h is not None else None for s in starts]
        for j, s in enumerate(starts):
            if s.h is None:
                self.children.setdefault(int(self.first[s.group]) + row, []).append((i, j))
        self._release(i)

    def _release(self, i: int) -> None:
        """Make search ``i`` ready once every start it has is known."""
        options = self.start_options[i]
        if any(o is None for o in options):
            return
        if len(options) == 1:
            self.start_mean[i] = cast("np.ndarray", options[0])  # none is None here
            del self.start_options[i]
        self.ready.append(i)

    @property
    def n_searches(self) -> int:
        return len(self.searches)

    def take(self, core: int, block: bool, stop: threading.Event) -> list[int] | None:
        """Ready searches for ``core`` (its fair share), waiting for some if ``block``;
        None when every search has been handed out and the core has nothing left to run."""
        with self.cond:
            while block and not self.ready and self.taken < self.n_searches and not stop.is_set():
                self.cond.wait(0.05)
            if block and (not self.ready or stop.is_set()):
                return None
            share = math.ceil((sum(self.live) + len(self.ready)) / self.n_cores)
            n = max(0, min(self.capacity, share) - self.live[core])
            taken = [self.ready.popleft() for _ in range(min(n, len(self.ready)))]
            self.live[core] += len(taken)
            self.taken += len(taken)
            return taken

    def finish(self, core: int, ended: list[int], answers: list[np.ndarray]) -> None:
        """Record the answers of searches that ended and release their children."""
        with self.cond:
            for i, x in zip(ended, answers):
                k = self.searches[i][0]
                self.answers[i] = activations(x, self.jobs[k].n_synergies)
                for child, j in self.children.get(i, []):
                    job = self.jobs[self.searches[child][0]]
                    self.start_options[child][j] = job.starts[j].mean(cast("np.ndarray", self.answers[i]), search_dimension(job.n_synergies))  # set just above
                    self._release(child)
                self.left_in_group[k] -= 1
                if self.left_in_group[k] == 0:
                    self.completed.append(k)
            self.live[core] -= len(ended)
            self.n_ended += len(ended)
            self.cond.notify_all()

    def group_slice(self, k: int) -> slice:
        return slice(int(self.first[k]), int(self.first[k + 1]))


@dataclass
class _Segment:
    """Rows ``rows`` of engine ``key`` that belong to group ``group``."""

    key: tuple[int, int]
    rows: np.ndarray
    group: int


class Population:
    """One core's live searches: one engine per (dimension, popsize), one rollout a generation."""

    def __init__(self, ledger: Ledger):
        self.ledger = ledger
        self.engines: dict[tuple[int, int], Engine] = {}
        self.members: dict[tuple[int, int], list[int]] = {}
        self.segments: list[_Segment] = []

    @property
    def live(self) -> int:
        return sum(len(m) for m in self.members.values())

    def admit(self, positions: list[int], core: BatchSimulator, sims: Simulators) -> None:
        """Start the searches ``positions`` (grouped by engine) in this population."""
        L, params = self.ledger, self.ledger.params
        self._choose_starts([i for i in positions if i in L.start_options], core, sims)
        by_key: dict[tuple[int, int], list[int]] = {}
        for i in positions:
            n_syn = L.jobs[L.searches[i][0]].n_synergies
            by_key.setdefault((search_dimension(n_syn), population_size(n_syn, params)), []).append(i)
        for key, idx in by_key.items():
            n_syn = L.jobs[L.searches[idx[0]][0]].n_synergies
            means = np.array([L.start_mean.get(i, np.zeros(key[0])) for i in idx])
            engine = new_engine(n_syn, [L.searches[i][1:] for i in idx], params, means, L.start_sigma[idx])
            if key in self.engines:
                self.engines[key].extend(engine)  # type: ignore[arg-type]
                self.members[key] += idx
            else:
                self.engines[key], self.members[key] = engine, list(idx)
        self._segment()

    def _choose_starts(self, positions: list[int], core: BatchSimulator, sims: Simulators) -> None:
        """A search with several starts begins at the one whose torques score the highest
        return G for its target in its own W' (the first on ties): one rollout a start."""
        if not positions:
            return
        L = self.ledger
        with L.cond:
            options = {i: np.array(L.start_options.pop(i)) for i in positions}
        controls, goals = [], []
        for i, X in options.items():
            k, _, n = L.searches[i]
            controls.append(sims.decode(L.jobs[k].W, activations(X, L.jobs[k].n_synergies)))
            goals.append(np.repeat(L.jobs[k].targets[n][None], len(X), axis=0))
        G, _, _ = open_loop_returns(core, sims.kin, np.concatenate(controls), np.concatenate(goals), sims.task)
        offset = 0
        for i, X in options.items():
            L.start_mean[i] = X[int(np.argmax(G[offset : offset + len(X)]))]
            offset += len(X)

    def _segment(self) -> None:
        self.segments = []
        for key, members in self.members.items():
            groups = np.array([self.ledger.searches[i][0] for i in members])
            for k in dict.fromkeys(groups.tolist()):
                self.segments.append(_Segment(key, np.nonzero(groups == k)[0], k))

    def step(self, core: BatchSimulator, sims: Simulators) -> tuple[list[int], list[np.ndarray]]:
        """One generation of every live search; returns the searches that ended and their answers."""
        L = self.ledger
        asked = {key: e.ask() for key, e in self.engines.items()}
        controls, goals = [], []
        for seg in self.segments:
            job, X = L.jobs[seg.group], asked[seg.key][seg.rows]
            controls.append(sims.decode(job.W, activations(X.reshape(-1, X.shape[-1]), job.n_synergies)))
            targets = np.array([L.searches[self.members[seg.key][r]][2] for r in seg.rows])
            goals.append(np.repeat(job.targets[targets], X.shape[1], axis=0))
        c = clip_controls(core, np.concatenate(controls))
        states = np.empty((*c.shape[:2], core.nstate))
        core.run(core.home_states(len(c)), c, states)
        G, err, _ = score_open_loop(core, sims.kin, c, states, np.concatenate(goals), sims.task)
        fitness = {key: np.zeros(X.shape[:2]) for key, X in asked.items()}
        offset = 0
        for seg in self.segments:
            X = asked[seg.key][seg.rows]
            n = X.shape[0] * X.shape[1]
            g, e = G[offset : offset + n].reshape(X.shape[:2]), err[offset : offset + n].reshape(X.shape[:2])
            offset += n
            fitness[seg.key][seg.rows] = -g  # the engines minimise; we maximise G
            self._record(seg, X, g, e)
        for key, engine in self.engines.items():
            engine.tell(asked[key], fitness[key])
            L.gens[self.members[key]] += 1
        return self._retire()

    def _record(self, seg: _Segment, X: np.ndarray, g: np.ndarray, e: np.ndarray) -> None:
        L = self.ledger
        pos = np.array(self.members[seg.key])[seg.rows]
        j = np.argmax(g, axis=1)
        rows = np.arange(len(j))
        if L.fitness is not None and L.errors is not None:
            L.fitness[pos, L.gens[pos]], L.errors[pos, L.gens[pos]] = g[rows, j], e[rows, j]
        L.latest_error[pos] = e[rows, j]
        L.latest_best_g[pos] = g[rows, j]
        L.latest_mean_g[pos] = g.mean(axis=1)
        for r, i in enumerate(pos):
            if g[r, j[r]] > L.best_g[i]:
                L.best_g[i], L.best_x[i] = g[r, j[r]], X[r, j[r]].copy()

    def _retire(self) -> tuple[list[int], list[np.ndarray]]:
        """Snapshot the means, end the searches whose rule says so, drop them from the engines."""
        L, params = self.ledger, self.ledger.params
        r: int | np.signedinteger[Any]  # enumerate's, then np.nonzero's
        ended: list[int] = []
        answers: list[np.ndarray] = []
        tol = params.tolerances()
        for key in list(self.engines):
            engine, members = self.engines[key], np.array(self.members[key])
            gens, mean = L.gens[members], engine.mean
            if L.means is not None:
                for r, i in enumerate(members):
                    if gens[r] in L.snapshots:
                        L.means[i][L.snapshots.index(gens[r])] = activations(mean[r], L.jobs[L.searches[i][0]].n_synergies)
            done = gens >= L.n_gen
            if params.stop == "converged":
                # From the first full history window on: a warm start sits where its
                # neighbour converged, and one flat generation there says nothing yet.
                done |= engine.converged(tol) & (gens >= cma_batch.history_length(*key))
            for r in np.nonzero(done)[0]:
                i = int(members[r])
                self._fill_later_snapshots(i, mean[r])
                ended.append(i)
                answers.append(cast("np.ndarray", L.best_x[i]) if params.answer == "best" else mean[r].copy())  # set by its first generation
            if done.all():
                del self.engines[key], self.members[key]
            elif done.any():
                engine.keep(np.nonzero(~done)[0])
                self.members[key] = members[~done].tolist()
        if ended:
            self._segment()
        return ended, answers

    def _fill_later_snapshots(self, i: int, mean: np.ndarray) -> None:
        """A search that stopped early keeps its last mean at the snapshots it never reached."""
        L = self.ledger
        if L.means is None:
            return
        later = [s for s, gen in enumerate(L.snapshots) if gen > L.gens[i]]
        L.means[i][later] = activations(mean, L.jobs[L.searches[i][0]].n_synergies)
