"""The experiment's steps as typed keys: what each stage holds for a plan, and the role text
a child job carries reads back as the same key."""

from __future__ import annotations

import pytest

from synergy_core import constants
from synergy_core.experiment import graph, plan_experiment
from synergy_core.params import ExperimentParams
from synergy_store.kinds import KINDS


def every_step(params: ExperimentParams) -> list[graph.StepKey]:
    plan = plan_experiment(params)
    return [*graph.train_stage(plan), *graph.analyze_stage(plan), *graph.sweep_stage(plan)]


@pytest.mark.parametrize("preset", ["smoke", "demo", "fast", "paper"])
def test_every_step_reads_back_from_its_role_and_runs_as_a_known_kind(preset: str) -> None:
    steps = every_step(ExperimentParams(preset=preset, shipped_policies=False))
    assert len({s.role for s in steps}) == len(steps)  # one child job per step, none twice
    for step in steps:
        assert graph.parse_role(step.role) == step
        assert step.kind in KINDS


@pytest.mark.parametrize("preset", ["smoke", "demo", "fast", "paper"])
def test_every_step_reads_only_earlier_stages_and_makes_its_kinds_output(preset: str) -> None:
    plan = plan_experiment(ExperimentParams(preset=preset, shipped_policies=False))
    done: set[graph.StepKey] = set()
    for stage in (graph.train_stage(plan), graph.analyze_stage(plan), graph.sweep_stage(plan)):
        for step in stage:
            assert set(step.inputs(plan)) <= done, step
            assert step.output == KINDS[step.kind].output
        done |= set(stage)
    sweep = graph.Sweep("frontal")
    assert sweep.inputs(plan) == (graph.Extract("horizontal"), graph.Extract("sagittal"))
    assert graph.Evaluate("sagittal", "upper").inputs(plan) == (graph.Train("sagittal"),)


def test_the_stages_hold_what_the_paper_runs() -> None:
    plan = plan_experiment(ExperimentParams(preset="fast", shipped_policies=False))
    assert [s.role for s in graph.train_stage(plan)] == [f"train:{k}" for k in plan.train]
    analyze = graph.analyze_stage(plan)
    assert {s.policy for s in analyze if isinstance(s, graph.Extract)} == set(plan.train)
    evaluated = {(s.source, s.target_set) for s in analyze if isinstance(s, graph.Evaluate)}
    assert evaluated == {(a, b) for a in ("horizontal", "sagittal") for b in ("horizontal", "sagittal", "frontal", "upper")}
    assert [s.task().n_directions for s in analyze if isinstance(s, graph.Evaluate32)] == [32, 32]
    later = [s.role for s in graph.sweep_stage(plan)]
    assert later == ["sweep:frontal", "sweep:upper", "sweep:horizontal", "sweep:sagittal", "transfer:shorter", "transfer:longer", "progress"]
    no_transfer = plan_experiment(ExperimentParams(preset="smoke", shipped_policies=False))
    assert not any(isinstance(s, graph.Transfer) for s in graph.sweep_stage(no_transfer))


@pytest.mark.parametrize("role", [None, "", "step", "cell:1:1", "cell:3", "evaluate:horizontal", "evaluate:horizontal:moon", "sweep:moon", "progress:1"])
def test_a_role_of_no_experiment_step_is_none(role: str | None) -> None:
    assert graph.parse_role(role) is None


@pytest.mark.parametrize("geometry", [None, "authors", "simplified"])
def test_one_hand_for_every_arm_the_experiment_runs_on(geometry: str | None) -> None:
    """arm_geometry reaches every policy trained, every search and the evaluations' arm."""
    plan = plan_experiment(ExperimentParams.model_validate({"preset": "fast", "arm_geometry": geometry}))
    want = geometry or constants.DEFAULT_ARM_GEOMETRY
    arms = [tp.arm for tp in plan.train.values()] + [plan.arm(), plan.sweep_params("frontal").arm, plan.transfer_params("shorter").arm, plan.progress_params().arm]
    assert {a.geometry for a in arms} == {want}
    assert {a.name for a in arms} == {"original", "shorter", "longer"} and plan.transfer_params("longer").arm.name == "original"
