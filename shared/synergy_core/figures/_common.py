"""Shared plumbing: a fresh Agg-backed Figure, a fixed style, PNG bytes out."""

from __future__ import annotations

import functools
import io
from collections.abc import Callable
from typing import Any, Literal, ParamSpec

import matplotlib.style
import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

DPI = 100
STYLE = {
    "font.size": 9,
    "axes.titlesize": 10,
    "axes.labelsize": 9,
    "legend.fontsize": 8,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "figure.titlesize": 12,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "image.cmap": "viridis",
}
AXES = ("x", "y", "z")

P = ParamSpec("P")


def renders(fn: Callable[P, bytes]) -> Callable[P, bytes]:
    """Run a figure function under Matplotlib's default style plus STYLE (restored after)."""

    @functools.wraps(fn)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> bytes:
        with matplotlib.style.context(["default", STYLE]):
            return fn(*args, **kwargs)

    return wrapper


def new_figure(width: float, height: float, layout: Literal["constrained", "compressed", "tight"] | None = "constrained") -> Figure:
    """A Figure with its own Agg canvas (no pyplot, nothing global to close)."""
    fig = Figure(figsize=(width, height), dpi=DPI, layout=layout)
    FigureCanvasAgg(fig)
    return fig


def to_png(fig: Figure) -> bytes:
    """PNG bytes (no software/time metadata, so equal inputs give equal bytes)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, metadata={"Software": None})
    return buf.getvalue()


def message_axes(ax: Axes, text: str) -> None:
    """An empty panel saying why it is empty."""
    ax.set_axis_off()
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, color="0.4")


def direction_colors(n: int) -> np.ndarray:
    """One colour per target direction, cyclic so neighbours on the circle look alike."""
    from matplotlib import colormaps

    return colormaps["hsv"](np.arange(n) / max(n, 1) * 0.92)


def equal_3d(ax: Any, points: np.ndarray, margin: float = 0.08) -> None:
    """Equal scale on x, y, z around the points (k, 3), so circles stay circles."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    pts = pts[np.isfinite(pts).all(axis=1)]
    if len(pts) == 0:
        return
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre, half = (lo + hi) / 2, max(float((hi - lo).max()) / 2, 1e-3) * (1 + margin)
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1, 1, 1), zoom=0.88)  # room for the axis labels inside the panel


def fmt_mean_std(value: Any) -> str:
    """'m ± s' from {"mean", "std"}, a number, or None."""
    if value is None:
        return "–"
    if isinstance(value, dict):
        m, s = value.get("mean"), value.get("std")
        if m is None:
            return "–"
        return f"{m:.3g} ± {s:.3g}" if s is not None else f"{m:.3g}"
    return f"{float(value):.3g}"


def plain_log(axis: Any) -> None:
    """Log-axis labels as plain numbers (0.5, 1, 10) instead of powers of ten."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(NullFormatter())
