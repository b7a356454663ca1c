"""Validation scores of every pair of results/recipe_search/payoff, beside its test cells.

Each pair folder ``<horizontal>__<sagittal>/`` there holds table 3's two paper cells
(frontal (5, 4), upper (5, 5); 3 repeats x 8 targets x 500 generations). Here the same two
repertories are scored as ``synergy select`` scores a pair (``selection.PairScorer``: lower
and tilted at (5, 5), 2 repeats x 8 targets x 500 generations from 0, seed 0), and the
validation score is set against the test cells over every pair: Spearman's and Pearson's
correlation, and the test cells of the pair best on validation. The repertories' names map
to files as the payoff command's ``synergies()`` does.

    .venv/bin/python results/selection/payoff_validation/score_pairs.py PAYOFF_ROOT OUT_DIR

PAYOFF_ROOT is a tree holding results/recipe_search/payoff, results/exact_arm/fast_8m/
table3_cells and results/simplified_arm/paper/synergies (command.sh extracts it from the
commit that had them). Pairs already in OUT_DIR/scores.json are not scored again.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np
from scipy.stats import pearsonr, spearmanr

from synergy_core.experiment.files import read_npz, write_json
from synergy_core.params import ArmParams, SelectParams
from synergy_core.results import ExtractionResult
from synergy_core.selection import Candidate, PairScorer

TEST_CELLS = ("frontal__Lh5_Ls4", "upper__Lh5_Ls5")
# The recipes whose every horizontal seed was searched beside every sagittal one (the payoff
# table's RECIPES): by their seed-0 and seed-1 tags; further seeds add `_seedN`.
RECIPES = {
    "kept recipe, 4 M": ("h_raw_4m_ls13", "s_raw_4m_ls13"),
    "kept at width 128, 6.4 M": ("h_raw_ls13_w128_6m4", "s_raw_ls13_w128_6m4"),
    "width 128, log-std schedule, tail average, 6.4 M": ("h_raw_ls13_w128_6m4_lsf46_avg25", "s_raw_ls13_w128_6m4_lsf46_avg25"),
    "the same with discount 1": ("h_raw_ls13_w128_6m4_lsf46_avg25_g1", "s_raw_ls13_w128_6m4_lsf46_avg25_g1"),
}
CHUNK = 4  # pairs per batch; scores.json is written after each


def synergies_file(root: Path, name: str) -> Path:
    payoff = root / "results/recipe_search/payoff"
    if name.startswith("shipped_"):
        return root / "results/exact_arm/fast_8m/table3_cells" / f"{name.removeprefix('shipped_')}_synergies.npz"
    if name.startswith("previous_") and not name.endswith("_authors_arm"):
        return root / "results/simplified_arm/paper/synergies" / f"{name.removeprefix('previous_')}.npz"
    return payoff / "synergies" / f"{name}.npz"


def test_cell(pair_dir: Path, cell: str) -> float:
    return float(np.mean(read_npz(pair_dir / f"{cell}.npz")["target_error_cm"]))


def pairs_of(root: Path) -> list[tuple[str, str, Path]]:
    out = []
    for d in sorted((root / "results/recipe_search/payoff").iterdir()):
        if "__" not in d.name or not all((d / f"{c}.npz").is_file() for c in TEST_CELLS):
            continue
        h, s = d.name.split("__")
        if synergies_file(root, h).is_file() and synergies_file(root, s).is_file():
            out.append((h, s, d))
    return out


def candidate(root: Path, name: str, plane: str) -> Candidate:
    return Candidate(name, plane, float("nan"), float("nan"), ExtractionResult.from_arrays(read_npz(synergies_file(root, name))))


def main() -> None:
    root, out = Path(sys.argv[1]), Path(sys.argv[2])
    params = SelectParams(horizontal=["-"], sagittal=["-"], arm=ArmParams(geometry="authors"))
    path = out / "scores.json"
    scores = (
        json.loads(path.read_text())
        if path.is_file()
        else {
            "rule": {"validation_sets": params.validation_sets, "cell": list(params.cell), "repeats": params.cma.repeats, "generations": params.cma.generations, "seed": params.cma.seed},
            "pairs": {},
            "wall_s": 0.0,
        }
    )
    todo = [p for p in pairs_of(root) if f"{p[0]}__{p[1]}" not in scores["pairs"]]
    scorer = PairScorer(params)
    try:
        for k in range(0, len(todo), CHUNK):
            chunk = todo[k : k + CHUNK]
            t0 = time.monotonic()
            got = scorer.score([(candidate(root, h, "horizontal"), candidate(root, s, "sagittal")) for h, s, _ in chunk], "payoff")
            scores["wall_s"] += time.monotonic() - t0
            for (h, s, d), score in zip(chunk, got):
                scores["pairs"][f"{h}__{s}"] = {"validation_cm": score.score, "per_set_cm": score.per_set_cm, **{c: test_cell(d, c) for c in TEST_CELLS}}
            write_json(path, scores)
            print(f"{len(scores['pairs'])} pairs scored, {scores['wall_s']:.0f} s", flush=True)
    finally:
        scorer.close()
    write_table(scores, out / "table.md")


def recipe_of(pair: str) -> str | None:
    h, s = pair.split("__")
    of = lambda tag, base: tag == base or (tag.startswith(base + "_seed") and tag[len(base) + 5 :].isdigit())  # noqa: E731
    return next((name for name, (hb, sb) in RECIPES.items() if of(h, hb) and of(s, sb)), None)


def write_table(scores: dict, path: Path) -> None:
    rows = sorted(scores["pairs"].items(), key=lambda kv: kv[1]["validation_cm"])
    v = np.array([r["validation_cm"] for _, r in rows])
    t = np.array([np.mean([r[c] for c in TEST_CELLS]) for _, r in rows])
    rule = scores["rule"]
    lines = [
        f"# Validation against test over {len(rows)} pairs of results/recipe_search/payoff",
        "",
        f"Validation: {' and '.join(rule['validation_sets'])} at (L_h, L_s) = {tuple(rule['cell'])}, {rule['repeats']} repeats x 8 targets x {rule['generations']} generations, seed {rule['seed']}; "
        "test: frontal (5, 4) and upper (5, 5), 3 repeats x 8 targets x 500 generations (the payoff table's). Mean target error, cm.",
        "",
        f"- Spearman (validation score, mean of the two test cells): {spearmanr(v, t).statistic:.3f}; Pearson {pearsonr(v, t).statistic:.3f}",
        f"- Best on validation: {rows[0][0]} ({rows[0][1]['validation_cm']:.3f}): frontal {rows[0][1][TEST_CELLS[0]]:.3f}, upper {rows[0][1][TEST_CELLS[1]]:.3f}",
        f"- Test cells over all pairs: frontal median {np.median([r[TEST_CELLS[0]] for _, r in rows]):.3f}, upper median {np.median([r[TEST_CELLS[1]] for _, r in rows]):.3f}",
        f"- Searches' wall time: {scores['wall_s']:.0f} s",
        "",
        "Each recipe over its pairs of seeds (medians; the pairs scored so far):",
        "",
        "| recipe | pairs | validation | frontal (5, 4) | upper (5, 5) |",
        "|---|---|---|---|---|",
    ]
    for name in RECIPES:
        mine = [r for k, r in rows if recipe_of(k) == name]
        if mine:
            med = lambda key: float(np.median([r[key] for r in mine]))  # noqa: E731
            lines.append(f"| {name} | {len(mine)} | {med('validation_cm'):.3f} | {med(TEST_CELLS[0]):.3f} | {med(TEST_CELLS[1]):.3f} |")
    lines += [
        "",
        "| pair (horizontal__sagittal) | validation | lower | tilted | frontal (5, 4) | upper (5, 5) |",
        "|---|---|---|---|---|---|",
    ]
    for name, r in rows:
        per = r["per_set_cm"]
        lines.append(f"| {name} | {r['validation_cm']:.3f} | {per.get('lower', float('nan')):.3f} | {per.get('tilted', float('nan')):.3f} | {r[TEST_CELLS[0]]:.3f} | {r[TEST_CELLS[1]]:.3f} |")
    path.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
