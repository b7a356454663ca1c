"""An error map over (L_h, L_s) as a Markdown grid, its best cell in bold (as the figure's red box).

    .venv/bin/python scripts/map_grid.py results/paper/maps/upper.json            # at the target
    .venv/bin/python scripts/map_grid.py results/paper/maps/upper.json --home     # back home

Cells not searched yet (and L_h = L_s = 0, which has no synergy) print as "–".
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np


def best_cell(map_json: dict) -> tuple[int, int] | None:
    """The searched (L_h, L_s) with the lowest mean error at the target, as SweepResult.best_cell
    and the figure's red box pick it."""
    means = np.asarray(map_json["target_error_mean"], float)
    if not np.isfinite(means).any():
        return None
    i, j = np.unravel_index(np.nanargmin(means), means.shape)
    return map_json["lh_values"][i], map_json["ls_values"][j]


def grid(map_json: dict, key: str) -> str:
    lh, ls, means = map_json["lh_values"], map_json["ls_values"], map_json[key]
    best = best_cell(map_json)
    lines = ["| L_h \\\\ L_s | " + " | ".join(map(str, ls)) + " |", "|---" * (len(ls) + 1) + "|"]
    for i, a in enumerate(lh):
        cells = []
        for j, b in enumerate(ls):
            v = means[i][j]
            text = "–" if not math.isfinite(v) else f"{v:.2f}"
            cells.append(f"**{text}**" if (a, b) == best else text)
        lines.append(f"| {a} | " + " | ".join(cells) + " |")
    searched = sum(math.isfinite(v) for row in means for v in row)
    return "\n".join(lines) + f"\n\n{searched} of {len(lh) * len(ls) - 1} cells searched; best cell {best}.\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("map", type=Path, help="a map's JSON, e.g. results/paper/maps/frontal.json")
    ap.add_argument("--home", action="store_true", help="the error back home instead of at the target")
    args = ap.parse_args()
    print(grid(json.loads(args.map.read_text()), "home_error_mean" if args.home else "target_error_mean"), end="")


if __name__ == "__main__":
    main()
