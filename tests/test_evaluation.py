"""Deterministic evaluation of a policy on a target set: shapes and consistent errors."""

from __future__ import annotations

import numpy as np
import pytest

from synergy_core.arm import build_model, ArmSpec
from synergy_core.bodies import body_of
from synergy_core.evaluation import evaluate_policy
from synergy_core.kinematics import HandKinematics
from synergy_core.params import ArmParams, TaskParams, TrainParams
from synergy_core.simulate import BatchSimulator, open_loop_returns, reach_errors_cm, simulate_controls
from synergy_core.task import ReachingTask
from synergy_core.training import load_policy, train_policy
from synergy_core.vecenv import ReachVecEnv


class FeedbackActor:
    """A closed-loop stand-in for a policy: PD towards a pose set by the target, saturating."""

    def predict(self, obs: np.ndarray) -> np.ndarray:
        qpos, qvel, target, phi = obs[:, :7], obs[:, 7:14], obs[:, 14:17], obs[:, 17:]
        goal = np.zeros_like(qpos)
        goal[:, :3] = 20 * (target - target.mean()) * (phi < 0.5)
        return 3.0 * (goal - qpos) - 0.3 * qvel  # often beyond [-1, 1]: must be clipped


@pytest.fixture(scope="module")
def trained():
    result = train_policy(TrainParams(preset="smoke", n_envs=16, total_steps=1600, torch_threads=1))
    return load_policy(result.policy_zip, result.config)


def test_shapes_follow_the_target_set():
    for task, n in ((TaskParams(), 8), (TaskParams(target_set="frontal", n_directions=32), 32)):
        result = evaluate_policy(FeedbackActor(), task, ArmParams())
        assert result.targets.shape == (n, 3)
        assert result.actions.shape == (n, 100, 7)
        assert result.hand.shape == (n, 101, 3)
        assert result.target_error_cm.shape == result.home_error_cm.shape == (n,)


def test_actions_are_clipped_as_applied():
    result = evaluate_policy(FeedbackActor(), TaskParams(), ArmParams())
    assert np.abs(result.actions).max() == pytest.approx(1.0)


def test_errors_match_a_replay_of_the_actions_and_the_closed_loop_env():
    task, arm = TaskParams(), ArmParams()
    result = evaluate_policy(FeedbackActor(), task, arm)
    model = build_model(ArmSpec.from_params(arm))
    kin, rtask = HandKinematics.from_model(model), ReachingTask.from_params(task, body_of(arm))
    with BatchSimulator(model, 1) as sim:
        traj = simulate_controls(sim, kin, result.actions)
        _, t_err, h_err = open_loop_returns(sim, kin, result.actions, rtask.targets, rtask)
    np.testing.assert_allclose(traj.hand, result.hand, atol=1e-12)
    np.testing.assert_allclose(result.hand[:, 0], np.broadcast_to(rtask.home, (8, 3)), atol=1e-12)
    errors = reach_errors_cm(traj.hand, rtask.targets, rtask)
    np.testing.assert_allclose(errors[0], result.target_error_cm)
    np.testing.assert_allclose(errors[1], result.home_error_cm)
    np.testing.assert_allclose(t_err, result.target_error_cm, atol=1e-9)
    np.testing.assert_allclose(h_err, result.home_error_cm, atol=1e-9)

    # The closed loop itself (the env's own error infos) saw the same movement.
    env = ReachVecEnv(8, task=task, arm=arm, fixed_targets=True)
    obs, infos = env.reset(), None
    for _ in range(100):
        obs, _, _, infos = env.step(np.clip(FeedbackActor().predict(obs), -1, 1))
    env.close()
    np.testing.assert_allclose([i["target_error_cm"] for i in infos], result.target_error_cm, atol=1e-9)
    np.testing.assert_allclose([i["home_error_cm"] for i in infos], result.home_error_cm, atol=1e-9)


def test_authors_hand_reading_is_one_step_earlier():
    ours = evaluate_policy(FeedbackActor(), TaskParams(), ArmParams())
    theirs = evaluate_policy(FeedbackActor(), TaskParams(hand_reading="authors"), ArmParams())
    np.testing.assert_allclose(theirs.target_error_cm, 100 * np.linalg.norm(ours.targets - ours.hand[:, 49], axis=-1))


def test_trained_policy_defaults_to_its_own_targets_and_is_deterministic(trained):
    a = evaluate_policy(trained)
    b = evaluate_policy(trained, TaskParams(target_set="horizontal"), ArmParams())
    assert np.array_equal(a.actions, b.actions) and np.array_equal(a.target_error_cm, b.target_error_cm)
    assert np.all(np.isfinite(a.target_error_cm)) and np.all(np.abs(a.actions) <= 1)
    summary = a.summary()
    assert summary["target_error_cm"]["mean"] == pytest.approx(a.target_error_cm.mean())


def test_trained_policy_runs_on_new_planes_and_other_arms(trained):
    result = evaluate_policy(trained, TaskParams(target_set="sagittal"), ArmParams(name="shorter"))
    assert result.actions.shape == (8, 100, 7) and np.all(np.isfinite(result.hand))


def test_the_committed_fast_policy_reaches_within_a_centimetre():
    """results/fast_preset/ holds the measured fast-preset run; it must still load and
    reach as recorded (guards the network's input scaling and the evaluation path)."""
    import json
    from pathlib import Path

    folder = Path(__file__).resolve().parents[1] / "results" / "fast_preset"
    if not (folder / "policy.zip").is_file():
        pytest.skip("no committed fast-preset policy")
    config = json.loads((folder / "config.json").read_text())
    result = evaluate_policy(load_policy((folder / "policy.zip").read_bytes(), config))
    recorded = json.loads((folder / "evaluation.json").read_text())
    np.testing.assert_allclose(result.target_error_cm, recorded["target_error_cm"], rtol=1e-6)
    assert result.target_error_cm.mean() < 1.0 and result.home_error_cm.mean() < 1.0
