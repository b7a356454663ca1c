"""What one experiment runs: the presets, the policies to train and the maps to sweep."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, cast

from .. import budgets, constants
from ..bodies import body_of
from ..params import ArmName, ArmParams, CMAParams, ExperimentParams, ExtractParams, GeneralizeParams, RepertoryRef, SelectParams, SweepParams, TargetSetName, TaskParams, TrainParams
from ..training.shipped import shipped_policy_path

# The presets and the paper's cells live in ..budgets (no imports, for the job service's
# admission cost); re-exported here, where the rest of the experiment reads them.
TRAINED_SETS, ALL_SETS, NEW_SETS = budgets.TRAINED_SETS, budgets.ALL_SETS, budgets.NEW_SETS
EXPERIMENT_PRESETS, PAPER_CELLS = budgets.EXPERIMENT_PRESETS, budgets.PAPER_CELLS
TRANSFER_CELL, TRANSFER_ARMS = budgets.TRANSFER_CELL, budgets.TRANSFER_ARMS
# Candidate k of a policy trains at the policy's seed + 10 k: the seeds of
# results/selection/runs.txt, clear of the 2-per-arm seeds of the policies themselves.
CANDIDATE_SEED_STRIDE = 10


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
    def sweep_sets(self) -> tuple[TargetSetName, ...]:
        """The new planes first: they carry the paper's claim, and a stopped run has them."""
        if self.params.sweep_sets:
            return tuple(dict.fromkeys(self.params.sweep_sets))
        return NEW_SETS + TRAINED_SETS if self.cells_mode == "grid" else NEW_SETS

    @property
    def extract(self) -> ExtractParams:
        return ExtractParams(policy="experiment", max_iter_r2=self.nmf_max_iter_r2)

    @property
    def cma(self) -> CMAParams:
        stop: Literal["paper", "converged"] = "converged" if self.map_rule == "converged" else "paper"
        return CMAParams(generations=self.generations, repeats=self.repeats, seed=self.params.seed, stop=stop)

    @property
    def map_cma(self) -> CMAParams:
        """The maps' CMA-ES: under the converged rule, cells also start from their neighbours."""
        return self.cma.model_copy(update={"init": "neighbour"}) if self.map_rule == "converged" else self.cma

    def arm(self, name: ArmName = "original") -> ArmParams:
        """One of the experiment's arms, with its hand."""
        return experiment_arm(self.params, name)

    def sweep_params(self, target_set: TargetSetName) -> SweepParams:
        lh_values, ls_values = budgets.sweep_values(target_set, self.grid_max, self.cells_mode)
        return SweepParams(
            sources=[policy_key("original", s) for s in TRAINED_SETS],
            arm=self.arm(),
            task=TaskParams(target_set=target_set),
            lh_values=lh_values,
            ls_values=ls_values,
            cma=self.map_cma,
        )

    def transfer_params(self, arm: ArmName) -> GeneralizeParams:
        lh, ls = (min(n, self.grid_max) for n in TRANSFER_CELL)
        return GeneralizeParams(
            repertories=[RepertoryRef(source=policy_key(arm, s), n_synergies=n) for s, n in zip(TRAINED_SETS, (lh, ls))],
            arm=self.arm(),
            task=TaskParams(target_set="frontal"),
            cma=self.cma,
        )

    def progress_params(self) -> GeneralizeParams:
        """The frontal targets at the paper's first cell, one repeat: the search we draw."""
        lh, ls = self.reported_cells("frontal")[0]
        return GeneralizeParams(
            repertories=[RepertoryRef(source=s, n_synergies=n) for s, n in zip(TRAINED_SETS, (lh, ls))],
            arm=self.arm(),
            task=TaskParams(target_set="frontal"),
            cma=self.cma.model_copy(update={"repeats": 1}),
        )

    @property
    def arms(self) -> tuple[ArmName, ...]:
        return ("original", *(TRANSFER_ARMS if self.arm_transfer else ()))

    def candidate_train(self, key: str, index: int) -> TrainParams:
        """Candidate ``index`` of policy ``key``: its seed + 10 index, keeping its weights
        every ``checkpoint_every`` steps along the run when asked."""
        tp = self.train[key]
        return tp.model_copy(update={"seed": tp.seed + CANDIDATE_SEED_STRIDE * index, "snapshot_every": self.params.checkpoint_every})

    def select_params(self, horizontal: list[str], sagittal: list[str]) -> SelectParams:
        """The selection of one arm's pair: ``SelectParams``' rule (validation sets, cell,
        qualification, rounds), with the experiment's generations and seed. Every arm's
        candidates are scored on the original arm, as the arm transfer uses them."""
        cell = tuple(min(n, self.grid_max) for n in SelectParams.model_fields["cell"].default)
        cma = SelectParams.model_fields["cma"].default.model_copy(update={"generations": self.generations, "seed": self.params.seed})
        return SelectParams(horizontal=horizontal, sagittal=sagittal, arm=self.arm(), cell=cell, cma=cma)

    def reported_cells(self, target_set: str) -> list[tuple[int, int]]:
        """The paper's cells on this set, clipped to the grid (small presets sweep less)."""
        return budgets.reported_cells(target_set, self.grid_max)


def experiment_arm(params: ExperimentParams, name: ArmName = "original") -> ArmParams:
    return ArmParams(name=name, geometry=params.arm_geometry or constants.DEFAULT_ARM_GEOMETRY, body=params.body)


def plan_experiment(params: ExperimentParams) -> ExperimentPlan:
    preset = EXPERIMENT_PRESETS[params.preset]
    transfer = preset.arm_transfer if params.arm_transfer is None else params.arm_transfer
    if not body_of(experiment_arm(params)).link_lengths:  # no shorter or longer version of it
        if params.arm_transfer:
            raise ValueError("arm_transfer: the shorter and longer arms are the authors' skeleton's (table 4); this body has its own geometry")
        transfer = False
    if transfer == "if shipped":
        transfer = all(shipped_policy_path(TrainParams(arm=experiment_arm(params, arm), task=TaskParams(target_set=s))) for arm in TRANSFER_ARMS for s in TRAINED_SETS)
    arms = cast("list[ArmName]", ["original"] + (list(TRANSFER_ARMS) if transfer else []))
    # A selection trains its candidates (ExperimentParams refuses shipped_policies with it).
    shipped = False if params.selecting else preset.shipped if params.shipped_policies is None else params.shipped_policies
    train = {}
    for a, arm in enumerate(arms):
        for s, target_set in enumerate(TRAINED_SETS):
            train[policy_key(arm, target_set)] = TrainParams(
                preset=params.train_preset or preset.train_preset,
                arm=experiment_arm(params, arm),
                task=TaskParams(target_set=target_set),
                total_steps=params.train_steps,
                seed=params.seed + 2 * a + s,  # one seed per policy, as the authors ran
                shipped=shipped,
            )
    return ExperimentPlan(
        params=params,
        train=train,
        generations=params.generations or preset.generations,
        repeats=params.repeats or preset.repeats,
        grid_max=params.grid_max if params.grid_max is not None else min(preset.grid_max, constants.MAX_SYNERGIES),
        arm_transfer=transfer,
        nmf_max_iter_r2=preset.nmf_max_iter_r2,
        cells_mode=preset.cells,
        map_rule=params.map_rule or preset.map_rule,
        shipped={k: path for k, tp in train.items() if tp.shipped and (path := shipped_policy_path(tp))},
    )
