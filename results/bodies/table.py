"""Table 3 of each body beside the authors' torque-driven arm, and the R^2 of each repertory.

    .venv/bin/python results/bodies/table.py > results/bodies/table.md

Reads ``results/paper`` (the authors' arm, the shipped policies) and each
``results/bodies/<body>`` written by ``command.sh``; errors at the target in cm, mean ± s.d.
over the row's repeats x 8 targets.
"""

from __future__ import annotations

import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RUNS = {"authors (torques; results/paper)": ROOT / "results" / "paper", **{p.name: p for p in sorted((ROOT / "results" / "bodies").iterdir()) if (p / "summary.json").is_file()}}
ROWS = [  # (target set, method, source, cell or None for the map's best, label)
    ("horizontal", "policy", "horizontal", (None, None), "horizontal policy, own plane"),
    ("sagittal", "policy", "sagittal", (None, None), "sagittal policy, own plane"),
    ("frontal", "synergies", "horizontal+sagittal", (5, 4), "frontal, synergies (5, 4)"),
    ("frontal", "synergies", "horizontal+sagittal", None, "frontal, synergies, the map's best cell"),
    ("frontal", "policy", "horizontal", (None, None), "frontal, horizontal policy"),
    ("upper", "synergies", "horizontal+sagittal", (5, 5), "upper, synergies (5, 5)"),
    ("upper", "synergies", "horizontal+sagittal", None, "upper, synergies, the map's best cell"),
    ("upper", "policy", "horizontal", (None, None), "upper, horizontal policy"),
]


def cell(rows: list[dict], target_set: str, method: str, source: str, at: tuple[int | None, int | None] | None) -> str:
    found = [r for r in rows if (r["target_set"], r["method"], r["source"], r.get("arm", "original")) == (target_set, method, source, "original")]
    if at is not None:
        found = [r for r in found if (r["L_h"], r["L_s"]) == at]
    elif found:
        found = [min(found, key=lambda r: r["target_error_cm"]["mean"])]
    if not found:
        return "–"
    r = found[0]
    e = r["target_error_cm"]
    where = f" at ({r['L_h']}, {r['L_s']})" if at is None else ""
    return f"{e['mean']:.3f} ± {e['std']:.3f}{where}"


def r2_row(run: Path) -> str:
    path = run / "r2_curves.json"
    if not path.is_file():
        return "–"
    curves = json.loads(path.read_text())
    return " / ".join(f"{curves[s][4]:.3f}" for s in ("horizontal", "sagittal") if s in curves)


def main() -> None:
    summaries = {name: json.loads((run / "summary.json").read_text())["rows"] for name, run in RUNS.items()}
    names = list(summaries)
    print("| row | " + " | ".join(names) + " |")
    print("|---|" + "---|" * len(names))
    for target_set, method, source, at, label in ROWS:
        print(f"| {label} | " + " | ".join(cell(summaries[n], target_set, method, source, at) for n in names) + " |")
    print("| R² at L = 5 (horizontal / sagittal) | " + " | ".join(r2_row(RUNS[n]) for n in names) + " |")


if __name__ == "__main__":
    main()
