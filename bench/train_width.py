"""PPO training throughput of the `quick` recipe by hidden-layer width, as ratios in one run.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/train_width.py [--steps 192000] [--rounds 2] [--threads 2]

The recipe search's kept flags (raw-action effort, log-std -1.3) on the authors' arm, sagittal
targets, seed 1, the periodic evaluation off; actor and critic both W x W for W in 256 (the
paper's), 128 and 64. The PPO update dominates a run's wall time and its cost grows with W², so
the width sets how many steps fit in a budget of minutes. The widths take turns, round after
round, so the machine's drift falls on all of them alike; each figure is steps a second over
the run after its first update (the set-up left out), the median over rounds. Writes
bench/results/train_width.json.
"""

from __future__ import annotations

import argparse
import json
import statistics
from collections.abc import Callable, Hashable, Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

from synergy_core.experiment.files import environment_record
from synergy_core.params import TrainParams
from synergy_core.training import resolve, train_policy

WIDTHS = (256, 128, 64)
OUT = Path(__file__).parent / "results" / "train_width.json"


KEPT_FLAGS = {"effort_on": "raw", "log_std_init": -1.3}  # the recipe search's kept flags over `quick`


def steps_per_second(steps: int, threads: int, preset: str = "quick", activation: str = "tanh", overrides: Mapping[str, Any] | None = None) -> float:
    """Environment steps a second of one short run (sagittal targets, seed 1, the periodic
    evaluation off), timed from the end of its first update."""
    params = TrainParams.model_validate(
        {"preset": preset, "seed": 1, "total_steps": steps, "torch_threads": threads, "activation": activation, "arm": {"geometry": "authors"}, "task": {"target_set": "sagittal"}}
    )
    hp = resolve(params) | dict(overrides or {}) | {"eval_every": 0}
    curve = train_policy(params, hyperparams=hp).learning_curve
    first, last = curve[0], curve[-1]
    return (last["steps"] - first["steps"]) / (last["wall_s"] - first["wall_s"])


Variant = TypeVar("Variant", bound=Hashable)


def bench_args(doc: str | None) -> argparse.Namespace:
    """--steps, --rounds and --threads, as every training-throughput bench takes them."""
    ap = argparse.ArgumentParser(description=doc)
    ap.add_argument("--steps", type=int, default=192_000)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--threads", type=int, default=2)
    return ap.parse_args()


def alternating_rates(variants: Sequence[Variant], rounds: int, measure: Callable[[Variant], float], label: str = "") -> tuple[dict[Variant, list[float]], dict[Variant, float]]:
    """Each variant's steps a second, the variants taking turns round after round (so the
    machine's drift falls on all of them alike), and the median of each over the rounds."""
    rates: dict[Variant, list[float]] = {v: [] for v in variants}
    for _ in range(rounds):
        for variant in variants:
            rates[variant].append(measure(variant))
            print(f"{label}{variant}: {rates[variant][-1]:.0f} steps/s", flush=True)
    return rates, {v: statistics.median(r) for v, r in rates.items()}


def main() -> None:
    args = bench_args(__doc__)

    def measure(width: int) -> float:
        widths = {"net_arch": {"pi": [width, width], "vf": [width, width]}}
        return steps_per_second(args.steps, args.threads, overrides=KEPT_FLAGS | widths)

    rates, median = alternating_rates(WIDTHS, args.rounds, measure, label="width ")
    record = {
        "command": f"bench/train_width.py --steps {args.steps} --rounds {args.rounds} --threads {args.threads}",
        "environment": environment_record(),
        "steps_per_s": {str(w): r for w, r in rates.items()},
        "median_steps_per_s": {str(w): m for w, m in median.items()},
        "ratio_to_256": {str(w): m / median[256] for w, m in median.items()},
        "steps_in_15_min": {str(w): int(m * 900) for w, m in median.items()},
    }
    OUT.write_text(json.dumps(record, indent=1) + "\n")
    for w in WIDTHS:
        print(f"{w:4d} x {w:<4d} {median[w]:7.0f} steps/s  x{record['ratio_to_256'][str(w)]:.2f}  {record['steps_in_15_min'][str(w)] / 1e6:.1f} M steps in 15 min")


if __name__ == "__main__":
    main()
