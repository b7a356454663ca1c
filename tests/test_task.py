"""Targets, observation and reward (paper §2.2, eqs 2.4-2.10)."""

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from synergy_core import arm, constants, task
from synergy_core.params import TaskParams
from synergy_core.targets import target_positions

HOME = np.array([0.21, 0.0, 0.24])
CONSTANT_AXIS = {"horizontal": 2, "sagittal": 1, "frontal": 0, "upper": 2}


@pytest.mark.parametrize("convention", ["code", "paper"])
@pytest.mark.parametrize("n", [8, 32])
@pytest.mark.parametrize("target_set", ["horizontal", "sagittal", "frontal", "upper"])
def test_targets_on_their_plane_015_from_home(target_set, n, convention):
    t = target_positions(TaskParams(target_set=target_set, n_directions=n, direction_convention=convention), HOME)
    assert t.shape == (n, 3)
    centre = HOME + ([0, 0, 0.05] if target_set == "upper" else 0)
    np.testing.assert_allclose(np.linalg.norm(t - centre, axis=1), 0.15, atol=1e-12)
    axis = CONSTANT_AXIS[target_set]
    np.testing.assert_allclose(t[:, axis], centre[axis], atol=1e-12)


def test_conventions_give_the_same_points_in_another_order():
    for s in ("horizontal", "sagittal", "frontal", "upper"):
        a = target_positions(TaskParams(target_set=s), HOME)
        b = target_positions(TaskParams(target_set=s, direction_convention="paper"), HOME)
        assert sorted(map(tuple, a.round(9))) == sorted(map(tuple, b.round(9)))


def test_user_targets_and_bounds():
    t = target_positions(TaskParams(targets=[(0.3, 0.1, 0.2)]), HOME)
    np.testing.assert_allclose(t, [[0.3, 0.1, 0.2]])
    with pytest.raises(ValueError):
        TaskParams(targets=[])
    with pytest.raises(ValueError):
        TaskParams(targets=[(float("nan"), 0, 0)])


def _hand(model, qpos):
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    return data.site_xpos[arm.hand_site_id(model)].copy()


@pytest.mark.parametrize("velocity_term", ["joint", "hand"])
def test_reward_equals_the_formula_on_hand_built_states(velocity_term):
    env = task.ReachEnv(task={"velocity_term": velocity_term})
    model, data = env.model, env.data
    env.reset(options={"target_index": 3})
    target = env.task.targets[3]
    rng = np.random.default_rng(0)
    for k in range(1, 101):
        q0, v0 = rng.uniform(-0.3, 0.3, 7), rng.uniform(-1, 1, 7)
        data.qpos[:], data.qvel[:] = q0, v0
        env._step = k - 1
        a = rng.uniform(-1, 1, 7)
        _, r, done, _, _ = env.step(a)
        expected = -0.2 * np.sum(a**2) * 0.01
        if k in (50, 100):
            q = _hand(model, data.qpos)
            if velocity_term == "joint":
                v = data.qvel
            else:
                jac = np.zeros((3, model.nv))
                mujoco.mj_forward(model, data)
                mujoco.mj_jacSite(model, data, jac, None, arm.hand_site_id(model))
                v = jac @ data.qvel
            goal = target if k == 50 else HOME
            expected -= np.sum((goal - q) ** 2) + 0.002 * np.sum(v**2)
        assert r == pytest.approx(expected, rel=1e-6, abs=1e-12), k
        assert done == (k == 100)


def test_observation_layout_and_start_pose():
    env = gym.make("synergy/Reach-v0", targets="sagittal")
    obs, info = env.reset(seed=0)
    assert obs.shape == (18,)
    np.testing.assert_array_equal(obs[:14], 0)
    np.testing.assert_allclose(obs[14:17], env.unwrapped.task.targets[info["target_index"]], atol=1e-7)
    assert obs[17] == 0
    obs, *_ = env.step(np.zeros(7))
    assert obs[17] == pytest.approx(1 / constants.EPISODE_STEPS)


def test_authors_hand_reading_lags_one_step():
    a = np.full(7, 0.5)
    now = task.ReachEnv()
    late = task.ReachEnv(task={"hand_reading": "authors"})
    for env in (now, late):
        env.reset(options={"target_index": 0})
    rewards = [[env.step(a)[1] for _ in range(50)][-1] for env in (now, late)]
    assert rewards[0] != rewards[1]


@pytest.mark.parametrize("m", [1, 2, 5, 7, 8, 11])
def test_sum_last_axis_is_numpy_sum_bit_for_bit(m):
    x = np.random.default_rng(m).uniform(-1, 1, (300, 100, m)) ** 2
    np.testing.assert_array_equal(task.sum_last_axis(x), np.sum(x, axis=-1))


def test_raw_effort_charges_the_sampled_action_and_clamps_the_physics():
    """effort_on="raw": the reward squares the action PPO sampled (as the authors' PPO), the arm moves
    as with the clamped control; "clipped" charges the clamped control."""
    from synergy_core.vecenv import ReachVecEnv

    sampled = np.full((2, constants.N_JOINTS), 2.0)
    runs = {}
    for effort_on in ("raw", "clipped"):
        env = ReachVecEnv(2, seed=0, effort_on=effort_on)
        env.reset()
        env.step_async(sampled)
        obs, rewards, _, _ = env.step_wait()
        runs[effort_on] = (obs, rewards, env.action_space.high[0])
    k2_dt = constants.K2_EFFORT * constants.CONTROL_DT
    np.testing.assert_allclose(runs["raw"][1], -k2_dt * 4.0 * constants.N_JOINTS, rtol=1e-6)
    np.testing.assert_allclose(runs["clipped"][1], -k2_dt * 1.0 * constants.N_JOINTS, rtol=1e-6)
    np.testing.assert_array_equal(runs["raw"][0], runs["clipped"][0])
    assert runs["raw"][2] == constants.RAW_ACTION_BOUND and runs["clipped"][2] == 1.0
    with pytest.raises(ValueError, match="effort_on"):
        ReachVecEnv(2, effort_on="squared")
