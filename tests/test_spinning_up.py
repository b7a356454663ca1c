"""The paper preset's PPO update, Spinning Up's: the actor stops at the KL limit, the critic
always takes its n_epochs steps, on the discounted reward-to-go."""

from __future__ import annotations

import io

import numpy as np
import pytest
from stable_baselines3 import PPO

from synergy_core.params import TrainParams
from synergy_core.training import PPO_PRESETS as PRESETS, load_checkpoint, resolve, train_policy
from synergy_core.training.spinning_up import SpinningUpPPO, reward_to_go
from synergy_core.training.train import algorithm, make_env
from synergy_core.training.train import build_ppo as build_model

N_ENVS, T = 10, 100  # one update = 10 episodes of the paper's 100 steps


def paper_params(updates: int = 1) -> TrainParams:
    return TrainParams(preset="paper", n_envs=N_ENVS, total_steps=updates * N_ENVS * T, torch_threads=1)


def adam_steps(result) -> tuple[set[int], set[int]]:
    """Adam's step count per parameter: (actor's, critic's)."""
    policy = PPO.load(io.BytesIO(result.policy_zip), device="cpu").policy
    actor, critic = policy.optimizer.param_groups  # ReachPolicy: actor first, critic second
    count = lambda group: {int(policy.optimizer.state[p]["step"]) for p in group["params"]}  # noqa: E731
    return count(actor), count(critic)


def test_reward_to_go_restarts_at_each_episode_start():
    rewards = np.array([[1.0, 2.0], [1.0, 0.0], [1.0, 4.0]])
    starts = np.array([[1.0, 1.0], [0.0, 1.0], [0.0, 0.0]])
    returns = reward_to_go(rewards, starts, gamma=0.5)
    np.testing.assert_allclose(returns[:, 0], [1 + 0.5 + 0.25, 1 + 0.5, 1])
    np.testing.assert_allclose(returns[:, 1], [2, 0 + 0.5 * 4, 4])  # env 1: a new episode at t = 1


def test_only_the_paper_preset_uses_it():
    assert resolve(paper_params())["update"] == "spinning_up"
    assert PRESETS["fast"]["update"] == PRESETS["smoke"]["update"] == "sb3"


def test_critic_takes_all_its_steps_when_the_kl_stops_the_actor():
    hp = resolve(paper_params(updates=2)) | {"n_epochs": 5, "target_kl": 1e-5}
    result = train_policy(paper_params(updates=2), hyperparams=hp)
    actor, critic = adam_steps(result)
    # Each update's first actor step is taken at KL ~0 (rounding); the next is over 1.5e-5.
    assert actor == {2} and critic == {10}
    assert [row["actor_steps"] for row in result.learning_curve[1:]] == [1.0]


def test_without_a_kl_limit_the_actor_takes_n_epochs_steps_too():
    hp = resolve(paper_params()) | {"n_epochs": 3, "target_kl": None}
    actor, critic = adam_steps(train_policy(paper_params(), hyperparams=hp))
    assert actor == critic == {3}


def test_a_spinning_up_run_resumes_with_its_update(tmp_path):
    hp = resolve(paper_params()) | {"n_epochs": 2, "target_kl": None}
    train_policy(paper_params(), checkpoint_dir=tmp_path, hyperparams=hp)
    resumed = train_policy(paper_params(updates=2), resume_from=tmp_path)
    assert load_checkpoint(tmp_path).state["config"]["hyperparams"]["update"] == "spinning_up"
    assert adam_steps(resumed) == ({4}, {4})


def test_the_critic_regresses_on_the_reward_to_go():
    params = paper_params()
    hp = resolve(params) | {"n_epochs": 1}
    _, env = make_env(params, hp)
    model = build_model(params, hp, env)
    model.learn(N_ENVS * T)
    env.close()
    buffer = model.rollout_buffer  # get() flattened the returns env-major, not the rewards
    expected = reward_to_go(buffer.rewards, buffer.episode_starts, model.gamma)  # (T, n_envs)
    np.testing.assert_allclose(buffer.returns.reshape(N_ENVS, T).T, expected, rtol=1e-6)
    assert not np.allclose(buffer.returns.ravel(), (buffer.advantages + buffer.values).ravel())  # not SB3's


def test_it_refuses_rollouts_that_cut_an_episode():
    hp = resolve(paper_params()) | {"n_steps": 50, "batch_size": N_ENVS * 50}
    with pytest.raises(ValueError, match="whole episodes"):
        train_policy(TrainParams(preset="paper", n_envs=N_ENVS, total_steps=2 * N_ENVS * 50, torch_threads=1), hyperparams=hp)


def test_model_class_is_chosen_by_the_recipe():
    assert algorithm({"update": "spinning_up"}) is SpinningUpPPO
    assert algorithm({}) is PPO  # a checkpoint from before the choice
