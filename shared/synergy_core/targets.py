"""Target sets (paper eqs 2.4-2.10, 3.1; directions as in the authors' code by default),
and the two validation sets of spec §3 (lower, tilted)."""

from __future__ import annotations

import numpy as np

from . import constants
from .params import TaskParams

_HALF_SQRT2 = float(np.sqrt(0.5))
# Height of each plane's circle above q_initial (m): upper above, lower below (spec §3).
_RAISE = {"upper": constants.UPPER_RAISE, "lower": -constants.UPPER_RAISE}

# Unit direction of target n on each plane as a function of theta_n, per convention.
_DIRECTIONS = {
    "code": {
        "horizontal": lambda s, c: (-s, -c, 0 * s),
        "sagittal": lambda s, c: (-s, 0 * s, -c),
        "frontal": lambda s, c: (0 * s, -s, -c),
        "upper": lambda s, c: (-s, -c, 0 * s),
        "lower": lambda s, c: (-s, -c, 0 * s),
        "tilted": lambda s, c: (-s, -c * _HALF_SQRT2, -c * _HALF_SQRT2),
    },
    "paper": {
        "horizontal": lambda s, c: (s, c, 0 * s),
        "sagittal": lambda s, c: (s, 0 * s, c),
        "frontal": lambda s, c: (0 * s, s, c),
        "upper": lambda s, c: (s, c, 0 * s),
        "lower": lambda s, c: (s, c, 0 * s),
        "tilted": lambda s, c: (s, c * _HALF_SQRT2, c * _HALF_SQRT2),
    },
}


def direction_angles(n_directions: int) -> np.ndarray:
    """theta_n = 2 pi n / n_directions."""
    return 2 * np.pi * np.arange(n_directions) / n_directions


def target_positions(task: TaskParams, home: np.ndarray) -> np.ndarray:
    """Targets (N x 3, m, world frame): q_initial + l * direction (+ z for 'upper', - z for
    'lower')."""
    if task.targets is not None:
        return np.asarray(task.targets, dtype=float).reshape(-1, 3)
    th = direction_angles(task.n_directions)
    d = np.stack(_DIRECTIONS[task.direction_convention][task.target_set](np.sin(th), np.cos(th)), axis=1)
    raise_z = _RAISE.get(task.target_set, 0.0)
    out: np.ndarray = np.asarray(home, dtype=float) + constants.TARGET_RADIUS * d + np.array([0.0, 0.0, raise_z])
    return out
