"""The policies shipped with the product, so nobody waits for PPO to see the paper.

``assets/policies/<arm>_<target set>.zip`` is an SB3 zip trained by
``scripts/train_policies.sh`` (the ``fast`` preset); ``<name>.json`` beside it is its
sidecar: config (params, seed, hyperparameters, package versions), learning curve, steps,
wall time and the command that made it.
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile
from pathlib import Path
from typing import Any

import torch as th

from ..arm import ASSET_DIR
from ..params import TrainParams
from ..results import TrainResult

SHIPPED_POLICY_DIR = ASSET_DIR / "policies"
_OPTIMIZER_ENTRY = "policy.optimizer.pth"


def shipped_name(params: TrainParams) -> str:
    return f"{params.arm.name}_{params.task.target_set}"


def shipped_policy_path(params: TrainParams, directory: Path | None = None) -> Path | None:
    """The shipped zip for this arm and target set, if there is one."""
    path = (directory or SHIPPED_POLICY_DIR) / f"{shipped_name(params)}.zip"
    return path if path.is_file() else None


SUMS = "SHA256SUMS"  # `sha256sum -c` reads it: "<hex>  <file name>" per shipped file


def write_sums(directory: Path | None = None) -> Path:
    """(Re)write ``SHA256SUMS`` over every shipped zip and sidecar of ``directory``."""
    directory = directory or SHIPPED_POLICY_DIR
    names = sorted(p.name for p in directory.iterdir() if p.suffix in (".zip", ".json"))
    out = directory / SUMS
    out.write_text("".join(f"{hashlib.sha256((directory / n).read_bytes()).hexdigest()}  {n}\n" for n in names))
    return out


def verified_bytes(path: Path) -> bytes:
    """A shipped file's bytes, refused unless ``SHA256SUMS`` beside it lists their hash."""
    path = Path(path)
    sums = path.parent / SUMS
    listed = dict(reversed(line.split(None, 1)) for line in sums.read_text().splitlines() if line.strip()) if sums.is_file() else {}
    data = path.read_bytes()
    want, got = listed.get(path.name), hashlib.sha256(data).hexdigest()
    if want != got:
        raise ValueError(f"shipped file {path} {'is not listed in' if want is None else 'does not match'} {sums} "
                         f"(sha256 {got}); regenerate it with `python -m synergy_core.training.shipped --sums` after shipping")
    return data


def load_shipped_policy(path: Path) -> TrainResult:
    """A shipped policy as the training step would have returned it, its files checked
    against ``SHA256SUMS``."""
    sidecar = json.loads(verified_bytes(Path(path).with_suffix(".json")))
    return TrainResult(
        policy_zip=verified_bytes(Path(path)),
        config=sidecar["config"],
        learning_curve=sidecar["learning_curve"],
        steps=int(sidecar["steps"]),
        wall_time_s=float(sidecar["wall_time_s"]),
    )


def slim_policy_zip(zip_bytes: bytes) -> bytes:
    """The same SB3 zip with Adam's moment estimates zeroed, so it deflates to a third.

    The weights, and so every action and evaluation, are untouched; only a training run
    resumed from the slim zip would restart Adam's moments (checkpoints keep them).
    """
    out = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(zip_bytes)) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == _OPTIMIZER_ENTRY:
                state = th.load(io.BytesIO(data), map_location="cpu", weights_only=True)
                for moments in state["state"].values():
                    for name, value in moments.items():
                        if name != "step" and isinstance(value, th.Tensor):
                            value.zero_()
                buffer = io.BytesIO()
                th.save(state, buffer)
                data = buffer.getvalue()
            dst.writestr(info.filename, data, compress_type=zipfile.ZIP_DEFLATED, compresslevel=9)
    return out.getvalue()


def ship_policy(policy_zip: Path, sidecar: dict[str, Any], name: str, command: str, directory: Path | None = None) -> Path:
    """Write ``<directory>/<name>.zip`` (slimmed) and its sidecar, recording ``command``."""
    directory = directory or SHIPPED_POLICY_DIR
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"{name}.zip"
    commands = _earlier_stages(path.with_suffix(".json"), sidecar) + [command]
    path.write_bytes(slim_policy_zip(Path(policy_zip).read_bytes()))
    meta = sidecar | {"policy_zip": path.name, "command": command, "commands": commands, "adam_moments": "zeroed (see slim_policy_zip)"}
    path.with_suffix(".json").write_text(json.dumps(meta, indent=1))
    write_sums(directory)
    return path


def _earlier_stages(old_sidecar: Path, sidecar: dict[str, Any]) -> list[str]:
    """The commands of the stages before this one, when the policy shipped under this name
    was this run's earlier stage (fewer steps, same config and seed, and this run's learning
    curve goes on from its curve): a run extended with ``--steps N --resume`` is reproduced
    by its commands in order, not by its last alone (the learning rate schedule of the first
    stage ended at its own step budget). A longer run from scratch replaces the old one's
    record: its curve parts from the old one as soon as the schedules differ."""
    if not old_sidecar.exists():
        return []
    old = json.loads(old_sidecar.read_text())
    same_run = old.get("config", {}).get("params", {}) | {"total_steps": None} == sidecar.get("config", {}).get("params", {}) | {"total_steps": None}
    old_curve = old.get("learning_curve", [])
    goes_on = sidecar.get("learning_curve", [])[: len(old_curve)] == old_curve
    if not (same_run and goes_on) or old.get("steps", 0) >= sidecar.get("steps", 0):
        return []
    return list(old.get("commands", [old["command"]]))


def main(argv: list[str] | None = None) -> None:
    """python -m synergy_core.training.shipped RUN_DIR NAME COMMAND [DIR]: ship
    RUN_DIR/policy.zip as DIR/NAME.zip (DIR: assets/policies); ``--sums [DIR]``: rewrite
    DIR/SHA256SUMS."""
    import sys

    args = list(argv or sys.argv[1:])
    if args[:1] == ["--sums"]:
        print(f"wrote {write_sums(Path(args[1]) if len(args) > 1 else None)}")
        return
    run_dir, name, command, *directory = args[:4]
    sidecar = json.loads((Path(run_dir) / "policy.json").read_text())
    out = Path(directory[0]) if directory else None
    print(f"shipped {ship_policy(Path(run_dir) / 'policy.zip', sidecar, name, command, out)}")


if __name__ == "__main__":
    main()
