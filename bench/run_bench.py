"""Run every benchmark of docs/performance.md and keep the figures with the machine.

    .venv/bin/python bench/run_bench.py [--quick] [--out bench/results/latest.json]

The same numbers as `synergy bench --json`, plus the machine, package versions and date.
Run it on an otherwise idle machine: the 2-core figures are shared with anything else.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
from pathlib import Path

from synergy_core.bench import run_benchmarks
from synergy_core.experiment.files import environment_record


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" / "latest.json"))
    args = parser.parse_args()
    result = run_benchmarks(quick=args.quick)
    record = {"date": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"), "machine": environment_record(), "results": result}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(record, indent=2))
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
