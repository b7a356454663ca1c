"""What the batched CMA-ES engine reads from pycma itself (``synergy_core.cma_batch``).

Every strategy parameter comes from a real ``cma.CMAEvolutionStrategy`` built with the
options ``generalize.make_strategy`` passes (:func:`reference_options`), never re-derived;
the asserts and :func:`pycma_defaults_hold` pin the default branches the engine implements.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import cma
import numpy as np
from cma import evolution_strategy as _es
from cma import sigma_adaptation as _sa
from cma.utilities.math import Mh

MIN_POPSIZE = 6  # below it pycma mirrors (CMA_mirrors='popsize < 6'): not reproduced
_COORDINATE_CONDITION = 1e8  # pycma's conditioncov_alleviate[0]: C -> correlation matrix
_CONDITION = 1e12  # conditioncov_alleviate[1]: pycma changes its geno-pheno map (not done)


@dataclass(frozen=True)
class StrategyParameters:
    """Everything pycma's default tell/ask needs for one (N, lambda), read off pycma."""

    dim: int
    popsize: int
    mu: int
    weights: np.ndarray  # (lambda,) recombination weights, negative ones finalised
    positive_weights: np.ndarray  # (mu,)
    mueff: float
    cmean: float
    cc: float
    c1: float
    cmu: float
    cs: float
    damps: float
    dampfac: float
    dampdown_fac: float
    max_delta_log_sigma: float
    chiN: float
    lazy_update_gap: float
    C0: np.ndarray  # (N, N) initial covariance (pycma perturbs the diagonal by exp(1e-4 i/N))
    B0: np.ndarray
    D0: np.ndarray


def reference_options(popsize: int, rng: np.random.Generator) -> dict[str, Any]:
    """The options ``generalize.make_strategy`` passes; the engine assumes exactly these."""
    return {
        "popsize": popsize,
        "randn": lambda *shape: rng.standard_normal(shape),
        "seed": np.nan,
        "verbose": -9,
        "verb_log": 0,
        "verb_disp": 0,
    }


def supports(popsize: int) -> bool:
    """Whether the engine reproduces pycma for this population size (no mirrors)."""
    return popsize >= MIN_POPSIZE


@lru_cache(maxsize=None)
def strategy_parameters(dim: int, popsize: int) -> StrategyParameters:
    """Parameters of a real pycma instance, after one ask/tell.

    pycma finalises the negative weights again in the first ``tell`` (with the sampler's
    c1 and cmu); doing one generation on a throwaway instance gives the weights every
    tell uses. The asserts pin the default branches the engine implements.
    """
    if not supports(popsize):
        raise ValueError(f"popsize {popsize} < {MIN_POPSIZE}: pycma mirrors; use pycma itself")
    rng = np.random.default_rng(0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        es = cma.CMAEvolutionStrategy(np.zeros(dim), 1.0, reference_options(popsize, rng))
    C0, B0, D0 = es.sm.C.copy(), es.sm.B.copy(), es.sm.D.copy()
    X = es.ask()
    es.tell(X, [float(np.sum(np.square(x))) for x in X])
    sp, sigma = es.sp, es.adapt_sigma
    assert isinstance(es.sm, cma.sampler.GaussFullSampler) and not es.sm.constant_trace
    assert not np.isfinite(es.sm.condition_limit)
    assert type(sigma) is _sa.CMAAdaptSigmaCSA and not es.mean_shift_samples
    assert sp.lam_mirr == 0 and sp.popsize == popsize and not es.opts["CMA_diagonal"]
    assert not es.opts["CMA_diagonal_decoding"] and not es.opts["CSA_squared"]
    assert es.opts["CMA_on"] == 1 and es.opts["CMA_rankone"] == 1 and es.opts["CMA_rankmu"] == 1
    assert es.opts.normalize_value("CSA_clip_length_value") is None
    assert not es.opts["CSA_invariant_path"] and not es.opts["CMA_elitist"]
    assert list(es.opts["conditioncov_alleviate"]) == [_COORDINATE_CONDITION, _CONDITION]
    p = es.sm.parameters(mueff=sp.weights.mueff, lam=sp.weights.lambda_)
    return StrategyParameters(
        dim=dim,
        popsize=popsize,
        mu=int(sp.weights.mu),
        weights=np.array(sp.weights(popsize), dtype=float),
        positive_weights=np.array(sp.weights.positive_weights, dtype=float),
        mueff=float(sp.weights.mueff),
        cmean=float(sp.cmean),
        cc=float(sp.cc),
        c1=float(p["c1"]),
        cmu=float(p["cmu"]),
        cs=float(sigma.cs),
        damps=float(sigma.damps),
        dampfac=float(es.opts["CSA_dampfac"]),
        dampdown_fac=float(sigma.dampdown_fac),
        max_delta_log_sigma=float(sigma.max_delta_log_sigma),
        chiN=float(Mh.chiN(dim)),
        lazy_update_gap=float(es.sm.lazy_update_gap),
        C0=C0,
        B0=B0,
        D0=D0,
    )


def pycma_defaults_hold() -> bool:
    """Module-level pycma switches the engine relies on (checked by the tests)."""
    return (
        _es._redistribute_sigma_above > 1
        and _es.mean_towards_boundary_factor == 0
        and _sa.csa_dampdown_fac == 1
        and not cma.options_parameters.CMAOptions._ps_for_pc
        and cma.options_parameters.CMAOptions._hsig
        and not cma.options_parameters.CMAOptions._stationary_sphere
        and math.isclose(_es._alleviate_conditioning_in_coordinates_condition, _COORDINATE_CONDITION)
    )
