"""The training callback: learning curve, progress, cancel checks and checkpoints."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from ..progress import Reporter
from .checkpoint import save_checkpoint

CANCEL_CHECK_INTERVAL_S = 0.5  # between rollouts too, so a cancel lands within ~a second
# SB3's statistics of the previous update, copied into the row (diagnostics for tuning).
TRAIN_STATS = {
    "train/std": "action_std",
    "train/approx_kl": "approx_kl",
    "train/clip_fraction": "clip_fraction",
    "train/actor_steps": "actor_steps",  # Spinning Up update only: actor steps before the KL stop
}


def _fmt_steps(n: float) -> str:
    return f"{n / 1e6:.1f}M" if n >= 1e5 else f"{n / 1e3:.0f}k"


class TrainingCallback(BaseCallback):
    """Per PPO update: one learning-curve row from the episode infos, a progress report,
    a cancel check, and every ``checkpoint_every`` updates a checkpoint. Every
    ``eval_every`` updates ``eval_fn`` adds the deterministic policy's errors to the row
    (the infos' errors are those of the exploring, noisy policy).

    The row of update k describes the policy that collected rollout k. Checkpoints are
    written at the start of the next rollout, i.e. after ``train()`` of update k, so a
    resumed run loses no update.
    """

    def __init__(
        self,
        total_steps: int,
        reporter: Reporter,
        curve: list[dict[str, float]],
        wall_offset_s: float = 0.0,
        checkpoint_dir: Path | None = None,
        checkpoint_every: int = 10,
        state_fn: Callable[[], dict[str, Any]] | None = None,
        eval_fn: Callable[[], dict[str, float]] | None = None,
        eval_every: int = 10,
    ):
        super().__init__()
        self.total_steps = total_steps
        self.reporter = reporter
        self.curve = curve
        self.wall_offset_s = wall_offset_s
        self.checkpoint_dir = checkpoint_dir
        self.checkpoint_every = checkpoint_every
        self.state_fn = state_fn or dict
        self.eval_fn = eval_fn
        self.eval_every = eval_every
        self._t0 = time.monotonic()
        self._last_check = 0.0
        self._last_saved = len(curve)
        self._episodes: list[tuple[float, float, float]] = []

    def wall_s(self) -> float:
        return self.wall_offset_s + time.monotonic() - self._t0

    def _check(self) -> None:
        self._last_check = time.monotonic()
        self.reporter.check()

    def _on_rollout_start(self) -> None:
        self._check()
        due = len(self.curve) - self._last_saved >= self.checkpoint_every
        if self.checkpoint_dir is not None and due:
            self.save()
        self._episodes = []

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            if "episode" in info:
                self._episodes.append((info["episode"]["r"], info["target_error_cm"], info["home_error_cm"]))
        if time.monotonic() - self._last_check >= CANCEL_CHECK_INTERVAL_S:
            self._check()
        return True

    def _on_rollout_end(self) -> None:
        if not self._episodes:
            return
        r, target, home = np.mean(np.array(self._episodes), axis=0)
        row = {
            "steps": int(self.num_timesteps),
            "mean_return": float(r),
            "target_error_cm": float(target),
            "home_error_cm": float(home),
            "wall_s": round(self.wall_s(), 3),
        }
        logged = self.model.logger.name_to_value
        row.update({name: float(logged[key]) for key, name in TRAIN_STATS.items() if key in logged})
        if self.eval_fn is not None and len(self.curve) % self.eval_every == 0:
            row.update(self.eval_fn())
        self.curve.append(row)
        message = f"PPO {_fmt_steps(row['steps'])}/{_fmt_steps(self.total_steps)} steps, reach {row['target_error_cm']:.2f} cm, home {row['home_error_cm']:.2f} cm"
        self.reporter(row["steps"] / self.total_steps, message, row)
        self._check()

    def save(self) -> Path:
        """Checkpoint now (weights, optimizer, step count, curve, wall time)."""
        assert self.checkpoint_dir is not None
        self._last_saved = len(self.curve)
        state = {**self.state_fn(), "learning_curve": self.curve, "wall_s": self.wall_s()}
        return save_checkpoint(self.checkpoint_dir, self.model, state)
