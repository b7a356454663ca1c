"""PPO training throughput of the `fast` recipe with tanh (its own) and ReLU hidden units
(the authors' command), as ratios in one run.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/train_activation.py [--steps 192000] [--rounds 2] [--threads 2]

On 2 cores the PPO update takes most of a run, and torch's tanh is its costliest
elementwise op (on a 1600 x 128 batch, about three times an exp and as much as the 128 x 128
matmul beside it). ReLU changes the recipe, so the numbers too: this measures only what the
change would buy in steps per 15 minutes. The activations
take turns, round after round; each figure is steps a second after the first update, the
median over rounds (bench/train_width.py). Writes bench/results/train_activation.json.
"""

from __future__ import annotations

import json
from pathlib import Path

from synergy_core.experiment.files import environment_record
from train_width import alternating_rates, bench_args, steps_per_second

ACTIVATIONS = ("tanh", "relu")
OUT = Path(__file__).parent / "results" / "train_activation.json"


def main() -> None:
    args = bench_args(__doc__)
    rates, median = alternating_rates(ACTIVATIONS, args.rounds, lambda a: steps_per_second(args.steps, args.threads, preset="fast", activation=a))
    record = {
        "command": f"bench/train_activation.py --steps {args.steps} --rounds {args.rounds} --threads {args.threads}",
        "environment": environment_record(),
        "steps_per_s": rates,
        "median_steps_per_s": median,
        "ratio_to_tanh": {a: m / median["tanh"] for a, m in median.items()},
        "minutes_for_8m_steps": {a: 8e6 / m / 60 for a, m in median.items()},
    }
    OUT.write_text(json.dumps(record, indent=1) + "\n")
    for a in ACTIVATIONS:
        print(f"{a:5s} {median[a]:7.0f} steps/s  x{record['ratio_to_tanh'][a]:.2f}  8 M steps in {record['minutes_for_8m_steps'][a]:.1f} min")


if __name__ == "__main__":
    main()
