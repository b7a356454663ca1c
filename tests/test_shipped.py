"""The shipped policies, the demo preset that uses them, resumable sweep files."""

import json
from pathlib import Path

import numpy as np
import pytest

from synergy_core import constants
from synergy_core.evaluation import evaluate_policy
from synergy_core.experiment import files
from synergy_core.experiment.plan import NEW_SETS, PAPER_CELLS, plan_experiment
from synergy_core.params import ArmParams, ExperimentParams, TaskParams, TrainParams
from synergy_core.training import load_policy
from synergy_core.results import weights_of
from synergy_core.training.policy import load_policy_weights
from synergy_core.training.shipped import SHIPPED_POLICY_DIR, load_shipped_policy, main, ship_policy, ship_weights, shipped_policy_path

ROOT = Path(__file__).resolve().parents[1]
ORIGINAL_HORIZONTAL = TrainParams(arm=ArmParams(name="original"), task=TaskParams(target_set="horizontal"))


def test_every_shipped_policy_has_its_record():
    shipped = sorted(SHIPPED_POLICY_DIR.glob("*.pt"))
    assert shipped, "assets/policies holds no policy"
    assert not list(SHIPPED_POLICY_DIR.glob("*.zip"))  # weights only: no SB3 zip (pickles) is shipped
    for path in shipped:
        sidecar = json.loads(path.with_suffix(".json").read_text())
        assert sidecar["weights"] == path.name and sidecar["commands"][-1] == sidecar["command"]
        params = sidecar["config"]["params"]
        assert path.stem == f"{params['arm']['name']}_{params['task']['target_set']}"
        assert sidecar["command"] and sidecar["learning_curve"] and sidecar["wall_time_s"] > 0
        assert params["preset"] == "fast" and isinstance(params["seed"], int)


def test_the_shipped_six_are_the_selections_choice():
    """Each shipped policy is the candidate its arm's selection chose: the weights kept in
    results/selection/<arm>/chosen, byte for byte, and a sidecar naming that candidate, its
    steps and its run's learning curve up to them."""
    for path in sorted(SHIPPED_POLICY_DIR.glob("*.pt")):
        arm, plane = path.stem.split("_")
        selection = json.loads((ROOT / "results" / "selection" / arm / "selection.json").read_text())
        sidecar = json.loads(path.with_suffix(".json").read_text())
        assert sidecar["selection"]["candidate"] == selection["chosen"][plane]
        assert path.read_bytes() == (ROOT / "results" / "selection" / arm / "chosen" / f"{plane}.pt").read_bytes()
        assert sidecar["steps"] == int(selection["chosen"][plane].rsplit("@", 1)[1]) == sidecar["learning_curve"][-1]["steps"]
        hp = sidecar["config"]["hyperparams"]
        assert [p["steps"] for p in sidecar["learning_curve"]] == list(range(hp["n_envs"] * hp["n_steps"], sidecar["steps"] + 1, hp["n_envs"] * hp["n_steps"]))


def test_shipped_weights_load_as_the_policy_they_came_from(tmp_path):
    """ship_weights writes a snapshot's state_dict as shipped: loaded back through
    SHA256SUMS it reaches its own targets as the selection measured the candidate."""
    chosen = ROOT / "results" / "selection" / "original" / "chosen"
    kept = json.loads((chosen / "horizontal.json").read_text())
    shipped = ship_weights((chosen / "horizontal.pt").read_bytes(), kept | {"learning_curve": [{"steps": 1}], "wall_time_s": 1.0}, "original_horizontal", "cmd", tmp_path)
    weights, config, sidecar = files.load_policy_file(shipped)
    assert sidecar["command"] == "cmd" and weights == (chosen / "horizontal.pt").read_bytes()
    own = evaluate_policy(load_policy_weights(weights, config)).summary()["target_error_cm"]["mean"]
    chose = json.loads((chosen.parent / "selection.json").read_text())
    record = next(c for c in chose["candidates"] if c["name"] == chose["chosen"]["horizontal"])
    np.testing.assert_allclose(own, record["own_error_cm"], rtol=1e-9)


def test_shipping_writes_the_weights_and_keeps_the_actions(tmp_path):
    fat = ROOT / "results" / "fast_preset" / "policy.zip"  # the training run's own zip, Adam state and all
    config = json.loads((ROOT / "results" / "fast_preset" / "config.json").read_text())  # the run's own network
    shipped = ship_policy(fat, {"config": config, "learning_curve": [{}], "steps": 1, "wall_time_s": 1.0}, "x_y", "cmd", tmp_path / "out")
    assert shipped.suffix == ".pt" and shipped.read_bytes() == weights_of(fat.read_bytes())
    a = evaluate_policy(load_policy(fat.read_bytes(), config)).actions
    weights, config_again, _ = files.load_policy_file(shipped)  # checked against the SHA256SUMS written beside it
    np.testing.assert_array_equal(evaluate_policy(load_policy_weights(weights, config_again)).actions, a)
    np.testing.assert_array_equal(evaluate_policy(load_policy(load_shipped_policy(shipped).policy_zip, config)).actions, a)
    assert shipped_policy_path(TrainParams(arm=ArmParams(name="original")), tmp_path / "out") is None
    assert load_shipped_policy(shipped).steps == 1 and json.loads(shipped.with_suffix(".json").read_text())["command"] == "cmd"
    # The same run extended (more steps, --resume) keeps the earlier stage's command first.
    config2 = config | {"params": config["params"] | {"total_steps": 2}}
    ship_policy(fat, {"config": config2, "learning_curve": [{}, {"step": 2}], "steps": 2, "wall_time_s": 2.0}, "x_y", "cmd2", tmp_path / "out")
    assert json.loads(shipped.with_suffix(".json").read_text())["commands"] == ["cmd", "cmd2"]
    # A longer run from scratch (its curve parts from the shipped one's) starts a new record.
    config3 = config | {"params": config["params"] | {"total_steps": 3}}
    ship_policy(fat, {"config": config3, "learning_curve": [{"step": 1}, {}, {}], "steps": 3, "wall_time_s": 3.0}, "x_y", "cmd3", tmp_path / "out")
    assert json.loads(shipped.with_suffix(".json").read_text())["commands"] == ["cmd3"]


def test_the_command_line_ships_into_another_folder(tmp_path):
    """results/not_shipped/command.sh keeps a run it does not ship beside the others."""
    run = tmp_path / "run"
    run.mkdir()
    (run / "policy.zip").write_bytes((ROOT / "results" / "fast_preset" / "policy.zip").read_bytes())
    sidecar = {"config": {}, "learning_curve": [{}], "steps": 1, "wall_time_s": 1.0}
    (run / "policy.json").write_text(json.dumps(sidecar))
    main([str(run), "kept_run", "cmd", str(tmp_path / "kept")])
    record = json.loads((tmp_path / "kept" / "kept_run.json").read_text())
    assert record["weights"] == "kept_run.pt" and record["commands"] == ["cmd"]
    assert (tmp_path / "kept" / "kept_run.pt").is_file()


def test_the_shipped_horizontal_policy_reaches_its_targets():
    result = load_shipped_policy(shipped_policy_path(ORIGINAL_HORIZONTAL))
    summary = evaluate_policy(load_policy(result.policy_zip, result.config)).summary()
    assert summary["target_error_cm"]["mean"] < 1.0 and summary["initial_error_cm"]["mean"] < 1.0


def test_a_policy_recorded_before_the_geometry_field_replays_on_the_simplified_hand():
    """The policies shipped before the authors' hand (results/simplified_arm/policies) hold
    no geometry in their records; they are read as the hand they were trained on and still
    reach exactly as the archived reproduction reported."""
    folder = ROOT / "results" / "simplified_arm"
    shipped = load_shipped_policy(folder / "policies" / "original_horizontal.pt")
    assert "geometry" not in shipped.config["params"]["arm"]
    handle = load_policy(shipped.policy_zip, shipped.config)
    assert handle.train_params.arm.geometry == constants.UNRECORDED_ARM_GEOMETRY == "simplified"
    row = next(r for r in json.loads((folder / "paper" / "summary.json").read_text())["rows"] if r["trajectories"] == "horizontal__policy_horizontal.npz")
    summary = evaluate_policy(handle).summary()
    for key in ("target_error_cm", "initial_error_cm"):
        np.testing.assert_allclose(summary[key]["mean"], row[key]["mean"], rtol=1e-6)


def test_a_shipped_policy_is_found_only_for_the_hand_it_was_trained_on():
    """assets/policies holds the authors' hand's policies, results/simplified_arm/policies
    the simplified hand's, under the same names: each is found for its own hand only, so an
    experiment on the other hand trains its policies instead of loading another arm's."""
    simplified = TrainParams(arm=ArmParams(name="original", geometry="simplified"), task=TaskParams(target_set="horizontal"))
    archive = ROOT / "results" / "simplified_arm" / "policies"
    assert shipped_policy_path(ORIGINAL_HORIZONTAL) == SHIPPED_POLICY_DIR / "original_horizontal.pt"
    assert shipped_policy_path(simplified) is None and shipped_policy_path(ORIGINAL_HORIZONTAL, archive) is None
    assert shipped_policy_path(simplified, archive) == archive / "original_horizontal.pt"
    longer_links = ORIGINAL_HORIZONTAL.model_copy(update={"arm": ArmParams(name="original", upper_arm_length=0.3)})
    assert shipped_policy_path(longer_links) is None
    plan = plan_experiment(ExperimentParams(preset="demo", arm_geometry="simplified"))
    assert plan.shipped == {} and not plan.arm_transfer


def test_demo_plan_loads_shipped_policies_and_sweeps_only_the_paper_cells():
    plan = plan_experiment(ExperimentParams(preset="demo"))
    assert plan.sweep_sets == NEW_SETS and plan.repeats == 1 and plan.generations == 500
    assert "horizontal" in plan.shipped and all(tp.shipped for tp in plan.train.values())
    assert set(plan.shipped) == set(plan.train)  # the demo never trains (transfer only if shipped)
    for target_set in NEW_SETS:
        sp = plan.sweep_params(target_set)
        for lh, ls in PAPER_CELLS[target_set]:
            assert lh in sp.lh_values and ls in sp.ls_values
        assert len(sp.lh_values) * len(sp.ls_values) <= 9
    full = plan_experiment(ExperimentParams(preset="fast"))
    assert full.shipped == {} and full.sweep_sets == ("frontal", "upper", "horizontal", "sagittal") and full.sweep_params("frontal").lh_values == list(range(9))
    shipped_fast = plan_experiment(ExperimentParams(preset="fast", shipped_policies=True)).shipped
    assert plan.shipped.items() <= shipped_fast.items() and all(p.is_file() for p in shipped_fast.values())
    assert plan_experiment(ExperimentParams(preset="fast", sweep_sets=["upper", "upper"])).sweep_sets == ("upper",)


def test_saved_activations_are_used_only_for_the_same_inputs(tmp_path):
    path = tmp_path / "frontal_activations.npz"
    cells = {(1, 0): np.ones((3, 8, 1)), (2, 3): np.arange(120.0).reshape(3, 8, 5)}
    inputs = files.MapInputs("params", np.array([1.0, -2.0]))
    files.save_activations(path, inputs, cells)
    for drift in (1e-14, 2e-6):  # W's last bits on one machine; float32 policy actions on another CPU
        back = files.load_activations(path, files.MapInputs("params", np.array([1.0 + drift, -2.0])))
        assert set(back) == set(cells) and all(np.array_equal(back[c], cells[c]) for c in cells)
    with pytest.raises(files.ForeignActivations, match="2 cells searched with other inputs .the sweep's parameters"):
        files.load_activations(path, files.MapInputs("other params", inputs.w_signature))
    with pytest.raises(files.ForeignActivations, match="the synergies W differ"):
        files.load_activations(path, files.MapInputs("params", np.array([1.1, -2.0])))
    with pytest.raises(files.ForeignActivations, match="the synergies W differ"):
        files.load_activations(path, files.MapInputs("params", np.array([1.0 + 1e-3, -2.0])))
    assert files.load_activations(tmp_path / "missing.npz", inputs) == {}


@pytest.mark.parametrize("name", ["../etc", "original_horizontal/../x"])
def test_shipped_names_come_from_validated_params_only(name):
    with pytest.raises(ValueError):
        TrainParams.model_validate({"arm": {"name": name}})


def test_run_json_keeps_the_stretches_before_it(tmp_path):
    run_json = tmp_path / "run.json"
    assert files.earlier_stretches(run_json) == []
    # A run.json from before stretches were kept counts as one stretch with no start time.
    files.write_json(run_json, {"status": "succeeded", "cpu_model": "A", "command": ["x"], "params": {}, "timings": {"total_s": 5.0}})
    legacy = files.earlier_stretches(run_json)
    assert [(s["started_at"], s["cpu_model"], s["timings"]["total_s"]) for s in legacy] == [(None, "A", 5.0)]
    second = files.stretch({"cpu_model": "B", "started_at": "2026-12-12T23:00:00+00:00"}, {"total_s": 7.0})
    files.write_json(run_json, {"status": "succeeded", "stretches": legacy + [second]})
    assert [s["timings"]["total_s"] for s in files.earlier_stretches(run_json)] == [5.0, 7.0]
    # An interrupted stretch is left out; the ones before it stay.
    files.write_json(run_json, {"status": "running", "stretches": legacy + [second]})
    assert len(files.earlier_stretches(run_json)) == 2
    files.write_json(run_json, {"status": "running"})
    assert files.earlier_stretches(run_json) == []
