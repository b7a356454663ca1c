"""The paper preset's learning curve (deterministic error at the sagittal targets, original
arm) beside the shipped fast-preset policy's, from their checkpoint and sidecar:

    .venv/bin/python results/paper_preset/paper_preset_curves.py   # writes results/paper_preset/learning_curves.png
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = Path(__file__).resolve().parents[2] / "results" / "paper_preset"
FAST = HERE.parents[1] / "assets" / "policies" / "original_sagittal.json"


def eval_curve(curve: list[dict]) -> tuple[list[float], list[float]]:
    rows = [r for r in curve if "eval_target_error_cm" in r]
    return [r["steps"] / 1e6 for r in rows], [r["eval_target_error_cm"] for r in rows]


def main() -> None:
    paper = json.loads(next((HERE / "checkpoint").glob("step-*/state.json")).read_text())
    fast = json.loads(FAST.read_text())
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(*eval_curve(paper["learning_curve"]), label="paper preset (Spinning Up update)")
    ax.plot(*eval_curve(fast["learning_curve"]), label="fast preset (shipped)")
    ax.axhline(1.0, color="grey", ls="--", lw=0.8, label="1 cm")
    ax.set(xlabel="PPO steps (M)", ylabel="error at the target (cm)", yscale="log", title="original arm, sagittal targets, seed 1: deterministic policy")
    ax.legend()
    fig.tight_layout()
    fig.savefig(HERE / "learning_curves.png", dpi=120)


if __name__ == "__main__":
    main()
