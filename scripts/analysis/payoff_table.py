"""The table of results/recipe_search/payoff: table 3's two paper cells from each pair of
the kept recipe's policies (``<horizontal tag>__<sagittal tag>/<target set>__Lh<a>_Ls<b>.npz``),
mean ± s.d. over every search (repeats x targets), beside each policy's own error on its
learned plane (its recipe-search summary.json); then the crossed pairs (``shipped_*``,
``previous_*``, and ``simplified_*``: a kept-recipe policy trained on the simplified hand,
its own error on that hand), the shipped pair's and the previous pair's cells from
results/exact_arm/table3_cells, either horizontal repertory alone, and the spread of each
cell over the kept recipe's pairs.

    .venv/bin/python scripts/analysis/payoff_table.py results/recipe_search/payoff
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from table3_cells import cell

CELLS = ("frontal__Lh5_Ls4", "upper__Lh5_Ls5")
GOAL_CM = {"frontal__Lh5_Ls4": 0.62, "upper__Lh5_Ls5": 0.75}  # the paper's own cells
TABLE3_CELLS = Path(__file__).resolve().parents[2] / "results" / "exact_arm" / "table3_cells"


def own_error(tag: str, recipe_search: Path) -> str:
    summary = recipe_search / tag / "summary.json"
    if not summary.is_file():  # the shipped or the previous pair's policy: docs/training.md
        return ""
    s = json.loads(summary.read_text())
    return f" {s['target_error_cm']['mean']:.3f} / {s['initial_error_cm']['mean']:.3f}"


def is_crossed(pair: Path) -> bool:
    return pair.name.startswith(("shipped_", "previous_", "simplified_"))


def mean_target_error(path: Path) -> float:
    with np.load(path) as z:
        return float(z["target_error_cm"].mean())


def main(directory: Path) -> None:
    pairs = sorted((p for p in directory.iterdir() if p.is_dir() and "__" in p.name), key=lambda p: (is_crossed(p), p.name))
    head = " | ".join(f"{c.replace('__', ' ')}: at the target (cm) | home (cm)" for c in CELLS)
    lines = [f"| horizontal policy: target / home (cm) | sagittal policy: target / home (cm) | {head} |", "|---|---|" + "---|---|" * len(CELLS)]
    for pair in pairs:
        h, s = pair.name.split("__")
        own = f"{h}{own_error(h, directory.parent)} | {s}{own_error(s, directory.parent)}"
        lines.append(f"| {own} | " + " | ".join(cell(pair / f"{c}.npz") for c in CELLS) + " |")
    for label, folder in (("the shipped pair (assets/policies)", "after_step"), ("the previous pair (simplified hand)", "previous_policies")):
        lines.append(f"| {label} | | " + " | ".join(cell(TABLE3_CELLS / folder / f"{c}.npz") for c in CELLS) + " |")
    alone = sorted(p for p in directory.iterdir() if p.is_dir() and p.name.endswith("_horizontal"))
    if alone:
        lines += ["", "| horizontal repertory alone | frontal Lh5_Ls0: at the target (cm) | home (cm) | upper Lh5_Ls0: at the target (cm) | home (cm) |", "|---|---|---|---|---|"]
        lines += [f"| {p.name} | " + " | ".join(cell(p / f"{t}__Lh5_Ls0.npz") for t in ("frontal", "upper")) + " |" for p in alone]
    lines.append("")
    for c in CELLS:
        errors = [mean_target_error(pair / f"{c}.npz") for pair in pairs if not is_crossed(pair) and (pair / f"{c}.npz").is_file()]
        if errors:
            lines.append(
                f"{c.replace('__', ' ')} over the {len(errors)} pairs of the kept recipe: median {np.median(errors):.3f} cm, "
                f"{min(errors):.3f}-{max(errors):.3f}; goal < {GOAL_CM[c]}; under it: {sum(e < GOAL_CM[c] for e in errors)}"
            )
    (directory / "table.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main(Path(sys.argv[1]))
