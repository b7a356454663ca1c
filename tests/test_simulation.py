"""The fast paths equal a plain mj_step loop (issue: both must, to floating-point precision)."""

import mujoco
import numpy as np
import pytest

from synergy_core.bodies import body_of
from synergy_core import arm, constants, kinematics, simulate, task, vecenv
from synergy_core.params import ArmParams, TaskParams


@pytest.fixture(scope="module")
def model():
    return arm.build_model()


def plain_loop(model, controls):
    data = mujoco.MjData(model)
    site = arm.hand_site_id(model)
    hand = []
    mujoco.mj_forward(model, data)
    hand.append(data.site_xpos[site].copy())
    for u in controls:
        data.ctrl[:] = u
        mujoco.mj_step(model, data)
        mujoco.mj_kinematics(model, data)
        hand.append(data.site_xpos[site].copy())
    return np.array(hand), data.qpos.copy()


@pytest.mark.parametrize("nthread", [1, 2])
def test_batched_rollout_equals_plain_loop(model, nthread):
    rng = np.random.default_rng(1)
    controls = rng.uniform(-1, 1, (5, 100, 7))  # large enough to hit the joint limits
    with simulate.BatchSimulator(model, nthread) as sim:
        traj = simulate.simulate_controls(sim, kinematics.HandKinematics.from_model(model), controls)
    for b in range(5):
        hand, qpos = plain_loop(model, controls[b])
        np.testing.assert_allclose(traj.hand[b], hand, atol=1e-9)
        np.testing.assert_allclose(traj.qpos[b, -1], qpos, atol=1e-9)


def test_kinematics_equal_mujoco(model):
    kin = kinematics.HandKinematics.from_model(model)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(2)
    q, v = rng.uniform(-1, 1, (20, 7)), rng.uniform(-2, 2, (20, 7))
    pos, vel = kin.hand_position(q), kin.hand_velocity(q, v)
    jac = np.zeros((3, 7))
    for i in range(20):
        data.qpos[:] = q[i]
        mujoco.mj_forward(model, data)
        mujoco.mj_jacSite(model, data, jac, None, arm.hand_site_id(model))
        np.testing.assert_allclose(pos[i], data.site_xpos[0], atol=1e-12)
        np.testing.assert_allclose(vel[i], jac @ v[i], atol=1e-7)


@pytest.mark.parametrize("reading", ["after_step", "authors"])
def test_vector_env_equals_plain_env(reading):
    n = 4
    venv = vecenv.ReachVecEnv(n, task=TaskParams(hand_reading=reading), seed=3)
    obs = venv.reset()
    envs = [task.ReachEnv(task={"hand_reading": reading}) for _ in range(n)]
    ref = np.stack([e.reset(options={"target_index": int(i)})[0] for e, i in zip(envs, venv._target_index)])
    np.testing.assert_array_equal(obs, ref)
    rng = np.random.default_rng(4)
    for k in range(100):
        a = rng.uniform(-1.2, 1.2, (n, 7)).astype(np.float32)
        obs, rew, done, infos = venv.step(a)
        steps = [e.step(a[i]) for i, e in enumerate(envs)]
        got = np.stack([info["terminal_observation"] for info in infos]) if k == 99 else obs
        np.testing.assert_allclose(got, np.stack([s[0] for s in steps]), atol=1e-5)
        np.testing.assert_allclose(rew, [s[1] for s in steps], rtol=1e-6, atol=1e-9)
        assert list(done) == [s[2] for s in steps]
    assert all("target_error_cm" in i and "episode" in i for i in infos)
    venv.close()


def test_open_loop_returns_match_env_returns():
    rng = np.random.default_rng(5)
    controls = rng.uniform(-0.5, 0.5, (3, 100, 7))
    env = task.ReachEnv(targets="frontal")
    with simulate.BatchSimulator(env.model, 2) as sim:
        g, err, home = simulate.open_loop_returns(sim, env.kin, controls, env.task.targets[:3], env.task)
        traj = simulate.simulate_controls(sim, env.kin, controls)
    for b in range(3):
        env.reset(options={"target_index": b})
        ret = sum(env.step(u)[1] for u in controls[b])
        assert g[b] == pytest.approx(ret, rel=1e-9)
    e2, h2 = simulate.reach_errors_cm(traj.hand, env.task.targets[:3], env.task)
    np.testing.assert_allclose(err, e2)
    np.testing.assert_allclose(home, h2)


def test_discounted_open_loop_returns_match_discounted_env_rewards():
    rng = np.random.default_rng(6)
    controls = rng.uniform(-0.5, 0.5, (2, 100, 7))
    env = task.ReachEnv(targets="sagittal")
    with simulate.BatchSimulator(env.model, 2) as sim:
        g, _, _ = simulate.open_loop_returns(sim, env.kin, controls, env.task.targets[:2], env.task, gamma=0.99)
    for b in range(2):
        env.reset(options={"target_index": b})
        ret = sum(0.99**k * env.step(u)[1] for k, u in enumerate(controls[b]))
        assert g[b] == pytest.approx(ret, rel=1e-9)


def test_a_blow_up_fails_loudly_instead_of_returning_a_reset_arm(model, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warning to ./MUJOCO_LOG.TXT
    with simulate.BatchSimulator(model, 2) as sim:
        start = sim.home_states(4)
        start[1, sim.qvel_slice] = np.nan  # MuJoCo would reset this arm and carry on
        with pytest.raises(simulate.PhysicsError, match="diverged in 1 of 4 rollouts"):
            sim.run(start, np.zeros((4, 10, 7)))
        assert np.isfinite(sim.run(sim.home_states(4), np.zeros((4, 10, 7)))).all()  # the pool lives on


@pytest.mark.parametrize("upper,fore", [(0.15, 0.1), (0.15, 0.5), (0.6, 0.1), (0.6, 0.5)])
def test_no_arm_within_the_bounds_blows_up_under_the_hardest_torques(upper, fore):
    """Why a blow-up cannot be asked for with request parameters: the corner arms of
    ArmParams' bounds, driven by the extreme torques a job can send (|u| = 1, constant or
    switching every step or two), stay finite and never reset."""
    from synergy_core.params import ArmParams

    bounds = ArmParams.model_json_schema()["properties"]
    lengths = (bounds["upper_arm_length"], bounds["forearm_length"])
    assert {upper, fore} <= {b["anyOf"][0][k] for b in lengths for k in ("minimum", "maximum")}
    rng = np.random.default_rng(0)
    steps = np.arange(300)
    signs = np.sign(rng.standard_normal((96, 1, 7)))
    controls = np.concatenate([
        np.broadcast_to(signs[:32], (32, 300, 7)),  # constant
        signs[32:64] * np.where(steps % 2 == 0, 1.0, -1.0)[None, :, None],  # switching every step
        signs[64:] * np.where((steps // 2) % 2 == 0, 1.0, -1.0)[None, :, None],  # every two steps
        rng.choice([-1.0, 1.0], size=(32, 300, 7)),  # random bang-bang
    ])
    with simulate.BatchSimulator(arm.build_model(arm.ArmSpec(upper=upper, fore=fore)), 1) as sim:
        states = sim.run(sim.home_states(len(controls)), controls)  # raises PhysicsError on a reset
    assert np.abs(states[..., sim.qvel_slice]).max() < 100.0


@pytest.mark.parametrize("geometry", ["authors", "simplified"])
def test_authors_hand_reading_is_mujoco_py_reading_xpos_straight_after_mj_step(geometry):
    """hand_reading="authors" scores what the authors' mujoco-py loop saw: site_xpos read
    right after mj_step, which still holds the pose from before that step's integration."""
    spec = arm.ArmSpec.from_params(ArmParams(geometry=geometry))
    model = arm.build_model(spec)
    controls = np.random.default_rng(3).uniform(-0.6, 0.6, (2, constants.EPISODE_STEPS, model.nu))
    stale = []
    for u_seq in controls:
        data = mujoco.MjData(model)
        site = arm.hand_site_id(model)
        seen = {}
        for step, u in enumerate(u_seq, start=1):
            data.ctrl[:] = u
            mujoco.mj_step(model, data)
            seen[step] = data.site_xpos[site].copy()  # no mj_kinematics: as mujoco-py read it
        stale.append((seen[50], seen[100]))
    authors = task.ReachingTask.from_params(TaskParams(hand_reading="authors"), body_of(ArmParams(geometry=geometry)))
    kin = kinematics.HandKinematics.from_model(model)
    with simulate.BatchSimulator(model, 1) as sim:
        hand = simulate.simulate_controls(sim, kin, controls).hand
        targets = authors.targets[:2]
        at_target, at_home = simulate.reach_errors_cm(hand, targets, authors)
        _, open_target, open_home = simulate.open_loop_returns(sim, kin, controls, targets, authors)
    expected_target = [100 * np.linalg.norm(t - s[0]) for t, s in zip(targets, stale)]
    expected_home = [100 * np.linalg.norm(authors.home - s[1]) for s in stale]
    np.testing.assert_allclose(at_target, expected_target, atol=1e-9)
    np.testing.assert_allclose(at_home, expected_home, atol=1e-9)
    np.testing.assert_allclose(open_target, expected_target, atol=1e-9)
    np.testing.assert_allclose(open_home, expected_home, atol=1e-9)

