"""The tables of results/exact_arm/fast_winner: the six policies (seed, wall time, the
deterministic evaluation of their recipe-search run's summary.json, R² at L = 4 of their
own-plane synergies), then every saved search of ``crossed/`` and of ``table3_cells/``'s
combined cells under our reading (mean ± s.d. over repeats x targets).

    .venv/bin/python results/exact_arm/fast_winner/fast_winner_table.py results/exact_arm/fast_winner
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "table3_cells"))  # table3_cells.py lives with its results
from table3_cells import cell  # noqa: E402

RECIPE_SEARCH = Path(__file__).resolve().parents[2] / "recipe_search"


def policy_row(sidecar: Path, synergies: Path) -> str:
    side = json.loads(sidecar.read_text())
    tag = side["command"].split()[-1]
    summary = json.loads((RECIPE_SEARCH / tag / "summary.json").read_text())
    with np.load(synergies) as z:
        r2_at_4 = float(z["r2_curve"][3])
    target, home = summary["target_error_cm"], summary["initial_error_cm"]
    return f"| {sidecar.stem} | {tag} | {summary['seed']} | {summary['wall_time_s']:.0f} | {target['mean']:.3f} ± {target['std']:.3f} | {home['mean']:.3f} ± {home['std']:.3f} | {r2_at_4:.3f} |"


def main(directory: Path) -> None:
    lines = ["| policy | recipe-search line | seed | wall (s) | at the target (cm) | back home (cm) | R² at L = 4 |", "|---|---|---|---|---|---|---|"]
    lines += [policy_row(p, directory / "synergies" / f"{p.stem}.npz") for p in sorted((directory / "policies").glob("*.json"))]
    lines += ["", "| target set | repertories | at the target (cm) | home (cm) |", "|---|---|---|---|"]
    searches = sorted((directory / "table3_cells" / "after_step").glob("*__Lh5_Ls[45].npz")) + sorted((directory / "crossed").glob("*.npz"))
    for path in searches:
        target, rows = path.stem.split("__", 1)
        label = "the pair, " + rows if path.parent.name == "after_step" else rows.replace("__", " + ")
        lines.append(f"| {target} | {label} | {cell(path)} |")
    (directory / "table.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main(Path(sys.argv[1]))
