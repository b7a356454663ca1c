"""Hand paths in 3-D with targets and the start (home) position, plus 2-D projections."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from .. import constants
from ._common import AXES, direction_colors, equal_3d, new_figure, renders, to_png

# (horizontal axis, vertical axis, panel title) of the three projections
PROJECTIONS = ((0, 1, "top view (x-y)"), (0, 2, "side view (x-z)"), (1, 2, "front view (y-z)"))


def _check(hand: np.ndarray, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    hand, targets = np.asarray(hand, dtype=float), np.asarray(targets, dtype=float)
    if hand.ndim != 3 or hand.shape[-1] != 3 or targets.shape != (hand.shape[0], 3):
        raise ValueError(f"need hand (N,T+1,3) and targets (N,3), got {hand.shape} and {targets.shape}")
    return hand, targets


def draw_paths_3d(ax: Any, hand: np.ndarray, targets: np.ndarray, home: np.ndarray | None, t_target: int | None, colors: np.ndarray | None = None, linewidth: float = 1.2) -> None:
    """Paths coloured by target, targets as crosses, the hand at t_target as dots, home as a star."""
    colors = direction_colors(len(hand)) if colors is None else colors
    for path, c in zip(hand, colors):
        ax.plot(path[:, 0], path[:, 1], path[:, 2], color=c, lw=linewidth)
    ax.scatter(*targets.T, marker="x", s=30, c=colors, depthshade=False, label="target")
    if t_target is not None and 0 <= t_target < hand.shape[1]:
        ax.scatter(*hand[:, t_target].T, marker="o", s=10, c=colors, depthshade=False, label=f"hand at step {t_target}")
    if home is not None:
        ax.scatter(*np.asarray(home, float), marker="*", s=110, c="k", depthshade=False, label="home")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.tick_params(labelsize=7, pad=0)
    equal_3d(ax, np.concatenate([hand.reshape(-1, 3), targets] + ([np.reshape(home, (1, 3))] if home is not None else [])))


def draw_paths_2d(ax: Any, hand: np.ndarray, targets: np.ndarray, home: np.ndarray | None, i: int, j: int, t_target: int | None, colors: np.ndarray | None = None) -> None:
    colors = direction_colors(len(hand)) if colors is None else colors
    for path, c in zip(hand, colors):
        ax.plot(path[:, i], path[:, j], color=c, lw=1.0)
    ax.scatter(targets[:, i], targets[:, j], marker="x", s=30, c=colors, zorder=3)
    if t_target is not None and 0 <= t_target < hand.shape[1]:
        ax.scatter(hand[:, t_target, i], hand[:, t_target, j], marker="o", s=10, c=colors, zorder=3)
    if home is not None:
        ax.scatter([home[i]], [home[j]], marker="*", s=110, c="k", zorder=4)
    ax.set_xlabel(f"{AXES[i]} (m)")
    ax.set_ylabel(f"{AXES[j]} (m)")
    ax.set_aspect("equal", adjustable="datalim")


def plane_axes(targets: np.ndarray) -> tuple[int, int]:
    """The two world axes the targets spread over most (their plane), in x, y, z order."""
    spread = np.ptp(np.asarray(targets, float), axis=0)
    i, j = sorted(np.argsort(spread)[-2:].tolist())
    return i, j


@renders
def hand_trajectories_png(
    hand: np.ndarray,
    targets: np.ndarray,
    home: np.ndarray | None = None,
    title: str = "Hand trajectories",
    *,
    t_target: int | None = constants.TARGET_STEP,
    projections: bool = True,
) -> bytes:
    """Hand paths (N,T+1,3) to targets (N,3) in 3-D; with ``projections`` also the three 2-D views.

    Each target has its colour (cyclic over the directions); crosses are targets, dots the
    hand at step ``t_target`` (None: no dots), the star the home position.
    """
    hand, targets = _check(hand, targets)
    home = None if home is None else np.asarray(home, float)
    colors = direction_colors(len(hand))
    fig = new_figure(15.5 if projections else 5.5, 4.4 if projections else 5.0)
    n_panels = 4 if projections else 1
    gs = fig.add_gridspec(1, n_panels, width_ratios=[1.3] + [1] * (n_panels - 1))
    ax = fig.add_subplot(gs[0, 0], projection="3d")
    draw_paths_3d(ax, hand, targets, home, t_target, colors)
    ax.set_title("3-D")
    if projections:
        for k, (i, j, name) in enumerate(PROJECTIONS, start=1):
            a = fig.add_subplot(gs[0, k])
            draw_paths_2d(a, hand, targets, home, i, j, t_target, colors)
            a.set_title(name)
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=3, frameon=False)
    fig.suptitle(f"{title}  (N = {len(hand)})")
    return to_png(fig)


@renders
def hand_trajectories_sets_png(
    sets: Mapping[str, tuple[np.ndarray, np.ndarray]],
    home: np.ndarray | None = None,
    title: str = "Hand trajectories on every target plane",
    *,
    t_target: int | None = constants.TARGET_STEP,
) -> bytes:
    """Several target sets (name -> (hand (N,T+1,3), targets (N,3))) side by side:
    a 3-D view on top and, below, the projection on the plane the set's targets span."""
    if not sets:
        raise ValueError("no target sets to draw")
    home = None if home is None else np.asarray(home, float)
    k = len(sets)
    fig = new_figure(4.1 * k, 8.0)
    gs = fig.add_gridspec(2, k, height_ratios=[1.15, 1])
    ax3: Any = None
    for c, (name, (hand, targets)) in enumerate(sets.items()):
        hand, targets = _check(hand, targets)
        colors = direction_colors(len(hand))
        ax3 = fig.add_subplot(gs[0, c], projection="3d")
        draw_paths_3d(ax3, hand, targets, home, t_target, colors)
        ax3.set_title(f"{name} (N = {len(hand)})")
        i, j = plane_axes(targets)
        a = fig.add_subplot(gs[1, c])
        draw_paths_2d(a, hand, targets, home, i, j, t_target, colors)
        a.set_title(f"{name}: {AXES[i]}-{AXES[j]} plane")
    handles, labels = ax3.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=3, frameon=False)
    fig.suptitle(title)
    return to_png(fig)
