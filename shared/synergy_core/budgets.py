"""What an experiment preset spends and which cells it sweeps: plain data, importing
nothing heavy, so the job service can price an experiment before accepting it
(``synergy_core.cost``) without loading the science. ``experiment.plan`` builds its plan
from the same numbers."""

from __future__ import annotations

from . import choices

TRAINED_SETS = ("horizontal", "sagittal")
ALL_SETS = ("horizontal", "sagittal", "frontal", "upper")
NEW_SETS = ("frontal", "upper")

# Per experiment preset: the training preset and the CMA-ES / sweep budgets. "smoke" is
# sized to finish in minutes on 2 cores; "fast" and "paper" run the paper's full budgets
# (500 generations, 3 repeats, L_h, L_s = 0..8) and differ in how the policies are trained.
# "demo" loads the shipped policies and searches only the paper's cells of the new planes
# (500 generations, one repeat): the paper's headline in minutes.
# ``cells``: "grid" sweeps every set over 0..grid_max; "paper" sweeps the new sets over the
# L_h and L_s values of the paper's cells (and 0) only.
# ``map_rule``: "paper" runs every search 500 generations from 0; "converged" (fast) ends a
# search once it has converged and starts a map's cells from their neighbours' answers
# (CMAParams.stop / init; docs/performance.md measures it). The admission cost prices
# every preset at 500 generations, an upper bound for "converged".
_FULL = {"generations": 500, "repeats": 3, "grid_max": 8, "arm_transfer": True, "nmf_max_iter_r2": choices.NMF_MAX_ITER_R2,
         "shipped": False, "cells": "grid", "map_rule": "paper"}
EXPERIMENT_PRESETS: dict[str, dict] = {
    # smoke also fits its R^2 curve with fewer NMF iterations (its barely trained policies'
    # torques make coordinate descent crawl); the others keep the code's 10 000.
    "smoke": _FULL | {"train_preset": "smoke", "generations": 40, "repeats": 1, "grid_max": 2, "arm_transfer": False, "nmf_max_iter_r2": 1000},
    # demo never trains: it runs the arm transfer only when those arms' policies are shipped.
    "demo": _FULL | {"train_preset": "fast", "repeats": 1, "shipped": True, "cells": "paper", "arm_transfer": "if shipped"},
    "fast": _FULL | {"train_preset": "fast", "map_rule": "converged"},
    "paper": _FULL | {"train_preset": "paper"},
}

# Table 3's synergy rows: the paper's (L_h, L_s) cells on each new target set.
PAPER_CELLS = {"frontal": [(5, 4), (5, 0), (0, 8)], "upper": [(5, 5), (8, 0), (0, 6)]}
# Figure 7: synergies of the shorter and longer arms on the original arm, frontal targets.
TRANSFER_CELL = (4, 4)
TRANSFER_ARMS = ("shorter", "longer")


def reported_cells(target_set: str, grid_max: int) -> list[tuple[int, int]]:
    """The paper's cells on this set, clipped to the grid (small presets sweep less)."""
    return [(min(lh, grid_max), min(ls, grid_max)) for lh, ls in PAPER_CELLS.get(target_set, [])]


def sweep_values(target_set: str, grid_max: int, cells_mode: str) -> tuple[list[int], list[int]]:
    """The L_h and L_s values one set's map sweeps: the whole grid, or the paper's cells."""
    if cells_mode == "grid":
        return list(range(grid_max + 1)), list(range(grid_max + 1))
    cells = reported_cells(target_set, grid_max)
    lh, ls = (sorted({0} | {c[i] for c in cells}) for i in (0, 1))
    return lh, ls
