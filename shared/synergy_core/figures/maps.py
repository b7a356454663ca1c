"""Error maps: mean target error (cm) over (L_h rows, L_s columns)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from matplotlib import colormaps
from matplotlib.colors import LogNorm, Normalize
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle
from matplotlib.ticker import NullFormatter

from ..results import SweepResult
from ._common import new_figure, renders, to_png

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from matplotlib.image import AxesImage

Cell = tuple[int, int]
BEST, PAPER = "red", "white"
# rows: the first repertory (horizontal policy), columns: the second (sagittal policy)
AXIS_LABELS = ("$L_h$ (horizontal-policy synergies)", "$L_s$ (sagittal-policy synergies)")


def _norm(maps: list[np.ndarray], log: bool) -> Normalize:
    vals = np.concatenate([np.asarray(m, float).ravel() for m in maps])
    vals = vals[np.isfinite(vals)]
    if vals.size == 0:
        return Normalize(0, 1)
    lo, hi = float(vals.min()), float(vals.max())
    if log and lo > 0 and hi > lo:
        return LogNorm(lo, hi)
    return Normalize(lo, hi if hi > lo else lo + 1)


def _cell_index(sweep: SweepResult, cell: Cell | None) -> tuple[int, int] | None:
    if cell is None:
        return None
    lh, ls = cell
    if lh not in sweep.lh_values or ls not in sweep.ls_values:
        return None
    return sweep.lh_values.index(lh), sweep.ls_values.index(ls)


def _best_index(sweep: SweepResult) -> tuple[int, int] | None:
    m = np.asarray(sweep.target_error_mean, float)
    if not np.isfinite(m).any():
        return None
    i, j = np.unravel_index(np.nanargmin(m), m.shape)
    return int(i), int(j)


def draw_map(ax: Axes, sweep: SweepResult, norm: Normalize, paper_cell: Cell | None, labels: tuple[str, str] | None = None, *, annotate: bool = True, show_std: bool = False) -> AxesImage:
    """One heat map on ax; returns the image (for a colour bar)."""
    labels = labels or AXIS_LABELS
    mean = np.asarray(sweep.target_error_mean, float)
    std = np.asarray(sweep.target_error_std, float)
    cmap = colormaps["viridis_r"].with_extremes(bad="0.85")
    im = ax.imshow(np.ma.masked_invalid(mean), origin="lower", cmap=cmap, norm=norm, aspect="equal")
    ax.set_xticks(range(len(sweep.ls_values)), [str(v) for v in sweep.ls_values])
    ax.set_yticks(range(len(sweep.lh_values)), [str(v) for v in sweep.lh_values])
    ax.set_xlabel(labels[1])
    ax.set_ylabel(labels[0])
    ax.grid(False)
    if annotate:
        # font from the cell's size on the page (points per cell)
        bbox = ax.get_position().transformed(ax.figure.transFigure)
        cell_pt = 72 / ax.figure.dpi * min(bbox.width / max(mean.shape[1], 1), bbox.height / max(mean.shape[0], 1))
        size = float(np.clip(cell_pt / (4.2 if show_std else 3.4), 5, 9))
        for (i, j), v in np.ndenumerate(mean):
            if not np.isfinite(v):
                ax.text(j, i, "–", ha="center", va="center", fontsize=size, color="0.3")
                continue
            r, g, b, _ = cmap(norm(v))
            color = "k" if 0.299 * r + 0.587 * g + 0.114 * b > 0.5 else "w"
            text = f"{v:.1f}" if v < 100 else f"{v:.0f}"
            if show_std and np.isfinite(std[i, j]):
                text += f"\n±{std[i, j]:.1f}"
            ax.text(j, i, text, ha="center", va="center", fontsize=size, color=color)
    best = _best_index(sweep)
    if best is not None:
        i, j = best
        ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, ec=BEST, lw=2.2, zorder=4))
    paper = _cell_index(sweep, paper_cell)
    if paper is not None:
        i, j = paper
        ax.add_patch(Rectangle((j - 0.42, i - 0.42), 0.84, 0.84, fill=False, ec=PAPER, lw=1.6, ls="--", zorder=5))
    return im


def _colorbar(fig: Figure, im: AxesImage, axes: Any, norm: Any, **kw: Any) -> None:
    bar = fig.colorbar(im, ax=axes, label="mean target error (cm)", **kw)
    if isinstance(norm, LogNorm):
        nice = np.array([0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 50, 100, 200, 500])
        ticks = nice[(nice >= norm.vmin) & (nice <= norm.vmax)]
        bar.set_ticks(ticks, labels=[f"{t:g}" for t in ticks])  # type: ignore[arg-type]  # matplotlib's stub: set_ticks takes an array too
        bar.ax.yaxis.set_minor_formatter(NullFormatter())


def _legend(fig: Figure, any_paper: bool) -> None:
    handles = [Line2D([], [], marker="s", ls="", mfc="none", mec=BEST, mew=2, ms=11, label="best cell (lowest mean)")]
    if any_paper:
        handles.append(Line2D([], [], marker="s", ls="", mfc="0.6", mec=PAPER, mew=1.5, ms=11, label="paper's cell"))
    handles.append(Line2D([], [], marker="s", ls="", mfc="0.85", mec="0.85", ms=11, label="L' = 0 (no search)"))
    fig.legend(handles=handles, loc="outside lower center", ncols=len(handles), frameon=False)


def _subtitle(sweep: SweepResult) -> str:
    best = _best_index(sweep)
    if best is None:
        return "no finite cell"
    i, j = best
    return f"best $L_h$={sweep.lh_values[i]}, $L_s$={sweep.ls_values[j]}: {sweep.target_error_mean[i, j]:.2f} cm"


@renders
def error_map_png(
    sweep: SweepResult,
    title: str = "Target error over ($L_h$, $L_s$)",
    paper_cell: Cell | None = None,
    *,
    log: bool = True,
    show_std: bool = False,
    labels: tuple[str, str] = AXIS_LABELS,
) -> bytes:
    """Heat map of the mean target error (cm) per cell, values written in, best cell boxed
    in red and ``paper_cell`` (L_h, L_s values, not indices) dashed white; NaN cells grey."""
    n_rows, n_cols = np.shape(sweep.target_error_mean)
    fig = new_figure(2.4 + 0.55 * n_cols, 1.9 + 0.55 * n_rows)
    ax = fig.add_subplot()
    im = draw_map(ax, sweep, _norm([sweep.target_error_mean], log), paper_cell, labels, show_std=show_std)
    _colorbar(fig, im, ax, im.norm, shrink=0.9)
    ax.set_title(_subtitle(sweep), fontsize=9)
    _legend(fig, _cell_index(sweep, paper_cell) is not None)
    fig.suptitle(title)
    return to_png(fig)


@renders
def error_maps_png(
    sweeps: Mapping[str, SweepResult],
    title: str = "Target error over ($L_h$, $L_s$) per target set",
    paper_cells: Mapping[str, Cell] | Cell | None = None,
    *,
    log: bool = True,
    labels: tuple[str, str] = AXIS_LABELS,
) -> bytes:
    """Several maps (name -> SweepResult) side by side on one colour scale. ``paper_cells``
    is one (L_h, L_s) for all maps or a dict name -> (L_h, L_s)."""
    if not sweeps:
        raise ValueError("no sweeps to draw")
    k = len(sweeps)
    n_rows, n_cols = max(np.shape(s.target_error_mean) for s in sweeps.values())
    fig = new_figure(k * (1.0 + 0.45 * n_cols) + 1.2, 2.0 + 0.45 * n_rows)
    axes = np.atleast_1d(fig.subplots(1, k, squeeze=False)[0])
    norm = _norm([s.target_error_mean for s in sweeps.values()], log)
    any_paper, im = False, None
    for ax, (name, sweep) in zip(axes, sweeps.items()):
        cell = paper_cells.get(name) if isinstance(paper_cells, Mapping) else paper_cells
        im = draw_map(ax, sweep, norm, cell, labels)
        any_paper |= _cell_index(sweep, cell) is not None
        ax.set_title(f"{name}\n{_subtitle(sweep)}", fontsize=9)
        if ax is not axes[0]:
            ax.set_ylabel("")
    _colorbar(fig, cast("AxesImage", im), axes[-1], norm, shrink=0.85)  # beside the last map: with fixed aspect a shared bar floats off
    _legend(fig, any_paper)
    fig.suptitle(title)
    return to_png(fig)
