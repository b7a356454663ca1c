"""The experiment's steps, each named by a typed key, and the stages they run in.

Both executors walk these stages in order: ``run_experiment`` in-process into a folder,
the job service as child jobs, one per key, whose ``role`` is the key's text
(``StepKey.role``, read back with ``parse_role``). A stage's steps depend only on the
stages before it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Union, cast, get_args

from ..params import ArmName, TargetSetName, TaskParams
from .plan import ALL_SETS, TRAINED_SETS, TRANSFER_ARMS, ExperimentPlan


@dataclass(frozen=True)
class Train:
    """Train (or load) one policy of ``plan.train``."""

    policy: str
    kind = "train"

    @property
    def role(self) -> str:
        return f"train:{self.policy}"


@dataclass(frozen=True)
class Extract:
    """Synergies of a trained policy, from its 8 trials on its own targets."""

    policy: str
    kind = "extract"

    @property
    def role(self) -> str:
        return f"extract:{self.policy}"


@dataclass(frozen=True)
class Evaluate:
    """A policy's deterministic trials on the 8 targets of one plane (table 3's policy rows)."""

    source: TargetSetName
    target_set: TargetSetName
    kind = "evaluate"

    @property
    def role(self) -> str:
        return f"evaluate:{self.source}:{self.target_set}"

    def task(self) -> TaskParams:
        return TaskParams(target_set=self.target_set)


@dataclass(frozen=True)
class Evaluate32:
    """A policy's trials on 32 directions of its own plane (figure 3's fans)."""

    source: TargetSetName
    kind = "evaluate"

    @property
    def role(self) -> str:
        return f"evaluate32:{self.source}"

    def task(self) -> TaskParams:
        return TaskParams(target_set=self.source, n_directions=32)


@dataclass(frozen=True)
class Sweep:
    """One plane's error map over (L_h, L_s)."""

    target_set: TargetSetName
    kind = "sweep"

    @property
    def role(self) -> str:
        return f"sweep:{self.target_set}"


@dataclass(frozen=True)
class Transfer:
    """Another arm's synergies on the original arm (figure 7)."""

    arm: ArmName
    kind = "generalize"

    @property
    def role(self) -> str:
        return f"transfer:{self.arm}"


@dataclass(frozen=True)
class Progress:
    """The one search drawn with its history (the CMA-ES progress figure)."""

    kind = "generalize"

    @property
    def role(self) -> str:
        return "progress"


StepKey = Union[Train, Extract, Evaluate, Evaluate32, Sweep, Transfer, Progress]


def parse_role(role: str | None) -> StepKey | None:
    """The key a child job's ``role`` names; None for a role of no experiment step."""
    head, _, rest = (role or "").partition(":")
    parts = rest.split(":") if rest else []
    sets = [cast(TargetSetName, p) for p in parts if p in get_args(TargetSetName)]
    if head == "train" and rest:
        return Train(rest)
    if head == "extract" and rest:
        return Extract(rest)
    if head == "evaluate" and len(parts) == len(sets) == 2:
        return Evaluate(sets[0], sets[1])
    if head == "evaluate32" and len(parts) == len(sets) == 1:
        return Evaluate32(sets[0])
    if head == "sweep" and len(parts) == len(sets) == 1:
        return Sweep(sets[0])
    if head == "transfer" and rest in get_args(ArmName):
        return Transfer(cast(ArmName, rest))
    if role == "progress":
        return Progress()
    return None


def train_stage(plan: ExperimentPlan) -> list[Train]:
    return [Train(key) for key in plan.train]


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
