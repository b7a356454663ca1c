"""A repertory's X factorised again from other NMF starts: the same torques, other W and H.

The paper's (and our) extraction starts NMF from nndsvd, deterministically. This refits the
L synergies (one or more L) of an extraction's X with ``synergies.fit_nmf`` (Frobenius,
coordinate descent, max_iter 1000, one BLAS thread) from nndsvda and from random starts,
and saves each as an extraction file (X, W<L>, H<L>, the R² of each fit) that ``synergy
generalize --repertory FILE:L`` reads. It tells whether a repertory's cells follow its policy's torques
or the factorisation's local optimum.

    .venv/bin/python results/recipe_search/payoff/nmf_starts.py SYNERGIES.npz OUT_PREFIX [L[,L...] [START ...]]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from synergy_core import constants
from synergy_core.synergies import decode, fit_nmf, reconstruction_r2

RANDOM_STARTS = 8
# name -> (sklearn's init, random_state); random_state matters only to the random starts
STARTS: dict[str, tuple[str, int]] = {"nndsvda": ("nndsvda", constants.NMF_RANDOM_STATE)} | {f"random{k}": ("random", k) for k in range(RANDOM_STARTS)}


def main(source: Path, prefix: Path, sizes: list[int], names: list[str]) -> None:
    with np.load(source) as z:
        X = z["X"]
    half = X.shape[0] // 2
    actions = (X[:half] - X[half:]).T.reshape(X.shape[1], constants.EPISODE_STEPS, -1)
    prefix.parent.mkdir(parents=True, exist_ok=True)
    for name in names:
        arrays, r2_curve = {"X": X}, np.full(max(sizes), np.nan)
        for n in sizes:
            init, random_state = STARTS[name]
            arrays[f"W{n}"], arrays[f"H{n}"] = fit_nmf(X, n, init=init, random_state=random_state)
            r2_curve[n - 1] = reconstruction_r2(actions, decode(arrays[f"W{n}"], arrays[f"H{n}"].T, constants.EPISODE_STEPS))
        out = Path(f"{prefix}__{name}.npz")
        np.savez_compressed(out, r2_curve=r2_curve, **arrays)
        print(f"{out}: R² " + ", ".join(f"L = {n} {r2_curve[n - 1]:.4f}" for n in sizes))


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]), [int(n) for n in sys.argv[3].split(",")] if len(sys.argv) > 3 else [5], sys.argv[4:] or list(STARTS))
