"""What one experiment runs: the presets, the policies to train and the maps to sweep."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .. import choices
from ..params import ArmParams, CMAParams, ExperimentParams, ExtractParams, GeneralizeParams, RepertoryRef, SweepParams, TaskParams, TrainParams
from ..training.shipped import shipped_policy_path

TRAINED_SETS = ("horizontal", "sagittal")
ALL_SETS = ("horizontal", "sagittal", "frontal", "upper")
NEW_SETS = ("frontal", "upper")

# Per experiment preset: the training preset and the CMA-ES / sweep budgets. "smoke" is
# sized to finish in minutes on 2 cores; "fast" and "paper" run the paper's full budgets
# (500 generations, 3 repeats, L_h, L_s = 0..8) and differ in how the policies are trained.
# "demo" loads the shipped policies and searches only the paper's cells of the new planes
# (500 generations, one repeat): the paper's headline in minutes.
# ``cells``: "grid" sweeps every set over 0..grid_max; "paper" sweeps the new sets over the
# L_h and L_s values of the paper's cells (and 0) only.
# ``map_rule``: "paper" runs every search 500 generations from 0; "converged" (fast) ends a
# search once it has converged and starts a map's cells from their neighbours' answers
# (CMAParams.stop / init; docs/performance.md measures it on all four maps).
_FULL = {"generations": 500, "repeats": 3, "grid_max": 8, "arm_transfer": True, "nmf_max_iter_r2": choices.NMF_MAX_ITER_R2,
         "shipped": False, "cells": "grid", "map_rule": "paper"}
PRESETS: dict[str, dict] = {
    # smoke also fits its R^2 curve with fewer NMF iterations (its barely trained policies'
    # torques make coordinate descent crawl); the others keep the code's 10 000.
    "smoke": _FULL | {"train_preset": "smoke", "generations": 40, "repeats": 1, "grid_max": 2, "arm_transfer": False, "nmf_max_iter_r2": 1000},
    # demo never trains: it runs the arm transfer only when those arms' policies are shipped.
    "demo": _FULL | {"train_preset": "fast", "repeats": 1, "shipped": True, "cells": "paper", "arm_transfer": "if shipped"},
    "fast": _FULL | {"train_preset": "fast", "map_rule": "converged"},
    "paper": _FULL | {"train_preset": "paper"},
}

# Table 3's synergy rows: the paper's (L_h, L_s) cells on each new target set.
PAPER_CELLS = {"frontal": [(5, 4), (5, 0), (0, 8)], "upper": [(5, 5), (8, 0), (0, 6)]}
# Figure 7: synergies of the shorter and longer arms on the original arm, frontal targets.
TRANSFER_CELL = (4, 4)
TRANSFER_ARMS = ("shorter", "longer")


def policy_key(arm: str, target_set: str) -> str:
    """'horizontal' for the original arm, 'shorter/horizontal' for the others."""
    return target_set if arm == "original" else f"{arm}/{target_set}"


@dataclass(frozen=True)
class ExperimentPlan:
    params: ExperimentParams
    train: dict[str, TrainParams]
    generations: int
    repeats: int
    grid_max: int
    arm_transfer: bool
    nmf_max_iter_r2: int
    cells_mode: str = "grid"
    shipped: dict[str, Path] = field(default_factory=dict)
    map_rule: str = "paper"

    @property
    def sweep_sets(self) -> tuple[str, ...]:
        """The new planes first: they carry the paper's claim, and a stopped run has them."""
        if self.params.sweep_sets:
            return tuple(dict.fromkeys(self.params.sweep_sets))
        return NEW_SETS + TRAINED_SETS if self.cells_mode == "grid" else NEW_SETS

    @property
    def extract(self) -> ExtractParams:
        return ExtractParams(policy="experiment", max_iter_r2=self.nmf_max_iter_r2)

    @property
    def cma(self) -> CMAParams:
        stop = "converged" if self.map_rule == "converged" else "paper"
        return CMAParams(generations=self.generations, repeats=self.repeats, seed=self.params.seed, stop=stop)

    @property
    def map_cma(self) -> CMAParams:
        """The maps' CMA-ES: under the converged rule, cells also start from their neighbours."""
        return self.cma.model_copy(update={"init": "neighbour"}) if self.map_rule == "converged" else self.cma

    def sweep_params(self, target_set: str) -> SweepParams:
        if self.cells_mode == "grid":
            lh_values = ls_values = list(range(self.grid_max + 1))
        else:
            cells = self.reported_cells(target_set)
            lh_values, ls_values = (sorted({0} | {c[i] for c in cells}) for i in (0, 1))
        return SweepParams(
            sources=[policy_key("original", s) for s in TRAINED_SETS],
            task=TaskParams(target_set=target_set),
            lh_values=lh_values,
            ls_values=ls_values,
            cma=self.map_cma,
        )

    def transfer_params(self, arm: str) -> GeneralizeParams:
        lh, ls = (min(n, self.grid_max) for n in TRANSFER_CELL)
        return GeneralizeParams(
            repertories=[RepertoryRef(source=policy_key(arm, s), n_synergies=n) for s, n in zip(TRAINED_SETS, (lh, ls))],
            arm=ArmParams(name="original"),
            task=TaskParams(target_set="frontal"),
            cma=self.cma,
        )

    def progress_params(self) -> GeneralizeParams:
        """The frontal targets at the paper's first cell, one repeat: the search we draw."""
        lh, ls = self.reported_cells("frontal")[0]
        return GeneralizeParams(
            repertories=[RepertoryRef(source=s, n_synergies=n) for s, n in zip(TRAINED_SETS, (lh, ls))],
            task=TaskParams(target_set="frontal"),
            cma=self.cma.model_copy(update={"repeats": 1}),
        )

    def reported_cells(self, target_set: str) -> list[tuple[int, int]]:
        """The paper's cells on this set, clipped to the grid (small presets sweep less)."""
        return [(min(lh, self.grid_max), min(ls, self.grid_max)) for lh, ls in PAPER_CELLS.get(target_set, [])]


def plan_experiment(params: ExperimentParams) -> ExperimentPlan:
    preset = PRESETS[params.preset]
    transfer = preset["arm_transfer"] if params.arm_transfer is None else params.arm_transfer
    if transfer == "if shipped":
        transfer = all(
            shipped_policy_path(TrainParams(arm=ArmParams(name=arm), task=TaskParams(target_set=s)))
            for arm in TRANSFER_ARMS
            for s in TRAINED_SETS
        )
    arms = ["original"] + (list(TRANSFER_ARMS) if transfer else [])
    shipped = preset["shipped"] if params.shipped_policies is None else params.shipped_policies
    train = {}
    for a, arm in enumerate(arms):
        for s, target_set in enumerate(TRAINED_SETS):
            train[policy_key(arm, target_set)] = TrainParams(
                preset=preset["train_preset"],
                arm=ArmParams(name=arm),
                task=TaskParams(target_set=target_set),
                total_steps=params.train_steps,
                seed=params.seed + 2 * a + s,  # one seed per policy, as the authors ran
                shipped=shipped,
            )
    return ExperimentPlan(
        params=params,
        train=train,
        generations=params.generations or preset["generations"],
        repeats=params.repeats or preset["repeats"],
        grid_max=params.grid_max if params.grid_max is not None else min(preset["grid_max"], choices.MAX_SYNERGIES),
        arm_transfer=transfer,
        nmf_max_iter_r2=preset["nmf_max_iter_r2"],
        cells_mode=preset["cells"],
        map_rule=params.map_rule or preset["map_rule"],
        shipped={k: path for k, tp in train.items() if tp.shipped and (path := shipped_policy_path(tp))},
    )
