"""The experiment's folder: policies with sidecar configs, arrays as .npz, tables as JSON."""

from __future__ import annotations

import json
import os
import platform
import sys
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from ..params import TrainParams
from ..results import TrainResult, weights_of


def write_json(path: Path, obj: Any) -> Path:
    """Write atomically, so an interrupted run never leaves half a file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(obj, indent=2, default=_jsonable))
    os.replace(tmp, path)
    return path


def _jsonable(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON-serialisable: {type(o).__name__}")


def write_npz(path: Path, arrays: dict[str, np.ndarray]) -> Path:
    """Write atomically, like ``write_json`` (a resumed run trusts what it finds)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    with open(tmp, "wb") as f:
        kwds: dict[str, Any] = arrays  # Any: a dict[str, ndarray] could name savez's allow_pickle (bool)
        np.savez_compressed(f, **kwds)
    os.replace(tmp, path)
    return path


def read_npz(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as f:
        return {k: f[k] for k in f.files}


def _cell_key(lh: int, ls: int) -> str:
    return f"h__Lh{lh}_Ls{ls}"


# The shipped policies act in float32, whose kernels round differently on other CPUs: one
# policy's W drifts by ~1e-6 (relative norm of the signature) from one machine to another
# (Intel vs AMD AVX-512, measured), while another policy's W differs at O(1). 1e-4 admits
# the first with a hundredfold margin and refuses the second.
W_SIGNATURE_RTOL = 1e-4


@dataclass(frozen=True)
class MapInputs:
    """What a sweep's saved cells came from: its params (exact) and a signature of W."""

    params: str
    w_signature: np.ndarray

    def same_params(self, other: "MapInputs") -> bool:
        return self.params == other.params

    def same_w(self, other: "MapInputs") -> bool:
        if self.w_signature.shape != other.w_signature.shape:
            return False
        drift = np.linalg.norm(self.w_signature - other.w_signature)
        return bool(drift <= W_SIGNATURE_RTOL * np.linalg.norm(other.w_signature))


def save_activations(path: Path, inputs: MapInputs, activations: dict[tuple[int, int], np.ndarray]) -> Path:
    """A sweep's answers so far, h (R, N, L') per cell, under what produced them."""
    arrays = {_cell_key(lh, ls): h for (lh, ls), h in activations.items()}
    return write_npz(path, arrays | {"params": np.array(inputs.params), "w_signature": inputs.w_signature})


class ForeignActivations(ValueError):
    """A saved map came from other inputs; resuming over it would overwrite its cells."""


def load_activations(path: Path, inputs: MapInputs) -> dict[tuple[int, int], np.ndarray]:
    """The cells saved by ``save_activations`` (none if there is no file). Raises
    ``ForeignActivations`` if they came from other inputs: never silently start over."""
    if not path.is_file():
        return {}
    arrays = read_npz(path)
    saved = MapInputs(str(arrays.pop("params", "")), arrays.pop("w_signature", np.zeros(0)))
    if not (saved.same_params(inputs) and saved.same_w(inputs)):
        what = "the synergies W" if saved.same_params(inputs) else "the sweep's parameters"
        raise ForeignActivations(f"{path} holds {len(arrays)} cells searched with other inputs ({what} differ); move it away to start this map over, or resume with the command that made it")
    cells = {}
    for key, h in arrays.items():
        lh, ls = key.removeprefix("h__Lh").split("_Ls")
        cells[(int(lh), int(ls))] = h
    return cells


def file_stem(key: str) -> str:
    """'shorter/horizontal' -> 'shorter__horizontal'."""
    return key.replace("/", "__")


def save_policy(directory: Path, key: str, result: TrainResult) -> Path:
    """``<key>.zip`` (the SB3 zip) and ``<key>.json`` (config, curve, steps, wall time)."""
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"{file_stem(key)}.zip"
    path.write_bytes(result.policy_zip)
    meta = {k: v for k, v in result.meta().items() if k != "policy_zip"}
    write_json(path.with_suffix(".json"), meta | {"policy_zip": path.name})
    return path


def load_policy_file(path: Path, default_params: TrainParams | None = None) -> tuple[bytes, dict[str, Any], dict[str, Any]]:
    """(weights, config, sidecar) of a policy file: shipped weights (``.pt``) with their
    sidecar, an SB3 zip saved by ``save_policy``, or a bare SB3 zip. Files listed in a
    ``SHA256SUMS`` beside them (the shipped ones) are checked against it."""
    from ..training.shipped import SUMS, WEIGHTS_SUFFIX, verified_bytes

    path = Path(path)
    read = verified_bytes if (path.parent / SUMS).is_file() else Path.read_bytes
    sidecar_path = path.with_suffix(".json")
    sidecar = json.loads(read(sidecar_path)) if sidecar_path.exists() else {}
    if path.suffix == WEIGHTS_SUFFIX and "config" not in sidecar:
        raise ValueError(f"{path} holds weights only; the network is rebuilt from the config in {sidecar_path}, which is missing")
    config = sidecar.get("config") or {"params": (default_params or TrainParams()).model_dump()}
    data = read(path)
    return (data if path.suffix == WEIGHTS_SUFFIX else weights_of(data)), config, sidecar


def environment_record() -> dict[str, Any]:
    """Package versions and the machine, for the record of a run."""
    versions: dict[str, str | None] = {}
    for name in ("mujoco", "torch", "stable-baselines3", "gymnasium", "scikit-learn", "cma", "numpy"):
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return {
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_model": _cpu_model(),  # float32 policy actions round per CPU kind (W_SIGNATURE_RTOL)
        "cpu_count": os.cpu_count(),
        "packages": versions,
        "command": sys.argv,
    }


def earlier_stretches(run_json: Path) -> list[dict[str, Any]]:
    """The stretches of work an earlier run into the same folder recorded, oldest first.

    A long reproduction is run in stretches that resume into one folder, and each rewrites
    run.json; keeping the stretches before it lets run.json give each one's machine, command
    and wall time, not only the last one's.
    A stretch that did not finish is not counted (its saved cells are, in the next one's).
    """
    if not run_json.exists():
        return []
    previous = json.loads(run_json.read_text())
    if "stretches" in previous:
        out: list[dict[str, Any]] = previous["stretches"]
        return out
    if previous.get("status") != "succeeded":
        return []
    # A run.json from before stretches were kept: its own stretch, without start time.
    return [stretch(previous, previous["timings"])]


def stretch(record: dict[str, Any], timings: dict[str, float]) -> dict[str, Any]:
    """One stretch of work, as run.json's ``stretches`` lists it."""
    return {k: record.get(k) for k in ("started_at", "cpu_model", "command", "params")} | {"timings": timings}


def _cpu_model() -> str | None:
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        return None
    return next((line.split(":", 1)[1].strip() for line in lines if line.startswith("model name")), None)
