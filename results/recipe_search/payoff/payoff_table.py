"""The table of results/recipe_search/payoff: table 3's two paper cells from each pair of
a recipe's policies, every horizontal seed with every sagittal one
(``<horizontal tag>__<sagittal tag>/<target set>__Lh<a>_Ls<b>.npz``), mean ± s.d. over
every search (repeats x targets), beside each policy's own error on its learned plane (its
recipe-search summary.json); then the crossed pairs (``shipped_*``, ``previous_*``, and
``simplified_*``: a kept-recipe policy trained on the simplified hand, its own error on
that hand), the quick preset's pair's (shipped before the six were retrained:
``shipped_*``) and the previous pair's cells from results/exact_arm/fast_8m/table3_cells,
either horizontal repertory alone, and the spread of each
cell over each recipe's pairs (``RECIPES``). Last, every horizontal repertory beside the
same sagittal one (``<horizontal>__shipped_sagittal``), with what its policy is, the
policy's own error and the repertory's alone on the horizontal targets (``own_plane/``);
and repertories' X refitted from other NMF starts (``nmf_starts/``), each beside the other
plane's shipped one.

    .venv/bin/python results/recipe_search/payoff/payoff_table.py results/recipe_search/payoff
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "exact_arm" / "table3_cells"))  # table3_cells.py lives with its results
from table3_cells import cell  # noqa: E402

CELLS = ("frontal__Lh5_Ls4", "upper__Lh5_Ls5")
GOAL_CM = {"frontal__Lh5_Ls4": 0.62, "upper__Lh5_Ls5": 0.75}  # the paper's own cells
RESULTS = Path(__file__).resolve().parents[3] / "results"
TABLE3_CELLS = RESULTS / "exact_arm" / "fast_8m" / "table3_cells"  # the shipped_* pair's


def own_error(tag: str, recipe_search: Path) -> str:
    summary = recipe_search / tag / "summary.json"
    if not summary.is_file():  # the shipped or the previous pair's policy: docs/training.md, docs/payoff.md
        return ""
    s = json.loads(summary.read_text())
    return f" {s['target_error_cm']['mean']:.3f} / {s['initial_error_cm']['mean']:.3f}"


# The recipes whose every horizontal seed was searched beside every sagittal one, by their
# seed-0 (horizontal) and seed-1 (sagittal) tags; further seeds add `_seedN` (seed_of).
RECIPES = {
    "the kept recipe": ("h_raw_4m_ls13", "s_raw_4m_ls13"),
    "the kept recipe at width 128": ("h_raw_ls13_w128_6m4", "s_raw_ls13_w128_6m4"),
    "width 128, log-std schedule, tail average": ("h_raw_ls13_w128_6m4_lsf46_avg25", "s_raw_ls13_w128_6m4_lsf46_avg25"),
    "width 128, log-std schedule, tail average, discount 1": ("h_raw_ls13_w128_6m4_lsf46_avg25_g1", "s_raw_ls13_w128_6m4_lsf46_avg25_g1"),
}

# What each horizontal repertory's policy is: recipe, steps, seed, the hand it was trained on
# and the arm its 8 trials (the synergies' torques) were rolled out on; its own error on the
# horizontal targets comes from its recipe-search summary.json or an evaluation in own_plane/.
HORIZONTAL = {
    "shipped_horizontal": ("`quick`, 8 M, seed 0 (results/exact_arm/fast_8m/policies)", "authors'", "authors'", "h_fast_8m"),
    "h_fast_8m_seed10": ("`quick`, 8 M, seed 10", "authors'", "authors'", "h_fast_8m_seed10"),
    "h_fast_8m_seed20": ("`quick`, 8 M, seed 20", "authors'", "authors'", "h_fast_8m_seed20"),
    "previous_horizontal": ("`quick`, 8 M, seed 0 (results/simplified_arm)", "simplified", "simplified", "previous_horizontal_authors_arm"),
    "previous_horizontal_authors_arm": ("the same policy", "simplified", "authors'", "previous_horizontal_authors_arm"),
    "longer_training_horizontal_authors_arm": ("`quick`, 4 M, seed 0 (results/longer_training)", "simplified", "authors'", "longer_training_horizontal_authors_arm"),
    "h_raw_4m_ls13": ("kept, 4 M, seed 0", "authors'", "authors'", "h_raw_4m_ls13"),
    "h_raw_4m_ls13_seed10": ("kept, 4 M, seed 10", "authors'", "authors'", "h_raw_4m_ls13_seed10"),
    "h_raw_4m_ls13_seed20": ("kept, 4 M, seed 20", "authors'", "authors'", "h_raw_4m_ls13_seed20"),
    "simplified_h_raw_4m_ls13": ("kept, 4 M, seed 0", "simplified", "simplified", "simplified_h_raw_4m_ls13"),
    "h_raw_ls13_w128_6m4": ("kept at 128 × 128, 6.4 M, seed 0", "authors'", "authors'", "h_raw_ls13_w128_6m4"),
    "h_raw_ls13_w128_6m4_seed10": ("kept at 128 × 128, 6.4 M, seed 10", "authors'", "authors'", "h_raw_ls13_w128_6m4_seed10"),
    "h_raw_ls13_w128_6m4_seed20": ("kept at 128 × 128, 6.4 M, seed 20", "authors'", "authors'", "h_raw_ls13_w128_6m4_seed20"),
}


def recipe_of(pair: Path) -> str | None:
    """The recipe whose two seeds the pair is, or None for a crossed pair."""
    h, s = pair.name.split("__")
    return next((name for name, (hp, sp) in RECIPES.items() if seed_of(h, hp) and seed_of(s, sp)), None)


def seed_of(tag: str, recipe_tag: str) -> bool:
    """Whether ``tag`` is the recipe's run or one of its further seeds (``<tag>_seedN``)."""
    return tag == recipe_tag or tag.startswith(recipe_tag + "_seed")


def pair_order(pair: Path) -> tuple[int, str]:
    """The recipes' pairs first, recipe by recipe, then the crossed ones; by name within."""
    recipe = recipe_of(pair)
    return (list(RECIPES).index(recipe) if recipe else len(RECIPES), pair.name)


def mean_target_error(path: Path) -> float:
    with np.load(path) as z:
        return float(z["target_error_cm"].mean())


def searched_both(folder: Path) -> bool:
    return all((folder / f"{c}.npz").is_file() for c in CELLS)


def policy_error(source: str, directory: Path) -> str:
    """The policy's own target / home error (cm): its evaluation on the authors' arm, else its run's."""
    evaluation = directory / "own_plane" / f"{source}.npz"
    if evaluation.is_file():
        with np.load(evaluation) as z:
            return f"{z['target_error_cm'].mean():.3f} / {z['home_error_cm'].mean():.3f}"
    own = own_error(source, directory.parent).strip()
    if not own:
        return "—"
    arm = json.loads((directory.parent / source / "config.json").read_text())["params"]["arm"]
    return own + (" (simplified hand)" if arm.get("geometry") == "simplified" else "")


def activation_sparsity(H: np.ndarray) -> float:
    """Mean over the trials of Hoyer's sparsity of a trial's activations H[:, n]: 1 when one
    synergy makes the trial, 0 when all take an equal part."""
    n = H.shape[0]
    l1, l2 = np.abs(H).sum(axis=0), np.sqrt((H**2).sum(axis=0))
    return float(np.mean((np.sqrt(n) - l1 / l2) / (np.sqrt(n) - 1)))


def nmf_starts_table(directory: Path) -> list[str]:
    """Repertories' X refitted from other NMF starts (nmf_starts/, results/recipe_search/payoff/nmf_starts.py),
    each beside the other plane's shipped repertory, and the extraction's own (nndsvd) fits."""

    def row(name: str, start: str, synergies: Path, searched: Path) -> str:
        beside = "shipped_horizontal" if name.endswith("_sagittal") else "shipped_sagittal"
        with np.load(synergies) as z:
            r2, sparsity = float(z["r2_curve"][4]), activation_sparsity(z["H5"])
        cells = " | ".join(f"{mean_target_error(searched / f'{c}.npz'):.3f}" for c in CELLS)
        return f"| {name} | {start} | {beside} | {r2:.4f} | {sparsity:.3f} | {cells} |"

    refits = [p for p in sorted((directory / "nmf_starts").glob("*__*.npz")) if searched_both(p.with_suffix(""))]
    if not refits:
        return []
    rows = [row(*p.stem.split("__"), p, p.with_suffix("")) for p in refits]
    for name in sorted({p.stem.split("__")[0] for p in refits}):
        pair = "shipped_horizontal__shipped_sagittal" if name.endswith("_sagittal") else f"{name}__shipped_sagittal"
        rows.append(row(name, "nndsvd (the extraction's)", synergies_path(name, directory), directory / pair))
    head = "| repertory's X | NMF start | beside | R² at L = 5 | activation sparsity at L = 5 | frontal Lh5_Ls4 (cm) | upper Lh5_Ls5 (cm) |"
    return ["", head, "|---|---|---|---|---|---|---|", *sorted(rows)]


def horizontal_table(directory: Path) -> list[str]:
    """Every horizontal repertory on disk beside the shipped sagittal one, best upper cell first."""
    rows = []
    for name, (policy, trained_on, trials_on, source) in HORIZONTAL.items():
        pair = directory / f"{name}__shipped_sagittal"
        if not searched_both(pair):
            continue
        with np.load(synergies_path(name, directory)) as z:
            r2, sparsity = float(z["r2_curve"][4]), activation_sparsity(z["H5"])
        own_plane = directory / "own_plane" / f"{name}__horizontal_Lh5.npz"
        alone = f"{mean_target_error(own_plane):.3f}" if own_plane.is_file() else "—"
        cells = " | ".join(f"{mean_target_error(pair / f'{c}.npz'):.3f}" for c in CELLS)
        rows.append(
            (mean_target_error(pair / f"{CELLS[1]}.npz"), f"| {name} | {policy} | {trained_on} | {trials_on} | {policy_error(source, directory)} | {alone} | {r2:.3f} | {sparsity:.3f} | {cells} |")
        )
    if not rows:
        return []
    head = "| horizontal repertory | policy: recipe, steps, seed | trained on the hand | trials rolled out on | policy on its targets: target / home (cm) | repertory alone on its targets, L_h = 5 (cm) | R² at L = 5 | activation sparsity at L = 5 | frontal Lh5_Ls4 beside the shipped sagittal (cm) | upper Lh5_Ls5 beside the shipped sagittal (cm) |"
    return ["", head, "|---|---|---|---|---|---|---|---|---|---|", *(line for _, line in sorted(rows))]


def synergies_path(name: str, directory: Path) -> Path:
    """As command.sh's synergies(): the committed file of a repertory."""
    if name.startswith("shipped_"):
        return TABLE3_CELLS / f"{name.removeprefix('shipped_')}_synergies.npz"
    if name.startswith("previous_") and not name.endswith("_authors_arm"):
        return RESULTS / "simplified_arm" / "paper" / "synergies" / f"{name.removeprefix('previous_')}.npz"
    return directory / "synergies" / f"{name}.npz"


def main(directory: Path) -> None:
    pairs = sorted((p for p in directory.iterdir() if p.is_dir() and "__" in p.name), key=pair_order)
    head = " | ".join(f"{c.replace('__', ' ')}: at the target (cm) | home (cm)" for c in CELLS)
    lines = [f"| horizontal policy: target / home (cm) | sagittal policy: target / home (cm) | {head} |", "|---|---|" + "---|---|" * len(CELLS)]
    for pair in pairs:
        h, s = pair.name.split("__")
        own = f"{h}{own_error(h, directory.parent)} | {s}{own_error(s, directory.parent)}"
        lines.append(f"| {own} | " + " | ".join(cell(pair / f"{c}.npz") for c in CELLS) + " |")
    for label, folder in (("the quick preset's pair (results/exact_arm/fast_8m)", "after_step"), ("the previous pair (simplified hand)", "previous_policies")):
        lines.append(f"| {label} | | " + " | ".join(cell(TABLE3_CELLS / folder / f"{c}.npz") for c in CELLS) + " |")
    alone = sorted(p for p in directory.iterdir() if p.is_dir() and p.name.endswith("_horizontal"))
    if alone:
        lines += ["", "| horizontal repertory alone | frontal Lh5_Ls0: at the target (cm) | home (cm) | upper Lh5_Ls0: at the target (cm) | home (cm) |", "|---|---|---|---|---|"]
        lines += [f"| {p.name} | " + " | ".join(cell(p / f"{t}__Lh5_Ls0.npz") for t in ("frontal", "upper")) + " |" for p in alone]
    lines.append("")
    for recipe in RECIPES:
        for c in CELLS:
            errors = [mean_target_error(pair / f"{c}.npz") for pair in pairs if recipe_of(pair) == recipe and (pair / f"{c}.npz").is_file()]
            if errors:
                lines.append(
                    f"{c.replace('__', ' ')} over the {len(errors)} pairs of {recipe}: median {np.median(errors):.3f} cm, "
                    f"{min(errors):.3f}-{max(errors):.3f}; goal < {GOAL_CM[c]}; under it: {sum(e < GOAL_CM[c] for e in errors)}"
                )
    lines += horizontal_table(directory) + nmf_starts_table(directory)
    (directory / "table.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main(Path(sys.argv[1]))
