"""Selection on held-out planes: the validation target sets, policy snapshots along a run,
the selection rule, its refusal of test sets, and `synergy select`."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import torch as th
from pydantic import ValidationError

from synergy_core import constants
from synergy_core.budgets import VALIDATION_SETS
from synergy_core.experiment.files import load_policy_file
from synergy_core.params import CMAParams, ExtractParams, SelectParams, TaskParams, TrainParams
from synergy_core.results import weights_of
from synergy_core.selection import Candidate, PairScorer, qualification_bounds, refuse_test_sets, select_pair
from synergy_core.synergies import extract_synergies
from synergy_core.targets import target_positions
from synergy_core.training import train_policy
from synergy_core.training.policy import load_policy_weights, load_weights

UPDATE = 16 * 100
HOME = np.array(constants.HAND_HOME)


def test_lower_is_the_horizontal_circle_5_cm_down_and_tilted_spans_x_and_y_plus_z():
    horizontal = target_positions(TaskParams(target_set="horizontal"), HOME)
    lower = target_positions(TaskParams(target_set="lower"), HOME)
    tilted = target_positions(TaskParams(target_set="tilted"), HOME)
    np.testing.assert_allclose(lower, horizontal - [0, 0, constants.UPPER_RAISE])
    offsets = tilted - HOME
    np.testing.assert_allclose(np.linalg.norm(offsets, axis=1), constants.TARGET_RADIUS)
    np.testing.assert_allclose(offsets[:, 1], offsets[:, 2], atol=1e-12)  # in the plane of x and (y + z)/sqrt 2
    assert np.ptp(offsets[:, 0]) > 0.2 and np.ptp(offsets[:, 1]) > 0.2
    # The authors' code convention, as the other planes: theta = 0 points to -(y + z).
    np.testing.assert_allclose(offsets[0], constants.TARGET_RADIUS * np.array([0, -1, -1]) / np.sqrt(2), atol=1e-12)


def test_the_selection_refuses_the_test_sets():
    for test_set in ("frontal", "upper", "horizontal"):
        with pytest.raises(ValidationError, match="validation_sets"):
            SelectParams(horizontal=["h"], sagittal=["s"], validation_sets=[test_set])
        with pytest.raises(ValueError, match="cannot be chosen on"):
            refuse_test_sets([test_set])
        sneaked = SelectParams.model_construct(**(SelectParams(horizontal=["h"], sagittal=["s"]).__dict__ | {"validation_sets": ["lower", test_set]}))
        with pytest.raises(ValueError, match=f"{test_set} cannot be chosen on"):
            PairScorer(sneaked)
    assert set(SelectParams(horizontal=["h"], sagittal=["s"]).validation_sets) == set(VALIDATION_SETS)


def _extraction(seed: int):
    r = np.random.default_rng(seed)
    t = np.linspace(0, 1, 100)[None, :, None]
    acts = 0.3 * np.sin(2 * np.pi * r.uniform(0.5, 2, (8, 1, 7)) * t + r.uniform(0, 6, (8, 1, 7)))
    return extract_synergies(acts, ExtractParams(policy="p", max_synergies=3, max_iter_r2=100))


@pytest.fixture(scope="module")
def candidates():
    h = [Candidate(f"h{k}", "horizontal", own, 0.5, _extraction(k)) for k, own in enumerate((0.8, 0.9, 1.4))]
    s = [Candidate(f"s{k}", "sagittal", own, 0.5, _extraction(10 + k)) for k, own in enumerate((1.3, 1.2))]
    return h, s


def small(**kw) -> SelectParams:
    return SelectParams(horizontal=["-"], sagittal=["-"], cell=(2, 2), validation_sets=["lower"], cma=CMAParams(generations=8, repeats=1), **kw)


def test_qualification_relaxes_only_where_no_candidate_reaches_the_bound(candidates):
    h, s = candidates
    bounds = qualification_bounds([*h, *s], small())
    assert bounds == {"horizontal": 1.0, "sagittal": pytest.approx(1.2 + 0.1)}


def test_select_pair_scores_in_rounds_and_picks_the_lowest_validation_score(candidates):
    h, s = candidates
    result = select_pair(h, s, small(top=2))
    by_name = {c["name"]: c for c in result.candidates}
    assert [by_name[n]["qualified"] for n in ("h0", "h1", "h2", "s0", "s1")] == [True, True, False, True, True]
    scored = {(p.horizontal, p.sagittal): p for p in result.pairs}
    # Round 1: each qualified horizontal beside the sagittal that reaches its own plane best (s1).
    assert {("h0", "s1"), ("h1", "s1")} <= set(scored)
    assert not any(p.horizontal == "h2" for p in result.pairs)  # unqualified: never searched
    # The top 2 x 2 in full: here every qualified pair.
    assert set(scored) == {(a, b) for a in ("h0", "h1") for b in ("s0", "s1")}
    best = min(result.pairs, key=lambda p: p.score)
    assert result.chosen == (best.horizontal, best.sagittal)
    assert result.searches == len(scored) * 8  # one set, one repeat, 8 targets; none twice
    record = json.loads(json.dumps(result.record()))
    assert record["chosen"] == {"horizontal": best.horizontal, "sagittal": best.sagittal}
    assert record["rule"]["validation_sets"] == ["lower"] and record["rule"]["cell"] == [2, 2]
    # Same inputs, same numbers.
    again = select_pair(h, s, small(top=2))
    assert [p.record() for p in again.pairs] == [p.record() for p in result.pairs]


def test_snapshots_along_a_run_change_nothing_and_the_last_is_the_returned_policy(tmp_path):
    params = TrainParams(preset="smoke", n_envs=16, total_steps=4 * UPDATE, torch_threads=1)
    plain = train_policy(params)
    snapped = train_policy(params, snapshot_dir=tmp_path / "snapshots", snapshot_every=2 * UPDATE)
    assert [r["mean_return"] for r in snapped.learning_curve] == [r["mean_return"] for r in plain.learning_curve]
    files = sorted((tmp_path / "snapshots").glob("step-*.pt"))
    assert [int(f.stem.split("-")[1]) for f in files] == [2 * UPDATE, 4 * UPDATE]
    final = load_weights(weights_of(snapped.policy_zip))
    last = th.load(files[-1], weights_only=True)
    assert all(th.equal(final[k], last[k]) for k in final)
    weights, config, sidecar = load_policy_file(files[0])
    assert sidecar["steps"] == 2 * UPDATE and load_policy_weights(weights, config).train_params == params


def test_synergy_select_on_a_training_folder_writes_every_candidate_and_the_choice(tmp_path):
    for plane in ("horizontal", "sagittal"):
        params = TrainParams(preset="smoke", n_envs=16, total_steps=2 * UPDATE, torch_threads=1, task=TaskParams(target_set=plane))
        train_policy(params, snapshot_dir=tmp_path / plane / "snapshots", snapshot_every=UPDATE)
    out = tmp_path / "selection.json"
    cmd = [sys.executable, "-m", "synergy_cli", "select", "--horizontal", str(tmp_path / "horizontal"), "--sagittal", str(tmp_path / "sagittal"),
           "--validation-sets", "tilted", "--repeats", "1", "--generations", "3", "--top", "1", "--cache", str(tmp_path / "cache"), "--out", str(out),
           "--params", '{"cell": [1, 1]}']
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    record = json.loads(out.read_text())
    assert sorted(c["name"] for c in record["candidates"]) == sorted(f"{p}@{s}" for p in ("horizontal", "sagittal") for s in (UPDATE, 2 * UPDATE))
    assert record["chosen"]["horizontal"].startswith("horizontal@") and "chosen:" in done.stdout
    assert len(list((tmp_path / "cache").glob("*.npz"))) == 4
    on_test = [a for a in cmd[:-2] if a not in ("--validation-sets", "tilted")] + ["--params", '{"validation_sets": ["frontal"]}']
    refused = subprocess.run(on_test, capture_output=True, text=True, timeout=300)
    assert refused.returncode != 0 and "validation_sets" in refused.stderr


def test_an_experiment_with_candidates_chooses_each_pair_on_the_validation_planes_and_resumes(tmp_path):
    """Two candidate runs a plane, each with a snapshot half-way: four candidates a plane,
    the pair chosen by ``synergy select``'s rule, its weights the experiment's policies;
    run again into the same folder, nothing retrains and every number comes out the same."""
    from synergy_core.experiment.run import run_experiment
    from synergy_core.params import ExperimentParams

    rollout = 6400  # one PPO update of the smoke recipe
    params = ExperimentParams(preset="smoke", candidates=2, checkpoint_every=rollout, train_steps=2 * rollout, generations=4, sweep_sets=["frontal"], grid_max=1)
    summary = run_experiment(params, tmp_path)
    record = json.loads((tmp_path / "selection" / "original.json").read_text())
    names = {c["name"] for c in record["candidates"]}
    assert names == {f"{plane}:seed{seed}{at}" for plane, seeds in (("horizontal", (0, 10)), ("sagittal", (1, 11))) for seed in seeds for at in (f"@{rollout}", "")}
    assert record["rule"]["validation_sets"] == ["lower", "tilted"] and record["rule"]["cell"] == [1, 1] and record["rule"]["generations"] == 4
    assert summary["chosen"] == record["chosen"] and record["pairs"]
    # The experiment's policies are the chosen candidates' weights.
    for plane, name in record["chosen"].items():
        run, _, steps = name.partition("@")
        folder = tmp_path / "candidates" / f"{plane}_{0 if run.endswith(('seed0', 'seed1')) else 1}"
        chosen = th.load(tmp_path / "policies" / f"{plane}.pt", weights_only=True)
        source = th.load(folder / "snapshots" / f"step-{int(steps):012d}.pt", weights_only=True) if steps else load_weights(weights_of((folder / "policy.zip").read_bytes()))
        assert all(th.equal(chosen[k], source[k]) for k in source)
    mtimes = {p: p.stat().st_mtime_ns for p in (tmp_path / "candidates").rglob("*.npz")}
    again = run_experiment(params, tmp_path)
    assert again == summary and {p: p.stat().st_mtime_ns for p in mtimes} == mtimes  # the candidates' repertories read back, not remade
    assert json.loads((tmp_path / "selection" / "original.json").read_text())["pairs"] == record["pairs"]
