"""Spatiotemporal motor synergies by NMF (paper §2.3, eqs 2.11-2.14 and 3.2).

Column n of X (2MT x N) stacks a+_n(0..T-1) over a-_n(0..T-1), each time-major
(row t*M + m holds joint m at step t). X ~ W H with W (2MT x L) the synergies and
H (L x N) their activations; any activation vector h decodes to torques
[a+; a-] = W h, a = a+ - a-. Excitations (a body of muscles, ``split=False``) are
non-negative already: X (MT x N) holds them as they are, and a = W h.
"""

from __future__ import annotations

import warnings

import numpy as np
from sklearn.decomposition import NMF
from sklearn.exceptions import ConvergenceWarning
from threadpoolctl import threadpool_limits

from . import constants
from .params import ExtractParams
from .results import ExtractionResult, SynergySet


def split_actions(actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """a+ = max(a, 0), a- = max(-a, 0): both non-negative and a = a+ - a-."""
    return np.maximum(actions, 0.0), np.maximum(-actions, 0.0)


def synergy_matrix(actions: np.ndarray, split: bool = True) -> np.ndarray:
    """X (2MT x N) from actions (N, T, M); with ``split=False`` X (MT x N) of excitations."""
    actions = np.asarray(actions, dtype=float)
    n = actions.shape[0]
    if not split:
        if (actions < 0).any():
            raise ValueError("excitations must be non-negative; signed controls need split=True")
        out: np.ndarray = actions.reshape(n, -1).T
        return out
    pos, neg = split_actions(actions)
    return np.concatenate([pos.reshape(n, -1), neg.reshape(n, -1)], axis=1).T


def decode(W: np.ndarray, h: np.ndarray, n_steps: int = constants.EPISODE_STEPS, split: bool = True) -> np.ndarray:
    """Controls from activations: h (..., L) -> a (..., T, M), a = a+ - a- of W h (or W h
    itself for excitations, ``split=False``)."""
    stacked = np.asarray(h) @ W.T
    if split:
        half = W.shape[0] // 2
        a = stacked[..., :half] - stacked[..., half:]
    else:
        a = stacked
    out: np.ndarray = a.reshape(*a.shape[:-1], n_steps, -1)
    return out


def reconstruction_r2(actions: np.ndarray, reconstructed: np.ndarray) -> float:
    """R^2 = 1 - sum |a - a_hat|^2 / sum |a - a_bar|^2, signed actions, one global mean."""
    a = np.asarray(actions, dtype=float)
    resid = np.sum((a - reconstructed) ** 2)
    total = np.sum((a - a.mean()) ** 2)
    return float(1.0 - resid / total) if total > 0 else 1.0


def fit_nmf(
    X: np.ndarray,
    n_synergies: int,
    max_iter: int = constants.NMF_MAX_ITER,
    init: str = constants.NMF_INIT,
    random_state: int = constants.NMF_RANDOM_STATE,
) -> tuple[np.ndarray, np.ndarray]:
    """W (2MT x L), H (L x N) with the code's settings: Frobenius, coordinate descent, nndsvd
    (another ``init`` only for diagnostics of the factorisation's local optima)."""
    model = NMF(
        n_components=n_synergies,
        init=init,
        solver=constants.NMF_SOLVER,
        beta_loss="frobenius",
        max_iter=max_iter,
        random_state=random_state,
    )
    # One BLAS thread: with several, the SVD and products change in the last bits with the
    # machine's thread count, and W's last bits decide every later CMA-ES path.
    with warnings.catch_warnings(), threadpool_limits(1):
        # nndsvd on a rank-deficient X (L = N) converges slowly; the fit is still exact enough.
        warnings.simplefilter("ignore", ConvergenceWarning)
        W = model.fit_transform(X)
    return W, model.components_


def synergy_set(actions: np.ndarray, X: np.ndarray, n_synergies: int, max_iter: int, split: bool = True) -> SynergySet:
    W, H = fit_nmf(X, n_synergies, max_iter)
    r2 = reconstruction_r2(actions, decode(W, H.T, actions.shape[1], split))
    return SynergySet(W=W, H=H, r2=r2)


def r2_curve(actions: np.ndarray, max_synergies: int, max_iter: int = constants.NMF_MAX_ITER_R2, split: bool = True) -> np.ndarray:
    """R^2 of the reconstruction for L = 1..max_synergies (index L-1)."""
    X = synergy_matrix(actions, split)
    return np.array([synergy_set(actions, X, n, max_iter, split).r2 for n in range(1, max_synergies + 1)])


def extract_synergies(actions: np.ndarray, params: ExtractParams, split: bool = True) -> ExtractionResult:
    """Synergy sets for L = 1..max_synergies and the R^2 curve, from actions (N, T, M);
    ``split`` as the body's control kind has it (``Body.split``).

    L cannot exceed N (the rank of X), so the number of trials caps max_synergies.
    """
    actions = np.asarray(actions, dtype=float)
    X = synergy_matrix(actions, split)
    top = min(params.max_synergies, actions.shape[0])
    sets = {n: synergy_set(actions, X, n, params.max_iter, split) for n in range(1, top + 1)}
    return ExtractionResult(X=X, r2_curve=r2_curve(actions, top, params.max_iter_r2, split), synergies=sets)
