"""The policies shipped with the product, so nobody waits for PPO to see the paper.

``assets/policies/<arm>_<target set>.pt`` is a trained policy's weights, the network's
``state_dict`` as ``torch.save`` writes it (read with ``weights_only=True``: no pickle);
``<name>.json`` beside it is its sidecar: the config that rebuilds the network (params,
seed, hyperparameters, observation scaling, package versions), learning curve, steps,
wall time and the commands that made it. ``SHA256SUMS`` lists both, and every load checks
them.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from ..arm import ASSET_DIR
from ..params import TrainParams, recorded_train_params
from ..results import TrainResult, weights_of

SHIPPED_POLICY_DIR = ASSET_DIR / "policies"
WEIGHTS_SUFFIX = ".pt"


def shipped_name(params: TrainParams) -> str:
    return f"{params.arm.name}_{params.task.target_set}"


def shipped_policy_path(params: TrainParams, directory: Path | None = None) -> Path | None:
    """The shipped weights for this arm and target set, if there are any. A policy shipped
    for another hand or other link lengths under the same name is not this arm's: the file
    name says only the arm's name and the target set, so its sidecar's recorded arm decides."""
    path = (directory or SHIPPED_POLICY_DIR) / f"{shipped_name(params)}{WEIGHTS_SUFFIX}"
    sidecar = path.with_suffix(".json")
    if not (path.is_file() and sidecar.is_file()):
        return None
    recorded = recorded_train_params(json.loads(sidecar.read_text())["config"]["params"])
    return path if recorded.arm == params.arm else None


SUMS = "SHA256SUMS"  # `sha256sum -c` reads it: "<hex>  <file name>" per shipped file


def write_sums(directory: Path | None = None) -> Path:
    """(Re)write ``SHA256SUMS`` over every shipped weights file and sidecar of ``directory``."""
    directory = directory or SHIPPED_POLICY_DIR
    names = sorted(p.name for p in directory.iterdir() if p.suffix in (WEIGHTS_SUFFIX, ".json"))
    out = directory / SUMS
    out.write_text("".join(f"{hashlib.sha256((directory / n).read_bytes()).hexdigest()}  {n}\n" for n in names))
    return out


def verified_bytes(path: Path) -> bytes:
    """A shipped file's bytes, refused unless ``SHA256SUMS`` beside it lists their hash."""
    path = Path(path)
    sums = path.parent / SUMS
    listed: dict[str, str] = dict(reversed(line.split(None, 1)) for line in sums.read_text().splitlines() if line.strip()) if sums.is_file() else {}  # type: ignore[misc]  # typeshed: dict() takes any 2-item iterables, not only tuples
    data = path.read_bytes()
    want, got = listed.get(path.name), hashlib.sha256(data).hexdigest()
    if want != got:
        raise ValueError(
            f"shipped file {path} {'is not listed in' if want is None else 'does not match'} {sums} (sha256 {got}); regenerate it with `python -m synergy_core.training.shipped --sums` after shipping"
        )
    return data


def load_shipped_policy(path: Path) -> TrainResult:
    """A shipped policy as the training step would have returned it, its files checked
    against ``SHA256SUMS``; its SB3 zip is made from the weights, as a download's is."""
    from .policy import sb3_zip

    sidecar = json.loads(verified_bytes(Path(path).with_suffix(".json")))
    return TrainResult(
        policy_zip=sb3_zip(verified_bytes(Path(path)), sidecar["config"]),
        config=sidecar["config"],
        learning_curve=sidecar["learning_curve"],
        steps=int(sidecar["steps"]),
        wall_time_s=float(sidecar["wall_time_s"]),
    )


def ship_policy(policy_zip: Path, sidecar: dict[str, Any], name: str, command: str, directory: Path | None = None) -> Path:
    """Write the weights of a training run's SB3 zip as ``<directory>/<name>.pt`` and its
    sidecar, recording ``command``; rewrite ``SHA256SUMS``."""
    return ship_weights(weights_of(Path(policy_zip).read_bytes()), sidecar, name, command, directory)


def ship_weights(weights: bytes, sidecar: dict[str, Any], name: str, command: str, directory: Path | None = None) -> Path:
    """Write a policy's weights (a ``state_dict`` as ``torch.save`` writes it: a snapshot
    along a run, or an SB3 zip's ``policy.pth``) as ``<directory>/<name>.pt`` and its
    sidecar (config, learning curve, steps, wall time), recording ``command``; rewrite
    ``SHA256SUMS``."""
    directory = directory or SHIPPED_POLICY_DIR
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"{name}{WEIGHTS_SUFFIX}"
    commands = _earlier_stages(path.with_suffix(".json"), sidecar) + [command]
    path.write_bytes(weights)
    meta = {k: v for k, v in sidecar.items() if k != "policy_zip"} | {"weights": path.name, "command": command, "commands": commands}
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
    """python -m synergy_core.training.shipped RUN_DIR NAME COMMAND [DIR]: ship the weights
    of RUN_DIR/policy.zip as DIR/NAME.pt (DIR: assets/policies); ``--sums [DIR]``: rewrite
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
