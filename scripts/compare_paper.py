"""Table 3 of the paper beside ours, as Markdown, from an experiment's summary.json.

    .venv/bin/python scripts/compare_paper.py results/paper > /tmp/table3.md

The paper's figures are ``synergy_core.paper`` (Kutsuzawa & Hayashibe 2022, table 3 and §3.3).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from synergy_core.paper import paper_row

ROOT = Path(__file__).resolve().parents[1]


def fmt(mean, sd) -> str:
    return "–" if mean is None else f"{mean:.3g} ± {sd:.2g}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("directory", type=Path, nargs="?", default=ROOT / "results" / "paper")
    rows = json.loads((ap.parse_args().directory / "summary.json").read_text())["rows"]
    print("| target set | method | why this row | paper: at target | ours: at target | paper: back home | ours: back home |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        row = paper_row(r["target_set"], r["method"], r["source"], r["L_h"], r["L_s"], r.get("arm", "original"))
        paper = (None, None, None, None) if row is None else (row.target_mean, row.target_std, row.home_mean, row.home_std)
        who = f"{r['source']} policy" if r["method"] == "policy" else f"synergies L_h={r['L_h']}, L_s={r['L_s']}"
        if r.get("arm", "original") != "original":
            who += f" ({r['arm']} arm's)"
        t, h = r["target_error_cm"], r["initial_error_cm"]
        print(f"| {r['target_set']} | {who} | {r.get('cell') or ''} | {fmt(*paper[:2])} | **{fmt(t['mean'], t['std'])}** | {fmt(*paper[2:])} | {fmt(h['mean'], h['std'])} |")


if __name__ == "__main__":
    main()
