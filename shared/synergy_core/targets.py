"""Target sets (paper eqs 2.4-2.10, 3.1; directions as in the authors' code by default)."""

from __future__ import annotations

import numpy as np

from . import constants
from .params import TaskParams

# Unit direction of target n on each plane as a function of theta_n, per convention.
_DIRECTIONS = {
    "code": {
        "horizontal": lambda s, c: (-s, -c, 0 * s),
        "sagittal": lambda s, c: (-s, 0 * s, -c),
        "frontal": lambda s, c: (0 * s, -s, -c),
        "upper": lambda s, c: (-s, -c, 0 * s),
    },
    "paper": {
        "horizontal": lambda s, c: (s, c, 0 * s),
        "sagittal": lambda s, c: (s, 0 * s, c),
        "frontal": lambda s, c: (0 * s, s, c),
        "upper": lambda s, c: (s, c, 0 * s),
    },
}


def direction_angles(n_directions: int) -> np.ndarray:
    """theta_n = 2 pi n / n_directions."""
    return 2 * np.pi * np.arange(n_directions) / n_directions


def target_positions(task: TaskParams, home: np.ndarray) -> np.ndarray:
    """Targets (N x 3, m, world frame): q_initial + l * direction (+ z for 'upper')."""
    if task.targets is not None:
        return np.asarray(task.targets, dtype=float).reshape(-1, 3)
    th = direction_angles(task.n_directions)
    d = np.stack(_DIRECTIONS[task.direction_convention][task.target_set](np.sin(th), np.cos(th)), axis=1)
    raise_z = constants.UPPER_RAISE if task.target_set == "upper" else 0.0
    out: np.ndarray = np.asarray(home, dtype=float) + constants.TARGET_RADIUS * d + np.array([0.0, 0.0, raise_z])
    return out
