"""The PPO policy network, its fixed input scaling, and loading a trained policy.

Actor and critic are separate MLPs (paper: 2 x 256, tanh; the authors ran ReLU). Two
additions to SB3's ``ActorCriticPolicy``:
- ``ObsScaler``: a parameter-free features extractor mapping s = [theta, theta_dot,
  q_target, phi] to unit scale with constants fixed before training (q_target relative to
  q_initial in units of l). Being part of the network it travels inside the SB3 zip, so
  evaluation, resume and synergy extraction need no extra normalisation state, and unlike
  running statistics it stays finite for targets off the training plane.
- ``ScaledLRAdam``: Adam whose parameter groups carry an ``lr_scale``, so the critic can run
  at its own rate (table 2: actor 3e-4, critic 1e-3) although SB3 sets one rate for all.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from functools import cached_property
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

from .. import constants
from ..bodies import Body, body_of
from ..params import TrainParams, recorded_train_params
from ..ppo_presets import PPOHyperparams
from ..results import weights_of

if TYPE_CHECKING:
    from stable_baselines3.common.type_aliases import Schedule

# Ours: typical joint speed (rad/s) of reaching movements, the unit theta_dot is scaled to.
QVEL_SCALE = 2.0


def obs_scaling(body: Body) -> dict[str, list[float]]:
    """Offset and scale per observation entry: (s - offset) / scale is of order 1.

    theta in rad is already O(1); theta_dot / QVEL_SCALE; (q_target - q_initial) / l;
    phi in [0, 1] -> [-1, 1].
    """
    n = body.n_joints
    offset = [0.0] * (2 * n) + [float(x) for x in body.home_point] + [0.5]
    scale = [1.0] * n + [QVEL_SCALE] * n + [constants.TARGET_RADIUS] * 3 + [0.5]
    return {"offset": offset, "scale": scale}


class ObsScaler(BaseFeaturesExtractor):
    """(s - offset) / scale with constant buffers; no trainable parameters."""

    if TYPE_CHECKING:  # the buffers registered in __init__
        offset: th.Tensor
        scale: th.Tensor

    def __init__(self, observation_space: gym.spaces.Box, offset: list[float], scale: list[float]) -> None:
        super().__init__(observation_space, features_dim=int(np.prod(observation_space.shape)))
        self.register_buffer("offset", th.as_tensor(offset, dtype=th.float32))
        self.register_buffer("scale", th.as_tensor(scale, dtype=th.float32))

    def forward(self, observations: th.Tensor) -> th.Tensor:
        return (observations.flatten(1) - self.offset) / self.scale


class ScaledLRAdam(th.optim.Adam):
    """Adam that multiplies each group's lr by its ``lr_scale`` while stepping.

    SB3 overwrites every group's ``lr`` with its schedule before each update; the scale
    is kept in the group, survives ``state_dict`` and is applied only inside ``step``.
    """

    def step(self, closure: Callable[[], float] | None = None) -> float | None:  # type: ignore[override]
        saved = [g["lr"] for g in self.param_groups]
        for g in self.param_groups:
            g["lr"] = g["lr"] * g.get("lr_scale", 1.0)
        try:
            out: float | None = super().step(closure)
            return out
        finally:
            for g, lr in zip(self.param_groups, saved):
                g["lr"] = lr


class ReachPolicy(ActorCriticPolicy):
    """SB3's actor-critic with the critic's parameters in a group at ``vf_lr_scale`` x lr."""

    def __init__(self, *args: Any, vf_lr_scale: float = 1.0, **kwargs: Any) -> None:
        self.vf_lr_scale = vf_lr_scale
        kwargs.setdefault("optimizer_class", ScaledLRAdam)
        super().__init__(*args, **kwargs)

    def _build(self, lr_schedule: Schedule) -> None:
        super()._build(lr_schedule)
        critic = list(self.mlp_extractor.value_net.parameters()) + list(self.value_net.parameters())
        critic_ids = {id(p) for p in critic}
        actor = [p for p in self.parameters() if id(p) not in critic_ids]
        self.optimizer = self.optimizer_class(  # type: ignore[call-arg]  # SB3 types optimizer_class as type[Optimizer], whose __init__ has no lr
            [{"params": actor, "lr_scale": 1.0}, {"params": critic, "lr_scale": self.vf_lr_scale}],
            lr=lr_schedule(1),
            **self.optimizer_kwargs,
        )


class LinearSchedule:
    """lr(p) = lr0 (f + (1 - f) p), p = SB3's progress remaining (1 -> 0); f = final fraction.

    A class, not a closure, so the saved zip refers to it by name.
    """

    def __init__(self, start: float, final_fraction: float = 1.0):
        self.start, self.final_fraction = start, final_fraction

    def __call__(self, progress_remaining: float) -> float:
        f = self.final_fraction
        return self.start * (f + (1.0 - f) * progress_remaining)


def _policy_kwargs(hp: PPOHyperparams, scaling: dict[str, list[float]] | None, ortho_init: bool) -> dict[str, Any]:
    kwargs: dict[str, Any] = {
        "net_arch": hp.net_arch.model_dump(),
        "activation_fn": {"tanh": th.nn.Tanh, "relu": th.nn.ReLU}[hp.activation],
        "log_std_init": hp.log_std_init,
        "ortho_init": ortho_init,
        "vf_lr_scale": hp.vf_lr_scale,
    }
    if hp.normalize_obs:
        kwargs["features_extractor_class"] = ObsScaler
        kwargs["features_extractor_kwargs"] = scaling
    return kwargs


def policy_kwargs(hp: PPOHyperparams, body: Body) -> dict[str, Any]:
    """SB3 ``policy_kwargs`` for the resolved hyperparameters."""
    return _policy_kwargs(hp, obs_scaling(body), hp.ortho_init)


def sb3_custom_objects(hp: PPOHyperparams | None = None) -> dict[str, Any]:
    """Rebuild the schedules on load instead of unpickling them (version-proof)."""
    if hp is None:  # inference only: no learning
        return {"learning_rate": 0.0, "lr_schedule": LinearSchedule(0.0), "clip_range": LinearSchedule(0.0)}
    lr = LinearSchedule(hp.learning_rate, hp.lr_final_fraction)
    return {"learning_rate": lr, "lr_schedule": lr, "clip_range": LinearSchedule(hp.clip_range, hp.clip_final_fraction)}


@dataclass
class PolicyHandle:
    """A trained policy ready to act: ``predict`` gives the mean action a(s), clipped to its
    body's control range."""

    model: ActorCriticPolicy
    config: dict[str, Any]

    def predict(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        """Actions (B, M) in control units for observations (B, S); the mean by default."""
        actions, _ = self.model.predict(np.asarray(obs, dtype=np.float32), deterministic=deterministic)
        out: np.ndarray = np.clip(actions, *self.body.control_range)
        return out

    @cached_property
    def body(self) -> Body:
        """The body the policy was trained on (resolved once: ``predict`` runs every step)."""
        return body_of(self.train_params.arm)

    @property
    def train_params(self) -> TrainParams:
        """The parameters the policy was trained with (its arm and targets)."""
        return recorded_train_params(self.config["params"])


def load_weights(weights: bytes) -> dict[str, th.Tensor]:
    """A ``state_dict`` read with ``weights_only=True``: tensors and plain containers only,
    so a crafted file cannot run code. (``PPO.load`` would also unpickle the zip's ``data``
    entry: spaces, schedules, classes.)"""
    out: dict[str, th.Tensor] = th.load(io.BytesIO(weights), map_location="cpu", weights_only=True)
    return out


def _network(config: dict[str, Any]) -> tuple[gym.spaces.Box, gym.spaces.Box, dict[str, Any]]:
    """The observation and action spaces and the SB3 ``policy_kwargs`` a config describes."""
    hp, scaling = PPOHyperparams.from_record(config["hyperparams"]), config["obs_scaling"]
    body = body_of(recorded_train_params(config["params"]).arm)
    n_obs = len(scaling["offset"]) if scaling else body.obs_dim
    scaling = {"offset": scaling["offset"], "scale": scaling["scale"]} if scaling else None
    kwargs = _policy_kwargs(hp, scaling, ortho_init=False)  # no init: the weights are loaded next
    # Actions leave predict() clipped to the control range whatever the training space
    # was, so the space here only has to hold that range.
    obs_space = gym.spaces.Box(-np.inf, np.inf, (n_obs,), dtype=np.float32)
    act_space = gym.spaces.Box(*body.control_range, (body.n_actions,), dtype=np.float32)
    return obs_space, act_space, kwargs


def build_policy(config: dict[str, Any]) -> ReachPolicy:
    """The untrained network a config describes (its hyperparameters and observation
    scaling), on CPU, to load weights into."""
    obs_space, act_space, kwargs = _network(config)
    return ReachPolicy(obs_space, act_space, LinearSchedule(0.0), **kwargs)


def load_policy_weights(weights: bytes, config: dict[str, Any]) -> PolicyHandle:
    """A ``PolicyHandle`` from stored weights (``weights_of``) and ``TrainResult.config``,
    with no pickle: the network is rebuilt from the JSON config and given the weights."""
    policy = build_policy(config)
    policy.load_state_dict(load_weights(weights))
    policy.set_training_mode(False)
    return PolicyHandle(model=policy, config=config)


def load_policy(policy_zip: bytes, config: dict[str, Any]) -> PolicyHandle:
    """A ``PolicyHandle`` from an SB3 zip (``TrainResult.policy_zip``), with no pickle."""
    return load_policy_weights(weights_of(policy_zip), config)


class _Spaces(gym.Env):
    """An environment that only has spaces: what SB3 needs to build a model to save."""

    def __init__(self, observation_space: gym.spaces.Box, action_space: gym.spaces.Box):
        self.observation_space, self.action_space = observation_space, action_space


def sb3_zip(weights: bytes, config: dict[str, Any]) -> bytes:
    """An SB3 zip of stored weights, made on demand for users who want ``PPO.load``: the
    model is built from the JSON config (its pickled parts are made here, by us) and given
    the weights; Adam's state starts fresh."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    obs_space, act_space, kwargs = _network(config)
    hp = PPOHyperparams.from_record(config["hyperparams"])
    schedules = sb3_custom_objects(hp)
    env = DummyVecEnv([lambda: _Spaces(obs_space, act_space)])
    model = PPO(
        ReachPolicy,
        env,
        policy_kwargs=kwargs,
        n_steps=hp.n_steps,
        batch_size=min(hp.batch_size, hp.n_steps),
        learning_rate=schedules["learning_rate"],
        clip_range=schedules["clip_range"],
        device="cpu",
        verbose=0,
    )
    model.policy.load_state_dict(load_weights(weights))
    out = io.BytesIO()
    model.save(out)
    return out.getvalue()
