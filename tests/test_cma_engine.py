"""The batched CMA-ES engine (synergy_core.cma_batch) against pycma itself.

Precision: with the same random streams the engine gives pycma's numbers *bit for bit*
(candidates, means, step sizes, covariance matrices, every generation), so these tests
compare with ``assert_array_equal``. That is achievable because every operation mirrors
pycma's: the same BLAS calls on the same memory layouts (B kept column-major as LAPACK
returns it, gemv/gemm per search through ``matmul``), left-to-right sums where pycma uses
Python's ``sum``, libm ``pow`` (``np.float_power``) where pycma raises numpy *scalars* to a
power, the same ``argsort`` per row. Anything looser drifts: a one-ulp change in C moves
the eigenvectors of a near-isotropic C by ~1e-13 relative, and such differences grow
along a run (a ~1e-16 difference in one negative weight's norm gave 1e-13 in candidates
within a few generations and, in 16-D, a different search after ~200 generations).
If another BLAS build ever broke the bit equality, expect agreement to ~1e-12 over a
short run at best, not a fixed tolerance over hundreds of generations.
"""

import math
import warnings

import cma
import numpy as np
import pytest

from synergy_core import cma_batch, constants, generalize, simulate
from synergy_core.cma_batch import BatchedCMA
from synergy_core.params import CMAParams, ExtractParams, TaskParams
from synergy_core.synergies import extract_synergies
from synergy_core.task import ReachingTask

DIMS = (2, 3, 5, 9, 16)


def _pycma(n: int, popsize: int, seeds: list[int]) -> list[cma.CMAEvolutionStrategy]:
    """pycma exactly as generalize.make_strategy builds it (mean 0, sigma0 1e-3)."""
    return [
        cma.CMAEvolutionStrategy(np.zeros(n), 1e-3, cma_batch.reference_options(popsize, np.random.default_rng(s)))
        for s in seeds
    ]


def _rotated_ellipsoid(n: int, condition: float, rotate: bool = True):
    """f(x) = sum_i c_i (R (x - x*))_i^2: no ties, an optimum away from the start."""
    rng = np.random.default_rng(1000 + n)
    R = np.linalg.qr(rng.standard_normal((n, n)))[0] if rotate else np.eye(n)
    scales = condition ** (np.arange(n) / max(n - 1, 1))
    shift = rng.uniform(-1, 1, n)
    return lambda X: np.sum(scales * np.einsum("ij,...j->...i", R, X - shift) ** 2, axis=-1)


def _side_by_side(n: int, popsize: int, generations: int, f, seeds=(11, 12, 13, 14)) -> BatchedCMA:
    """Run pycma and the engine on their own candidates, asserting equality each generation."""
    strategies = _pycma(n, popsize, list(seeds))
    engine = BatchedCMA(len(seeds), n, popsize, 1e-3, [np.random.default_rng(s) for s in seeds])
    for gen in range(generations):
        X = np.array([es.ask() for es in strategies])
        Y = engine.ask()
        np.testing.assert_array_equal(Y, X, err_msg=f"candidates, generation {gen}")
        for es, x, fx in zip(strategies, X, f(X)):
            es.tell(list(x), list(fx))
        engine.tell(Y, f(Y))
        np.testing.assert_array_equal(engine.mean, [es.mean for es in strategies], err_msg=f"mean, generation {gen}")
        np.testing.assert_array_equal(engine.sigma, [es.sigma for es in strategies], err_msg=f"sigma, generation {gen}")
    np.testing.assert_array_equal(engine.C, [es.sm.C for es in strategies])
    np.testing.assert_array_equal(engine.pc, [es.pc for es in strategies])
    np.testing.assert_array_equal(engine.ps, [es.adapt_sigma.ps for es in strategies])
    return engine


@pytest.mark.parametrize("n", DIMS)
def test_matches_pycma_bit_for_bit_on_a_rotated_ellipsoid(n):
    popsize = constants.cma_population_size(n)
    assert popsize >= cma_batch.MIN_POPSIZE
    engine = _side_by_side(n, popsize, 150, _rotated_ellipsoid(n, 1e4))
    assert engine.last_update.max() > 10  # the lazy eigen-decomposition ran many times
    assert np.all(engine.sigma != 1e-3)


def test_matches_pycma_on_the_reach_objective():
    """The real G (one target, open-loop torques decoded from |x|) as the fitness."""
    from synergy_core.bodies import body_of

    arm = body_of(None)
    sims = generalize.Simulators.build(arm, ReachingTask.from_params(TaskParams(target_set="frontal"), arm), nthread=1)
    try:
        rng = np.random.default_rng(3)
        W = np.abs(rng.standard_normal((2 * constants.N_JOINTS * constants.EPISODE_STEPS, 5)))  # 2MT x L'
        target = sims.task.targets[2]

        def f(X):
            controls = generalize.decode(W, np.abs(X.reshape(-1, X.shape[-1])))
            G, _, _ = simulate.open_loop_returns(sims.sim, sims.kin, controls, np.broadcast_to(target, (len(controls), 3)), sims.task)
            return -G.reshape(X.shape[:2])

        _side_by_side(5, constants.cma_population_size(5), 40, f)
    finally:
        sims.sim.close()


@pytest.mark.parametrize("n", (3, 5))
def test_coordinate_conditioning_alleviation_matches(n):
    """An axis-parallel ellipsoid of condition 1e9 drives diag(C) past pycma's 1e8, where
    pycma turns C into a correlation matrix and moves the scales into sigma_vec."""
    engine = _side_by_side(n, constants.cma_population_size(n), 250, _rotated_ellipsoid(n, 1e9, rotate=False), seeds=(7, 8, 9))
    assert np.any(engine.scaling != 1)


def test_float_power_is_libm_pow():
    """The engine relies on np.float_power computing C pow, as numpy scalars' ** does."""
    x = np.random.default_rng(0).random(20000) * 30
    for e in (0.5, 2.0):
        np.testing.assert_array_equal(np.float_power(x, e), [np.float64(v) ** e for v in x])
        np.testing.assert_array_equal(np.float_power(x, e), [math.pow(v, e) for v in x])


def test_small_populations_are_left_to_pycma():
    assert not cma_batch.supports(4) and not cma_batch.supports(5) and cma_batch.supports(6)
    with pytest.raises(ValueError):
        cma_batch.strategy_parameters(2, 4)
    assert cma_batch.pycma_defaults_hold()


def test_parameters_come_from_pycma():
    p = cma_batch.strategy_parameters(9, 10)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        es = cma.CMAEvolutionStrategy(np.zeros(9), 1e-3, cma_batch.reference_options(10, np.random.default_rng(0)))
    assert p.mu == es.sp.weights.mu and p.mueff == es.sp.weights.mueff and p.cc == es.sp.cc
    assert p.cs == es.adapt_sigma.cs and p.damps == es.adapt_sigma.damps
    assert p.lazy_update_gap == es.sm.lazy_update_gap
    assert p.weights[-1] < 0  # active CMA: negative weights


@pytest.fixture(scope="module")
def extractions():
    out = []
    t = np.linspace(0, 1, 100)[None, :, None]
    for seed in (1, 2):
        r = np.random.default_rng(seed)
        acts = 0.3 * np.sin(2 * np.pi * r.uniform(0.5, 2, (8, 1, 7)) * t + r.uniform(0, 6, (8, 1, 7)))
        out.append(extract_synergies(acts, ExtractParams(policy="p", max_synergies=4, max_iter_r2=200)))
    return out


@pytest.mark.parametrize("answer", ["mean", "best"])
def test_run_searches_gives_pycma_numbers(extractions, answer):
    """Several groups in one call: L' = 1 (popsize 4: pycma in both), L' = 3 twice (one
    shared BatchedCMA) and L' = 4; every returned number equals the pycma engine's."""
    from synergy_core.bodies import body_of

    arm = body_of(None)
    cells = [(1, 0), (2, 1), (1, 2), (2, 2)]
    results = {}
    for engine in ("batched", "pycma"):
        sims = generalize.Simulators.build(arm, ReachingTask.from_params(TaskParams(target_set="frontal"), arm))
        try:
            groups = [
                generalize.SearchGroup(generalize.combine([extractions[0].repertory(lh), extractions[1].repertory(ls)]), sims.task.targets, 2)
                for lh, ls in cells
            ]
            params = CMAParams(generations=25, repeats=2, engine=engine, answer=answer)
            results[engine] = generalize.run_searches(groups, sims, params)
        finally:
            sims.sim.close()
    for a, b in zip(results["batched"], results["pycma"]):
        for field in ("h", "torques", "target_error_cm", "home_error_cm", "fitness_history", "error_history_cm", "mean_snapshots"):
            np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
        assert a.snapshot_generations == b.snapshot_generations


def test_batched_is_the_default():
    assert CMAParams().engine == "batched" == constants.CMA_ENGINE
