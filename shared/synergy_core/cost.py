"""What a job will cost before it runs, in simulated control steps: one step of one arm
in MuJoCo (10 ms of its time), the unit every stage of the method spends. A job's cost
includes every child it will create, so a service can refuse a request that would hold
its workers for a year, and say which fields to lower.

- ``train``: the PPO environment steps.
- ``evaluate``, ``extract``: one episode per target (the rollout; NMF simulates nothing).
- ``generalize``: repeats x targets searches, each ``popsize`` episodes a generation.
- ``sweep``: a ``generalize`` per cell with L' = L_h + L_s > 0.
- ``select``: one rollout per candidate, and the validation searches of every pair its
  rounds may score.
- ``experiment``: the trainings, evaluations, extractions, sweeps, transfer and progress
  searches its plan creates.

Each cost also bounds the peak memory of the one worker process a step of the job runs in
(``peak_bytes``): the process with the science imported, plus the step's largest batch
(PPO's environments and minibatch, or the CMA-ES searches in flight), with constants
measured on this project's machine (docs/service.md, "Admission control").

Pure arithmetic on the parameter models (nothing is simulated or imported beyond them), so
an API can call it on every submit.
"""

from __future__ import annotations

from dataclasses import dataclass

from . import budgets, constants
from .params import CMAParams, EvaluateParams, ExperimentParams, ExtractParams, GeneralizeParams, SelectParams, SweepParams, TaskParams, TrainParams
from .ppo_presets import PPO_PRESETS

# The PPO presets' step budgets, environments and minibatch sizes.
TRAIN_PRESET_STEPS = {name: hp.total_steps for name, hp in PPO_PRESETS.items()}
TRAIN_PRESET_BATCH = {name: (hp.n_envs, hp.batch_size) for name, hp in PPO_PRESETS.items()}
EVALUATE_DIRECTIONS = 32  # an experiment's evaluate32 row

# Peak resident memory, measured with /usr/bin/time on 2-core x86_64 (docs/service.md): a
# process with torch, MuJoCo, SB3 and scikit-learn imported 380 MB; a 9 x 9 sweep (256
# searches in flight) 498 MB; PPO smoke (64 envs) 504 MB, paper (100 envs, minibatch
# 10 000) 609 MB, fast with 256 envs 591 MB. The constants round each part up.
MiB = 2**20
BASE_PROCESS_BYTES = 400 * MiB
SEARCH_BYTES = MiB // 2  # per CMA-ES search in flight: its population's rollouts and history
PPO_BYTES = 100 * MiB  # the two networks, Adam's state, the rollout buffer's fixed part
ENV_BYTES = MiB // 2  # per parallel environment (its MuJoCo data and buffer rows)
SAMPLE_BYTES = 12 * 1024  # per sample of a minibatch: activations and gradients of 2 x 256 units
ROLLOUT_BYTES = 50 * MiB  # evaluation rollouts and NMF on one target set


@dataclass(frozen=True)
class Cost:
    steps: int
    fields: tuple[str, ...]  # what to lower to make it cheaper
    peak_bytes: int = BASE_PROCESS_BYTES + ROLLOUT_BYTES
    memory_fields: tuple[str, ...] = ()  # what to lower to make it need less memory


def train_peak_bytes(preset: str, n_envs: int | None) -> int:
    envs, batch = TRAIN_PRESET_BATCH[preset]
    if n_envs is not None:  # the preset's minibatches per update are kept (ppo_presets.resolve)
        batch = max(1, n_envs * constants.EPISODE_STEPS // max(1, envs * constants.EPISODE_STEPS // batch))
        envs = n_envs
    return BASE_PROCESS_BYTES + PPO_BYTES + envs * ENV_BYTES + batch * SAMPLE_BYTES


def search_peak_bytes(searches_at_once: int) -> int:
    return BASE_PROCESS_BYTES + searches_at_once * SEARCH_BYTES


def n_targets(task: TaskParams) -> int:
    return len(task.targets) if task.targets is not None else task.n_directions


def train_cost(p: TrainParams) -> Cost:
    return Cost(p.total_steps or TRAIN_PRESET_STEPS[p.preset], ("total_steps", "preset"), train_peak_bytes(p.preset, p.n_envs), ("n_envs", "preset"))


def rollout_cost(task: TaskParams | None) -> int:
    return n_targets(task or TaskParams()) * constants.EPISODE_STEPS


def evaluate_cost(p: EvaluateParams) -> Cost:
    return Cost(rollout_cost(p.task), ("task.targets", "task.n_directions"))


def extract_cost(p: ExtractParams) -> Cost:
    return Cost(rollout_cost(p.task), ("task.targets", "task.n_directions"))


def search_steps(n_synergies: int, task: TaskParams, cma: CMAParams) -> int:
    """Every CMA-ES search of one repertory size over a task's targets, all repeats."""
    popsize = cma.popsize or constants.cma_population_size(n_synergies)
    return cma.repeats * n_targets(task) * popsize * cma.generations * constants.EPISODE_STEPS


CMA_FIELDS = ("cma.generations", "cma.repeats", "cma.popsize", "task.targets")


def generalize_cost(p: GeneralizeParams) -> Cost:
    searches = p.cma.repeats * n_targets(p.task)  # all at once
    return Cost(search_steps(sum(r.n_synergies for r in p.repertories), p.task, p.cma), CMA_FIELDS, search_peak_bytes(searches), ("cma.repeats", "task.targets"))


def select_pairs_at_most(n_horizontal: int, n_sagittal: int, top: int) -> int:
    """The pairs a selection may score: each plane's round, then the top x top in full."""
    return n_horizontal + n_sagittal + min(top, n_horizontal) * min(top, n_sagittal)


def select_cost(p: SelectParams) -> Cost:
    """Each candidate's rollout on its own targets (for its errors and its repertory), then
    every pair the rounds may score, on every validation set; at its peak a job holds one
    pair's searches on one set (its children run one candidate, or one pair and set, each)."""
    pairs = select_pairs_at_most(len(p.horizontal), len(p.sagittal), p.top)
    rollouts = (len(p.horizontal) + len(p.sagittal)) * rollout_cost(None)
    searches = pairs * sum(search_steps(sum(p.cell), TaskParams(target_set=ts), p.cma) for ts in p.validation_sets)
    at_once = p.cma.repeats * n_targets(TaskParams())
    fields = ("horizontal", "sagittal", "top", "validation_sets", "cma.generations", "cma.repeats")
    return Cost(rollouts + searches, fields, search_peak_bytes(at_once), ("cma.repeats",))


def sweep_cells(lh_values: list[int], ls_values: list[int]) -> list[tuple[int, int]]:
    return [(lh, ls) for lh in lh_values for ls in ls_values if lh + ls > 0]


def sweep_searches_at_once(n_cells: int, task: TaskParams, cma: CMAParams) -> int:
    """A map runs its cells' searches a chunk at a time, and a cell's searches together."""
    per_cell = cma.repeats * n_targets(task)
    return min(n_cells * per_cell, max(constants.SEARCHES_PER_CHUNK, per_cell))


def sweep_cost(p: SweepParams) -> Cost:
    cells = sweep_cells(p.lh_values, p.ls_values)
    steps = sum(search_steps(lh + ls, p.task, p.cma) for lh, ls in cells)
    return Cost(steps, ("lh_values", "ls_values", *CMA_FIELDS), search_peak_bytes(sweep_searches_at_once(len(cells), p.task, p.cma)), ("cma.repeats", "task.targets"))


def experiment_cost(p: ExperimentParams) -> Cost:
    """An upper bound: a policy asked for as shipped counts as trained (it is trained when
    none is shipped), and so does the arm transfer of ``demo``."""
    preset = budgets.EXPERIMENT_PRESETS[p.preset]
    train_preset = p.train_preset or preset.train_preset
    transfer = bool(preset.arm_transfer) if p.arm_transfer is None else p.arm_transfer
    arms = 1 + (len(budgets.TRANSFER_ARMS) if transfer else 0)
    given = (p.horizontal_policy is not None) + (p.sagittal_policy is not None)
    per_policy = p.train_steps or TRAIN_PRESET_STEPS[train_preset]
    train = (arms * len(budgets.TRAINED_SETS) - given) * per_policy * p.candidates
    analyze = (
        len(budgets.TRAINED_SETS) * (len(budgets.ALL_SETS) * 8 * constants.EPISODE_STEPS + EVALUATE_DIRECTIONS * constants.EPISODE_STEPS)
        + arms * len(budgets.TRAINED_SETS) * 8 * constants.EPISODE_STEPS
    )
    cma = CMAParams(generations=p.generations or preset.generations, repeats=p.repeats or preset.repeats)
    grid_max = p.grid_max if p.grid_max is not None else min(preset.grid_max, constants.MAX_SYNERGIES)
    sweep_sets = tuple(dict.fromkeys(p.sweep_sets)) if p.sweep_sets else (budgets.NEW_SETS + budgets.TRAINED_SETS if preset.cells == "grid" else budgets.NEW_SETS)
    searches = 0
    for ts in sweep_sets:
        lh_values, ls_values = budgets.sweep_values(ts, grid_max, preset.cells)
        searches += sum(search_steps(lh + ls, TaskParams(target_set=ts), cma) for lh, ls in sweep_cells(lh_values, ls_values))
    frontal = TaskParams(target_set="frontal")
    if transfer:
        searches += len(budgets.TRANSFER_ARMS) * search_steps(sum(min(n, grid_max) for n in budgets.TRANSFER_CELL), frontal, cma)
    first = budgets.PAPER_CELLS["frontal"][0]
    searches += search_steps(sum(min(n, grid_max) for n in first), frontal, cma.model_copy(update={"repeats": 1}))
    if p.selecting:  # each arm's candidates: their rollouts, then every pair the rounds may score
        per_plane = p.candidates * (max(1, per_policy // p.checkpoint_every) if p.checkpoint_every else 1)
        rule = SelectParams(horizontal=["h"], sagittal=["s"])
        validation = cma.model_copy(update={"repeats": rule.cma.repeats})
        cell = sum(min(n, grid_max) for n in rule.cell)
        pairs = select_pairs_at_most(per_plane, per_plane, rule.top)
        searches += arms * pairs * sum(search_steps(cell, TaskParams(target_set=ts), validation) for ts in rule.validation_sets)
        analyze += arms * 2 * per_plane * rollout_cost(None)
    peak = max(train_peak_bytes(train_preset, None), search_peak_bytes(sweep_searches_at_once((grid_max + 1) ** 2, frontal, cma)))
    fields = ("preset", "train_preset", "train_steps", "generations", "repeats", "grid_max", "sweep_sets", "arm_transfer", "candidates", "checkpoint_every")
    return Cost(train + analyze + searches, fields, peak, ("preset", "train_preset", "repeats"))
