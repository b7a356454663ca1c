"""The reaching task (paper §2.2): timing, observation and reward, and a gymnasium env.

Step k = 1..T is the state after applying action a(k-1). The reward of step k is
  k == t_target: -(|q_target - q_k|^2 + k1 |v_k|^2 + k2 |a(k-1)|^2 dt)
  k == t_finish: -(|q_initial - q_k|^2 + k1 |v_k|^2 + k2 |a(k-1)|^2 dt)
  otherwise:     -k2 |a(k-1)|^2 dt
with v the joint velocities (the code) or the hand velocity (the paper's text), and q the
hand read after the step (ours) or before it (the authors' mujoco-py reading).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import gymnasium as gym
import mujoco
import numpy as np

from . import constants
from .kinematics import HandKinematics
from .params import ArmParams, TaskParams
from .targets import target_positions

if TYPE_CHECKING:
    from .bodies import Body


@dataclass(frozen=True)
class ReachingTask:
    """Everything the reward needs: targets, home, constants and the chosen variants."""

    targets: np.ndarray  # (N, 3)
    home: np.ndarray  # (3,) q_initial
    velocity_term: str = constants.DEFAULT_VELOCITY_TERM
    hand_reading: str = constants.DEFAULT_HAND_READING
    k1: float = constants.K1_VELOCITY
    k2: float = constants.K2_EFFORT
    dt: float = constants.CONTROL_DT
    t_target: int = constants.TARGET_STEP
    t_finish: int = constants.EPISODE_STEPS

    @classmethod
    def from_params(cls, task: TaskParams, body: Body) -> "ReachingTask":
        """The task on ``body``: its targets around q_initial, the effector at the start pose."""
        home = body.home_point
        return cls(
            targets=target_positions(task, home),
            home=home,
            velocity_term=task.velocity_term,
            hand_reading=task.hand_reading,
        )


def observation(qpos: np.ndarray, qvel: np.ndarray, target: np.ndarray, step: int, t_finish: int) -> np.ndarray:
    """s = [theta, theta_dot, q_target, phi], phi = t / t_finish; batched over rows."""
    phi = np.full((qpos.shape[0], 1), step / t_finish)
    return np.concatenate([qpos, qvel, target, phi], axis=1).astype(np.float32)


def effort_cost(action: np.ndarray, task: ReachingTask) -> np.ndarray:
    """k2 |a|^2 dt per row, with a in control units."""
    return task.k2 * sum_last_axis(action**2) * task.dt


def sum_last_axis(x: np.ndarray) -> np.ndarray:
    """``np.sum(x, axis=-1)``, bit for bit, several times faster for a last axis under 8.

    There numpy adds a row's few numbers left to right, one row at a time; adding whole
    columns left to right gives the same numbers (tested) without the per-row loop, which
    dominated CMA-ES's scoring of 7-joint torques.
    """
    if x.shape[-1] >= 8 or x.shape[-1] == 0:
        out: np.ndarray = np.sum(x, axis=-1)
        return out
    total = x[..., 0].copy()
    for k in range(1, x.shape[-1]):
        total += x[..., k]
    return total


def reward(
    action: np.ndarray,
    task: ReachingTask,
    goal: np.ndarray | None = None,
    hand: np.ndarray | None = None,
    velocity: np.ndarray | None = None,
) -> np.ndarray:
    """Reward per row; ``goal`` is the target at t_target, home at t_finish, else None."""
    r = -effort_cost(action, task)
    if goal is not None:
        r = r - np.sum((goal - hand) ** 2, axis=-1) - task.k1 * np.sum(cast("np.ndarray", velocity) ** 2, axis=-1)  # given with goal
    return r


def step_goal(step: int, targets: np.ndarray, task: ReachingTask) -> np.ndarray | None:
    if step == task.t_target:
        return targets
    if step == task.t_finish:
        return np.broadcast_to(task.home, targets.shape)
    return None


def hand_and_velocity(kin: HandKinematics, qpos: np.ndarray, qvel: np.ndarray, task: ReachingTask, joints: slice | np.ndarray = slice(None)) -> tuple[np.ndarray, np.ndarray]:
    """The hand point and the k1 term's velocity (the body's ``joints``, or the hand's), batched
    over the model's positions and velocities."""
    hand = kin.hand_position(qpos)
    vel = qvel[:, joints] if task.velocity_term == "joint" else kin.hand_velocity(qpos, qvel)
    return hand, vel


class ReachEnv(gym.Env):
    """One body, one target per episode, plain ``mj_step``: the reference the fast paths match.

    ``reset(options={"target_index": i})`` picks target i; otherwise a target is drawn
    uniformly from the set with the env's RNG.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        targets: str | None = None,
        task: TaskParams | dict[str, Any] | None = None,
        arm: ArmParams | dict[str, Any] | None = None,
    ) -> None:
        task_params = TaskParams.model_validate(task or {})
        if targets is not None:
            task_params = task_params.model_copy(update={"target_set": targets})
        from .bodies import body_of

        self.body = body_of(ArmParams.model_validate(arm or {}))
        self.model = self.body.model
        self.data = mujoco.MjData(self.model)
        self.kin = self.body.kinematics
        self.task = ReachingTask.from_params(task_params, self.body)
        low, high = self.body.control_range
        self.action_space = gym.spaces.Box(low, high, (self.body.n_actions,), np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (self.body.obs_dim,), np.float32)
        self._target = self.task.targets[0]
        self._step = 0

    def _obs(self) -> np.ndarray:
        d, b = self.data, self.body
        out: np.ndarray = observation(d.qpos[None, b.qpos_index], d.qvel[None, b.qvel_index], self._target[None], self._step, self.task.t_finish)[0]
        return out

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        index = (options or {}).get("target_index")
        if index is None:
            index = int(self.np_random.integers(len(self.task.targets)))
        self._target = self.task.targets[index]
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = self.body.home_qpos
        self._step = 0
        return self._obs(), {"target_index": index}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = np.clip(np.asarray(action, dtype=float), *self.body.control_range)
        d = self.data
        before = (d.qpos.copy(), d.qvel.copy())
        d.ctrl[:] = self.body.controls(a)
        mujoco.mj_step(self.model, d)
        self._step += 1
        goal = step_goal(self._step, self._target[None], self.task)
        hand = vel = None
        if goal is not None:
            qpos, qvel = before if self.task.hand_reading == "authors" else (d.qpos, d.qvel)
            hand, vel = hand_and_velocity(self.kin, qpos[None], qvel[None], self.task, self.body.qvel_index)
        r = float(reward(a[None], self.task, goal, hand, vel)[0])
        done = self._step >= self.task.t_finish
        return self._obs(), r, done, False, {}


def register() -> None:
    if "synergy/Reach-v0" not in gym.registry:
        gym.register(id="synergy/Reach-v0", entry_point="synergy_core.task:ReachEnv")


# Importing this module registers the env: gymnasium.make("synergy/Reach-v0", targets=...)
# (or, with no prior import, gymnasium.make("synergy_core.task:synergy/Reach-v0")).
register()
