"""Table 3 of the paper beside ours, as Markdown, from an experiment's summary.json.

    .venv/bin/python scripts/compare_paper.py results/paper > /tmp/table3.md

The paper's figures are spec §7 (Kutsuzawa & Hayashibe 2022, table 3 and §3.3).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# (target set, method, source, L_h, L_s, arm): (target mean, sd, home mean, sd), cm
PAPER = {
    ("horizontal", "policy", "horizontal", None, None, "original"): (0.781, 0.494, 0.419, 0.110),
    ("sagittal", "policy", "sagittal", None, None, "original"): (0.863, 0.310, 0.890, 0.296),
    ("frontal", "synergies", "horizontal+sagittal", 5, 4, "original"): (0.621, 0.331, 0.411, 0.164),
    ("frontal", "synergies", "horizontal", 5, 0, "original"): (6.49, 4.12, 2.44, 2.06),
    ("frontal", "synergies", "sagittal", 0, 8, "original"): (9.21, 5.07, 0.492, 0.152),
    ("frontal", "policy", "horizontal", None, None, "original"): (9.52, 5.69, 0.618, 0.230),
    ("frontal", "policy", "sagittal", None, None, "original"): (9.46, 5.51, 0.667, 0.210),
    ("upper", "synergies", "horizontal+sagittal", 5, 5, "original"): (0.754, 0.342, 0.957, 0.438),
    ("upper", "synergies", "horizontal", 8, 0, "original"): (3.81, 0.577, 1.69, 0.165),
    ("upper", "synergies", "sagittal", 0, 6, "original"): (9.50, 4.68, 0.943, 0.380),
    ("upper", "policy", "horizontal", None, None, "original"): (4.97, 0.288, 0.483, 0.177),
    ("upper", "policy", "sagittal", None, None, "original"): (9.55, 5.11, 0.861, 0.331),
    ("frontal", "synergies", "horizontal+sagittal", 4, 4, "shorter"): (0.577, 0.27, None, None),
    ("frontal", "synergies", "horizontal+sagittal", 4, 4, "longer"): (2.192, 1.08, None, None),
}


def fmt(mean, sd) -> str:
    return "–" if mean is None else f"{mean:.3g} ± {sd:.2g}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("directory", type=Path, nargs="?", default=ROOT / "results" / "paper")
    rows = json.loads((ap.parse_args().directory / "summary.json").read_text())["rows"]
    print("| target set | method | why this row | paper: at target | ours: at target | paper: back home | ours: back home |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        key = (r["target_set"], r["method"], r["source"], r["L_h"], r["L_s"], r.get("arm", "original"))
        paper = PAPER.get(key, (None, None, None, None))
        who = f"{r['source']} policy" if r["method"] == "policy" else f"synergies L_h={r['L_h']}, L_s={r['L_s']}"
        if r.get("arm", "original") != "original":
            who += f" ({r['arm']} arm's)"
        t, h = r["target_error_cm"], r["initial_error_cm"]
        print(f"| {r['target_set']} | {who} | {r.get('cell') or ''} | {fmt(*paper[:2])} | **{fmt(t['mean'], t['std'])}** "
              f"| {fmt(*paper[2:])} | {fmt(h['mean'], h['std'])} |")


if __name__ == "__main__":
    main()
