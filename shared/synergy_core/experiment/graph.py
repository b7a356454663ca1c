"""The experiment's steps, each named by a typed key, and the stages they run in.

Both executors walk these stages in order: ``run_experiment`` in-process into a folder,
the job service as child jobs, one per key, whose ``role`` is the key's text
(``StepKey.role``, read back with ``parse_role``). Each key names what it makes
(``output``, the stored type) and the steps whose outputs it reads (``inputs``); a stage's
steps read only the stages before it.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, ClassVar, Union, cast, get_args, get_type_hints

from ..params import ArmName, TargetSetName, TaskParams, TrainParams
from .plan import ALL_SETS, TRAINED_SETS, TRANSFER_ARMS, ExperimentPlan, policy_key


@dataclass(frozen=True)
class _Step:
    """A step key: its role is ``prefix`` and its fields' values, joined by ':'."""

    prefix: ClassVar[str]
    kind: ClassVar[str]  # the job kind that runs it as a child job
    output: ClassVar[str]  # what it makes: a policy, a synergy set, an evaluation, ...

    @property
    def role(self) -> str:
        return ":".join((self.prefix, *(str(getattr(self, f.name)) for f in fields(self))))

    def inputs(self, plan: ExperimentPlan) -> tuple["StepKey", ...]:
        """The steps whose outputs this one reads."""
        return ()


@dataclass(frozen=True)
class Train(_Step):
    """Train (or load) one policy of ``plan.train``."""

    prefix, kind, output = "train", "train", "policy"
    policy: str


@dataclass(frozen=True)
class TrainCandidate(_Step):
    """Candidate ``index`` of one policy of ``plan.train`` (``plan.candidate_train``): a run
    at its own seed whose final policy, and with ``checkpoint_every`` its snapshots along
    the run, are candidates of a selection."""

    prefix, kind, output = "candidate", "train", "policy"
    policy: str
    index: int


@dataclass(frozen=True)
class Select(_Step):
    """Choose one arm's pair among its candidates, on the validation planes."""

    prefix, kind, output = "select", "select", "selection"
    arm: ArmName

    def inputs(self, plan: ExperimentPlan) -> tuple["StepKey", ...]:
        keys = [policy_key(self.arm, s) for s in TRAINED_SETS]
        return tuple(TrainCandidate(key, k) for key in keys for k in range(plan.params.candidates))


@dataclass(frozen=True)
class Extract(_Step):
    """Synergies of a trained policy, from its 8 trials on its own targets."""

    prefix, kind, output = "extract", "extract", "synergy_set"
    policy: str

    def inputs(self, plan: ExperimentPlan) -> tuple["StepKey", ...]:
        return (Select(arm_of(self.policy)),) if plan.params.selecting else (Train(self.policy),)


@dataclass(frozen=True)
class Evaluate(_Step):
    """A policy's deterministic trials on the 8 targets of one plane (table 3's policy rows)."""

    prefix, kind, output = "evaluate", "evaluate", "evaluation"
    source: TargetSetName
    target_set: TargetSetName

    def inputs(self, plan: ExperimentPlan) -> tuple["StepKey", ...]:
        return Extract(policy_key("original", self.source)).inputs(plan)

    def task(self) -> TaskParams:
        return TaskParams(target_set=self.target_set)


@dataclass(frozen=True)
class Evaluate32(_Step):
    """A policy's trials on 32 directions of its own plane (figure 3's fans)."""

    prefix, kind, output = "evaluate32", "evaluate", "evaluation"
    source: TargetSetName

    def inputs(self, plan: ExperimentPlan) -> tuple["StepKey", ...]:
        return Extract(policy_key("original", self.source)).inputs(plan)

    def task(self) -> TaskParams:
        return TaskParams(target_set=self.source, n_directions=32)


@dataclass(frozen=True)
class Sweep(_Step):
    """One plane's error map over (L_h, L_s)."""

    prefix, kind, output = "sweep", "sweep", "sweep"
    target_set: TargetSetName

    def inputs(self, plan: ExperimentPlan) -> tuple["StepKey", ...]:
        return tuple(Extract(source) for source in plan.sweep_params(self.target_set).sources)


@dataclass(frozen=True)
class Transfer(_Step):
    """Another arm's synergies on the original arm (figure 7)."""

    prefix, kind, output = "transfer", "generalize", "generalization"
    arm: ArmName

    def inputs(self, plan: ExperimentPlan) -> tuple["StepKey", ...]:
        return tuple(Extract(r.source) for r in plan.transfer_params(self.arm).repertories)


@dataclass(frozen=True)
class Progress(_Step):
    """The one search drawn with its history (the CMA-ES progress figure)."""

    prefix, kind, output = "progress", "generalize", "generalization"

    def inputs(self, plan: ExperimentPlan) -> tuple["StepKey", ...]:
        return tuple(Extract(r.source) for r in plan.progress_params().repertories)


StepKey = Union[Train, TrainCandidate, Select, Extract, Evaluate, Evaluate32, Sweep, Transfer, Progress]
_BY_PREFIX: dict[str, type[StepKey]] = {c.prefix: c for c in (Train, TrainCandidate, Select, Extract, Evaluate, Evaluate32, Sweep, Transfer, Progress)}


def arm_of(key: str) -> ArmName:
    """The arm of a policy key (``policy_key``'s inverse)."""
    return cast(ArmName, key.split("/")[0]) if "/" in key else "original"


def parse_role(role: str | None) -> StepKey | None:
    """The key a child job's ``role`` names; None for a role of no experiment step (an
    unknown prefix, a missing or extra part, or a value outside a field's literals)."""
    prefix, *values = (role or "").split(":")
    step = _BY_PREFIX.get(prefix)
    if step is None:
        return None
    hints = get_type_hints(step)
    names = [f.name for f in fields(step)]
    if len(values) != len(names) or any(get_args(hints[n]) and v not in get_args(hints[n]) for n, v in zip(names, values)):
        return None
    if any(hints[n] is int and not v.isdigit() for n, v in zip(names, values)):
        return None
    typed: list[Any] = [int(v) if hints[n] is int else v for n, v in zip(names, values)]
    return step(*typed)  # checked against the fields above


def train_stage(plan: ExperimentPlan) -> list[Train | TrainCandidate]:
    """Each policy, or, when the experiment selects, each policy's candidate runs."""
    if plan.params.selecting:
        return [TrainCandidate(key, k) for key in plan.train for k in range(plan.params.candidates)]
    return [Train(key) for key in plan.train]


def train_params(plan: ExperimentPlan, step: Train | TrainCandidate) -> TrainParams:
    return plan.candidate_train(step.policy, step.index) if isinstance(step, TrainCandidate) else plan.train[step.policy]


def select_stage(plan: ExperimentPlan) -> list[Select]:
    """Each arm's pair chosen among its candidates; none without a selection."""
    return [Select(arm) for arm in plan.arms] if plan.params.selecting else []


def analyze_stage(plan: ExperimentPlan) -> list[Extract | Evaluate | Evaluate32]:
    """Every policy's synergies; the two trained planes' policies on all four planes and on
    32 directions of their own."""
    steps: list[Extract | Evaluate | Evaluate32] = [Extract(key) for key in plan.train]
    for source in TRAINED_SETS:
        steps += [Evaluate(source, target_set) for target_set in ALL_SETS]
        steps.append(Evaluate32(source))
    return steps


def sweep_stage(plan: ExperimentPlan) -> list[Sweep | Transfer | Progress]:
    """The maps (new planes first), the arm transfer when planned, the drawn search."""
    steps: list[Sweep | Transfer | Progress] = [Sweep(ts) for ts in plan.sweep_sets]
    if plan.arm_transfer:
        steps += [Transfer(arm) for arm in TRANSFER_ARMS]
    steps.append(Progress())
    return steps
