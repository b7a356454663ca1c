"""What an experiment preset spends and which cells it sweeps: plain data, importing
nothing heavy, so the job service can price an experiment before accepting it
(``synergy_core.cost``) without loading the science. ``experiment.plan`` builds its plan
from the same numbers."""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

from pydantic import BaseModel, ConfigDict, Field

from . import constants

if TYPE_CHECKING:
    from .params import ArmName, TargetSetName

TRAINED_SETS: tuple[TargetSetName, ...] = ("horizontal", "sagittal")
ALL_SETS: tuple[TargetSetName, ...] = ("horizontal", "sagittal", "frontal", "upper")
NEW_SETS: tuple[TargetSetName, ...] = ("frontal", "upper")
# The validation sets: the only ones a selection among candidates may score on.
VALIDATION_SETS: tuple[TargetSetName, ...] = ("lower", "tilted")

# The PPO recipes by name (ppo_presets.PPO_PRESETS holds them).
TrainPresetName = Literal["fast", "quick", "paper", "smoke"]


class ExperimentPreset(BaseModel):
    """What one experiment preset spends and sweeps."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    train_preset: TrainPresetName = Field(description="The PPO recipe its policies train with (ppo_presets).")
    generations: int = Field(default=500, description="CMA-ES generations per search (the most, under the converged rule).")
    repeats: int = Field(default=3, description="CMA-ES runs per target.")
    grid_max: int = Field(default=8, description="The maps sweep L_h, L_s over 0..grid_max.")
    arm_transfer: bool | Literal["if shipped"] = Field(default=True, description="Figure 7's arm transfer; 'if shipped': only when those arms' policies are shipped.")
    nmf_max_iter_r2: int = Field(default=constants.NMF_MAX_ITER_R2, description="NMF iterations per fit of the R^2 curve.")
    shipped: bool = Field(default=False, description="Load the shipped policies instead of training them.")
    cells: Literal["grid", "paper"] = Field(default="grid", description="grid: every set over 0..grid_max; paper: the new sets at the L_h and L_s of the paper's cells (and 0).")
    map_rule: Literal["paper", "converged"] = Field(
        default="paper",
        description="paper: every search 500 generations from 0; converged: a search ends once it has converged and a map's "
        "cells start from their neighbours' answers (CMAParams.stop, init; docs/performance.md measures it).",
    )


# "smoke" is sized to finish in minutes on 2 cores; "fast" and "paper" run the paper's full
# budgets and differ in how the policies are trained (and "fast" in its map rule). The
# admission cost prices every preset at its full generations, an upper bound for "converged".
EXPERIMENT_PRESETS: dict[str, ExperimentPreset] = {
    # smoke also fits its R^2 curve with fewer NMF iterations (its barely trained policies'
    # torques make coordinate descent crawl); the others keep the code's 10 000.
    "smoke": ExperimentPreset(train_preset="smoke", generations=40, repeats=1, grid_max=2, arm_transfer=False, nmf_max_iter_r2=1000),
    # demo never trains: it loads the shipped policies and searches only the paper's cells of
    # the new planes, one repeat each (the paper's headline in minutes), with the arm
    # transfer only when those arms' policies are shipped.
    "demo": ExperimentPreset(train_preset="fast", repeats=1, shipped=True, cells="paper", arm_transfer="if shipped"),
    "fast": ExperimentPreset(train_preset="fast", map_rule="converged"),
    "paper": ExperimentPreset(train_preset="paper"),
}

# Table 3's synergy rows: the paper's (L_h, L_s) cells on each new target set.
PAPER_CELLS = {"frontal": [(5, 4), (5, 0), (0, 8)], "upper": [(5, 5), (8, 0), (0, 6)]}
# Figure 7: synergies of the shorter and longer arms on the original arm, frontal targets.
TRANSFER_CELL = (4, 4)
TRANSFER_ARMS: tuple[ArmName, ...] = ("shorter", "longer")


def reported_cells(target_set: str, grid_max: int) -> list[tuple[int, int]]:
    """The paper's cells on this set, clipped to the grid (small presets sweep less)."""
    return [(min(lh, grid_max), min(ls, grid_max)) for lh, ls in PAPER_CELLS.get(target_set, [])]


def sweep_values(target_set: str, grid_max: int, cells_mode: str) -> tuple[list[int], list[int]]:
    """The L_h and L_s values one set's map sweeps: the whole grid, or the paper's cells."""
    if cells_mode == "grid":
        return list(range(grid_max + 1)), list(range(grid_max + 1))
    cells = reported_cells(target_set, grid_max)
    lh, ls = (sorted({0} | {c[i] for c in cells}) for i in (0, 1))
    return lh, ls
