"""Checkpoints: one folder per save, ``step-<num_timesteps>/`` with ``model.pt`` and
``state.json``, written under a temporary name and renamed into place (atomic on POSIX),
so a crash mid-save never leaves a half checkpoint that ``latest_checkpoint`` would pick.

``model.pt`` holds the algorithm's torch state (the policy's and its optimizer's
``state_dict``s, SB3's ``get_parameters``), read back with ``weights_only=True``: a
checkpoint is tensors and plain containers, never a pickle, so resuming one runs no code
from the file. ``state.json`` holds the rest: the step and update counts, the learning
curve so far, the wall time spent, the resolved config and the RNG states. The model
itself is rebuilt from that config.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from stable_baselines3.common.base_class import BaseAlgorithm

MODEL_FILE = "model.pt"
STATE_FILE = "state.json"
_NAME = re.compile(r"^step-(\d+)$")
KEEP_LAST = 3  # older checkpoints are pruned; a few MB each


@dataclass
class Checkpoint:
    path: Path
    steps: int
    state: dict[str, Any]

    @property
    def model_path(self) -> Path:
        return self.path / MODEL_FILE


def _checkpoints(directory: Path) -> list[tuple[int, Path]]:
    found = []
    for p in Path(directory).iterdir() if Path(directory).is_dir() else ():
        m = _NAME.match(p.name)
        if m and (p / STATE_FILE).is_file() and (p / MODEL_FILE).is_file():
            found.append((int(m.group(1)), p))
    return sorted(found)


def latest_checkpoint(directory: Path | str) -> Path | None:
    """The newest complete checkpoint folder in ``directory``, or None."""
    found = _checkpoints(Path(directory))
    return found[-1][1] if found else None


def save_checkpoint(directory: Path, model: BaseAlgorithm, state: dict[str, Any], keep_last: int = KEEP_LAST) -> Path:
    """Write ``model``'s torch state (an SB3 algorithm) and ``state`` as ``directory/step-N``;
    prune old ones."""
    import torch as th

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    steps = int(model.num_timesteps)
    final = directory / f"step-{steps:012d}"
    tmp = Path(tempfile.mkdtemp(prefix=".tmp-", dir=directory))
    try:
        th.save(model.get_parameters(), tmp / MODEL_FILE)
        (tmp / STATE_FILE).write_text(json.dumps({**state, "steps": steps, "n_updates": int(model._n_updates)}))
        if final.exists():  # the same step saved twice (e.g. periodic then final)
            shutil.rmtree(final)
        os.replace(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    for _, old in _checkpoints(directory)[:-keep_last]:
        shutil.rmtree(old, ignore_errors=True)
    return final


def load_checkpoint(path: Path | str) -> Checkpoint:
    """A checkpoint folder, or the latest one inside a checkpoint directory."""
    path = Path(path)
    if not (path / STATE_FILE).is_file():
        latest = latest_checkpoint(path)
        if latest is None:
            raise FileNotFoundError(f"no checkpoint in {path}")
        path = latest
    state = json.loads((path / STATE_FILE).read_text())
    return Checkpoint(path=path, steps=int(state["steps"]), state=state)


def restore_model(model: BaseAlgorithm, ckpt: Checkpoint) -> None:
    """Give a freshly built ``model`` (the checkpoint's recipe) the checkpoint's weights,
    optimizer state and counters."""
    import torch as th

    model.set_parameters(th.load(ckpt.model_path, map_location="cpu", weights_only=True), exact_match=True, device="cpu")
    model.num_timesteps = ckpt.steps
    model._n_updates = int(ckpt.state["n_updates"])
