"""Figures of the paper (the paper's figures) as PNG bytes, from the result objects every step returns.

Pure functions: each takes arrays or result dataclasses plus a few plain arguments and
returns the bytes of one PNG. They draw on ``matplotlib.figure.Figure`` with an Agg
canvas and never import pyplot, so there is no figure registry, nothing to close and no
backend switch; each call renders under Matplotlib's default style plus ours
(``_common.STYLE``), so the bytes do not depend on the user's matplotlibrc.
Nothing here runs physics: ``cma_progress_png`` takes a ``simulate_hand`` callable.
"""

from .curves import learning_curve_png, r2_curve_png
from .maps import error_map_png, error_maps_png
from .search import cma_progress_png
from .synergy_plots import activity_vs_direction_png, synergy_waveforms_png
from .table import table_png
from .trajectories import hand_trajectories_png, hand_trajectories_sets_png

__all__ = [
    "activity_vs_direction_png",
    "cma_progress_png",
    "error_map_png",
    "error_maps_png",
    "hand_trajectories_png",
    "hand_trajectories_sets_png",
    "learning_curve_png",
    "r2_curve_png",
    "synergy_waveforms_png",
    "table_png",
]
