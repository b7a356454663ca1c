"""Synergy waveforms (a+ and a- per joint, or the excitation per muscle, over time) and
activation vs target direction."""

from __future__ import annotations

from typing import TYPE_CHECKING, cast

import numpy as np

from .. import constants
from ..targets import direction_angles
from ._common import message_axes, new_figure, renders, to_png

if TYPE_CHECKING:
    from matplotlib.projections.polar import PolarAxes

POSITIVE, NEGATIVE = "tab:red", "tab:blue"


def split_synergy(W: np.ndarray, n_joints: int = constants.N_JOINTS, split: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """W (2MT, L) -> a+ (L, T, M) and a- (L, T, M): rows t*M + m, a+ block then a- block.
    Excitations (``split=False``): W (MT, L) -> the excitations (L, T, M) and zeros."""
    W = np.asarray(W, dtype=float)
    blocks = 2 if split else 1
    if W.ndim != 2 or W.shape[0] % (blocks * n_joints):
        raise ValueError(f"W must be ({blocks}*T*{n_joints}, L), got {W.shape}")
    if not split:
        excitation = W.T.reshape(-1, W.shape[0] // n_joints, n_joints)
        return excitation, np.zeros_like(excitation)
    half = W.shape[0] // 2
    t = half // n_joints
    pos = W[:half].T.reshape(-1, t, n_joints)
    neg = W[half:].T.reshape(-1, t, n_joints)
    return pos, neg


def _joint_label(name: str) -> str:
    return name.replace("_", "\n", 1)


@renders
def synergy_waveforms_png(
    W: np.ndarray,
    title: str = "Spatiotemporal synergies",
    *,
    dt: float = constants.CONTROL_DT,
    joint_names: tuple[str, ...] = constants.JOINT_NAMES,
    split: bool = True,
) -> bytes:
    """A grid: one column per synergy, one row per joint (``joint_names``: the body's
    labels); in each panel the positive part a+ (up, red) and the negative part a- (drawn
    downward, blue) over time, or for excitations (``split=False``) the excitation alone.
    One y-scale for all panels, so amplitudes compare across synergies and joints."""
    pos, neg = split_synergy(W, len(joint_names), split)
    n_syn, t, m = pos.shape
    if n_syn == 0:
        fig = new_figure(4, 2)
        message_axes(fig.add_subplot(), "no synergies (L = 0)")
        fig.suptitle(title)
        return to_png(fig)
    time = np.arange(t) * dt
    peak = max(float(np.nanmax(np.concatenate([pos.ravel(), neg.ravel()]))), 1e-12)
    # A fixed layout: the constrained solver takes seconds on 56 panels.
    width, height = 1.5 + 1.55 * n_syn, 1.3 + 0.95 * m
    fig = new_figure(width, height, layout=None)
    fig.subplots_adjust(left=1.15 / width, right=1 - 0.15 / width, bottom=0.8 / height, top=1 - 0.55 / height, wspace=0.12, hspace=0.18)
    # Limits set per panel, not shared: sharing 56 axes costs seconds in sibling bookkeeping.
    axes = np.asarray(fig.subplots(m, n_syn, squeeze=False))
    xlim, ylim = (0.0, t * dt), (-1.08 * peak if split else 0.0, 1.08 * peak)
    # Few fixed ticks: tick objects are most of the drawing time here.
    r = float(f"{peak:.1g}") if float(f"{peak:.1g}") <= peak else peak
    xticks, yticks = [0.0, t * dt / 2], [-r, 0.0, r] if split else [0.0, r]
    for l in range(n_syn):
        for j in range(m):
            ax = axes[j, l]
            ax.fill_between(time, 0, pos[l, :, j], fc=POSITIVE, ec=POSITIVE, alpha=0.6, lw=0.5)
            if split:
                ax.fill_between(time, 0, -neg[l, :, j], fc=NEGATIVE, ec=NEGATIVE, alpha=0.6, lw=0.5)
            ax.grid(False)
            ax.set_xticks(xticks, [f"{x:g}" for x in xticks])
            ax.set_yticks(yticks)
            ax.set_xlim(*xlim)
            ax.set_ylim(*ylim)
            ax.tick_params(labelsize=6, length=2, labelbottom=j == m - 1, labelleft=l == 0)
            if j == 0:
                ax.set_title(f"synergy {l + 1}", fontsize=9)
            if l == 0:
                ax.set_ylabel(_joint_label(joint_names[j]), fontsize=7, rotation=0, ha="right", va="center")
            if j == m - 1:
                ax.set_xlabel("time (s)", fontsize=7)
    from matplotlib.patches import Patch

    parts = [(POSITIVE, "positive part a⁺"), (NEGATIVE, "negative part a⁻ (drawn as −a⁻)")] if split else [(POSITIVE, "excitation")]
    fig.legend([Patch(color=c, alpha=0.6) for c, _ in parts], [label for _, label in parts], loc="lower center", ncols=len(parts), frameon=False)
    fig.suptitle(f"{title}  (L = {n_syn}; columns of W, shared scale)")
    return to_png(fig)


@renders
def activity_vs_direction_png(
    H: np.ndarray,
    title: str = "Synergy activity vs target direction",
    *,
    kind: str = "polar",
) -> bytes:
    """Activation of each synergy (H (L,N), column n for target n) against the target
    direction theta_n = 2 pi n / N: ``kind="polar"`` gives one small polar panel per
    synergy, ``kind="line"`` one line per synergy vs theta in degrees."""
    H = np.asarray(H, dtype=float)
    if H.ndim != 2:
        raise ValueError(f"H must be (L, N), got {H.shape}")
    if kind not in ("polar", "line"):
        raise ValueError(f"kind must be 'polar' or 'line', got {kind!r}")
    n_syn, n = H.shape
    theta = direction_angles(n)
    if n_syn == 0 or n == 0:
        fig = new_figure(4, 2)
        message_axes(fig.add_subplot(), "no activations")
        fig.suptitle(title)
        return to_png(fig)
    top = max(float(np.nanmax(H)), 1e-12) * 1.08
    if kind == "line":
        fig = new_figure(8.5, 4.4)
        ax = fig.add_subplot()
        deg = np.append(np.degrees(theta), 360.0)  # theta = 360 repeats target 0, closing the cycle
        for l in range(n_syn):
            ax.plot(deg, np.append(H[l], H[l, 0]), marker="o", ms=3, lw=1.3, label=f"synergy {l + 1}")
        ax.set_xticks(np.arange(0, 361, 45))
        ax.set_xlim(-5, 365)
        ax.set_ylim(0, top)
        ax.set_xlabel("target direction θₙ = 2πn/N (deg)")
        ax.set_ylabel("activation h")
        fig.legend(loc="outside right center", frameon=False)
        ax.set_title(title)
        return to_png(fig)
    rows = -(-n_syn // 4)
    cols = -(-n_syn // rows)
    fig = new_figure(0.4 + 2.9 * cols, 0.6 + 2.9 * rows)
    closed = np.append(theta, theta[:1])
    for l in range(n_syn):
        ax = fig.add_subplot(rows, cols, l + 1, projection="polar")
        ax.plot(closed, np.append(H[l], H[l, :1]), color=f"C{l % 10}", lw=1.5)
        ax.fill(closed, np.append(H[l], H[l, :1]), color=f"C{l % 10}", alpha=0.2)
        ax.scatter(theta, H[l], s=8, color=f"C{l % 10}", zorder=3)
        ax.set_ylim(0, top)
        rt = float(f"{top / 1.08:.1g}")
        ax.set_yticks([rt / 2, rt], [f"{rt / 2:g}", f"{rt:g}"])
        cast("PolarAxes", ax).set_rlabel_position(67.5)  # add_subplot(projection="polar") is typed as Axes
        ax.set_xticks(np.radians(np.arange(0, 360, 45)))
        ax.tick_params(labelsize=7)
        ax.set_title(f"synergy {l + 1}", fontsize=9, pad=14)
    fig.suptitle(f"{title}  (radius: activation h; angle: θₙ = 2πn/N, N = {n})")
    return to_png(fig)
