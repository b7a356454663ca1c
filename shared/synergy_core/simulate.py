"""Batched native simulation: many arms stepped in C threads by ``mujoco.rollout``.

One ``BatchSimulator`` keeps a persistent thread pool and one ``MjData`` per thread. Both
the open-loop evaluation (whole torque sequences, CMA-ES populations) and the closed-loop
vector environment (one control step at a time) go through it, so both equal a plain
``mj_step`` loop (tested).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np
from mujoco import rollout

from .kinematics import HandKinematics
from .task import ReachingTask, effort_cost, hand_and_velocity

if TYPE_CHECKING:
    from .bodies import Body

STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS.value


class PhysicsError(RuntimeError):
    """The simulation diverged: MuJoCo met NaN/Inf or huge values and reset the arm."""


def default_threads() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)


def _shifted(index: slice | np.ndarray, by: int) -> slice | np.ndarray:
    if isinstance(index, slice):
        return slice(index.start + by, index.stop + by)
    return index + by


class BatchSimulator:
    """Persistent ``mujoco.rollout`` pool over one model.

    The full-physics state is [time, qpos, qvel, act, ...]; ``qpos_slice``/``qvel_slice``
    cut the whole model's positions and velocities out of it, ``obs_qpos``/``obs_qvel`` the
    body's own joints'. Given a ``body``, the rollouts start at its start pose and take its
    actions (B, T, n_actions), scattered onto the model's actuators where it drives only some.
    """

    def __init__(self, model: mujoco.MjModel, nthread: int | None = None, body: Body | None = None):
        self.model = model
        self.body = body
        self.nthread = nthread or default_threads()
        self.datas = [mujoco.MjData(model) for _ in range(self.nthread)]
        self._pool = rollout.Rollout(nthread=self.nthread if self.nthread > 1 else 0)
        self.nstate = mujoco.mj_stateSize(model, STATE_SPEC)
        t = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_TIME.value)
        self.qpos_slice = slice(t, t + model.nq)
        self.qvel_slice = slice(t + model.nq, t + model.nq + model.nv)
        self.obs_qpos = _shifted(body.qpos_index, t) if body is not None else self.qpos_slice
        self.obs_qvel = _shifted(body.qvel_index, t + model.nq) if body is not None else self.qvel_slice
        self.body_qvel = body.qvel_index if body is not None else slice(None)  # within the model's qvel
        self._models: list[mujoco.MjModel] = []
        self._sensordata = np.empty((0, 0, model.nsensordata))
        self._scratch = np.empty((0, 0, self.nstate))
        home = mujoco.MjData(model)
        if body is not None:
            home.qpos[:] = body.home_qpos
        self._home_state = np.empty(self.nstate)
        mujoco.mj_getState(model, home, self._home_state, STATE_SPEC)

    @classmethod
    def of(cls, body: Body, nthread: int | None = None) -> "BatchSimulator":
        return cls(body.model, nthread, body)

    def home_states(self, n: int) -> np.ndarray:
        """The start pose (the body's; all joints 0 by default), at rest, for n arms: (n, nstate)."""
        return np.tile(self._home_state, (n, 1))

    def run(self, initial_state: np.ndarray, controls: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """States after each step, (B, T, nstate), for controls (B, T, nu) from initial_state."""
        b, t, _ = controls.shape
        if out is None:
            out = np.empty((b, t, self.nstate))
        self._run_into(initial_state, controls, out)
        return out

    def run_scratch(self, initial_state: np.ndarray, controls: np.ndarray) -> np.ndarray:
        """``run`` into a buffer this simulator keeps and overwrites on the next call: for
        callers that read a few steps and drop the rest (CMA-ES scoring)."""
        b, t, _ = controls.shape
        if self._scratch.shape[:2] != (b, t):
            self._scratch = np.empty((b, t, self.nstate))
        self._run_into(initial_state, controls, self._scratch)
        return self._scratch

    def _run_into(self, initial_state: np.ndarray, controls: np.ndarray, out: np.ndarray) -> None:
        b, t, _ = controls.shape
        if len(self._models) != b:
            self._models = [self.model] * b
        if self.body is not None and not self.body.drives_all_actuators:
            controls = self.body.controls(controls)
        # Shapes are ours to guarantee, so skip the wrapper's per-call checks: at one step
        # a call they cost more than the physics of a small batch.
        self._pool.rollout(
            self._models,
            self.datas,
            np.ascontiguousarray(initial_state, dtype=np.float64),
            np.ascontiguousarray(controls, dtype=np.float64),
            nstep=t,
            state=out,
            sensordata=self._no_sensors(b, t),
            chunk_size=max(1, b // (4 * self.nthread)),
            skip_checks=True,
        )
        self._check_no_reset(initial_state, out)

    def _check_no_reset(self, initial_state: np.ndarray, out: np.ndarray) -> None:
        """MuJoCo answers a blow-up by resetting the data (time back to 0) with a warning on
        stderr, which a rollout would silently return as a trajectory. Time must advance by
        one timestep a step; anything else, or a non-finite state, fails loudly."""
        t = out.shape[1]
        expected = initial_state[:, :1] + self.model.opt.timestep * np.arange(1, t + 1)
        # A reset sets time back, so the time column finds every reset; the last step's
        # state being finite then covers the rest at a fraction of a full isfinite scan.
        bad = (np.abs(out[..., 0] - expected) > 1e-9).any(axis=1) | ~np.isfinite(out[:, -1]).all(axis=1)
        if bad.any():
            raise PhysicsError(
                f"the simulation diverged in {int(bad.sum())} of {len(bad)} rollouts (first: #{int(np.argmax(bad))}): "
                "MuJoCo met NaN, Inf or huge velocities/accelerations and reset the arm; "
                "check the torques or activations for extreme or non-finite values"
            )

    def _no_sensors(self, b: int, t: int) -> np.ndarray:
        if self._sensordata.shape[:2] != (b, t):
            self._sensordata = np.empty((b, t, self.model.nsensordata))
        return self._sensordata

    def close(self) -> None:
        self._pool.close()

    def __enter__(self) -> "BatchSimulator":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def clip_controls(sim: BatchSimulator, controls: np.ndarray) -> np.ndarray:
    """Controls clamped to the body's range: [-1, 1] for torques, [0, 1] for excitations."""
    low, high = sim.body.control_range if sim.body is not None else (-1.0, 1.0)
    out: np.ndarray = np.clip(controls, low, high)
    return out


@dataclass(frozen=True)
class Trajectories:
    """Open-loop results: controls (B,T,M), hand (B,T+1,3), the model's positions and
    velocities (B,T+1,nq), (B,T+1,nv)."""

    controls: np.ndarray
    hand: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray


def simulate_controls(sim: BatchSimulator, kin: HandKinematics, controls: np.ndarray) -> Trajectories:
    """Apply torque sequences open loop from the start pose; the hand from step 0 to T."""
    controls = clip_controls(sim, controls)
    b, t, _ = controls.shape
    states = sim.run(sim.home_states(b), controls)
    start = sim.home_states(1)[0]
    qpos = np.concatenate([np.broadcast_to(start[sim.qpos_slice], (b, 1, sim.model.nq)), states[..., sim.qpos_slice]], 1)
    qvel = np.concatenate([np.broadcast_to(start[sim.qvel_slice], (b, 1, sim.model.nv)), states[..., sim.qvel_slice]], 1)
    hand = kin.hand_position(qpos.reshape(-1, sim.model.nq)).reshape(b, t + 1, 3)
    return Trajectories(controls=controls, hand=hand, qpos=qpos, qvel=qvel)


def reading_index(step: int, task: ReachingTask) -> int:
    """Index into a (T+1)-long trajectory at which step ``step`` is read."""
    return step - 1 if task.hand_reading == "authors" else step


def reach_errors_cm(hand: np.ndarray, targets: np.ndarray, task: ReachingTask) -> tuple[np.ndarray, np.ndarray]:
    """Distance (cm) to the target after t_target and to q_initial after t_finish, per row."""
    at_target = hand[:, reading_index(task.t_target, task)]
    at_finish = hand[:, reading_index(task.t_finish, task)]
    return (
        100 * np.linalg.norm(targets - at_target, axis=-1),
        100 * np.linalg.norm(task.home - at_finish, axis=-1),
    )


def open_loop_returns(sim: BatchSimulator, kin: HandKinematics, controls: np.ndarray, targets: np.ndarray, task: ReachingTask, gamma: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return G (eq. 2.15) of each torque sequence for its target, and both errors (cm);
    with ``gamma`` < 1 the discounted return instead (``score_open_loop``)."""
    controls = clip_controls(sim, controls)
    states = sim.run_scratch(sim.home_states(controls.shape[0]), controls)
    return score_open_loop(sim, kin, controls, states, targets, task, gamma)


def score_open_loop(
    sim: BatchSimulator, kin: HandKinematics, controls: np.ndarray, states: np.ndarray, targets: np.ndarray, task: ReachingTask, gamma: float = 1.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """G and both errors (cm) of clipped controls (B,T,7) whose rollout gave states (B,T,nstate).

    Only the two scored steps need the hand, so the kinematics run on 2B rows, not B(T+1).
    With ``gamma`` < 1 the first value is instead sum_k gamma^(k-1) r_k, the return PPO with
    that discount pursues (results/recipe_search/reward_optimum.py); reward k charges a(k-1)'s
    effort and scores the hand read at step k.
    """
    b = controls.shape[0]
    start = sim.home_states(1)[0]
    effort = effort_cost(controls, task)
    g = -(effort.sum(axis=1) if gamma == 1.0 else (effort * gamma ** np.arange(controls.shape[1])).sum(axis=1))
    # Both scored steps through the kinematics in one call (row-wise, so the same numbers).
    steps = (task.t_target, task.t_finish)
    scored = [states[:, i - 1] if i > 0 else np.broadcast_to(start, (b, sim.nstate)) for i in (reading_index(step, task) for step in steps)]
    s = np.concatenate(scored)
    hand, vel = hand_and_velocity(kin, s[:, sim.qpos_slice], s[:, sim.qvel_slice], task, sim.body_qvel)
    hands = (hand[:b], hand[b:])
    for k, (step, goal) in enumerate(zip(steps, (targets, task.home), strict=True)):
        term = np.sum((goal - hands[k]) ** 2, axis=-1) + task.k1 * np.sum(vel[k * b : (k + 1) * b] ** 2, axis=-1)
        g -= term if gamma == 1.0 else gamma ** (step - 1) * term
    return g, 100 * np.linalg.norm(targets - hands[0], axis=-1), 100 * np.linalg.norm(task.home - hands[1], axis=-1)
