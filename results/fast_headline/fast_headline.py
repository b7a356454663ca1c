"""results/fast_headline/table.md: each headline run of the `fast` preset beside the
recipe-search line it reruns. For each run: its seed and torch threads, its wall time alone
on the machine, its deterministic errors at the target and back home, and whether its
learning curve (every field but ``wall_s``), its evaluation and its hyperparameters are
those of the line, exactly; then the median of each target set's seeds.

    .venv/bin/python results/fast_headline/fast_headline.py [results/fast_headline]
"""

from __future__ import annotations

import json
import statistics
import sys
from pathlib import Path
from typing import Any

RESULTS = Path(__file__).resolve().parents[2] / "results"


def read(directory: Path, name: str) -> Any:
    return json.loads((directory / name).read_text())


def same_run(run: Path, line: Path) -> bool:
    """The same numbers, the wall clock aside: curve, evaluation, recipe and seed."""

    def curve(d: Path) -> list[dict[str, float]]:
        return [{k: v for k, v in point.items() if k != "wall_s"} for point in read(d, "learning_curve.json")]

    return (
        curve(run) == curve(line)
        and read(run, "evaluation.json") == read(line, "evaluation.json")
        and read(run, "config.json")["hyperparams"] == read(line, "config.json")["hyperparams"]
        and read(run, "summary.json")["seed"] == read(line, "summary.json")["seed"]
    )


def runs(directory: Path) -> list[list[str]]:
    rows = [line.split("|") for line in (directory / "runs.txt").read_text().splitlines() if line.strip() and not line.startswith("#")]
    return [[field.strip() for field in row] for row in rows]


def main(directory: Path) -> None:
    lines = [
        "| run | target set | seed | torch threads | wall alone (min) | at the target (cm) | back home (cm) | the line's numbers, bit for bit | recipe-search line |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    by_set: dict[str, list[dict[str, Any]]] = {}
    for tag, target_set, seed, threads, line_tag in runs(directory):
        run = directory / tag
        summary = read(run, "summary.json")
        same = same_run(run, RESULTS / "recipe_search" / line_tag)
        by_set.setdefault(target_set, []).append(summary)
        target, home = summary["target_error_cm"]["mean"], summary["initial_error_cm"]["mean"]
        lines.append(f"| {tag} | {target_set} | {seed} | {threads} | {summary['wall_time_s'] / 60:.1f} | {target:.3f} | {home:.3f} | {'yes' if same else 'NO'} | {line_tag} |")
    lines += ["", "| target set | seeds | median wall alone (min) | median at the target (cm) | median back home (cm) |", "|---|---|---|---|---|"]
    for target_set, summaries in by_set.items():
        median = {key: statistics.median(s[key]["mean"] for s in summaries) for key in ("target_error_cm", "initial_error_cm")}
        wall = statistics.median(s["wall_time_s"] for s in summaries) / 60
        seeds = ", ".join(str(s["seed"]) for s in summaries)
        lines.append(f"| {target_set} | {seeds} | {wall:.1f} | {median['target_error_cm']:.3f} | {median['initial_error_cm']:.3f} |")
    (directory / "table.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else RESULTS / "fast_headline")
