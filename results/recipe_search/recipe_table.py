"""The recipe search's table and learning-curve figure, from the runs' own files.

    .venv/bin/python results/recipe_search/recipe_table.py   # writes table.md and learning_curves.png here

One row per line of candidates.txt that has finished (summary.json present): the change
from the quick preset, seed, steps, wall time, and the deterministic policy's mean error
at the target and back home over the 8 targets (evaluation.json); then, for each recipe run
with several seeds, the median and range over them.
"""

from __future__ import annotations

import json
import re
import statistics
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = Path(__file__).resolve().parents[2] / "results" / "recipe_search"
PAPER_CM = {"horizontal": 0.781, "sagittal": 0.863}  # the paper's own policies (table 3)


def candidates() -> list[dict[str, str]]:
    rows = []
    for line in (HERE / "candidates.txt").read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            tag, target_set, seed, steps, flags = (p.strip() for p in line.split("|"))
            rows.append({"tag": tag, "target_set": target_set, "seed": seed, "steps": steps, "flags": flags})
    return rows


def finished(rows: list[dict[str, str]]) -> list[tuple[dict[str, str], dict, list[dict]]]:
    out = []
    for row in rows:
        folder = HERE / row["tag"]
        if (folder / "summary.json").exists():
            summary = json.loads((folder / "summary.json").read_text())
            curve = json.loads((folder / "learning_curve.json").read_text())
            out.append((row, summary, curve))
    return out


def markdown(runs) -> str:
    lines = [
        "| run | plane | seed | steps | change from `quick` | wall (s) | at the target (cm) | back home (cm) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row, s, _ in runs:
        te, he = s["target_error_cm"], s["initial_error_cm"]
        change = row["flags"].replace("|", "\\|") or "none"
        lines.append(
            f"| {row['tag']} | {row['target_set']} | {row['seed']} | {s['steps'] / 1e6:.1f} M | `{change}` | "
            f"{s['wall_time_s']:.0f} | {te['mean']:.3f} ± {te['std']:.3f} | {he['mean']:.3f} ± {he['std']:.3f} |"
        )
    return "\n".join(lines) + "\n"


def by_recipe(runs) -> dict[tuple[str, str, str], list]:
    """The runs grouped by recipe (plane, steps, flags), a recipe's seeds together, in the
    order of each recipe's first run."""
    groups: dict[tuple[str, str, str], list] = {}
    for run in runs:
        row = run[0]
        groups.setdefault((row["target_set"], row["steps"], row["flags"]), []).append(run)
    return groups


def seeds_markdown(runs) -> str:
    """One row per recipe run with more than one seed: the median and the range over its
    seeds, the figure a kept candidate is judged by."""
    lines = [
        "| plane | steps | change from `quick` | seeds | at the target: median (range) (cm) | back home: median (range) (cm) |",
        "|---|---|---|---|---|---|",
    ]
    for (target_set, steps, flags), group in by_recipe(runs).items():
        summaries = [s for _, s, _ in group]
        if len(summaries) < 2:
            continue
        cols = []
        for key in ("target_error_cm", "initial_error_cm"):
            means = sorted(s[key]["mean"] for s in summaries)
            cols.append(f"{statistics.median(means):.3f} ({means[0]:.3f}-{means[-1]:.3f})")
        seeds = ", ".join(str(s["seed"]) for s in summaries)
        change = flags.replace("|", "\\|") or "none"
        lines.append(f"| {target_set} | {int(steps) / 1e6:.1f} M | `{change}` | {seeds} | {cols[0]} | {cols[1]} |")
    return "\n".join(lines) + "\n"


def recipe_label(tag: str) -> str:
    """A recipe's name in the figure: its first run's tag without the plane's prefix and the
    seed's suffix."""
    return re.sub(r"_seed\d+$", "", tag.split("_", 1)[1])


def figure(runs, path: Path) -> None:
    """One panel per plane; a recipe's seeds share a colour and one legend entry."""
    sets = sorted({row["target_set"] for row, _, _ in runs})
    fig, axes = plt.subplots(1, len(sets), figsize=(6 * len(sets), 6.2), squeeze=False)
    colours = plt.get_cmap("tab20")
    for ax, target_set in zip(axes[0], sets):
        recipes = [group for (plane, _, _), group in by_recipe(runs).items() if plane == target_set]
        for index, group in enumerate(recipes):
            name = recipe_label(group[0][0]["tag"])
            label = f"{name} ({len(group)} seeds)" if len(group) > 1 else name
            for k, (_, _, curve) in enumerate(group):
                pts = [(c["steps"] / 1e6, c["eval_target_error_cm"]) for c in curve if "eval_target_error_cm" in c]
                ax.plot(*zip(*pts), label=label if k == 0 else None, lw=1.0, color=colours(index % 20))
        ax.axhline(PAPER_CM[target_set], color="k", ls="--", lw=1, label=f"paper {PAPER_CM[target_set]} cm")
        optimum = HERE / f"reward_optimum_{target_set}.json"
        if optimum.exists():
            floor = json.loads(optimum.read_text())["target_error_cm_mean"]
            ax.axhline(floor, color="k", ls=":", lw=1, label=f"the reward's optimum, original arm {floor:.3f} cm")
        ax.set(yscale="log", xlabel="environment steps (M)", ylabel="deterministic error at the target (cm)", title=target_set)
        ax.set_ylim(0.5, 30)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, ncol=2, loc="upper center", bbox_to_anchor=(0.5, -0.14))
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main() -> None:
    runs = finished(candidates())
    table = markdown(runs) + "\n" + seeds_markdown(runs)
    (HERE / "table.md").write_text(table)
    figure(runs, HERE / "learning_curves.png")
    print(table)


if __name__ == "__main__":
    main()
