"""The selection's report: what choosing on the validation planes bought, arm by arm.

    .venv/bin/python results/selection/report.py > results/selection/report.md

Read from the committed records only (no search runs): each arm's ``selection.json`` (every
candidate's own-plane error and whether it qualified, every pair scored on lower and
tilted, the choice), the chosen pair's test cells (``<arm>/test/*.txt``, searched once after
the choice), the test cells of the nine pairs of the runs' final policies
(``<arm>/test/final_pairs``), which is what taking each run's last policy, without
validation, would have given, and the test cells of every pair scored
(``<arm>/test/scored_pairs``), which is what the validation score ranked.
"""

from __future__ import annotations

import json
import re
import statistics
from pathlib import Path
from typing import Any

from scipy.stats import spearmanr

DIR = Path(__file__).resolve().parent
ARMS = ("original", "shorter", "longer")
PLANES = ("horizontal", "sagittal")
ERROR_LINE = re.compile(r"error at the target (?P<mean>[\d.]+) ± (?P<std>[\d.]+) cm")


def cell_error(txt: Path) -> tuple[float, float]:
    """(mean, s.d.) of the last error line `synergy generalize` printed into ``txt``."""
    hits = ERROR_LINE.findall(txt.read_text())
    if not hits:
        raise ValueError(f"{txt}: no error line")
    return float(hits[-1][0]), float(hits[-1][1])


def cells_of(folder: Path) -> dict[str, tuple[float, float]]:
    """Test cell name (``frontal__Lh5_Ls4``) -> (mean, s.d.) of the .txt files in ``folder``."""
    return {p.stem: cell_error(p) for p in sorted(folder.glob("*.txt"))}


def scored_pair_name(pair: dict[str, Any]) -> str:
    """A scored pair's folder under ``test/scored_pairs``: its candidates as cache files name them."""
    return "__".join(pair[p].replace("@", "_at_") for p in PLANES)


def spread_line(label: str, values: list[float], chosen: float) -> str:
    """Median and range of a group's test-cell errors, and how many of them beat the chosen pair."""
    values = sorted(values)
    beaten = sum(v < chosen for v in values)
    return f"the {len(values)} {label} median {statistics.median(values):.3f} (range {values[0]:.3f}-{values[-1]:.3f}); {beaten} of them below the chosen pair"


def final_pair_name(pair: dict[str, Any], finals: dict[str, str]) -> str | None:
    """``h_seedA__s_seedB`` when both of a scored pair's candidates are their runs' final policies."""
    runs = [pair[p].rsplit("@", 1) for p in PLANES]
    if all(finals.get(run) == steps for run, steps in runs):
        return "__".join(run for run, _ in runs)
    return None


def arm_report(arm: str) -> list[str]:
    record = json.loads((DIR / arm / "selection.json").read_text())
    chosen, candidates, pairs = record["chosen"], record["candidates"], record["pairs"]
    finals: dict[str, str] = {}  # run -> its last snapshot's steps
    for c in candidates:
        run, steps = c["name"].rsplit("@", 1)
        if int(steps) > int(finals.get(run, 0)):
            finals[run] = steps
    best_of: dict[str, float] = {}
    for p in pairs:
        for plane in PLANES:
            best_of[p[plane]] = min(best_of.get(p[plane], float("inf")), p["score_cm"])
    winner = next(p for p in pairs if all(p[q] == chosen[q] for q in PLANES))
    chosen_test = cells_of(DIR / arm / "test")
    final_tests = {d.name: cells_of(d) for d in sorted((DIR / arm / "test" / "final_pairs").iterdir()) if d.is_dir()}
    scored_finals = {n: p["score_cm"] for p in pairs if (n := final_pair_name(p, finals))}
    scored_dir = DIR / arm / "test" / "scored_pairs"
    scored_tests = {scored_pair_name(p): cells_of(scored_dir / scored_pair_name(p)) for p in pairs}
    qualified = [c for c in candidates if c["qualified"]]

    out = [f"## The {arm} arm", ""]
    out.append(
        f"Chosen: **{chosen['horizontal']}** with **{chosen['sagittal']}**, validation {winner['score_cm']:.3f} cm "
        f"(lower {winner['per_set_cm']['lower']:.3f}, tilted {winner['per_set_cm']['tilted']:.3f}). "
        f"{len(qualified)} of {len(candidates)} candidates qualified (own plane within "
        + ", ".join(f"{plane} {bound:.3f}" for plane, bound in record["bounds_cm"].items())
        + f" cm); {len(pairs)} pairs scored, {record['searches']} searches in {record['search_wall_s']:.0f} s."
    )
    out += ["", "### Test cells: the chosen pair against the runs' final policies", ""]
    cells = sorted(chosen_test)
    out.append("| pair | validation | " + " | ".join(cells) + " |")
    out.append("|---|---|" + "---|" * len(cells))
    out.append(
        f"| **chosen** ({chosen['horizontal']} + {chosen['sagittal']}) | {winner['score_cm']:.3f} | " + " | ".join(f"**{chosen_test[c][0]:.3f} ± {chosen_test[c][1]:.3f}**" for c in cells) + " |"
    )
    for name, tests in final_tests.items():
        score = f"{scored_finals[name]:.3f}" if name in scored_finals else "not scored"
        same = " = the chosen pair" if name == final_pair_name(winner, finals) else ""
        out.append(f"| {name} (final policies{same}) | {score} | " + " | ".join(f"{tests[c][0]:.3f} ± {tests[c][1]:.3f}" for c in cells) + " |")
    for c in cells:
        line = f"- {c}: chosen {chosen_test[c][0]:.3f} cm; " + spread_line("final-policy pairs", [t[c][0] for t in final_tests.values()], chosen_test[c][0])
        scored = [scored_tests[scored_pair_name(p)][c][0] for p in pairs]
        rho = spearmanr([p["score_cm"] for p in pairs], scored).statistic
        line += f"; {spread_line('pairs scored', scored, chosen_test[c][0])}; Spearman's rho between their validation score and this cell {rho:.2f}"
        out += ["", line + "."]
    out += ["", "### Every candidate", ""]
    out.append("| candidate | plane | own plane (cm) | home (cm) | qualified | best validation of its pairs (cm) |")
    out.append("|---|---|---|---|---|---|")
    for c in candidates:
        mark = " (chosen)" if chosen[c["plane"]] == c["name"] else ""
        best = f"{best_of[c['name']]:.3f}" if c["name"] in best_of else "–"
        out.append(f"| {c['name']}{mark} | {c['plane']} | {c['own_error_cm']:.3f} | {c['own_home_cm']:.3f} | {'yes' if c['qualified'] else 'no'} | {best} |")
    out += ["", "### Every pair scored", ""]
    out.append("| round | horizontal | sagittal | validation (cm) | lower | tilted |" + "".join(f" test: {c} |" for c in cells))
    out.append("|---|---|---|---|---|---|" + "---|" * len(cells))
    for p in pairs:
        mark = "**" if p is winner else ""
        tests = [scored_tests[scored_pair_name(p)][c] for c in cells]
        out.append(
            f"| {p['round']} | {p['horizontal']} | {p['sagittal']} | {mark}{p['score_cm']:.3f}{mark} | "
            f"{p['per_set_cm']['lower']:.3f} ± {p['per_set_std_cm']['lower']:.3f} | {p['per_set_cm']['tilted']:.3f} ± {p['per_set_std_cm']['tilted']:.3f} |"
            + "".join(f" {m:.3f} ± {sd:.3f} |" for m, sd in tests)
        )
    return out + [""]


def main() -> None:
    rule = json.loads((DIR / "original" / "selection.json").read_text())["rule"]
    print("# The selection, arm by arm\n")
    print(
        f"Written by `.venv/bin/python results/selection/report.py` from the committed records. Rule, fixed before any test cell: "
        f"qualify on the own plane within {rule['qualify_cm']} cm (where no candidate of a plane reaches it, its best plus "
        f"{rule['qualify_slack_cm']} cm); score a pair on {' and '.join(rule['validation_sets'])} at (L_h, L_s) = "
        f"{tuple(rule['cell'])}, {rule['repeats']} repeats x 8 targets x {rule['generations']} generations from 0, seed 0 "
        f"(the mean of the two sets' mean errors); rounds (each plane's candidates beside the other plane's best so far), "
        f"then the top {rule['top']} x {rule['top']} in full; the lowest score wins, ties within {rule['tie_cm']} cm going to "
        "the pair whose policies reach their own planes better. "
        "Test cells: 3 repeats x 8 targets x 500 generations from 0, seed 0, on the original arm.\n"
    )
    print(
        "Every pair scored has its test cells beside its validation score, searched after the choice "
        "(`sh results/selection/test_scored_pairs.sh <arm>`, on the candidates' snapshots rebuilt by "
        "`train_candidates.sh`), as have the nine pairs of each arm's final policies.\n"
    )
    for arm in ARMS:
        print("\n".join(arm_report(arm)))


if __name__ == "__main__":
    main()
