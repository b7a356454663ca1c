"""A 9x9 map with 3 repeats through the service against the command line, in one run.

    .venv/bin/python bench/sweep_service.py [--generations 10] [--target-set frontal]

Four runs of the same sweep (results/simplified_arm/paper's horizontal and sagittal synergies, L_h and
L_s over 0..8, 3 repeats x 8 targets, seed 0, every search ``--generations`` generations
from 0), one after another on this machine:

- ``cli``: ``synergy sweep`` (one process, both cores);
- ``serve_1``: ``synergy serve`` on the embedded default (SQLite store and broker, its own
  worker), the sweep submitted over HTTP: its cells run as one chunk job;
- ``worker_1core``: ``synergy serve --no-worker`` and one ``synergy worker`` held to one
  core (``taskset``): a one-core machine;
- ``workers_2x1core``: the same with two workers, each held to its own core, and
  ``SYNERGY_SWEEP_CHUNKS=2``: two one-core machines sharing the map.

A service run's time is from the POST to the sweep's success, as a client sees it; the
command line's is the process's whole life. Every run's map must equal the command
line's bit for bit. Writes bench/results/sweep_service.json.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SYNERGIES = ROOT / "results" / "simplified_arm" / "paper" / "synergies"
OUT = Path(__file__).resolve().parent / "results" / "sweep_service.json"
GRID = list(range(9))


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def base_env(data_dir: Path, **extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("SYNERGY_")}
    return env | {"SYNERGY_DATA_DIR": str(data_dir), "OPENBLAS_NUM_THREADS": "1", **extra}


def run_cli(work: Path, args: argparse.Namespace) -> tuple[float, np.ndarray]:
    out = work / "cli.json"
    cmd = [sys.executable, "-m", "synergy_cli", "sweep", str(SYNERGIES / "horizontal.npz"), str(SYNERGIES / "sagittal.npz")]
    cmd += ["--target-set", args.target_set, "--grid-max", "8", "--repeats", "3", "--generations", str(args.generations), "--out", str(out)]
    t0 = time.perf_counter()
    subprocess.run(cmd, env=base_env(work / "cli"), cwd=ROOT, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    return wall, np.array(json.loads(out.read_text())["cell_errors_cm"], dtype=float)


def seed_store(data_dir: Path) -> list[str]:
    """The two extractions as finished extract jobs' synergy sets, in the service's store."""
    from synergy_core.experiment.files import read_npz
    from synergy_core.results import ExtractionResult
    from synergy_store import jobs, migrate, outputs
    from synergy_store.db import dispose_all, session_scope
    from synergy_store.settings import Settings

    settings = Settings(data_dir=data_dir)
    migrate.upgrade(settings.database_url)
    ids = []
    with session_scope(settings.database_url) as s:
        for name in ("horizontal", "sagittal"):
            job = jobs.create_job(s, "extract", {"policy": f"results/simplified_arm/paper {name}"})
            job.status = "succeeded"
            s.flush()
            ids.append(str(outputs.save_extraction(s, job.id, ExtractionResult.from_arrays(read_npz(SYNERGIES / f"{name}.npz")), None, None).id))
    dispose_all()
    return ids


def wait_ready(base: str, log: Path) -> None:
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"{base}/readyz", timeout=2).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.3)
    raise RuntimeError(f"the service did not come up:\n{log.read_text()[-3000:]}")


def run_service(work: Path, name: str, args: argparse.Namespace, cores: list[int] | None, chunks: int) -> tuple[float, np.ndarray]:
    """``cores`` None: ``synergy serve`` with its embedded worker; else one worker per core."""
    data = work / name
    data.mkdir()
    sources = seed_store(data)
    port = free_port()
    env = base_env(data, SYNERGY_PORT=str(port), SYNERGY_SWEEP_CHUNKS=str(chunks))
    log = data / "serve.log"
    serve = [sys.executable, "-m", "synergy_cli", "serve"] + (["--no-worker"] if cores is not None else [])
    procs = [subprocess.Popen(serve, env=env, cwd=ROOT, stdout=log.open("wb"), stderr=subprocess.STDOUT, start_new_session=True)]
    base = f"http://127.0.0.1:{port}"
    try:
        wait_ready(base, log)
        for core in cores or []:
            worker = ["taskset", "-c", str(core), sys.executable, "-m", "synergy_cli", "worker"]
            procs.append(subprocess.Popen(worker, env=env, cwd=ROOT, stdout=(data / f"worker{core}.log").open("wb"), stderr=subprocess.STDOUT, start_new_session=True))
        time.sleep(5.0)  # the workers connect and import before the clock starts
        body = {
            "kind": "sweep",
            "params": {"sources": sources, "task": {"target_set": args.target_set}, "lh_values": GRID, "ls_values": GRID, "cma": {"generations": args.generations, "repeats": 3}},
        }
        t0 = time.perf_counter()
        job = httpx.post(f"{base}/jobs", json=body, timeout=30).raise_for_status().json()
        while job["status"] not in ("succeeded", "failed", "cancelled"):
            job = httpx.get(f"{base}/jobs/{job['id']}", params={"wait": 10}, timeout=30).json()
        wall = time.perf_counter() - t0
        if job["status"] != "succeeded":
            raise RuntimeError(f"{name}: sweep {job['status']}: {job.get('error')}")
        sweep = httpx.get(base + job["outputs"][0]["url"], timeout=60).json()
        return wall, np.array(sweep["cell_errors_cm"], dtype=float)
    finally:
        for p in reversed(procs):
            os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--generations", type=int, default=10)
    ap.add_argument("--target-set", default="frontal")
    args = ap.parse_args()
    from synergy_core.experiment.files import environment_record

    work = Path(tempfile.mkdtemp(prefix="sweep_service_"))
    try:
        runs: dict[str, dict[str, Any]] = {}
        cli_wall, cli_cells = run_cli(work, args)
        runs["cli"] = {"wall_s": cli_wall}
        print(f"cli: {cli_wall:.1f} s", flush=True)
        for name, cores, chunks in (("serve_1", None, 0), ("worker_1core", [0], 1), ("workers_2x1core", [0, 1], 2)):
            wall, cells = run_service(work, name, args, cores, chunks)
            same = bool(np.array_equal(cells, cli_cells, equal_nan=True))
            runs[name] = {"wall_s": wall, "map_equals_cli": same}
            print(f"{name}: {wall:.1f} s, map equal to the command line's: {same}", flush=True)
        ratios = {
            "serve_1 / cli": runs["serve_1"]["wall_s"] / cli_wall,
            "workers_2x1core / worker_1core": runs["workers_2x1core"]["wall_s"] / runs["worker_1core"]["wall_s"],
        }
        record = {
            "command": f"{Path(sys.executable).name} bench/sweep_service.py --generations {args.generations} --target-set {args.target_set}",
            "map": {"lh_values": GRID, "ls_values": GRID, "repeats": 3, "targets": 8, "generations": args.generations, "target_set": args.target_set, "seed": 0},
            "runs": runs,
            "ratios": ratios,
            "environment": environment_record(),
        }
        OUT.parent.mkdir(parents=True, exist_ok=True)
        OUT.write_text(json.dumps(record, indent=1) + "\n")
        print(json.dumps(ratios, indent=1))
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
