"""The benchmarks of two source trees side by side, as ratios measured in one run.

    git archive <commit> --prefix=base/ | tar -x -C /tmp
    .venv/bin/python bench/compare_trees.py /tmp/base [--rounds 3] [--quick] [--out FILE]

Runs ``synergy bench --json`` alternately on the base tree (its packages first on
PYTHONPATH, the same interpreter and libraries) and on this one, ``--rounds`` times each,
and prints for every figure the median of this tree's over the base's. Alternating keeps a
drift of the machine's speed (or a job beside it) from reading as a change of the code.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

PACKAGE_DIRS = ("shared", "cli", "services/api", "services/worker")


def bench(tree: Path | None, quick: bool) -> dict[str, float]:
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    if tree is not None:
        env["PYTHONPATH"] = os.pathsep.join(str(tree / d) for d in PACKAGE_DIRS)
    cmd = [sys.executable, "-m", "synergy_cli", "bench", "--json", *(["--quick"] if quick else [])]
    out: dict[str, float] = json.loads(subprocess.run(cmd, env=env, capture_output=True, text=True, check=True).stdout)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("base", type=Path, help="the other source tree (e.g. git archive of the commit before)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", type=Path, default=None, help="also write every run's figures and the ratios as JSON")
    a = ap.parse_args()
    runs: dict[str, list[dict[str, float]]] = {"base": [], "this": []}
    for _ in range(a.rounds):
        runs["base"].append(bench(a.base, a.quick))
        runs["this"].append(bench(None, a.quick))
    ratios = {}
    for key in runs["this"][0]:
        base = statistics.median(r[key] for r in runs["base"])
        this = statistics.median(r[key] for r in runs["this"])
        if isinstance(base, (int, float)) and base:
            ratios[key] = this / base
    for key, r in ratios.items():
        print(f"{key:<40} this / base = {r:.3f}")
    if a.out:
        a.out.write_text(json.dumps({"runs": runs, "ratios": ratios}, indent=2))


if __name__ == "__main__":
    main()
