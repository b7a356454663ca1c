"""Stopping rules (CMAParams.stop), warm starts across a map (CMAParams.init) and the
scheduler that lets searches join and leave a running batch."""

import json
import warnings

import cma
import numpy as np
import pytest

from synergy_core import constants, cma_batch, generalize, sweep
from synergy_core.bodies import body_of
from synergy_core.cma_batch import BatchedCMA, Tolerances
from synergy_core.experiment import files
from synergy_core.experiment.plan import plan_experiment
from synergy_core.experiment.run import sweep_fingerprint
from synergy_core.params import ArmParams, CMAParams, ExperimentParams, ExtractParams, SweepParams, TaskParams
from synergy_core.results import ExtractionResult
from synergy_core.search_pool import WarmStart
from synergy_core.simulate import open_loop_returns
from synergy_core.synergies import decode, extract_synergies
from synergy_core.task import ReachingTask

RESULTS = files.Path(__file__).resolve().parent.parent / "results"
PAPER, SIMPLIFIED_PAPER = RESULTS / "paper", RESULTS / "simplified_arm" / "paper"


def _ellipsoid(n: int):
    rng = np.random.default_rng(50 + n)
    R = np.linalg.qr(rng.standard_normal((n, n)))[0]
    scales = 1e2 ** (np.arange(n) / max(n - 1, 1))
    shift = rng.uniform(-0.01, 0.01, n)
    return lambda X: np.sum(scales * np.einsum("ij,...j->...i", R, X - shift) ** 2, axis=-1)


def _pycma(n, popsize, seeds, tol, x0=None, sigma0=1e-3):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return [
            cma.CMAEvolutionStrategy(np.zeros(n) if x0 is None else x0[i], sigma0,
                                     cma_batch.reference_options(popsize, np.random.default_rng(s)) | tol.options())
            for i, s in enumerate(seeds)
        ]


STOPS = ("tolfun", "tolfunhist", "tolx")


@pytest.mark.parametrize(
    "n, tol, fires",
    [
        (2, Tolerances(tolfun=1e-9, tolfunhist=0.0, tolx=0.0), "tolfun"),
        (3, Tolerances(tolfun=0.0, tolfunhist=1e-9, tolx=0.0), "tolfunhist"),
        (5, Tolerances(tolfun=0.0, tolfunhist=0.0, tolx=1e-5), "tolx"),
        (4, Tolerances(tolfun=1e-8, tolfunhist=1e-9, tolx=1e-5), None),
    ],
)
def test_converged_is_pycmas_stop(n, tol, fires):
    """Each generation, the engine's converged() says what pycma's stop() says about
    tolfun/tolfunhist/tolx, search by search, and the numbers stay pycma's to the bit."""
    seeds, popsize, f = (21, 22, 23), constants.cma_population_size(n), _ellipsoid(n)
    strategies = _pycma(n, popsize, seeds, tol)
    engine = BatchedCMA(len(seeds), n, popsize, 1e-3, [np.random.default_rng(s) for s in seeds])
    stopped_at = np.full(len(seeds), -1)
    for gen in range(400):
        X = np.array([es.ask() for es in strategies])
        np.testing.assert_array_equal(engine.ask(), X)
        for es, x, fx in zip(strategies, X, f(X)):
            es.tell(list(x), list(fx))
        engine.tell(X, f(X))
        np.testing.assert_array_equal(engine.mean, [es.mean for es in strategies])
        theirs = np.array([any(k in es.stop() for k in STOPS) for es in strategies])
        np.testing.assert_array_equal(engine.converged(tol), theirs, err_msg=f"generation {gen}")
        stopped_at[(stopped_at < 0) & theirs] = gen
        if fires:
            assert all(k == fires for es in strategies for k in es.stop() if k in STOPS)
        if np.all(stopped_at >= 0):
            break
    assert np.all(stopped_at > 5), stopped_at  # each search stopped, none at once


def test_searches_may_start_anywhere_join_late_and_leave_early():
    """keep/extend and per-search starts change no search's numbers (pycma's, to the bit)."""
    n, popsize, f, tol = 3, 7, _ellipsoid(3), Tolerances()
    x0 = np.random.default_rng(0).uniform(0, 0.1, (4, n))
    ref = _pycma(n, popsize, (1, 2), tol) + _pycma(n, popsize, (3, 4), tol, x0=x0[2:], sigma0=2e-3)
    engine = BatchedCMA(2, n, popsize, 1e-3, [np.random.default_rng(s) for s in (1, 2)])
    rows = [0, 1]
    for gen in range(60):
        if gen == 10:  # two searches join, from their own starts
            engine.extend(BatchedCMA(2, n, popsize, np.full(2, 2e-3), [np.random.default_rng(s) for s in (3, 4)], mean0=x0[2:]))
            rows = [0, 1, 2, 3]
        if gen == 30:  # the first leaves
            engine.keep(np.array([1, 2, 3]))
            rows = [1, 2, 3]
        live = [ref[i] for i in rows]
        X = np.array([es.ask() for es in live])
        np.testing.assert_array_equal(engine.ask(), X, err_msg=f"generation {gen}")
        for es, x, fx in zip(live, X, f(X)):
            es.tell(list(x), list(fx))
        engine.tell(X, f(X))
    np.testing.assert_array_equal(engine.C, [ref[i].sm.C for i in rows])
    np.testing.assert_array_equal(engine.sigma, [ref[i].sigma for i in rows])


def test_warm_start_mean_inserts_zeros():
    h = np.array([0.1, 0.2, 0.3])
    np.testing.assert_array_equal(WarmStart(insert_at=1, n_new=2).mean(h, 5), [0.1, 0, 0, 0.2, 0.3])
    np.testing.assert_array_equal(WarmStart(insert_at=3, n_new=1).mean(h, 4), [0.1, 0.2, 0.3, 0])
    np.testing.assert_array_equal(WarmStart(insert_at=1, n_new=1).mean(np.array([0.4]), 2), [0.4, 0])


@pytest.fixture(scope="module")
def extractions():
    out = []
    t = np.linspace(0, 1, 100)[None, :, None]
    for seed in (1, 2):
        r = np.random.default_rng(seed)
        acts = 0.3 * np.sin(2 * np.pi * r.uniform(0.5, 2, (8, 1, 7)) * t + r.uniform(0, 6, (8, 1, 7)))
        out.append(extract_synergies(acts, ExtractParams(policy="p", max_synergies=4, max_iter_r2=200)))
    return out


# Loose tolerances so that the small test searches converge within a few dozen generations.
LOOSE = {"stop": "converged", "tolfun": 1e-4, "tolfunhist": 1e-4, "tolx": 1e-4}


def _params(lh_values, ls_values, **cma) -> SweepParams:
    return SweepParams(sources=["h", "s"], lh_values=lh_values, ls_values=ls_values, cma=CMAParams(**({"generations": 60, "repeats": 2} | cma)))


def test_converged_searches_end_early_and_keep_their_counts(extractions):
    paper = generalize.run_searches([_group(extractions, 2, 1)], _arena(), CMAParams(generations=20, repeats=2))[0]
    assert np.all(paper.search_generations == 20) and paper.search_generations.shape == (2, 8)
    result = generalize.run_searches([_group(extractions, 2, 1)], _arena(), CMAParams(generations=200, repeats=2, **LOOSE))[0]
    gens = result.search_generations
    assert gens.shape == (2, 8) and np.all(gens < 200) and len(np.unique(gens)) > 1
    window = cma_batch.history_length(3, generalize.population_size(3, CMAParams()))
    assert np.all(gens >= window)  # never before a full history window
    history = result.fitness_history  # (R, G, N): NaN after each search's last generation
    for r in range(2):
        for n in range(8):
            g = int(gens[r, n])
            assert np.all(np.isfinite(history[r, :g, n])) and np.all(np.isnan(history[r, g:, n]))
    assert result.mean_snapshots.shape[2] == len(result.snapshot_generations)


def _arena(nthread=None):
    arm = body_of(None)
    return generalize.Simulators.build(arm, ReachingTask.from_params(TaskParams(target_set="frontal"), arm), nthread=nthread)


def _group(extractions, lh, ls, *starts):
    W = generalize.combine([extractions[0].repertory(lh), extractions[1].repertory(ls)])
    return generalize.SearchGroup(W, ReachingTask.from_params(TaskParams(target_set="frontal"), body_of(None)).targets, 2, starts)


def test_neighbour_cells_run_in_order_and_start_from_their_neighbours():
    p = _params([0, 1, 3], [0, 2], init="neighbour")
    assert sweep.cells(p) == [(1, 0), (0, 2), (1, 2), (3, 0), (3, 2)]
    assert sweep.neighbours(1, 0, p) == [] and sweep.neighbours(0, 2, p) == []
    assert sweep.neighbours(3, 2, p) == [(1, 2), (3, 0)] and sweep.neighbours(1, 2, p) == [(0, 2), (1, 0)]
    assert sweep.neighbours(3, 0, p) == [(1, 0)]
    assert all(sweep.cells(p).index(n) < sweep.cells(p).index(c) for c in sweep.cells(p) for n in sweep.neighbours(*c, p))
    assert sweep.warm_start(3, 2, (1, 2)) == WarmStart(insert_at=1, n_new=2)
    assert sweep.warm_start(1, 2, (1, 0)) == WarmStart(insert_at=1, n_new=2)


def test_a_neighbour_map_is_deterministic_and_each_cell_reproducible_alone(extractions, monkeypatch):
    p = _params([0, 1, 2], [0, 1, 2], init="neighbour", **LOOSE)
    result, by_cell = sweep.sweep(extractions, p)
    assert np.isfinite(result.cell_generations[1:, 1:]).all() and np.isnan(result.cell_generations[0, 0]).all()
    monkeypatch.setattr(sweep, "SEARCHES_PER_CHUNK", 16)  # another schedule: fewer searches at once
    again, by_cell_again = sweep.sweep(extractions, p)
    np.testing.assert_array_equal(again.cell_errors_cm, result.cell_errors_cm)
    np.testing.assert_array_equal(again.cell_generations, result.cell_generations)
    alone = sweep.sweep_cell(extractions, 2, 2, p, neighbour_h={c: by_cell[c].h for c in [(1, 2), (2, 1)]})
    np.testing.assert_array_equal(alone.h, by_cell[(2, 2)].h)
    np.testing.assert_array_equal(alone.search_generations, by_cell[(2, 2)].search_generations)
    with pytest.raises(ValueError, match=r"cells \[\(1, 2\), \(2, 1\)\].*h of \[\(2, 1\)\]"):
        sweep.sweep_cell(extractions, 2, 2, p, neighbour_h={(1, 2): by_cell[(1, 2)].h})
    # Resumed from saved answers, the warm-started cells after them come out the same.
    done = {c: by_cell[c].h for c in [(1, 0), (0, 1), (1, 1)]}
    resumed, _ = sweep.sweep(extractions, p, done=done)
    np.testing.assert_array_equal(resumed.cell_errors_cm, result.cell_errors_cm)
    assert np.isnan(resumed.cell_generations[1, 1]).all()  # not saved with h


def test_a_warm_start_begins_at_the_neighbours_answer(extractions):
    """A group started from its parent inside the call equals one started from the parent's h."""
    cma_params = CMAParams(generations=30, repeats=2, **LOOSE)
    sims = _arena()
    try:
        parent = _group(extractions, 1, 1)
        child = _group(extractions, 2, 1, sweep.warm_start(2, 1, (1, 1), group=0))
        inside = generalize.run_searches([parent, child], sims, cma_params)
        h = inside[0].h.reshape(-1, 2)
        outside = generalize.run_searches([_group(extractions, 2, 1, sweep.warm_start(2, 1, (1, 1), h=h))], sims, cma_params)[0]
        np.testing.assert_array_equal(outside.h, inside[1].h)
        # its first snapshot (generation 1) is one step from the padded answer
        first = outside.mean_snapshots[:, :, 0]
        assert np.max(np.abs(first - WarmStart(1, 1).mean(h[0], 3)[None, None])) < 1
    finally:
        sims.close()


def test_a_search_with_two_neighbours_starts_from_the_one_that_scores_best(extractions):
    """Each search of (2, 2) begins at whichever neighbour's padded answer scores the higher
    G in (2, 2)'s own repertory: the same numbers as started from that neighbour alone."""
    cma_params = CMAParams(generations=20, repeats=2, **LOOSE)
    sims = _arena()
    try:
        found = generalize.run_searches([_group(extractions, 1, 2), _group(extractions, 2, 1)], sims, cma_params)
        starts = tuple(sweep.warm_start(2, 2, c, h=r.h.reshape(-1, 3)) for c, r in zip([(1, 2), (2, 1)], found))
        child = _group(extractions, 2, 2, *starts)
        both = generalize.run_searches([child], sims, cma_params, keep_history=False)[0].h.reshape(-1, 4)
        goals = np.tile(child.targets, (2, 1))
        G = [
            open_loop_returns(sims.sim, sims.kin, decode(child.W, np.array([s.mean(x, 4) for x in s.h])), goals, sims.task)[0]
            for s in starts
        ]
        second = G[1] > G[0]
        assert second.any() and not second.all()  # each neighbour is the better start somewhere
        for k, rows in enumerate([~second, second]):
            alone = generalize.run_searches([_group(extractions, 2, 2, starts[k])], sims, cma_params, keep_history=False)[0]
            np.testing.assert_array_equal(both[rows], alone.h.reshape(-1, 4)[rows])
    finally:
        sims.close()


@pytest.mark.parametrize("stop", ["paper", "converged"])
def test_lanes_change_no_number_when_searches_leave(extractions, stop):
    cma_params = CMAParams(generations=40, repeats=2, **(LOOSE | {"stop": stop}))
    out = []
    for nthread in (1, 2):
        sims = _arena(nthread)
        try:
            out.append(generalize.run_searches([_group(extractions, 2, 1), _group(extractions, 1, 2)], sims, cma_params, keep_history=False))
        finally:
            sims.close()
    for a, b in zip(*out):
        np.testing.assert_array_equal(a.h, b.h)
        np.testing.assert_array_equal(a.search_generations, b.search_generations)


def test_presets_pick_the_map_rule():
    fast = plan_experiment(ExperimentParams(preset="fast"))
    assert fast.sweep_params("frontal").cma.stop == "converged" and fast.sweep_params("frontal").cma.init == "neighbour"
    assert fast.cma.stop == "converged" and fast.cma.init == "zero"
    for preset in ("paper", "demo", "smoke"):
        cma_params = plan_experiment(ExperimentParams(preset=preset)).sweep_params("frontal").cma
        assert (cma_params.stop, cma_params.init) == ("paper", "zero")
    kept = plan_experiment(ExperimentParams(preset="fast", map_rule="paper")).sweep_params("upper").cma
    assert (kept.stop, kept.init) == ("paper", "zero")
    assert CMAParams().stop == "paper" and CMAParams().init == "zero"


@pytest.mark.parametrize(("folder", "geometry"), [(PAPER, constants.DEFAULT_ARM_GEOMETRY), (SIMPLIFIED_PAPER, constants.UNRECORDED_ARM_GEOMETRY)])
def test_paper_rule_params_still_fingerprint_as_the_committed_maps(folder, geometry):
    """A paper-rule map's fingerprint is the one the committed maps carry, whole: the new
    CMA-ES fields at the paper's values add nothing to it, and neither does the simplified
    hand's geometry (its maps predate the field), so each command still resumes its maps."""
    sources = [ExtractionResult.from_arrays(files.read_npz(folder / "synergies" / f"{s}.npz")) for s in ("horizontal", "sagittal")]
    plan = plan_experiment(ExperimentParams(preset="fast", map_rule="paper"))
    maps = sorted((folder / "maps").glob("*_activations.npz"))
    assert maps, f"no saved map in {folder}"
    for path in maps:
        params = plan.sweep_params(path.name.removesuffix("_activations.npz")).model_copy(update={"arm": ArmParams(geometry=geometry)})
        saved = json.loads(str(files.read_npz(path)["params"]))
        assert json.loads(sweep_fingerprint(sources, params).params) == saved, path.name
    fast = json.loads(sweep_fingerprint(sources, plan_experiment(ExperimentParams(preset="fast")).sweep_params("frontal")).params)
    assert fast["cma"]["stop"] == "converged" and fast["cma"]["init"] == "neighbour" and "lh_values" in fast
