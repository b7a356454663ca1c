"""``train_policy``: SB3 PPO on the lock-step ``ReachVecEnv`` (paper §2.3).

One run = one policy for one target set. Seeded end to end (torch, numpy, the env's
target draws), so the same parameters give the same numbers, and a run resumed from a
checkpoint continues exactly as the uninterrupted run would have (RNG states and the
env's pending episode are part of the checkpoint).
"""

from __future__ import annotations

import base64
import io
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np
import stable_baselines3
import torch as th
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.vec_env import VecEnvWrapper

from ..bodies import body_of
from ..evaluation import evaluate_policy
from ..params import TrainParams, recorded_train_params
from ..ppo_presets import PPOHyperparams, resolve
from ..progress import Reporter
from ..results import TrainResult
from ..vecenv import ReachVecEnv
from .callbacks import LogStdSchedule, PolicySnapshots, TailAverage, TrainingCallback
from .checkpoint import Checkpoint, load_checkpoint, restore_model
from .policy import ReachPolicy, policy_kwargs, sb3_custom_objects
from .spinning_up import SpinningUpPPO

if TYPE_CHECKING:
    from stable_baselines3.common.vec_env import VecEnv
    from stable_baselines3.common.vec_env.base_vec_env import VecEnvObs, VecEnvStepReturn


class ScaleReward(VecEnvWrapper):
    """r -> c r before PPO sees it; the infos' returns and errors stay raw."""

    def __init__(self, venv: VecEnv, scale: float) -> None:
        super().__init__(venv)
        self.scale = scale

    def reset(self) -> VecEnvObs:
        return self.venv.reset()

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, dones, infos = self.venv.step_wait()
        return obs, rewards * self.scale, dones, infos


def make_env(params: TrainParams, hp: PPOHyperparams) -> tuple[ReachVecEnv, Any]:
    """The vector env (targets drawn uniformly per episode) and what PPO steps."""
    base = ReachVecEnv(hp.n_envs, task=params.task, arm=params.arm, seed=params.seed, effort_on=hp.effort_on)
    env = ScaleReward(base, hp.reward_scale) if hp.reward_scale != 1.0 else base
    return base, env


def _ppo_kwargs(hp: PPOHyperparams) -> dict[str, Any]:
    keys = ("n_steps", "batch_size", "n_epochs", "target_kl", "gamma", "gae_lambda", "vf_coef", "ent_coef")
    return {k: hp[k] for k in keys} | {"max_grad_norm": hp.max_grad_norm, "normalize_advantage": hp.normalize_advantage}


def algorithm(hp: PPOHyperparams | Mapping[str, Any]) -> type[PPO]:
    """Whose PPO update the recipe, or a recorded one, asks for; a record from before the
    choice is SB3's."""
    return {"sb3": PPO, "spinning_up": SpinningUpPPO}[hp.get("update", "sb3")]


def build_ppo(params: TrainParams, hp: PPOHyperparams, env: VecEnv) -> PPO:
    schedules = sb3_custom_objects(hp)
    return algorithm(hp)(
        ReachPolicy,
        env,
        learning_rate=schedules["learning_rate"],
        clip_range=schedules["clip_range"],
        policy_kwargs=policy_kwargs(hp, body_of(params.arm)),
        seed=params.seed,
        device="cpu",
        verbose=0,
        **_ppo_kwargs(hp),
    )


# --- exact resume: RNG and pending-episode state --------------------------------------


def _rng_state(base: ReachVecEnv) -> dict[str, Any]:
    """torch + numpy global RNG (sampling, minibatch shuffles) and the env's target draws.

    The env state reaches into ReachVecEnv's episode fields: at a checkpoint (between
    updates) every arm is at the start pose, so the targets are all the state there is.
    """
    kind, keys, pos, has_gauss, cached = cast("tuple[str, np.ndarray, int, int, float]", np.random.get_state())  # legacy=True: the tuple
    return {
        "torch": base64.b64encode(th.get_rng_state().numpy().tobytes()).decode(),
        "numpy": [kind, keys.tolist(), int(pos), int(has_gauss), float(cached)],
        "env_rng": base._rng.bit_generator.state,
        "env_target_index": base._target_index.tolist(),
        "env_step": int(base._step),
    }


def _restore_rng(base: ReachVecEnv, model: PPO, state: dict[str, Any]) -> None:
    th.set_rng_state(th.from_numpy(np.frombuffer(base64.b64decode(state["torch"]), dtype=np.uint8).copy()))
    kind, keys, pos, has_gauss, cached = state["numpy"]
    np.random.set_state((kind, np.array(keys, dtype=np.uint32), pos, has_gauss, cached))
    if state["env_step"] != 0 or len(state["env_target_index"]) != base.num_envs:
        return  # a different env layout: let SB3 reset it (inexact but valid resume)
    base._rng.bit_generator.state = state["env_rng"]
    base._target_index = np.asarray(state["env_target_index"])
    base._targets = base.task.targets[base._target_index]
    model._last_obs = base._obs()  # SB3 then skips its env.reset()
    model._last_episode_starts = np.ones(base.num_envs, dtype=bool)


class _MeanActor:
    """The policy being trained, acting with its mean (for evaluation during training)."""

    def __init__(self, model: PPO) -> None:
        self.model = model

    def predict(self, obs: np.ndarray) -> np.ndarray:
        return self.model.predict(obs, deterministic=True)[0]


def _eval_fn(model: PPO, params: TrainParams) -> Callable[[], dict[str, float]]:
    def run() -> dict[str, float]:
        result = evaluate_policy(_MeanActor(model), params.task, params.arm)
        return {
            "eval_target_error_cm": float(result.target_error_cm.mean()),
            "eval_home_error_cm": float(result.home_error_cm.mean()),
        }

    return run


def train_config(params: TrainParams, hp: PPOHyperparams) -> dict[str, Any]:
    """What TrainResult.config records: the parameters, the hyperparameters, versions."""
    return {
        "params": params.model_dump(mode="json"),
        "hyperparams": hp.record(),
        "obs_scaling": policy_kwargs(hp, body_of(params.arm)).get("features_extractor_kwargs"),
        "versions": {"stable_baselines3": stable_baselines3.__version__, "torch": th.__version__},
    }


def _refuse_another_problem(params: TrainParams, ckpt: Checkpoint) -> None:
    """A checkpoint goes on only on the arm and targets it was trained on: resuming it
    elsewhere would train one policy on two problems and record it as one."""
    recorded = recorded_train_params(ckpt.state["config"]["params"])
    for field in ("arm", "task"):
        was, now = getattr(recorded, field), getattr(params, field)
        if was != now:
            raise ValueError(f"the checkpoint was trained with {field} {was.model_dump(mode='json')}, not {now.model_dump(mode='json')}: resume it with the same {field} (e.g. --params)")


def _hyperparams(params: TrainParams, given: PPOHyperparams | None, ckpt: Checkpoint | None) -> PPOHyperparams:
    """Explicit ``given`` > the checkpoint's own (so a resumed job keeps its recipe even if
    the presets changed since) > the preset. ``params.total_steps`` may extend a resume."""
    if given is not None:
        return given
    if ckpt is None:
        return resolve(params)
    return PPOHyperparams.from_record(ckpt.state["config"]["hyperparams"]) | {"total_steps": resolve(params).total_steps}


def train_policy(
    params: TrainParams,
    reporter: Reporter | None = None,
    checkpoint_dir: Path | None = None,
    resume_from: Path | None = None,
    hyperparams: PPOHyperparams | None = None,
    snapshot_dir: Path | None = None,
    snapshot_every: int | None = None,
) -> TrainResult:
    """Train one PPO policy on ``params.task``'s targets and return it with its curve.

    ``checkpoint_dir``: save every ``params.checkpoint_every`` updates and at the end.
    ``resume_from``: a checkpoint folder or a directory of them (the latest is taken);
    weights, Adam state, step count, curve, wall time and RNG states are restored and
    training goes on to ``total_steps``. ``hyperparams`` replaces the resolved preset
    (for tuning). ``snapshot_dir`` with ``snapshot_every`` (default
    ``params.snapshot_every``): keep the policy's weights every that many steps there
    (``PolicySnapshots``), the candidates along the run. Raises ``progress.Cancelled`` when the reporter's cancel check fires.
    """
    reporter = reporter or Reporter()
    ckpt = load_checkpoint(resume_from) if resume_from is not None else None
    if ckpt is not None:
        _refuse_another_problem(params, ckpt)
    hp = _hyperparams(params, hyperparams, ckpt)
    th.set_num_threads(params.torch_threads)
    config = train_config(params, hp)
    base, env = make_env(params, hp)
    curve: list[dict[str, float]] = []
    wall_offset = 0.0
    try:
        model = build_ppo(params, hp, env)
        average = TailAverage(int(hp.total_steps * (1.0 - hp.average_tail))) if hp.average_tail > 0 else None
        if ckpt is not None:
            restore_model(model, ckpt)
            curve = list(ckpt.state["learning_curve"])
            wall_offset = float(ckpt.state["wall_s"])
            _restore_rng(base, model, ckpt.state["rng"])
            if average is not None:
                average.restore(ckpt.state.get("tail_average"), model.policy.state_dict())
        callback = TrainingCallback(
            hp.total_steps,
            reporter,
            curve,
            wall_offset_s=wall_offset,
            checkpoint_dir=Path(checkpoint_dir) if checkpoint_dir is not None else None,
            checkpoint_every=params.checkpoint_every,
            state_fn=lambda: {"config": config, "rng": _rng_state(base)} | ({"tail_average": average.state()} if average is not None else {}),
            eval_fn=_eval_fn(model, params) if hp.eval_every else None,
            eval_every=hp.eval_every or 1,
        )
        # The TrainingCallback first: it checkpoints at a rollout's start, before the others act.
        extra: list[BaseCallback] = [] if hp.log_std_final is None else [LogStdSchedule(hp.log_std_init, hp.log_std_final, hp.total_steps)]
        extra += [] if average is None else [average]
        every = snapshot_every or params.snapshot_every
        if snapshot_dir is not None and every:
            extra.append(PolicySnapshots(Path(snapshot_dir), every, config))
        callbacks = CallbackList([callback, *extra]) if extra else callback
        t0 = time.monotonic()
        remaining = max(0, hp.total_steps - model.num_timesteps)
        if remaining > 0:
            model.learn(remaining, callback=callbacks, reset_num_timesteps=False)
            if checkpoint_dir is not None:
                callback.save()
        # else: resumed from a finished run's checkpoint; it is the result as it stands.
        buffer = io.BytesIO()
        model.save(buffer)
        return TrainResult(
            policy_zip=buffer.getvalue(),
            config=config,
            learning_curve=curve,
            steps=int(model.num_timesteps),
            wall_time_s=wall_offset + time.monotonic() - t0,
        )
    finally:
        env.close()
