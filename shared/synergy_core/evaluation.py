"""Run a policy deterministically on a target set (paper table 3, policy rows; the authors' published code).

The policy acts closed loop in ``ReachVecEnv(N, fixed_targets=True)`` (env i reaches target
i), with its mean action a(s). The applied actions (clipped to the body's control range) are kept and
replayed open loop with ``simulate_controls``: the physics is deterministic, so the replay
is the same movement, and it yields the hand trajectory q(t), t = 0..T, from which the
errors |q_target - q(t_target)| and |q_initial - q(t_finish)| are read (in cm).
"""

from __future__ import annotations

from typing import Any, Protocol, cast

import numpy as np

from .params import ArmParams, TaskParams
from .results import EvaluationResult
from .simulate import reach_errors_cm, simulate_controls
from .targets import target_positions
from .vecenv import ReachVecEnv


class Actor(Protocol):
    """Anything that maps observations (B, S) to actions (B, M), e.g. ``PolicyHandle``."""

    def predict(self, obs: np.ndarray) -> np.ndarray: ...


def _actions(policy: Actor, obs: np.ndarray, n_actions: int) -> np.ndarray:
    out = policy.predict(obs)
    if isinstance(out, tuple):  # an SB3 model or policy: (actions, state)
        raise TypeError("pass a PolicyHandle (training.load_policy) or an object whose predict returns actions")
    return np.asarray(out, dtype=np.float64).reshape(obs.shape[0], n_actions)


def rollout_actions(policy: Actor, env: ReachVecEnv) -> np.ndarray:
    """One closed-loop episode of every env: the applied actions (N, T, M), clipped to the
    body's control range."""
    obs = env.reset()
    steps, body = env.task.t_finish, env.body
    actions = np.empty((env.num_envs, steps, body.n_actions))
    for t in range(steps):
        a = np.clip(_actions(policy, obs, body.n_actions), *body.control_range)
        actions[:, t] = a
        obs, _, _, _ = cast("tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]", env.step(a))  # ReachVecEnv's obs: an array
    return actions


def evaluate_policy(
    policy: Actor,
    task: TaskParams | None = None,
    arm: ArmParams | None = None,
) -> EvaluationResult:
    """The policy's movements to every target of ``task`` on ``arm`` and their errors.

    Defaults: the policy's own arm and targets when it is a ``PolicyHandle`` that knows
    them, else the horizontal targets on the original arm.
    """
    own = getattr(policy, "train_params", None)
    task = task or (own.task if own is not None else TaskParams())
    arm = arm or (own.arm if own is not None else ArmParams())
    n = len(target_positions(task, np.zeros(3)))
    env = ReachVecEnv(n, task=task, arm=arm, fixed_targets=True)
    try:
        actions = rollout_actions(policy, env)
        traj = simulate_controls(env.sim, env.kin, actions)
        target_err, home_err = reach_errors_cm(traj.hand, env.task.targets, env.task)
        return EvaluationResult(
            targets=env.task.targets.copy(),
            actions=traj.controls,
            hand=traj.hand,
            target_error_cm=target_err,
            home_error_cm=home_err,
        )
    finally:
        env.close()
