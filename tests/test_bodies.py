"""Bodies: each built-in one declared once, a user's own from MJCF, and every layer sized
from the body (observation, action, X's rows, decoding, the search) rather than the arm."""

import json
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from synergy_cli import main
from synergy_core import constants
from synergy_core.arm import ASSET_PATH, ArmSpec
from synergy_core.bodies import BUILTIN_BODIES, BodyError, body_of, declared_body
from synergy_core.generalize import Simulators
from synergy_core.params import ArmParams, BodyDeclaration, ExtractParams, TaskParams
from synergy_core.simulate import simulate_controls
from synergy_core.synergies import decode, extract_synergies, synergy_matrix
from synergy_core.task import ReachEnv, ReachingTask
from synergy_core.vecenv import ReachVecEnv

# A two-link planar arm on a motorised rail, and a free ball outside the body; the
# declaration below drives and observes the two hinges only.
TWO_LINK = """<mujoco model="two_link">
  <option timestep="0.01" gravity="0 0 0"/>
  <worldbody>
    <body name="base" pos="0 0 0.5">
      <joint name="rail" type="slide" axis="0 1 0" range="-0.2 0.2" damping="2"/>
      <geom type="box" size="0.05 0.05 0.05" mass="1"/>
      <body name="upper">
        <joint name="shoulder" type="hinge" axis="0 0 1" damping="1"/>
        <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" mass="0.5"/>
        <body name="fore" pos="0.3 0 0">
          <joint name="elbow" type="hinge" axis="0 0 1" damping="1"/>
          <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.02" mass="0.3"/>
          <site name="tip" pos="0.25 0 0"/>
        </body>
      </body>
    </body>
    <body name="ball" pos="1 1 1">
      <freejoint/>
      <geom type="sphere" size="0.05" mass="0.1"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="rail_motor" joint="rail" gear="20"/>
    <motor name="shoulder_motor" joint="shoulder" gear="5" ctrlrange="-1 1"/>
    <motor name="elbow_motor" joint="elbow" gear="3" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
"""


def two_link(**kw) -> BodyDeclaration:
    return BodyDeclaration(name="two_link", mjcf=TWO_LINK, effector="tip", **{"actuators": ["shoulder_motor", "elbow_motor"], "home": [0.3, 1.2]} | kw)


def mujoco_site(model: mujoco.MjModel, qpos: np.ndarray, site: str) -> np.ndarray:
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    return data.site_xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)].copy()


def test_the_default_body_is_the_authors_arm_as_committed():
    body = body_of(None)
    assert body is body_of(ArmParams(body="authors")), "the default, named or not, is one body"
    assert body.mjcf == ASSET_PATH.read_text()
    assert body.actuators == body.joints == constants.JOINT_NAMES and body.control == "signed" and body.split
    np.testing.assert_array_equal(body.home_point, ArmSpec().hand_home)  # the closed form every number used
    assert "body" not in ArmParams(body="authors").model_dump(), "records made before bodies existed read and hash as they did"


@pytest.mark.parametrize("name", sorted(BUILTIN_BODIES))
def test_each_builtin_body_sizes_the_environment(name):
    body = body_of(ArmParams(body=name))
    env = ReachVecEnv(8, arm=ArmParams(body=name), task=TaskParams(), fixed_targets=True)
    try:
        assert env.observation_space.shape == (2 * body.n_joints + 4,) and env.action_space.shape == (body.n_actions,)
        assert tuple(env.action_space.low[:1]) == (body.control_range[0],)
        np.testing.assert_allclose(env.task.home, body.home_point)
        obs = env.reset()
        np.testing.assert_allclose(obs[:, : body.n_joints], np.broadcast_to(body.home_qpos[body.qpos_index], (8, body.n_joints)), atol=1e-7)
        low, high = body.control_range
        obs, rewards, _, _ = env.step(np.full((8, body.n_actions), (low + high) / 2 + 0.3, np.float32))
        assert obs.shape == (8, body.obs_dim) and np.isfinite(rewards).all()
    finally:
        env.close()


def test_muscles_pull_their_joint_each_way_at_the_motor_strength():
    """A pair per joint: the plus muscle turns it positive, the minus one negative; at optimal
    length and rest a fully active muscle gives the motor's gear as torque."""
    body = body_of(ArmParams(body="authors_muscles"))
    m = body.model
    assert body.n_actions == 2 * constants.N_JOINTS and body.control == "excitation" and not body.split
    for j, (joint, gear) in enumerate(zip(constants.JOINT_NAMES, constants.MOTOR_GEARS)):
        for side, sign in (("plus", 1), ("minus", -1)):
            a = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{joint}_{side}")
            d = mujoco.MjData(m)
            lo, hi = m.actuator_lengthrange[a]
            l0 = (lo + hi) / 2  # in the middle of the range: normalised length 0.9, FL(0.9) near 1
            d.qpos[j] = l0 / m.actuator_gear[a, 0]
            d.act[a] = 1.0
            mujoco.mj_forward(m, d)
            assert np.sign(d.qfrc_actuator[j]) == sign
            assert 0.8 * gear < abs(d.qfrc_actuator[j]) <= gear * 1.0001


def test_pusher_keeps_its_object_outside_the_body():
    body = body_of(ArmParams(body="pusher"))
    m = body.model
    assert body.n_joints == 7 and m.njnt == 11 and {"obj_slidex", "goal_slidey"} <= set(body.describe()["other_joints"])  # type: ignore[operator]
    np.testing.assert_allclose(body.home_point, mujoco_site(m, body.home_qpos, "fingertip"), atol=1e-12)
    np.testing.assert_allclose(m.actuator_gear[:, 0] * m.actuator_ctrlrange[:, 1], 2.0), "the same torque at |ctrl| = 1 as gymnasium's at 2"
    with pytest.raises(BodyError, match="own geometry"):
        body_of(ArmParams(body="pusher", name="shorter"))


def test_kinematics_match_mujoco_through_slides_and_hinges():
    body = declared_body(two_link())
    rng = np.random.default_rng(0)
    q = np.tile(body.home_qpos, (20, 1))
    q[:, :3] = rng.uniform(-1, 1, (20, 3)) * [0.2, 2, 2]  # the rail (outside the body, in the chain) and both hinges
    hand = body.kinematics.hand_position(q)
    for i in range(20):
        np.testing.assert_allclose(hand[i], mujoco_site(body.model, q[i], "tip"), atol=1e-12)


def test_a_declared_body_drives_only_its_actuators_and_sees_only_its_joints():
    body = declared_body(two_link())
    assert body.joints == ("shoulder", "elbow") and body.actuators == ("shoulder_motor", "elbow_motor")
    assert body.obs_dim == 8 and body.n_actions == 2 and not body.drives_all_actuators
    np.testing.assert_array_equal(body.controls(np.array([[0.5, -0.25]])), [[0.0, 0.5, -0.25]])
    # The Gymnasium reference env and the batched path agree on the same body.
    arm = ArmParams(body=two_link())
    env = ReachEnv(arm=arm.model_dump())
    obs, _ = env.reset(options={"target_index": 0})
    np.testing.assert_allclose(obs[:2], [0.3, 1.2])
    sims = Simulators.build(body_of(arm), ReachingTask.from_params(TaskParams(), body_of(arm)), nthread=1)
    try:
        u = np.random.default_rng(1).uniform(-1, 1, (1, constants.EPISODE_STEPS, 2))
        traj = simulate_controls(sims.sim, sims.kin, u)
        for k in range(constants.EPISODE_STEPS):
            env.step(u[0, k])
        np.testing.assert_allclose(traj.hand[0, -1], body.kinematics.hand_position(env.data.qpos[None])[0], atol=1e-9)
    finally:
        sims.close()


def test_excitations_are_factorised_as_they_are():
    rng = np.random.default_rng(0)
    u = rng.uniform(0, 1, (8, constants.EPISODE_STEPS, 14))
    X = synergy_matrix(u, split=False)
    assert X.shape == (constants.EPISODE_STEPS * 14, 8)
    np.testing.assert_allclose(decode(X, np.eye(8), split=False), u)
    ex = extract_synergies(u, ExtractParams(policy="u", max_synergies=3, max_iter_r2=50), split=False)
    assert ex.synergies[3].W.shape == (constants.EPISODE_STEPS * 14, 3) and 0 < ex.r2_curve[-1] < 1
    with pytest.raises(ValueError, match="non-negative"):
        synergy_matrix(u - 0.5, split=False)


def test_a_repertory_of_another_body_is_refused_with_its_sizes():
    body = declared_body(two_link())
    sims = Simulators.build(body, ReachingTask.from_params(TaskParams(), body), nthread=1)
    try:
        with pytest.raises(ValueError, match="needs 400"):
            sims.decode(np.ones((2 * 7 * constants.EPISODE_STEPS, 2)), np.ones((1, 2)))
    finally:
        sims.close()


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"effector": "nowhere"}, "neither a site nor a body"),
        ({"actuators": ["shoulder_motor", "wrist"]}, "'wrist' is not an actuator"),
        ({"joints": ["shoulder", "knee"]}, "'knee' is not in the model"),
        ({"home": [0.0]}, "home has 1 positions for 2 joints"),
        ({"mjcf": TWO_LINK.replace('mass="0.5"', 'mass="0"')}, "zero mass|mass and inertia"),
        ({"mjcf": TWO_LINK.replace('timestep="0.01"', 'timestep="0"')}, "timestep"),
        ({"mjcf": TWO_LINK.replace("<worldbody>", '<asset><mesh name="m" file="/etc/passwd"/></asset><worldbody>')}, "names a file"),
        ({"mjcf": TWO_LINK.replace("<worldbody>", '<include file="other.xml"/><worldbody>')}, "<include> is not allowed"),
        ({"mjcf": '<?xml version="1.0"?><!DOCTYPE m [<!ENTITY a "aaaa">]><mujoco/>'}, "DOCTYPE"),
        ({"mjcf": "<mujoco><worldbody>"}, "malformed XML"),
        ({"mjcf": TWO_LINK.replace('type="hinge"', 'type="hinge" bogus="1"', 1)}, "MuJoCo refused the model"),
    ],
)
def test_a_broken_declaration_says_what_is_wrong(change, message):
    with pytest.raises(BodyError, match=message):
        declared_body(two_link().model_copy(update=change))


def synergy(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "synergy_cli", *args], capture_output=True, text=True, check=True, timeout=900)


def synergy_here(capsys: pytest.CaptureFixture[str], *args: str) -> str:
    """``synergy ARGS`` through the command line's own entry point, in this process: the
    same parsing and commands, without a fresh interpreter's imports (~5 s a command; the
    entry point as a process is tests/test_cli.py's)."""
    capsys.readouterr()
    assert main(list(args)) == 0
    return capsys.readouterr().out


@pytest.mark.parametrize("body", ["authors_muscles", "pusher", "two_link.xml"])
def test_each_body_trains_extracts_combines_and_sweeps_from_the_command_line(body, tmp_path, capsys):
    if body.endswith(".xml"):
        (tmp_path / body).write_text(TWO_LINK)
        flags = ["--body", str(tmp_path / body), "--effector", "tip", "--actuators", "shoulder_motor,elbow_motor", "--home", "0.3,1.2"]
    else:
        flags = ["--body", body]
    n_actions = body_of(ArmParams(body=two_link() if body.endswith(".xml") else body)).n_actions
    extractions = []
    for plane in ("horizontal", "sagittal"):
        synergy_here(capsys, "train", "--preset", "smoke", "--steps", "2000", "--target-set", plane, "--out", str(tmp_path / plane), *flags)
        out = synergy_here(capsys, "extract", str(tmp_path / plane / "policy.zip"), "--max-synergies", "2", "--out", str(tmp_path / f"{plane}.npz"))
        assert "L = 2" in out
        extractions.append(tmp_path / f"{plane}.npz")
    X = np.load(extractions[0])["X"]
    assert X.shape[0] == (1 if body == "authors_muscles" else 2) * n_actions * constants.EPISODE_STEPS
    g = synergy_here(capsys, "generalize", "--repertory", f"{extractions[0]}:1", "--repertory", f"{extractions[1]}:1", "--generations", "3", "--out", str(tmp_path / "g.npz"), *flags)
    assert "L' = 2" in g
    torques = np.load(tmp_path / "g.npz")["torques"]
    assert torques.shape[-1] == n_actions
    s = synergy_here(capsys, "sweep", str(extractions[0]), str(extractions[1]), "--grid-max", "1", "--generations", "2", "--repeats", "1", "--out", str(tmp_path / "s.json"), *flags)
    assert "best cell" in s
    assert json.loads((tmp_path / "s.json").read_text())["target_error_mean"]


def test_synergy_body_shows_a_body(tmp_path):
    (tmp_path / "m.xml").write_text(TWO_LINK)
    shown = json.loads(synergy("body", "--body", str(tmp_path / "m.xml"), "--effector", "tip").stdout)
    assert shown["actuators"] == ["rail_motor", "shoulder_motor", "elbow_motor"] and shown["joints"] == ["rail", "shoulder", "elbow"]
    assert json.loads(synergy("body", "--body", "pusher").stdout)["effector"] == "fingertip"
    assert Path(tmp_path / "m.xml").read_text() == TWO_LINK
