"""Learning curves (return and reach errors vs environment steps) and R^2 vs L."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ._common import message_axes, new_figure, plain_log, renders, to_png

PANELS = (
    ("mean_return", "mean return G", False),
    ("target_error_cm", "target error (cm)", True),
    ("home_error_cm", "home error (cm)", True),
)


def _column(curve: Sequence[Mapping[str, float]], key: str) -> np.ndarray:
    return np.array([np.nan if row.get(key) is None else float(row[key]) for row in curve], dtype=float)


@renders
def learning_curve_png(
    curves: Mapping[str, Sequence[Mapping[str, float]]],
    title: str = "Learning progress",
    *,
    reference_cm: float | None = 1.0,
) -> bytes:
    """Mean return and reach errors (target, home; cm, log scale) vs environment steps.

    ``curves`` maps a policy name to its ``TrainResult.learning_curve`` (dicts with
    "steps", "mean_return", "target_error_cm", "home_error_cm"). A dashed line marks
    ``reference_cm`` on the error panels (None: no line).
    """
    fig = new_figure(14.0, 4.3)
    axes = fig.subplots(1, 3)
    if not any(len(c) for c in curves.values()):
        for ax in axes:
            message_axes(ax, "no learning-curve points")
        fig.suptitle(title)
        return to_png(fig)
    for name, curve in curves.items():
        steps = _column(curve, "steps")
        order = np.argsort(steps, kind="stable")
        for ax, (key, _, log) in zip(axes, PANELS):
            y = _column(curve, key)[order]
            if log:
                y = np.where(y > 0, y, np.nan)
            ax.plot(steps[order], y, marker="o" if len(curve) < 30 else None, ms=3, lw=1.4, label=name)
    for ax, (key, label, log) in zip(axes, PANELS):
        if not any(np.isfinite(_column(curve, key)).any() for curve in curves.values()):
            # A curve read back from a progress log carries no return, for one.
            message_axes(ax, f"no {label} in these curves")
            continue
        ax.set_xlabel("environment steps")
        ax.set_ylabel(label)
        ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 3), useMathText=True)
        if log:
            if reference_cm is not None:
                ax.axhline(reference_cm, color="0.3", ls="--", lw=1, label=f"{reference_cm:g} cm")
            ax.set_yscale("log")
            plain_log(ax.yaxis)
    axes[0].set_title("return")
    axes[1].set_title("error to the target at t_target")
    axes[2].set_title("error to home at t_finish")
    handles, labels = axes[1].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=min(len(labels), 6), frameon=False)
    fig.suptitle(title)
    return to_png(fig)


def first_reaching(r2: np.ndarray, threshold: float) -> int | None:
    """Smallest L (1-based) with R^2 >= threshold, or None."""
    hits = np.flatnonzero(np.asarray(r2, float) >= threshold)
    return int(hits[0]) + 1 if hits.size else None


@renders
def r2_curve_png(
    curves: Mapping[str, np.ndarray],
    title: str = "Variance accounted for by L synergies",
    *,
    threshold: float = 0.95,
) -> bytes:
    """R^2 vs number of synergies L = 1..L_max (``ExtractionResult.r2_curve``), one line per
    policy, with the paper's threshold line; the legend gives the first L reaching it."""
    fig = new_figure(6.4, 4.6)
    ax = fig.add_subplot()
    lmax, lo = 1, threshold
    for name, r2 in curves.items():
        r2 = np.asarray(r2, dtype=float).ravel()
        if r2.size == 0:
            continue
        ls = np.arange(1, r2.size + 1)
        first = first_reaching(r2, threshold)
        ax.plot(ls, r2, marker="o", ms=4, lw=1.5, label=f"{name} (R² ≥ {threshold:g} at L = {first if first else '–'})")
        lmax, lo = max(lmax, r2.size), min(lo, float(np.nanmin(r2)))
    ax.axhline(threshold, color="0.3", ls="--", lw=1, label=f"R² = {threshold:g}")
    ax.set_xticks(np.arange(1, lmax + 1))
    ax.set_xlim(0.6, lmax + 0.4)
    ax.set_ylim(max(lo - 0.05, -0.05) if np.isfinite(lo) else 0.0, 1.005)
    ax.set_xlabel("number of synergies L")
    ax.set_ylabel("R²")
    ax.legend(loc="lower right")
    ax.set_title(title)
    return to_png(fig)
