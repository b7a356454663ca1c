"""What a job will cost before it runs, in simulated control steps: one step of one arm
in MuJoCo (10 ms of its time), the unit every stage of the method spends. A job's cost
includes every child it will create, so a service can refuse a request that would hold
its workers for a year, and say which fields to lower.

- ``train``: the PPO environment steps.
- ``evaluate``, ``extract``: one episode per target (the rollout; NMF simulates nothing).
- ``generalize``: repeats x targets searches, each ``popsize`` episodes a generation.
- ``sweep``: a ``generalize`` per cell with L' = L_h + L_s > 0.
- ``experiment``: the trainings, evaluations, extractions, sweeps, transfer and progress
  searches its plan creates.

Pure arithmetic on the parameter models (nothing is simulated or imported beyond them), so
an API can call it on every submit. Memory is not estimated: the bounds on the models keep
every batch within a few hundred MB.
"""

from __future__ import annotations

from dataclasses import dataclass

from . import budgets, choices
from .params import CMAParams, EvaluateParams, ExperimentParams, ExtractParams, GeneralizeParams, SweepParams, TaskParams, TrainParams

# The PPO presets' step budgets (training/presets.py, which imports torch; a test checks
# that the two agree).
TRAIN_PRESET_STEPS = {"paper": 30_000_000, "fast": 2_000_000, "smoke": 320_000}
EVALUATE_DIRECTIONS = 32  # an experiment's evaluate32 row


@dataclass(frozen=True)
class Cost:
    steps: int
    fields: tuple[str, ...]  # what to lower to make it cheaper


def n_targets(task: TaskParams) -> int:
    return len(task.targets) if task.targets is not None else task.n_directions


def train_cost(p: TrainParams) -> Cost:
    return Cost(p.total_steps or TRAIN_PRESET_STEPS[p.preset], ("total_steps", "preset"))


def rollout_cost(task: TaskParams | None) -> int:
    return n_targets(task or TaskParams()) * choices.EPISODE_STEPS


def evaluate_cost(p: EvaluateParams) -> Cost:
    return Cost(rollout_cost(p.task), ("task.targets", "task.n_directions"))


def extract_cost(p: ExtractParams) -> Cost:
    return Cost(rollout_cost(p.task), ("task.targets", "task.n_directions"))


def search_steps(n_synergies: int, task: TaskParams, cma: CMAParams) -> int:
    """Every CMA-ES search of one repertory size over a task's targets, all repeats."""
    popsize = cma.popsize or choices.cma_population_size(n_synergies)
    return cma.repeats * n_targets(task) * popsize * cma.generations * choices.EPISODE_STEPS


CMA_FIELDS = ("cma.generations", "cma.repeats", "cma.popsize", "task.targets")


def generalize_cost(p: GeneralizeParams) -> Cost:
    return Cost(search_steps(sum(r.n_synergies for r in p.repertories), p.task, p.cma), CMA_FIELDS)


def sweep_cells(lh_values: list[int], ls_values: list[int]) -> list[tuple[int, int]]:
    return [(lh, ls) for lh in lh_values for ls in ls_values if lh + ls > 0]


def sweep_cost(p: SweepParams) -> Cost:
    steps = sum(search_steps(lh + ls, p.task, p.cma) for lh, ls in sweep_cells(p.lh_values, p.ls_values))
    return Cost(steps, ("lh_values", "ls_values", *CMA_FIELDS))


def experiment_cost(p: ExperimentParams) -> Cost:
    """An upper bound: a policy asked for as shipped counts as trained (it is trained when
    none is shipped), and so does the arm transfer of ``demo``."""
    preset = budgets.EXPERIMENT_PRESETS[p.preset]
    transfer = bool(preset["arm_transfer"]) if p.arm_transfer is None else p.arm_transfer
    arms = 1 + (len(budgets.TRANSFER_ARMS) if transfer else 0)
    given = (p.horizontal_policy is not None) + (p.sagittal_policy is not None)
    per_policy = p.train_steps or TRAIN_PRESET_STEPS[preset["train_preset"]]
    train = (arms * len(budgets.TRAINED_SETS) - given) * per_policy
    analyze = len(budgets.TRAINED_SETS) * (
        len(budgets.ALL_SETS) * 8 * choices.EPISODE_STEPS + EVALUATE_DIRECTIONS * choices.EPISODE_STEPS
    ) + arms * len(budgets.TRAINED_SETS) * 8 * choices.EPISODE_STEPS
    cma = CMAParams(generations=p.generations or preset["generations"], repeats=p.repeats or preset["repeats"])
    grid_max = p.grid_max if p.grid_max is not None else min(preset["grid_max"], choices.MAX_SYNERGIES)
    sweep_sets = tuple(dict.fromkeys(p.sweep_sets)) if p.sweep_sets else (
        budgets.NEW_SETS + budgets.TRAINED_SETS if preset["cells"] == "grid" else budgets.NEW_SETS
    )
    searches = 0
    for ts in sweep_sets:
        lh_values, ls_values = budgets.sweep_values(ts, grid_max, preset["cells"])
        searches += sum(search_steps(lh + ls, TaskParams(target_set=ts), cma) for lh, ls in sweep_cells(lh_values, ls_values))
    frontal = TaskParams(target_set="frontal")
    if transfer:
        searches += len(budgets.TRANSFER_ARMS) * search_steps(sum(min(n, grid_max) for n in budgets.TRANSFER_CELL), frontal, cma)
    first = budgets.PAPER_CELLS["frontal"][0]
    searches += search_steps(sum(min(n, grid_max) for n in first), frontal, cma.model_copy(update={"repeats": 1}))
    return Cost(train + analyze + searches, ("preset", "train_steps", "generations", "repeats", "grid_max", "sweep_sets", "arm_transfer"))
