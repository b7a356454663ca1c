"""Many independent CMA-ES searches as stacked numpy arrays (pycma 4.6.0's default algorithm).

pycma spends ~0.5 ms of Python per ask+tell pair; with hundreds of searches advancing in
lock step that dwarfed the physics. :class:`BatchedCMA` runs S searches of one dimension N
and population size lambda at once: means (S, N), step sizes (S,), covariance matrices and
their eigen-decompositions (S, N, N) / (S, N), evolution paths (S, N); stacked ``eigh``,
``matmul`` and row-wise ``argsort`` do the work, and the only loop over searches draws each
search's normals from its own Generator.

It reproduces ``cma.CMAEvolutionStrategy`` built as ``generalize.make_strategy`` builds it
(mean 0, scalar sigma0, ``popsize``, ``randn`` from a Generator, every other option at its
default): full covariance, active (negative) weights, CSA step size with the hsig stall,
the lazy eigen-decomposition gap, the coordinate-wise conditioning alleviation at 1e8.
Given the same random draws, candidates, means and step sizes equal pycma's to
floating-point precision (tests/test_cma_engine.py). Every strategy parameter (weights,
mueff, cc, c1, cmu, cs, damps, chiN, lazy gap, initial C) is read from a real pycma
instance with the same options (:func:`strategy_parameters`), never re-derived.

Not covered, by design:

- ``popsize < 6``: pycma's default ``CMA_mirrors='popsize < 6'`` then turns on selective
  mirroring (injected directions). :func:`supports` says False and callers keep pycma.
- pycma's second alleviation, at condition(C) > 1e12, moves C into a linear genotype-
  phenotype map. The engine does not; it warns once and carries on with plain CMA-ES
  (from there on that search's numbers leave pycma's). Searches here never get near it.
- Injections, bounds, integer variables, ``es.best``/logging: unused. Of pycma's stopping
  criteria only ``tolfun``, ``tolfunhist`` and ``tolx`` exist here (:class:`Tolerances`,
  :meth:`BatchedCMA.converged`), with pycma's semantics; the others never stop a search.

Searches may start from their own mean and step size, join a batch late (``extend``) and
leave it early (``keep``): every number of a search depends on its own state only, so a
search gives the same numbers whatever runs beside it.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Sequence

import numpy as np

# The engine's public face includes what it reads from pycma (cma_reference), so callers
# and tests ask one module: which population sizes it reproduces and with which options.
from .cma_reference import (  # noqa: F401  (re-exported)
    _CONDITION as _CONDITION,
    _COORDINATE_CONDITION as _COORDINATE_CONDITION,
    MIN_POPSIZE as MIN_POPSIZE,
    StrategyParameters as StrategyParameters,
    pycma_defaults_hold as pycma_defaults_hold,
    reference_options as reference_options,
    strategy_parameters as strategy_parameters,
    supports as supports,
)


@dataclass(frozen=True)
class Tolerances:
    """pycma's ``tolfun``, ``tolfunhist`` and ``tolx`` (``cma.CMAOptions``), checked after
    each tell as ``CMAEvolutionStrategy.stop()`` checks them:

    - tolfun: the current population's f-range and the range of the best-of-generation
      history (the last ``10 + 30 N / lambda`` generations) are both below ``tolfun``;
    - tolfunhist: more than 9 generations in that history and its range below ``tolfunhist``;
    - tolx: ``sigma * sigma_vec * sqrt(diag C)`` and ``sigma * sigma_vec * pc`` below ``tolx``
      in every coordinate.

    A criterion set to 0 never fires (pycma compares with ``<``).
    """

    tolfun: float = 1e-11  # pycma's defaults
    tolfunhist: float = 1e-12
    tolx: float = 1e-11

    def options(self) -> dict[str, float]:
        return {"tolfun": self.tolfun, "tolfunhist": self.tolfunhist, "tolx": self.tolx}


def history_length(dim: int, popsize: int) -> int:
    """How many best-of-generation values pycma's ``fit.hist`` keeps: it inserts, then pops
    while the length exceeds ``10 + 30 N / popsize``."""
    limit = 10 + 30 * dim / popsize
    return math.floor(limit)


def _sequential_sum(a: np.ndarray) -> np.ndarray:
    """Sum over the last axis left to right, as Python's builtin ``sum`` on an array does
    (pycma uses it in GaussFullSampler.update/norm; numpy's pairwise sum rounds otherwise)."""
    total = a[..., 0].copy()
    for k in range(1, a.shape[-1]):
        total += a[..., k]
    return total


def _pow(x: np.ndarray, exponent: float | np.ndarray) -> np.ndarray:
    """libm ``pow`` elementwise, as ``**`` on pycma's numpy/Python *scalars* computes.

    ``array ** 2`` and ``array ** 0.5`` become square and sqrt, and ``np.power`` has its
    own SIMD pow; they differ from libm's pow in the last bit for ~0.1 % of inputs.
    ``np.float_power`` on float64 calls libm's pow (checked in tests/test_cma_engine.py).
    """
    out: np.ndarray = np.float_power(x, exponent)
    return out


def _mT(a: np.ndarray) -> np.ndarray:
    """Transpose of each matrix of a stack (a view, as ``.T`` is in pycma)."""
    return np.swapaxes(a, -1, -2)


def _matvec(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """(S, N, N) @ (S, N) -> (S, N); each product is a gemv, as pycma's ``np.dot(A, x)``."""
    out: np.ndarray = np.matmul(A, x[..., None])[..., 0]
    return out


class BatchedCMA:
    """S independent pycma-default CMA-ES searches of dimension N and population lambda.

    ``ask() -> (S, lambda, N)``; ``tell(candidates, fitness (S, lambda))`` minimises, like
    pycma; ``mean`` (S, N) and ``sigma`` (S,) are the distributions. Search i draws its
    normals from ``rngs[i]`` exactly as pycma's ``randn`` option would (one (lambda, N) draw
    per ask), so with the same Generators it gives pycma's numbers.
    """

    def __init__(
        self,
        n_searches: int,
        dim: int,
        popsize: int,
        sigma0: float | np.ndarray,
        rngs: Sequence[np.random.Generator],
        mean0: np.ndarray | None = None,
    ):
        if len(rngs) != n_searches:
            raise ValueError(f"{len(rngs)} generators for {n_searches} searches")
        self.p = p = strategy_parameters(dim, popsize)
        S, N = n_searches, dim
        self.rngs = list(rngs)
        self.mean = np.zeros((S, N)) if mean0 is None else np.array(mean0, dtype=float).reshape(S, N)
        self.sigma = np.broadcast_to(np.asarray(sigma0, dtype=float), (S,)).copy()
        self.pc = np.zeros((S, N))
        self.ps = np.zeros((S, N))
        self.C = np.repeat(p.C0[None], S, axis=0)
        # Each B is kept column-major (B.T stored C-contiguous), as LAPACK returns it to
        # pycma: BLAS picks its kernel (and rounding) by layout, so this keeps products exact.
        self._Bt = np.repeat(p.B0.T[None], S, axis=0)
        self.D = np.repeat(p.D0[None], S, axis=0)
        # pycma's sigma_vec: 1 until a coordinate-conditioning alleviation sets it.
        self.scaling = np.ones((S, N))
        # Per search, as searches may join a batch late: pycma's countiter and sm.count_tell.
        self.countiter = np.zeros(S, dtype=int)
        self.count_tell = np.zeros(S, dtype=int)
        self.last_update = np.zeros(S, dtype=int)  # per search: an alleviation decomposes early
        # pycma's fit.hist (newest first, NaN where not yet filled) and the last f-range.
        self.fit_hist = np.full((S, history_length(dim, popsize)), np.nan)
        self.fit_range = np.full(S, np.inf)
        self._asked: np.ndarray | None = None
        self._warned_condition = False
        # Indices of the sampler weights (pc first, then the sorted population) below zero.
        self._negative = np.nonzero(np.concatenate([[0.0], p.weights]) < 0)[0]

    _PER_SEARCH = ("mean", "sigma", "pc", "ps", "C", "_Bt", "D", "scaling", "countiter", "count_tell", "last_update", "fit_hist", "fit_range")

    def keep(self, rows: np.ndarray) -> None:
        """Keep only the searches ``rows`` (in that order): finished searches leave."""
        rows = np.asarray(rows, dtype=int)
        for name in self._PER_SEARCH:
            setattr(self, name, getattr(self, name)[rows])
        self.rngs = [self.rngs[i] for i in rows]
        self._asked = None

    def extend(self, other: "BatchedCMA") -> None:
        """Append the searches of ``other`` (same dimension and popsize) to this batch."""
        if (other.p.dim, other.p.popsize) != (self.p.dim, self.p.popsize):
            raise ValueError("extend: searches of another dimension or population size")
        for name in self._PER_SEARCH:
            setattr(self, name, np.concatenate([getattr(self, name), getattr(other, name)]))
        self.rngs += other.rngs
        self._asked = None

    def converged(self, tol: Tolerances) -> np.ndarray:
        """(S,) bool: searches that pycma's ``stop()`` would end on tolfun, tolfunhist or tolx."""
        filled = np.sum(~np.isnan(self.fit_hist), axis=1)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # no history before the first tell
            hist_range = np.nanmax(self.fit_hist, axis=1) - np.nanmin(self.fit_hist, axis=1)
        told = self.countiter > 0
        tolfun = (self.fit_range < tol.tolfun) & (hist_range < tol.tolfun)
        tolfunhist = (filled > 9) & (hist_range < tol.tolfunhist)
        sigma_scaling = self.sigma[:, None] * self.scaling
        tolx = np.all(sigma_scaling * np.sqrt(np.diagonal(self.C, axis1=1, axis2=2)) < tol.tolx, axis=1)
        tolx &= np.all(sigma_scaling * self.pc < tol.tolx, axis=1)
        out: np.ndarray = told & (tolfun | tolfunhist | tolx)
        return out

    @property
    def B(self) -> np.ndarray:
        """(S, N, N) eigenvectors of C in columns (a view of column-major matrices)."""
        return _mT(self._Bt)

    @property
    def n_searches(self) -> int:
        return self.mean.shape[0]

    # --- ask -------------------------------------------------------------------------
    def ask(self) -> np.ndarray:
        """Candidates (S, lambda, N): ``mean + sigma * scaling * B (D z)``, z ~ N(0, I)."""
        self._alleviate_conditioning()
        self._update_now(self.p.lazy_update_gap)
        lam, N = self.p.popsize, self.p.dim
        arz = np.stack([rng.standard_normal((lam, N)) for rng in self.rngs])
        # pycma: np.dot(B, (D * arz).T).T, one gemm per search on the same layouts.
        ary = _mT(np.matmul(self.B, _mT(self.D[:, None, :] * arz)))
        if not np.all(self.scaling == 1):  # exact either way; skip the multiply when unused
            ary = self.scaling[:, None, :] * ary
        self._asked = self.mean[:, None, :] + self.sigma[:, None, None] * ary
        return self._asked.copy()

    def _update_now(self, gap: float) -> None:
        """GaussFullSampler.update_now: re-decompose C once ``gap`` tells have passed."""
        since = self.count_tell - self.last_update
        due = ~((self.count_tell < self.last_update + gap) | ((since == 0) & (gap == since)))
        if due.any():
            idx = np.nonzero(due)[0]
            self._decompose(idx)
            self.last_update[idx] = self.count_tell[idx]

    def _decompose(self, idx: np.ndarray) -> None:
        """GaussFullSampler._decompose_C for the searches ``idx``: symmetrise, eigh, sort."""
        C = self.C[idx]
        C = (C + _mT(C)) / 2
        D, B = np.linalg.eigh(C)
        ok = np.all(D > 0, axis=1) & np.all(np.isfinite(D), axis=1)
        order = np.argsort(D, axis=1)  # pycma's _sortBD (eigh already ascends)
        D = np.take_along_axis(D, order, axis=1)
        B = np.take_along_axis(B, order[:, None, :], axis=2)
        self.C[idx] = C
        good = idx[ok]
        self._Bt[good], self.D[good] = _mT(B[ok]), D[ok] ** 0.5
        for i in idx[~ok]:  # pycma's rescue of a non-positive-definite C: rare, per search
            self._rescue(int(i))

    def _rescue(self, i: int) -> None:
        """Add min(D_old)^2 to the diagonal and decompose again, as pycma does."""
        D_old = self.D[i].copy()
        min_di2 = np.min(D_old) ** 2
        self.C[i][np.diag_indices(self.p.dim)] += min_di2
        self.D[i] = (D_old**2 + min_di2) ** 0.5
        self._decompose(np.array([i]))

    def _alleviate_conditioning(self) -> None:
        """pycma's ``conditioncov_alleviate`` checks at the start of each ask_geno."""
        dC = np.diagonal(self.C, axis1=1, axis2=2)
        for i in np.nonzero(np.max(dC, axis=1) / np.min(dC, axis=1) >= _COORDINATE_CONDITION)[0]:
            self._to_correlation(int(i))
        cond = (self.D[:, -1] / self.D[:, 0]) ** 2
        if not self._warned_condition and np.any(cond >= _CONDITION):
            self._warned_condition = True
            warnings.warn(
                "BatchedCMA: condition(C) >= 1e12; pycma would move C into a geno-pheno map, the engine continues with plain CMA-ES (numbers leave pycma's from here on)",
                RuntimeWarning,
                stacklevel=3,
            )

    def _to_correlation(self, i: int) -> None:
        """alleviate_conditioning_in_coordinates: C -> correlation matrix, scales -> sigma_vec."""
        self._update_now_one(i)
        factors = np.diag(self.C[i]) ** 0.5
        c = self.C[i].copy()
        for k in range(c.shape[0]):  # GaussFullSampler.correlation_matrix, same op order
            fac = c[k, k] ** 0.5
            c[:, k] /= fac
            c[k, :] /= fac
        self.C[i] = (c + c.T) / 2.0
        self._decompose(np.array([i]))
        self.scaling[i] *= factors
        self.pc[i] /= factors

    def _update_now_one(self, i: int) -> None:
        if self.count_tell[i] - self.last_update[i] != 0:  # update_now(0)
            self._decompose(np.array([i]))
            self.last_update[i] = self.count_tell[i]

    # --- tell ------------------------------------------------------------------------
    def tell(self, candidates: np.ndarray, fitness: np.ndarray) -> None:
        """Update every search from its candidates' values (minimised), as pycma's tell."""
        p = self.p
        X = np.asarray(candidates, dtype=float)
        f = np.array(fitness, dtype=float)
        S, lam, N = X.shape
        if f.shape != (S, lam) or S != self.n_searches or lam != p.popsize or N != p.dim:
            raise ValueError(f"tell got candidates {X.shape} and fitness {f.shape}")
        _median_for_nan(f)
        self.countiter += 1
        order = np.argsort(f, axis=1)  # pycma: np.argsort(0 + f), same algorithm per row
        self._record_fitness(np.take_along_axis(f, order, axis=1))
        pop = np.take_along_axis(X, order[:, :, None], axis=1)
        mold = self.mean
        # pycma: np.dot(positive_weights, pop[:mu]), a vector-matrix product per search.
        mean = np.matmul(p.positive_weights, pop[:, : p.mu, :])
        if p.cmean != 1:
            mean = mean * p.cmean + (1 - p.cmean) * mold
        self.mean = mean
        dm = mean - mold
        hsig = self._update_ps(dm)
        cc = p.cc
        c1a = p.c1 * (1 - (1 - hsig) * cc * (2 - cc))
        coef = hsig * ((cc * (2 - cc) * p.mueff) ** 0.5 / self.sigma / p.cmean)
        self.pc = (1 - cc) * self.pc + coef[:, None] * dm / self.scaling
        self._update_C(pop, mold, c1a)
        self.sigma = self.sigma * self._sigma_factor()

    def _record_fitness(self, sorted_f: np.ndarray) -> None:
        """pycma's fit.hist.insert(0, best) (dropping the oldest) and the population's range."""
        self.fit_hist[:, 1:] = self.fit_hist[:, :-1]
        self.fit_hist[:, 0] = sorted_f[:, 0]
        self.fit_range = sorted_f[:, -1] - sorted_f[:, 0]

    def _update_ps(self, dm: np.ndarray) -> np.ndarray:
        """CSA path with the isotropic mean shift (B, D before the C update); hsig as 0/1."""
        p = self.p
        y = dm / self.scaling
        z = _matvec(self.B, _matvec(_mT(self.B), y) / self.D)  # sm.transform_inverse
        z *= (p.mueff**0.5 / self.sigma / p.cmean)[:, None]
        self.ps *= 1 - p.cs
        self.ps += np.sqrt(p.cs * (2 - p.cs)) * z
        # pycma raises a Python float to an int power: libm pow, as np.float_power does.
        squared_sum = np.sum(self.ps**2, axis=1) / (1 - _pow(np.full(len(self.countiter), 1 - p.cs), 2.0 * self.countiter))
        out: np.ndarray = (squared_sum / p.dim - 1 < 1 + 4.0 / (p.dim + 1)).astype(float)
        return out

    def _update_C(self, pop: np.ndarray, mold: np.ndarray, c1a: np.ndarray) -> None:
        """GaussFullSampler.update with the rank-one vector and the sorted steps."""
        p = self.p
        S = self.n_searches
        weights = np.empty((S, p.popsize + 1))
        weights[:, 0] = c1a
        weights[:, 1:] = p.cmu * p.weights
        v0 = _pow(p.c1 / (c1a + 1e-23), 0.5)
        vectors = np.empty((S, p.popsize + 1, p.dim))
        vectors[:, 0] = v0[:, None] * self.pc
        vectors[:, 1:] = (pop - mold[:, None, :]) / (self.sigma[:, None] * self.scaling)[:, None, :]
        self.C *= (1 - _sequential_sum(weights))[:, None, None]
        # Negative weights are rescaled by N / |v|^2 in C's Mahalanobis norm (pycma's
        # sm.norm: the B, D of the last decomposition, builtin sum).
        for k in self._negative:
            t = _matvec(_mT(self.B), vectors[:, k]) / self.D
            norm = _pow(_sequential_sum(t**2), 0.5)
            weights[:, k] *= p.dim / _pow(norm + 1e-9, 2.0)
        # pycma: np.dot(weights * vectors.T, vectors), a gemm per search whose left factor
        # is column-major; the same layout here (the transpose of a C-contiguous product).
        self.C += np.matmul(_mT(weights[:, :, None] * vectors), vectors)
        self.count_tell += 1

    def _sigma_factor(self) -> np.ndarray:
        """CMAAdaptSigmaCSA.update2: exp of the clipped, damped path-length deviation."""
        p = self.p
        s = np.sqrt(np.sum(np.square(self.ps), axis=1)) / p.chiN - 1
        s *= p.cs / p.damps
        s /= p.dampfac
        s = np.where(s < 0, s / p.dampdown_fac, s)
        out: np.ndarray = np.exp(np.clip(s, -p.max_delta_log_sigma, p.max_delta_log_sigma))
        return out


def _median_for_nan(f: np.ndarray) -> None:
    """pycma replaces NaN values by the median of the others (in place, per search)."""
    bad = np.isnan(f)
    for i in np.nonzero(bad.any(axis=1))[0]:
        f[i, bad[i]] = np.median(f[i, ~bad[i]])
