"""What each step returns: plain dataclasses of numpy arrays and JSON-able values.

The command line saves them as ``.npz``/JSON, the worker as ``.npy`` blobs in the store;
neither needs pickles. ``arrays()`` gives the numeric part, ``meta()`` the rest.
"""

from __future__ import annotations

import io
import zipfile
from dataclasses import Field, dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np


def mean_std(values: np.ndarray) -> dict[str, float]:
    v = np.asarray(values, dtype=float).ravel()
    return {"mean": float(v.mean()), "std": float(v.std())}


class _Arrays:
    if TYPE_CHECKING:  # every subclass is a dataclass
        __dataclass_fields__: ClassVar[dict[str, Field[Any]]]

    def arrays(self) -> dict[str, np.ndarray]:
        return {f.name: getattr(self, f.name) for f in fields(self) if isinstance(getattr(self, f.name), np.ndarray)}

    def meta(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self) if not isinstance(getattr(self, f.name), np.ndarray)}

    def save_npz(self, path: Path) -> Path:
        arrays: dict[str, Any] = self.arrays()  # Any: a dict[str, ndarray] could name savez's allow_pickle (bool)
        np.savez_compressed(path, **arrays)
        return path


WEIGHTS_ENTRY = "policy.pth"  # the SB3 zip's state_dict of the policy, saved by torch.save


def weights_of(policy_zip: bytes) -> bytes:
    """A trained policy as it is stored: the SB3 zip's ``policy.pth``, the network's
    ``state_dict`` as ``torch.save`` wrote it (tensors only; the zip's other entries are
    pickles). Read with ``training.policy.load_weights``."""
    with zipfile.ZipFile(io.BytesIO(policy_zip)) as z:
        return z.read(WEIGHTS_ENTRY)


@dataclass
class TrainResult(_Arrays):
    """A trained policy: SB3 zip bytes, its resolved config and learning curve."""

    policy_zip: bytes
    config: dict[str, Any]
    learning_curve: list[dict[str, float]]
    steps: int
    wall_time_s: float


@dataclass
class EvaluationResult(_Arrays):
    """A policy (or torques) on N targets: actions (N,T,7), hand (N,T+1,3), errors (cm)."""

    targets: np.ndarray
    actions: np.ndarray
    hand: np.ndarray
    target_error_cm: np.ndarray
    home_error_cm: np.ndarray

    def summary(self) -> dict[str, dict[str, float]]:
        return {"target_error_cm": mean_std(self.target_error_cm), "initial_error_cm": mean_std(self.home_error_cm)}


@dataclass
class SynergySet(_Arrays):
    """L spatiotemporal synergies W (2MT x L), activations H (L x N), R^2 of X ~ W H."""

    W: np.ndarray
    H: np.ndarray
    r2: float

    @property
    def n_synergies(self) -> int:
        return int(self.W.shape[1])


@dataclass
class ExtractionResult(_Arrays):
    """X (2MT x N), synergy sets for L = 1..L_max and the R^2 curve (index L-1)."""

    X: np.ndarray
    r2_curve: np.ndarray
    synergies: dict[int, SynergySet] = field(default_factory=dict)

    def arrays(self) -> dict[str, np.ndarray]:
        out = {"X": self.X, "r2_curve": self.r2_curve}
        for n, s in self.synergies.items():
            out[f"W{n}"], out[f"H{n}"] = s.W, s.H
        return out

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> "ExtractionResult":
        r2 = np.asarray(arrays["r2_curve"])
        sets = {int(k[1:]): SynergySet(W=np.asarray(arrays[k]), H=np.asarray(arrays[f"H{k[1:]}"]), r2=float(r2[int(k[1:]) - 1])) for k in arrays if k.startswith("W")}
        return cls(X=np.asarray(arrays["X"]), r2_curve=r2, synergies=dict(sorted(sets.items())))

    def repertory(self, n_synergies: int) -> np.ndarray:
        """W with n_synergies columns (0 gives an empty 2MT x 0 matrix)."""
        if n_synergies == 0:
            return np.zeros((self.X.shape[0], 0))
        if n_synergies not in self.synergies:
            raise ValueError(f"n_synergies={n_synergies} not extracted (have 1..{max(self.synergies)})")
        return self.synergies[n_synergies].W


@dataclass
class GeneralizationResult(_Arrays):
    """CMA-ES per target over R repeats: h (R,N,L'), torques (R,N,T,7), hand (R,N,T+1,3),
    errors (R,N) in cm, and the search's progress: the best sample's return G and target
    error per generation (R,G,N; NaN after a search stopped), h of the mean at
    ``snapshot_generations`` (R,N,S,L'; a stopped search keeps its last mean) and the
    generations each search ran (R,N; NaN where not known: a replayed converged search)."""

    targets: np.ndarray
    h: np.ndarray
    torques: np.ndarray
    hand: np.ndarray
    target_error_cm: np.ndarray
    home_error_cm: np.ndarray
    fitness_history: np.ndarray
    error_history_cm: np.ndarray
    mean_snapshots: np.ndarray
    snapshot_generations: list[int]
    n_synergies: list[int]
    generations: int
    search_generations: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))

    def summary(self) -> dict[str, dict[str, float]]:
        return {"target_error_cm": mean_std(self.target_error_cm), "initial_error_cm": mean_std(self.home_error_cm)}


@dataclass
class SweepResult(_Arrays):
    """Error maps over (L_h, L_s): mean and s.d. over repeats x targets, per cell."""

    lh_values: list[int]
    ls_values: list[int]
    target_error_mean: np.ndarray
    target_error_std: np.ndarray
    home_error_mean: np.ndarray
    home_error_std: np.ndarray
    cell_errors_cm: np.ndarray  # (len lh, len ls, R, N) target errors; NaN where L' = 0
    cell_home_errors_cm: np.ndarray  # the same at q_initial after t_finish
    # (len lh, len ls, R, N) generations each search ran; NaN where L' = 0 or not known
    cell_generations: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0, 0)))

    def best_cell(self) -> tuple[int, int]:
        i, j = np.unravel_index(np.nanargmin(self.target_error_mean), self.target_error_mean.shape)
        return self.lh_values[i], self.ls_values[j]
