"""CMA-ES progress: best-sample error and return per generation, and the hand paths that
the search mean gives at chosen generations."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np
from matplotlib import colormaps
from matplotlib.colors import LogNorm, Normalize
from matplotlib.cm import ScalarMappable

from .. import constants
from ..results import GeneralizationResult
from ..synergies import decode
from ._common import AXES, equal_3d, message_axes, new_figure, plain_log, renders, to_png
from .trajectories import plane_axes

if TYPE_CHECKING:
    from matplotlib.axes import Axes

SimulateHand = Callable[[np.ndarray], np.ndarray]


def _band(ax: Axes, history: np.ndarray, label: str, log: bool) -> None:
    """Median, interquartile and min-max over all searches of history (R,G,N) per generation."""
    r, g, n = history.shape
    flat = np.moveaxis(history, 1, 0).reshape(g, r * n)
    if log:
        flat = np.where(flat > 0, flat, np.nan)
    gens = np.arange(1, g + 1)
    q = np.nanpercentile(flat, [0, 25, 50, 75, 100], axis=1)
    ax.fill_between(gens, q[0], q[4], color="C0", alpha=0.15, lw=0, label="min–max")
    ax.fill_between(gens, q[1], q[3], color="C0", alpha=0.35, lw=0, label="25–75 %")
    ax.plot(gens, q[2], color="C0", lw=1.6, label="median")
    ax.set_xscale("log")
    ax.set_xlim(1, max(g, 2))
    plain_log(ax.xaxis)
    if log:
        ax.set_yscale("log")
        plain_log(ax.yaxis)
    ax.set_ylabel(label)


def snapshot_hands(
    result: GeneralizationResult,
    W: np.ndarray,
    simulate_hand: SimulateHand,
    targets: Sequence[int],
    repeat: int,
    snaps: Sequence[int],
    split: bool = True,
) -> np.ndarray:
    """Hand paths (K, S, T+1, 3) of the CMA mean at snapshot indices ``snaps`` for the given targets."""
    h = np.asarray(result.mean_snapshots)[repeat][np.ix_(list(targets), list(snaps))]  # (K, S, L')
    k, s, n_syn = h.shape
    torques = np.clip(decode(W, h.reshape(k * s, n_syn), split=split), -1.0, 1.0)
    hand = np.asarray(simulate_hand(torques), dtype=float)
    return hand.reshape(k, s, *hand.shape[1:])


@renders
def cma_progress_png(
    result: GeneralizationResult,
    W: np.ndarray,
    simulate_hand: SimulateHand,
    targets_to_show: Sequence[int] = (0,),
    *,
    repeat: int = 0,
    generations: Sequence[int] | None = None,
    home: np.ndarray | None = None,
    view: str = "3d",
    t_target: int | None = constants.TARGET_STEP,
    title: str = "CMA-ES progress",
    split: bool = True,
) -> bytes:
    """Left: best-sample target error (cm, log) and return per generation, median and bands
    over every repeat x target. Right, one panel per index in ``targets_to_show``: the hand
    path decoded from the CMA mean at each of ``generations`` (default: every snapshot),
    coloured by generation, plus the search's final answer (``result.hand``).

    ``W`` (2MT, L') is the repertory the search used; ``simulate_hand(torques (B,T,7)) ->
    hand (B,T+1,3)`` runs them (e.g. ``simulate_controls(sims.sim, sims.kin, a).hand``).
    ``view`` is "3d" or "plane" (2-D, on the plane the targets span); ``split`` as the
    body's controls (``synergies.decode``).
    """
    if view not in ("3d", "plane"):
        raise ValueError(f"view must be '3d' or 'plane', got {view!r}")
    W = np.asarray(W, float)
    snaps_h = np.asarray(result.mean_snapshots)
    if snaps_h.size and W.shape[1] != snaps_h.shape[-1]:
        raise ValueError(f"W has {W.shape[1]} synergies but the search used {snaps_h.shape[-1]}")
    targets = np.asarray(result.targets, float)
    shown = [int(t) for t in targets_to_show]
    if any(not 0 <= t < len(targets) for t in shown):
        raise ValueError(f"targets_to_show {shown} out of range 0..{len(targets) - 1}")
    if not 0 <= repeat < snaps_h.shape[0]:
        raise ValueError(f"repeat {repeat} out of range 0..{snaps_h.shape[0] - 1}")
    gens_all = list(result.snapshot_generations)
    wanted = gens_all if generations is None else [g for g in generations if g in gens_all]
    snap_idx = [gens_all.index(g) for g in wanted]

    k = max(len(shown), 1)
    fig = new_figure(4.6 + 4.2 * k, 6.4)
    gs = fig.add_gridspec(2, 1 + k, width_ratios=[1.1] + [1] * k)
    ax_err, ax_ret = fig.add_subplot(gs[0, 0]), fig.add_subplot(gs[1, 0])
    err, fit = np.asarray(result.error_history_cm, float), np.asarray(result.fitness_history, float)
    if err.ndim == 3 and err.shape[1] > 0:
        _band(ax_err, err, "best-sample target error (cm)", log=True)
        ax_err.axhline(1.0, color="0.3", ls="--", lw=1, label="1 cm")
        _band(ax_ret, fit, "best-sample return G", log=False)
        ax_ret.set_xlabel("generation")
        for g in wanted:
            for a in (ax_err, ax_ret):
                a.axvline(g, color="0.6", lw=0.6, ls=":")
        ax_err.legend(loc="upper right", fontsize=7)
        ax_err.set_title(f"best sample per generation ({err.shape[0]} repeats × {err.shape[2]} targets)", fontsize=9)
    else:
        message_axes(ax_err, "no per-generation history kept")
        message_axes(ax_ret, "")

    cmap = colormaps["plasma"]
    norm = LogNorm(min(wanted), max(wanted)) if len(wanted) > 1 and min(wanted) > 0 else Normalize(0, max(wanted or [1]))
    hands = snapshot_hands(result, W, simulate_hand, shown, repeat, snap_idx, split) if shown and snap_idx else None
    i, j = plane_axes(targets)
    for c, n in enumerate(shown):
        if view == "3d":
            ax = fig.add_subplot(gs[:, 1 + c], projection="3d")
            ax.computed_zorder = False  # draw order as given: paths over the answer, markers on top
        else:
            ax = fig.add_subplot(gs[:, 1 + c])
        pts = [targets, np.asarray(result.hand)[repeat, n]]
        proj = (lambda p: p.T) if view == "3d" else (lambda p: (p[..., i], p[..., j]))  # noqa: E731
        final = np.asarray(result.hand)[repeat, n]
        err_n = float(np.asarray(result.target_error_cm)[repeat, n])
        ax.plot(*proj(final), color="k", lw=2.2, alpha=0.35, zorder=1, label=f"answer ({err_n:.2f} cm)")
        if hands is not None:
            for s, g in enumerate(wanted):
                ax.plot(*proj(hands[c, s]), color=cmap(norm(g)), lw=1.3, zorder=2)
            pts.append(hands[c].reshape(-1, 3))
        others = np.delete(targets, n, axis=0)
        if len(others):
            ax.scatter(*proj(others), marker="x", s=20, color="0.6", label="other targets")
        ax.scatter(*proj(targets[n]), marker="X", s=90, color="tab:green", edgecolor="k", zorder=5, label=f"target {n}")
        if t_target is not None and 0 <= t_target < final.shape[0]:
            ax.scatter(*proj(final[t_target]), marker="o", s=22, color="k", zorder=5, label=f"answer at step {t_target}")
        if home is not None:
            home = np.asarray(home, float)
            ax.scatter(*proj(home), marker="*", s=110, color="k", zorder=5, label="home")
            pts.append(home[None])
        if view == "3d":
            ax.set_xlabel("x (m)")
            ax.set_ylabel("y (m)")
            ax.set_zlabel("z (m)")
            ax.tick_params(labelsize=7, pad=0)
            equal_3d(ax, np.concatenate([p.reshape(-1, 3) for p in pts]))
        else:
            ax.set_xlabel(f"{AXES[i]} (m)")
            ax.set_ylabel(f"{AXES[j]} (m)")
            ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"target {n}, repeat {repeat}: mean of the search")
        ax.legend(loc="upper left", fontsize=7)
    if shown and wanted:
        sm = ScalarMappable(norm=norm, cmap=cmap)
        bar = fig.colorbar(sm, ax=fig.axes[2:], orientation="horizontal", shrink=0.6, aspect=40, pad=0.02)
        bar.set_label("generation of the CMA mean")
        bar.set_ticks(wanted, labels=[str(g) for g in wanted])
        bar.minorticks_off()
    L = W.shape[1]
    fig.suptitle(f"{title}  (L' = {L}, {result.generations} generations)")
    return to_png(fig)
