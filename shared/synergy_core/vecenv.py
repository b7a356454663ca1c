"""Closed-loop batched environment for PPO: an SB3 ``VecEnv`` stepping all arms natively.

All episodes have the same fixed length T and start together, so the envs stay in lock
step: one ``mujoco.rollout`` call of one step advances every arm, observations and rewards
are numpy over the batch, and the hand kinematics run only at the two scored steps.
"""

from __future__ import annotations

from collections.abc import Sized
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from . import constants
from .bodies import body_of
from .params import ArmParams, TaskParams

if TYPE_CHECKING:
    import gymnasium as gym
    from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvStepReturn
from .simulate import BatchSimulator
from .task import ReachingTask, hand_and_velocity, observation, reward, step_goal


class ReachVecEnv(VecEnv):
    """``n_envs`` bodies (``arm.body``; the authors' arm by default); each episode draws its
    target uniformly from the task's set.

    With ``fixed_targets`` env i always reaches target i (n_envs == number of targets),
    as evaluation does. ``effort_on="raw"`` charges the effort term on the action as
    sampled, before clamping, as the authors' PPO did (their Spinning Up PPO passes the raw Gaussian sample on); "clipped" on the control.
    ``info`` at the end of an episode carries SB3's ``terminal_observation`` and
    ``episode`` ({r, l}) plus ``target_error_cm`` and ``home_error_cm``.
    """

    def __init__(
        self,
        n_envs: int,
        task: TaskParams | None = None,
        arm: ArmParams | None = None,
        seed: int = 0,
        nthread: int | None = None,
        fixed_targets: bool = False,
        effort_on: str = "clipped",
    ):
        self.body = body_of(arm)
        self.model = self.body.model
        self.kin = self.body.kinematics
        self.task = ReachingTask.from_params(task or TaskParams(), self.body)
        self.sim = BatchSimulator.of(self.body, nthread)
        self.render_mode = None
        if fixed_targets and n_envs != len(self.task.targets):
            raise ValueError(f"fixed_targets needs n_envs == {len(self.task.targets)} targets, got {n_envs}")
        self._fixed = fixed_targets
        if effort_on not in ("clipped", "raw"):
            raise ValueError(f"effort_on must be 'clipped' or 'raw', got {effort_on!r}")
        self._raw_effort = effort_on == "raw"
        # "raw": SB3 clips to the action space, so a wide one lets the sampled action
        # through to the reward; the physics still clamps the control to its range.
        self._range = self.body.control_range
        low, high = (-constants.RAW_ACTION_BOUND, constants.RAW_ACTION_BOUND) if self._raw_effort else self._range
        super().__init__(
            n_envs,
            spaces.Box(-np.inf, np.inf, (self.body.obs_dim,), np.float32),
            spaces.Box(low, high, (self.body.n_actions,), np.float32),
        )
        self._rng = np.random.default_rng(seed)
        self._actions = np.zeros((n_envs, self.body.n_actions))
        self._sampled = self._actions
        self._state_out = np.empty((n_envs, 1, self.sim.nstate))
        self._start_episodes()

    def _start_episodes(self) -> None:
        self._state = self.sim.home_states(self.num_envs)
        n = len(self.task.targets)
        self._target_index = np.arange(n) if self._fixed else self._rng.integers(n, size=self.num_envs)
        self._targets = self.task.targets[self._target_index]
        self._step = 0
        self._returns = np.zeros(self.num_envs)
        self._target_error = np.full(self.num_envs, np.nan)

    def _obs(self) -> np.ndarray:
        s = self._state
        return observation(s[:, self.sim.obs_qpos], s[:, self.sim.obs_qvel], self._targets, self._step, self.task.t_finish)

    def seed(self, seed: int | None = None) -> list[int | None]:
        self._rng = np.random.default_rng(seed)
        return [seed] * self.num_envs

    def reset(self) -> np.ndarray:
        if self._seeds[0] is not None:
            self.seed(self._seeds[0])
        self._reset_seeds()
        self._start_episodes()
        return self._obs()

    def step_async(self, actions: np.ndarray) -> None:
        sampled = np.asarray(actions, dtype=np.float64).reshape(self.num_envs, -1)
        self._actions = np.clip(sampled, *self._range)
        self._sampled = sampled if self._raw_effort else self._actions

    def step_wait(self) -> VecEnvStepReturn:
        before = self._state
        after = self.sim.run(before, self._actions[:, None, :], out=self._state_out)[:, 0].copy()
        self._state = after
        self._step += 1
        goal = step_goal(self._step, self._targets, self.task)
        hand = vel = None
        if goal is not None:
            read = before if self.task.hand_reading == "authors" else after
            hand, vel = hand_and_velocity(self.kin, read[:, self.sim.qpos_slice], read[:, self.sim.qvel_slice], self.task, self.sim.body_qvel)
            if self._step == self.task.t_target:
                self._target_error = 100 * np.linalg.norm(goal - hand, axis=-1)
        rewards = reward(self._sampled, self.task, goal, hand, vel)
        self._returns += rewards
        obs = self._obs()
        if self._step < self.task.t_finish:
            return obs, rewards.astype(np.float32), np.zeros(self.num_envs, bool), [{} for _ in range(self.num_envs)]
        home_error = 100 * np.linalg.norm(self.task.home - hand, axis=-1)
        infos = [
            {
                "terminal_observation": obs[i],
                "episode": {"r": float(self._returns[i]), "l": self.task.t_finish},
                "target_error_cm": float(self._target_error[i]),
                "home_error_cm": float(home_error[i]),
                "target_index": int(self._target_index[i]),
            }
            for i in range(self.num_envs)
        ]
        self._start_episodes()
        return self._obs(), rewards.astype(np.float32), np.ones(self.num_envs, bool), infos

    def close(self) -> None:
        self.sim.close()

    # SB3 types _get_indices as Iterable[int]; it returns a list or a range
    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self, attr_name)] * len(cast(Sized, self._get_indices(indices)))

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any) -> list[Any]:
        return [getattr(self, method_name)(*method_args, **method_kwargs)] * len(cast(Sized, self._get_indices(indices)))

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper[Any, Any, Any, Any]], indices: VecEnvIndices = None) -> list[bool]:
        return [False] * len(cast(Sized, self._get_indices(indices)))
