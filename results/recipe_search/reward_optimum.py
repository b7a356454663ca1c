"""The best any policy can do under the paper's reward: open-loop torques per target by L-BFGS-B.

The start state and the physics are deterministic, so every policy's movement to a
target is one torque sequence a(0..T-1); minimising -G (eq. 2.15) over those 700 numbers
directly gives the reward's own optimum (up to local optima): the errors a policy that
maximised G exactly would make (a policy may beat them at a target by paying more effort).
Gradients by forward differences in one batched rollout.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python results/recipe_search/reward_optimum.py > results/fast_preset/reward_optimum.json
    OPENBLAS_NUM_THREADS=1 .venv/bin/python results/recipe_search/reward_optimum.py frontal > results/paper/reward_optimum_frontal.json
    OPENBLAS_NUM_THREADS=1 .venv/bin/python results/recipe_search/reward_optimum.py sagittal [original|shorter|longer] > results/paper/reward_optimum_sagittal[_shorter|_longer].json
    OPENBLAS_NUM_THREADS=1 .venv/bin/python results/recipe_search/reward_optimum.py sagittal original authors > results/recipe_search/reward_optimum_sagittal.json
    OPENBLAS_NUM_THREADS=1 .venv/bin/python results/recipe_search/reward_optimum.py sagittal original authors 0.99 > results/recipe_search/reward_optimum_sagittal_gamma099.json

A fourth argument, a discount gamma < 1, maximises the discounted return sum_k gamma^(k-1) r_k
instead of G: the objective PPO with that discount pursues (its fixed point), in which the
effort before the target costs up to gamma^-49 = 1.6 times as much against the target's
term as in G, and the home term counts gamma^50 = 0.6 of the target's.
"""

from __future__ import annotations

import json

import numpy as np
from scipy.optimize import minimize

from synergy_core.arm import ArmSpec, build_model
from synergy_core.kinematics import HandKinematics
from synergy_core.params import ArmParams, TaskParams
from synergy_core.simulate import BatchSimulator, open_loop_returns
from synergy_core.task import ReachingTask

EPS = 1e-5  # forward-difference step in control units


def optimise(sim, kin, task, target: np.ndarray, steps: int = 100, joints: int = 7, gamma: float = 1.0) -> dict:
    n = steps * joints
    targets = np.repeat(target[None], n + 1, axis=0)

    def cost_and_grad(x: np.ndarray):
        batch = np.repeat(x[None], n + 1, axis=0)
        batch[1:] += EPS * np.eye(n)
        g, _, _ = open_loop_returns(sim, kin, batch.reshape(n + 1, steps, joints), targets, task, gamma)
        return -g[0], -(g[1:] - g[0]) / EPS

    res = minimize(cost_and_grad, np.zeros(n), jac=True, method="L-BFGS-B", bounds=[(-1, 1)] * n, options={"maxiter": 3000, "ftol": 1e-15, "gtol": 1e-12})
    g, te, he = open_loop_returns(sim, kin, res.x.reshape(1, steps, joints), target[None], task)
    return {"cost": float(-g[0]), "target_error_cm": float(te[0]), "home_error_cm": float(he[0]), "iterations": int(res.nit)}


def main() -> None:
    import sys

    target_set = sys.argv[1] if len(sys.argv) > 1 else "horizontal"
    arm = sys.argv[2] if len(sys.argv) > 2 else "original"
    geometry = sys.argv[3] if len(sys.argv) > 3 else ArmParams().geometry
    gamma = float(sys.argv[4]) if len(sys.argv) > 4 else 1.0
    spec = ArmSpec.from_params(ArmParams(name=arm, geometry=geometry))
    model = build_model(spec)
    kin = HandKinematics.from_model(model)
    task = ReachingTask.from_params(TaskParams(target_set=target_set), spec)
    with BatchSimulator(model, 2) as sim:
        rows = [optimise(sim, kin, task, t, gamma=gamma) for t in task.targets]
    te = np.array([r["target_error_cm"] for r in rows])
    he = np.array([r["home_error_cm"] for r in rows])
    print(
        json.dumps(
            {
                "target_set": target_set,
                "arm": arm,
                "geometry": geometry,
                **({"gamma": gamma} if gamma < 1.0 else {}),
                "per_target": rows,
                "target_error_cm_mean": te.mean(),
                "home_error_cm_mean": he.mean(),
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
