"""The training callback: learning curve, progress, cancel checks and checkpoints."""

from __future__ import annotations

import base64
import io
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, cast

import numpy as np
import torch as th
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


class LogStdSchedule(BaseCallback):
    """The policy's log sigma as a schedule instead of a learned parameter: before each
    rollout it is set to log_std_init + (log_std_final - log_std_init) t / T, t the steps
    taken and T ``total_steps``. A function of the step count alone, so a resumed run sets
    the same values."""

    def __init__(self, start: float, final: float, total_steps: int):
        super().__init__()
        self.start, self.final, self.total_steps = start, final, total_steps

    def _log_std(self) -> th.Tensor:
        return cast("th.Tensor", self.model.policy.log_std)

    def _init_callback(self) -> None:
        self._log_std().requires_grad_(False)  # Adam skips a parameter with no gradient

    def _on_rollout_start(self) -> None:
        progress = min(1.0, self.num_timesteps / self.total_steps)
        with th.no_grad():
            self._log_std().fill_(self.start + (self.final - self.start) * progress)

    def _on_step(self) -> bool:
        return True


class TailAverage(BaseCallback):
    """The mean of the policy's weights after every update past ``start_step``, which
    becomes the policy at the end of training (tail averaging: the updates' weights wander
    about a better centre than any one of them).

    The post-update weights are seen at the next rollout's start and at the end. A
    checkpoint is written at a rollout's start before this callback adds that update (it
    comes after the ``TrainingCallback`` in the list), so ``state`` there excludes it and a
    resumed run adds it once, as the uninterrupted run did.
    """

    def __init__(self, start_step: int):
        super().__init__()
        self.start_step = start_step
        self.total: dict[str, th.Tensor] = {}
        self.count = 0

    def _add(self) -> None:
        if self.num_timesteps <= self.start_step:
            return
        for name, value in self.model.policy.state_dict().items():
            self.total[name] = self.total.get(name, th.zeros(value.shape, dtype=th.float64)) + value.double()
        self.count += 1

    def _on_rollout_start(self) -> None:
        self._add()

    def _on_step(self) -> bool:
        return True

    def _on_training_end(self) -> None:
        self._add()
        if self.count:
            policy = self.model.policy
            current = policy.state_dict()
            policy.load_state_dict({name: (self.total[name] / self.count).to(value.dtype) for name, value in current.items()})

    def state(self) -> dict[str, Any]:
        """JSON-able: the window's start, the count and the sums (float64 bytes, base64)."""
        sums = {name: base64.b64encode(t.numpy().tobytes()).decode() for name, t in self.total.items()}
        return {"start_step": self.start_step, "count": self.count, "sums": sums}

    def restore(self, state: dict[str, Any] | None, like: dict[str, th.Tensor]) -> None:
        """Take a checkpoint's sums if they are of the same window (a run extended past its
        end averages afresh over its new tail)."""
        if state is None or state["start_step"] != self.start_step:
            return
        self.count = int(state["count"])
        self.total = {name: th.from_numpy(np.frombuffer(base64.b64decode(data), dtype=np.float64).copy()).reshape(like[name].shape) for name, data in state["sums"].items()}


SNAPSHOT_GLOB = "step-*.pt"


def snapshot_paths(directory: Path) -> list[tuple[int, Path]]:
    """(steps, weights file) of every snapshot ``PolicySnapshots`` kept in ``directory``, in
    step order; none when it does not exist."""
    found = Path(directory).glob(SNAPSHOT_GLOB) if Path(directory).is_dir() else []
    return sorted((int(p.stem.split("-")[1]), p) for p in found)


def snapshots_before_the_end(directory: Path, steps: int, curve: list[dict[str, Any]]) -> list[tuple[int, Path, list[dict[str, Any]]]]:
    """(steps, weights file, the run's curve up to it) of each snapshot a run of ``steps``
    steps kept before its end: the one at the end is the run's result."""
    return [(n, path, [point for point in curve if point.get("steps", 0) <= n]) for n, path in snapshot_paths(directory) if n < steps]


class PolicySnapshots(BaseCallback):
    """The policy's weights every ``every_steps`` environment steps, kept (checkpoints are
    pruned and carry the optimizer): ``step-<N>.pt`` (a ``state_dict``, loaded with
    ``weights_only``) with a ``step-<N>.json`` sidecar holding the config, as the shipped
    policies are stored. Along-the-run candidates for selection come from these.

    A snapshot is the raw weights after the update that crossed a multiple of
    ``every_steps``; one crossed by the last update is the returned policy (tail-averaged,
    if the recipe averages). It reads
    the model and writes files, nothing else, so the run goes on bit for bit as without it.
    A resumed run takes up the count where its checkpoint left it.
    """

    def __init__(self, directory: Path, every_steps: int, config: dict[str, Any]):
        super().__init__()
        self.directory, self.every_steps, self.config = Path(directory), every_steps, config
        self._mark = 0

    def _init_callback(self) -> None:
        self.directory.mkdir(parents=True, exist_ok=True)
        self._mark = self.num_timesteps // self.every_steps

    def _on_rollout_start(self) -> None:
        if self.num_timesteps // self.every_steps > self._mark:
            self._mark = self.num_timesteps // self.every_steps
            self.save()

    def _on_training_end(self) -> None:
        # After a TailAverage earlier in the list: the last snapshot is the returned policy.
        self._on_rollout_start()

    def _on_step(self) -> bool:
        return True

    def save(self) -> Path:
        """Write the current weights as ``step-<num_timesteps>.pt`` and its sidecar."""
        import json

        path = self.directory / f"step-{int(self.num_timesteps):012d}.pt"
        buffer = io.BytesIO()
        th.save(self.model.policy.state_dict(), buffer)
        path.write_bytes(buffer.getvalue())
        path.with_suffix(".json").write_text(json.dumps({"config": self.config, "steps": int(self.num_timesteps)}))
        return path
