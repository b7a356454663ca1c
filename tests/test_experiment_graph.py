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
    return [*graph.train_stage(plan), *graph.select_stage(plan), *graph.analyze_stage(plan), *graph.sweep_stage(plan)]


SELECTING = {"candidates": 3, "checkpoint_every": 2_000_000, "arm_transfer": True}


@pytest.mark.parametrize("preset", ["smoke", "demo", "fast", "paper"])
@pytest.mark.parametrize("selecting", [False, True])
def test_every_step_reads_back_from_its_role_and_runs_as_a_known_kind(preset: str, selecting: bool) -> None:
    steps = every_step(ExperimentParams(preset=preset, shipped_policies=False, **(SELECTING if selecting else {})))
    assert len({s.role for s in steps}) == len(steps)  # one child job per step, none twice
    for step in steps:
        assert graph.parse_role(step.role) == step
        assert step.kind in KINDS


@pytest.mark.parametrize("preset", ["smoke", "demo", "fast", "paper"])
@pytest.mark.parametrize("selecting", [False, True])
def test_every_step_reads_only_earlier_stages_and_makes_its_kinds_output(preset: str, selecting: bool) -> None:
    plan = plan_experiment(ExperimentParams(preset=preset, shipped_policies=False, **(SELECTING if selecting else {})))
    done: set[graph.StepKey] = set()
    for stage in (graph.train_stage(plan), graph.select_stage(plan), graph.analyze_stage(plan), graph.sweep_stage(plan)):
        for step in stage:
            assert set(step.inputs(plan)) <= done, step
            assert step.output == KINDS[step.kind].output
        done |= set(stage)
    sweep = graph.Sweep("frontal")
    assert sweep.inputs(plan) == (graph.Extract("horizontal"), graph.Extract("sagittal"))
    assert graph.Evaluate("sagittal", "upper").inputs(plan) == ((graph.Select("original"),) if selecting else (graph.Train("sagittal"),))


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


def test_a_selecting_experiment_trains_candidates_at_their_seeds_and_chooses_per_arm() -> None:
    plan = plan_experiment(ExperimentParams(preset="fast", **SELECTING))
    runs = graph.train_stage(plan)
    assert [s.role for s in runs[:3]] == ["candidate:horizontal:0", "candidate:horizontal:1", "candidate:horizontal:2"]
    assert len(runs) == 3 * len(plan.train) == 18
    # The seeds of results/selection/runs.txt: each policy's own, then 10 and 20 past it.
    seeds = {(s.policy, s.index): graph.train_params(plan, s).seed for s in runs}
    assert [seeds[("shorter/sagittal", k)] for k in range(3)] == [3, 13, 23]
    assert all(graph.train_params(plan, s).snapshot_every == 2_000_000 and not graph.train_params(plan, s).shipped for s in runs)
    assert [s.role for s in graph.select_stage(plan)] == ["select:original", "select:shorter", "select:longer"]
    assert graph.Select("shorter").inputs(plan) == tuple(graph.TrainCandidate(k, i) for k in ("shorter/horizontal", "shorter/sagittal") for i in range(3))
    sp = plan.select_params(["a"], ["b"])
    assert sp.arm.name == "original" and tuple(sp.cell) == (5, 5) and sp.cma.generations == 500 and list(sp.validation_sets) == ["lower", "tilted"]
    assert graph.parse_role("candidate:horizontal:x") is None and graph.parse_role("candidate:horizontal:1") == graph.TrainCandidate("horizontal", 1)


def test_one_candidate_is_todays_experiment_bit_for_bit() -> None:
    """candidates 1 without checkpoint_every: the same dump (so the same run.json, and the
    same fingerprints), the same plan and the same steps as before the fields existed."""
    params = ExperimentParams(preset="fast", candidates=1)
    assert params.model_dump() == ExperimentParams(preset="fast").model_dump() and "candidates" not in params.model_dump()
    plan = plan_experiment(params)
    assert not params.selecting and graph.select_stage(plan) == [] and all(isinstance(s, graph.Train) for s in graph.train_stage(plan))
    assert all("snapshot_every" not in tp.model_dump() for tp in plan.train.values())


@pytest.mark.parametrize(
    "fields, message",
    [
        ({"candidates": 2, "shipped_policies": True}, "shipped_policies: false"),
        ({"candidates": 2, "horizontal_policy": "p.zip"}, "leave horizontal_policy"),
        ({"checkpoint_every": 100_000, "candidates": 8, "preset": "fast"}, "640 candidates a plane; at most 64"),
        ({"candidates": 9}, "less than or equal to 8"),
    ],
)
def test_a_selection_it_cannot_run_is_refused_naming_the_field(fields: dict, message: str) -> None:
    from pydantic import ValidationError

    with pytest.raises(ValidationError, match=message):
        ExperimentParams(**fields)
