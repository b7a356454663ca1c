"""PPO training: presets, seeding, learning, checkpoints and exact resume, cancel, loading."""

from __future__ import annotations

import io
import json
import pickle
from pathlib import Path

import cloudpickle
import numpy as np
import pytest
import torch as th
from stable_baselines3 import PPO

from synergy_core import constants
from synergy_core.params import ArmParams, TaskParams, TrainParams
from synergy_core.progress import Cancelled, Reporter
from synergy_core.training import PPO_PRESETS as PRESETS, latest_checkpoint, load_checkpoint, load_policy, resolve, train_policy
from synergy_core.training.checkpoint import save_checkpoint
from synergy_core.training.policy import ObsScaler, obs_scaling
from synergy_core.bodies import body_of

UPDATE = 16 * 100  # one PPO update with 16 envs


def tiny(updates: int, **kw) -> TrainParams:
    """Smoke preset on 16 envs: each update is 1600 steps (well under a second)."""
    return TrainParams(preset="smoke", n_envs=16, total_steps=max(1000, updates * UPDATE), torch_threads=1, **kw)


def weights(model: PPO) -> dict[str, np.ndarray]:
    return {k: v.detach().numpy().copy() for k, v in model.policy.state_dict().items()}


def model_of(result) -> PPO:
    return PPO.load(io.BytesIO(result.policy_zip), device="cpu")


def test_paper_preset_matches_table_2():
    hp = PRESETS["paper"]
    assert hp["n_envs"] * hp["n_steps"] == 10_000 and hp["batch_size"] == 10_000
    assert hp["n_steps"] % constants.EPISODE_STEPS == 0  # whole episodes per rollout
    assert (hp["n_epochs"], hp["target_kl"], hp["gamma"], hp["gae_lambda"], hp["clip_range"]) == (80, 0.01, 0.99, 0.97, 0.2)
    assert hp["learning_rate"] == 3e-4 and hp["learning_rate"] * hp["vf_lr_scale"] == pytest.approx(1e-3)
    assert hp["total_steps"] == 30_000_000 and hp["log_std_init"] == constants.PPO_LOG_STD_INIT


def test_every_preset_has_the_same_keys_and_whole_episodes():
    keys = set(PRESETS["paper"])
    for name, hp in PRESETS.items():
        assert set(hp) == keys, name
        assert hp["n_steps"] % constants.EPISODE_STEPS == 0, name


def test_resolve_applies_overrides_and_keeps_minibatch_count():
    hp = resolve(TrainParams(preset="fast", n_envs=64, total_steps=5000, activation="relu"))
    fast = PRESETS["fast"]
    assert hp["n_envs"] == 64 and hp["total_steps"] == 5000 and hp["activation"] == "relu"
    assert 64 * hp["n_steps"] // hp["batch_size"] == fast["n_envs"] * fast["n_steps"] // fast["batch_size"]
    assert hp["net_arch"] == fast["net_arch"] == {"pi": [128, 128], "vf": [128, 128]}


@pytest.mark.parametrize("tag", ["h_raw_ls13_w128_8m_lsf46_avg10_g1", "s_raw_ls13_w128_8m_lsf46_avg10_g1"])
def test_fast_is_the_recipe_its_headline_runs_recorded(tag: str) -> None:
    """fast is quick with the recipe search's winning overrides: field for field the recipe
    those runs (quick + their candidates.txt flags) recorded."""
    recorded = json.loads((Path(__file__).parents[1] / "results" / "recipe_search" / tag / "config.json").read_text())["hyperparams"]
    assert resolve(TrainParams(preset="fast")).record() == recorded
    assert PRESETS["quick"] | {k: recorded[k] for k in ("total_steps", "effort_on", "log_std_init", "net_arch", "log_std_final", "average_tail", "gamma")} == PRESETS["fast"]


def test_result_is_a_plain_sb3_zip_with_separate_2x256_nets():
    result = train_policy(tiny(1))
    model = PPO.load(io.BytesIO(result.policy_zip))  # no custom objects needed
    sizes = [m.out_features for m in model.policy.mlp_extractor.policy_net if isinstance(m, th.nn.Linear)]
    assert sizes == [256, 256]
    assert isinstance(model.policy.mlp_extractor.value_net[1], th.nn.Tanh)
    assert result.steps == model.num_timesteps == UPDATE
    assert result.config["hyperparams"]["n_envs"] == 16
    assert set(result.learning_curve[0]) >= {"steps", "mean_return", "target_error_cm", "home_error_cm", "wall_s"}


def test_observation_scaling_is_inside_the_saved_policy():
    result = train_policy(tiny(1))
    extractor = load_policy(result.policy_zip, result.config).model.features_extractor
    assert isinstance(extractor, ObsScaler)
    expected = obs_scaling(body_of(None))
    np.testing.assert_allclose(extractor.offset.numpy(), expected["offset"], rtol=1e-6)
    np.testing.assert_allclose(extractor.scale.numpy(), expected["scale"], rtol=1e-6)
    assert result.config["obs_scaling"] == expected


def test_same_seed_same_numbers_other_seed_other_numbers():
    a, b, c = train_policy(tiny(2)), train_policy(tiny(2)), train_policy(tiny(2, seed=1))
    assert a.learning_curve[-1]["mean_return"] == b.learning_curve[-1]["mean_return"]
    wa, wb, wc = weights(model_of(a)), weights(model_of(b)), weights(model_of(c))
    assert all(np.array_equal(wa[k], wb[k]) for k in wa)
    assert not all(np.array_equal(wa[k], wc[k]) for k in wa)


def test_training_raises_the_return():
    # 64 episodes per update, or the updates' means are too noisy to compare (~10 s).
    result = train_policy(TrainParams(preset="smoke", n_envs=64, total_steps=8 * 6400, torch_threads=1))
    returns = [row["mean_return"] for row in result.learning_curve]
    errors = [row["target_error_cm"] for row in result.learning_curve]
    assert len(returns) == 8
    assert np.mean(returns[-2:]) > np.mean(returns[:2]) + 0.05
    assert np.mean(errors[-2:]) < np.mean(errors[:2]) - 3


def test_policy_handle_predicts_clipped_mean_actions():
    result = train_policy(tiny(1))
    handle = load_policy(result.policy_zip, result.config)
    obs = np.zeros((5, 18), np.float32)
    a1, a2 = handle.predict(obs), handle.predict(obs)
    assert a1.shape == (5, 7) and np.array_equal(a1, a2) and np.all(np.abs(a1) <= 1)
    assert handle.train_params.preset == "smoke"


def _refuse(*_a, **_k):
    raise AssertionError("a pickle was loaded")


def test_checkpoints_then_resume_restore_everything_and_match_an_uninterrupted_run(tmp_path, monkeypatch):
    full = train_policy(tiny(4))
    # An interrupted run: the same job, checkpointing every update, cancelled during its
    # third rollout; the latest checkpoint then holds two updates.
    ckpt_dir = tmp_path / "cut"
    rows: list[float] = []
    stop_at_third = Reporter(lambda f, m, x=None: rows.append(f), should_cancel=lambda: len(rows) >= 3)
    with pytest.raises(Cancelled):
        train_policy(tiny(4, checkpoint_every=1), stop_at_third, checkpoint_dir=ckpt_dir)
    latest = latest_checkpoint(ckpt_dir)
    assert latest is not None and load_checkpoint(latest).steps == 2 * UPDATE
    saved = th.load(latest / "model.pt", weights_only=True)  # tensors and plain containers only
    assert set(saved) == {"policy", "policy.optimizer"} and load_checkpoint(latest).state["n_updates"] == 2 * 10

    reports: list[float] = []
    with monkeypatch.context() as no_pickles:  # the resume reads no pickle
        for target, name in [(pickle, "loads"), (pickle, "load"), (pickle, "Unpickler"), (cloudpickle, "loads"), (cloudpickle, "load")]:
            no_pickles.setattr(target, name, _refuse)
        no_pickles.setattr(PPO, "load", _refuse)
        resumed = train_policy(tiny(4), Reporter(lambda f, m, x=None: reports.append(f)), resume_from=ckpt_dir)
    assert reports[0] == pytest.approx(3 / 4)  # step count restored: the first report is update 3
    assert resumed.steps == full.steps == 4 * UPDATE
    assert [r["steps"] for r in resumed.learning_curve] == [UPDATE * k for k in (1, 2, 3, 4)]
    # The first two rows come from the checkpoint; all match the uninterrupted run exactly,
    # which needs weights, Adam state, the lr schedule's position and RNG states restored.
    for got, want in zip(resumed.learning_curve, full.learning_curve):
        assert got["mean_return"] == want["mean_return"]
    wr, wf = weights(model_of(resumed)), weights(model_of(full))
    assert all(np.array_equal(wr[k], wf[k]) for k in wf)
    opt_r, opt_f = model_of(resumed).policy.optimizer.state_dict(), model_of(full).policy.optimizer.state_dict()
    assert opt_r["state"][0]["step"] == opt_f["state"][0]["step"]
    assert all(np.array_equal(opt_r["state"][i]["exp_avg_sq"], opt_f["state"][i]["exp_avg_sq"]) for i in opt_f["state"])


def test_a_log_std_schedule_sets_sigma_before_each_rollout_and_resumes_exactly(tmp_path):
    hp = resolve(tiny(4)) | {"log_std_final": -3.0}
    full = train_policy(tiny(4), hyperparams=hp)
    # The last rollout starts at 3 of 4 updates' steps, and training leaves sigma alone.
    want = hp.log_std_init + (-3.0 - hp.log_std_init) * 3 / 4
    log_std = model_of(full).policy.log_std.detach().numpy()
    assert np.allclose(log_std, want, atol=1e-6) and log_std.shape == (constants.N_JOINTS,)
    # SB3 logs each update's std in the next row: the schedule's values at 1/4 and 2/4.
    logged = [row["action_std"] for row in full.learning_curve if "action_std" in row]
    assert logged[-2:] == pytest.approx([np.exp(hp.log_std_init + (-3.0 - hp.log_std_init) * k / 4) for k in (1, 2)], rel=1e-5)
    assert full.config["hyperparams"]["log_std_final"] == -3.0
    learned = train_policy(tiny(4))
    assert not np.allclose(model_of(learned).policy.log_std.detach().numpy(), want, atol=1e-3)

    rows: list[float] = []
    with pytest.raises(Cancelled):
        train_policy(tiny(4, checkpoint_every=1), Reporter(lambda f, m, x=None: rows.append(f), should_cancel=lambda: len(rows) >= 3), checkpoint_dir=tmp_path, hyperparams=hp)
    resumed = train_policy(tiny(4), resume_from=tmp_path)  # the checkpoint's own recipe
    wr, wf = weights(model_of(resumed)), weights(model_of(full))
    assert all(np.array_equal(wr[k], wf[k]) for k in wf)


def test_a_clip_schedule_decays_epsilon_to_its_final_fraction():
    hp = resolve(tiny(2)) | {"clip_final_fraction": 0.1}
    clip = model_of(train_policy(tiny(2), hyperparams=hp)).clip_range
    assert clip(1.0) == pytest.approx(0.2) and clip(0.0) == pytest.approx(0.02)
    assert model_of(train_policy(tiny(1))).clip_range(0.0) == 0.2  # constant by default


def test_tail_averaging_returns_the_mean_of_the_last_updates_weights_and_resumes_exactly(tmp_path):
    plain = train_policy(tiny(4, checkpoint_every=1), checkpoint_dir=tmp_path / "plain")
    after_3 = th.load(tmp_path / "plain" / f"step-{3 * UPDATE:012d}" / "model.pt", weights_only=True)["policy"]
    after_4 = model_of(plain).policy.state_dict()
    averaged = train_policy(tiny(4), hyperparams=resolve(tiny(4)) | {"average_tail": 0.5})  # updates 3 and 4
    got = model_of(averaged).policy.state_dict()
    for name, value in got.items():
        assert th.equal(value, ((after_3[name].double() + after_4[name].double()) / 2).to(value.dtype)), name
    assert not th.equal(got["action_net.weight"], after_4["action_net.weight"])
    # The training itself is untouched: the curves are the same row for row.
    assert [r["mean_return"] for r in averaged.learning_curve] == [r["mean_return"] for r in plain.learning_curve]

    hp = resolve(tiny(6)) | {"average_tail": 0.75}  # updates 2 to 6
    full = train_policy(tiny(6), hyperparams=hp)
    rows: list[float] = []
    with pytest.raises(Cancelled):
        train_policy(tiny(6, checkpoint_every=1), Reporter(lambda f, m, x=None: rows.append(f), should_cancel=lambda: len(rows) >= 4), checkpoint_dir=tmp_path / "cut", hyperparams=hp)
    saved = load_checkpoint(tmp_path / "cut")
    assert saved.steps == 3 * UPDATE and saved.state["tail_average"]["count"] == 1  # update 2 so far
    resumed = train_policy(tiny(6), resume_from=tmp_path / "cut")
    wr, wf = weights(model_of(resumed)), weights(model_of(full))
    assert all(np.array_equal(wr[k], wf[k]) for k in wf)


def test_resume_of_a_finished_run_changes_nothing(tmp_path):
    first = train_policy(tiny(1), checkpoint_dir=tmp_path)
    again = train_policy(tiny(1), resume_from=tmp_path)
    # as the experiment resumes: checkpointing into the folder it resumes from
    twice = train_policy(tiny(1), checkpoint_dir=tmp_path, resume_from=tmp_path)
    assert again.steps == twice.steps == first.steps and again.learning_curve == first.learning_curve
    w1, w2, w3 = weights(model_of(first)), weights(model_of(again)), weights(model_of(twice))
    assert all(np.array_equal(w1[k], w2[k]) and np.array_equal(w1[k], w3[k]) for k in w1)


def test_latest_checkpoint_ignores_partial_and_foreign_folders(tmp_path):
    assert latest_checkpoint(tmp_path) is None and latest_checkpoint(tmp_path / "missing") is None
    (tmp_path / ".tmp-abc").mkdir()
    (tmp_path / "step-000000999999").mkdir()  # no files: an interrupted copy
    (tmp_path / "notes").mkdir()
    assert latest_checkpoint(tmp_path) is None
    with pytest.raises(FileNotFoundError):
        load_checkpoint(tmp_path)


def test_old_checkpoints_are_pruned(tmp_path):
    train_policy(tiny(5, checkpoint_every=1), checkpoint_dir=tmp_path)
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == [f"step-{UPDATE * k:012d}" for k in (3, 4, 5)]


def test_cancel_stops_training_with_cancelled():
    calls: list[float] = []
    reporter = Reporter(lambda f, m, x=None: calls.append(f), should_cancel=lambda: len(calls) >= 1)
    with pytest.raises(Cancelled):
        train_policy(tiny(50), reporter)
    assert len(calls) == 1  # stopped right after the first update's report


def test_save_checkpoint_is_atomic_on_failure(tmp_path):
    class Broken:
        num_timesteps = 100

        def get_parameters(self):
            raise OSError("disk full")

    with pytest.raises(OSError):
        save_checkpoint(tmp_path, Broken(), {})
    assert list(tmp_path.iterdir()) == []


def test_resume_keeps_the_checkpoints_recipe_and_may_extend_the_budget(tmp_path):
    train_policy(tiny(1), checkpoint_dir=tmp_path)
    longer = train_policy(tiny(2), resume_from=tmp_path)
    assert longer.steps == 2 * UPDATE and len(longer.learning_curve) == 2
    assert longer.config["hyperparams"]["n_envs"] == 16 and longer.config["hyperparams"]["total_steps"] == 2 * UPDATE


def test_a_checkpoint_resumes_only_on_its_own_arm_and_targets(tmp_path):
    train_policy(tiny(1), checkpoint_dir=tmp_path)
    for other in (tiny(2, arm=ArmParams(name="shorter")), tiny(2, task=TaskParams(target_set="sagittal")), tiny(2, arm=ArmParams(geometry="simplified"))):
        with pytest.raises(ValueError, match="resume it with the same"):
            train_policy(other, resume_from=tmp_path)
    # a checkpoint written before ArmParams had a geometry was trained on the simplified hand
    state = next(tmp_path.glob("step-*/state.json"))
    record = json.loads(state.read_text())
    del record["config"]["params"]["arm"]["geometry"]
    state.write_text(json.dumps(record))
    with pytest.raises(ValueError, match="'geometry': 'simplified'"):
        train_policy(tiny(2), resume_from=tmp_path)
    assert train_policy(tiny(2, arm=ArmParams(geometry="simplified")), resume_from=tmp_path).steps == 2 * UPDATE


def test_paper_preset_trains_with_two_learning_rates_and_raw_observations():
    result = train_policy(TrainParams(preset="paper", n_envs=10, total_steps=1000, torch_threads=1))
    policy = model_of(result).policy
    scales = sorted(g["lr_scale"] for g in policy.optimizer.param_groups)
    assert scales == pytest.approx([1.0, 1e-3 / 3e-4])
    assert not isinstance(policy.features_extractor, ObsScaler)
    assert result.config["hyperparams"]["batch_size"] == 1000  # still one full batch
    assert result.config["obs_scaling"] is None
