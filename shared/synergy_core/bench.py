"""Throughput of every hot path, measured in one run against its plain baseline.

The torques are what CMA-ES actually visits (decoded from synergies with small random
activations), because physics cost depends on them: an arm pinned at its joint limits
steps slower than one moving freely. ``raw_mj_step_per_s_per_core`` is C stepping with no
Python per step (a one-thread rollout of those torques), the reference for the others.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from . import constants
from .arm import build_model
from .params import CMAParams, ExtractParams, GeneralizeParams, RepertoryRef, TaskParams
from .simulate import BatchSimulator, default_threads
from .synergies import decode, extract_synergies

if TYPE_CHECKING:
    from stable_baselines3.common.vec_env import VecEnv

T = constants.EPISODE_STEPS


def _best_rate(fn: Callable[[], int], repeats: int) -> float:
    """Steps per second of the fastest of ``repeats`` runs (the least disturbed one)."""
    best = 0.0
    for _ in range(repeats):
        t0 = time.perf_counter()
        n = fn()
        best = max(best, n / (time.perf_counter() - t0))
    return best


def bench_synergies(seed: int = 0) -> list[np.ndarray]:
    """Two repertories (5 and 4 synergies) from smooth random torque profiles."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, T)[None, :, None]
    mats = []
    for n in (5, 4):
        freq = rng.uniform(0.5, 2.0, (8, 1, 7))
        phase = rng.uniform(0, 2 * np.pi, (8, 1, 7))
        actions = 0.3 * np.sin(2 * np.pi * freq * t + phase)
        mats.append(extract_synergies(actions, ExtractParams(policy="bench", max_synergies=n)).repertory(n))
    return mats


def visited_torques(mats: list[np.ndarray], n: int, seed: int = 1) -> np.ndarray:
    W = np.concatenate(mats, axis=1)
    h = np.abs(np.random.default_rng(seed).normal(0.0, 0.5, (n, W.shape[1])))
    out: np.ndarray = np.clip(decode(W, h), -1, 1)
    return out


def bench_physics(controls: np.ndarray, repeats: int) -> dict[str, float]:
    model = build_model()
    data = mujoco.MjData(model)
    b = controls.shape[0]

    def python_loop() -> int:
        for i in range(min(b, 40)):
            mujoco.mj_resetData(model, data)
            for k in range(T):
                data.ctrl[:] = controls[i, k]
                mujoco.mj_step(model, data)
        steps: int = min(b, 40) * T
        return steps

    out = {"python_loop_control_steps_per_s": _best_rate(python_loop, repeats)}
    with BatchSimulator(model, 1) as one:
        out["raw_mj_step_per_s_per_core"] = _best_rate(lambda: one.run(one.home_states(b), controls).shape[0] * T, repeats)
    with BatchSimulator(model) as every:
        out["open_loop_control_steps_per_s"] = _best_rate(lambda: every.run(every.home_states(b), controls).shape[0] * T, repeats)
        out["open_loop_threads"] = every.nthread

    def nstep() -> int:
        mujoco.mj_resetData(model, data)
        mujoco.mj_step(model, data, nstep=20_000)
        return 20_000

    out["mj_step_nstep_zero_control_per_s"] = _best_rate(nstep, repeats)
    return out


def bench_envs(n_steps: int, repeats: int) -> dict[str, float]:
    from stable_baselines3.common.vec_env import DummyVecEnv

    from .task import ReachEnv
    from .vecenv import ReachVecEnv

    rng = np.random.default_rng(0)

    def run(env: VecEnv, n: int) -> Callable[[], int]:
        actions = rng.uniform(-1, 1, (n_steps, n, 7)).astype(np.float32)

        def go() -> int:
            env.reset()
            for a in actions:
                env.step(a)
            return n_steps * n

        return go

    vec = ReachVecEnv(256)
    dummy = DummyVecEnv([ReachEnv for _ in range(16)])
    try:
        return {
            "closed_loop_env_steps_per_s": _best_rate(run(vec, 256), repeats),
            "closed_loop_n_envs": 256,
            "gym_dummyvecenv_steps_per_s": _best_rate(run(dummy, 16), repeats),
            "gym_dummyvecenv_n_envs": 16,
        }
    finally:
        vec.close()
        dummy.close()


def bench_generalize(mats: list[np.ndarray], generations: int, repeats: int = 1) -> dict[str, float]:
    """Seconds of one generalisation configuration, the best of ``repeats`` runs (as the
    rates are best-of: this VM's noise only ever slows a run down)."""
    from .generalize import generalize

    params = GeneralizeParams(
        repertories=[RepertoryRef(source="bench", n_synergies=m.shape[1]) for m in mats],
        task=TaskParams(target_set="frontal"),
        cma=CMAParams(generations=generations),
    )
    seconds = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = generalize(mats, params)
        seconds.append(time.perf_counter() - t0)
    popsize = constants.cma_population_size(sum(m.shape[1] for m in mats))
    steps = len(result.targets) * generations * popsize * T
    return {"generalize_seconds": min(seconds), "generalize_generations": generations, "generalize_control_steps": steps}


def run_benchmarks(quick: bool = False) -> dict[str, float]:
    """Every figure of ``docs/performance.md``, measured now on this machine."""
    repeats = 2 if quick else 5
    mats = bench_synergies()
    result: dict[str, float] = {"cpu_count": os.cpu_count() or 1, "threads_used": default_threads()}
    result |= bench_physics(visited_torques(mats, 400 if quick else 800), repeats)
    result |= bench_envs(50 if quick else 200, repeats)
    result |= bench_generalize(mats, 100 if quick else constants.CMA_GENERATIONS, 1 if quick else 3)
    cores = result["threads_used"]
    at_raw = result["generalize_control_steps"] / (result["raw_mj_step_per_s_per_core"] * cores)
    result["generalize_vs_raw_all_cores"] = result["generalize_seconds"] / at_raw
    result["open_loop_vs_raw_all_cores"] = result["open_loop_control_steps_per_s"] / (result["raw_mj_step_per_s_per_core"] * cores)
    result["closed_loop_vs_dummyvecenv"] = result["closed_loop_env_steps_per_s"] / result["gym_dummyvecenv_steps_per_s"]
    return result
