"""The table of results/exact_arm/table3_cells: one row per saved evaluation or search
(``<reading>/<target set>__policy_<source>.npz``, ``<reading>/<target set>__Lh<a>_Ls<b>.npz``),
mean ± s.d. of the target and home errors over every search (repeats x targets), one column
pair per hand reading, and one for the previous (simplified-hand) policies' synergies searched
on the authors' arm.

    .venv/bin/python results/exact_arm/table3_cells/table3_cells.py results/exact_arm/table3_cells
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

COLUMNS = {
    "after_step": "ours (after the step)",
    "authors": "the authors' (one step late)",
    "previous_policies": "the previous policies' synergies, ours",
}


def cell(path: Path) -> str:
    if not path.is_file():
        return "— | —"
    with np.load(path) as z:
        t, h = z["target_error_cm"], z["home_error_cm"]
    return f"{t.mean():.3f} ± {t.std():.3f} | {h.mean():.3f} ± {h.std():.3f}"


def main(directory: Path) -> None:
    names = sorted({p.name for r in COLUMNS for p in (directory / r).glob("*.npz")}, key=lambda n: (n.split("__")[0] != "frontal", "policy" not in n, n))
    head = " | ".join(f"{label}: at the target (cm) | home (cm)" for label in COLUMNS.values())
    lines = [f"| target set | row | {head} |", "|---|---|" + "---|---|" * len(COLUMNS)]
    for name in names:
        target, row = name.removesuffix(".npz").split("__")
        lines.append(f"| {target} | {row} | " + " | ".join(cell(directory / r / name) for r in COLUMNS) + " |")
    (directory / "table.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main(Path(sys.argv[1]))
