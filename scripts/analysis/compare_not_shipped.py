"""PPO runs that were trained and not shipped, against the shipped policy of the same arm
and plane, on its own 8 targets: deterministic error at the target and back home, the
return G (eq. 2.15) and its effort part, per target. Each longer run earned a
higher G and missed by more, so the shipped (shorter) run stays; the original arm's
sagittal policy from another seed (11 instead of 1) missed by as much, and with ReLU in
place of tanh (the authors' command's activation) by more.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python scripts/analysis/compare_not_shipped.py > results/not_shipped/compare.json
"""

from __future__ import annotations

import json
from pathlib import Path

from synergy_core.arm import ArmSpec
from synergy_core.evaluation import evaluate_policy
from synergy_core.experiment.files import load_policy_file
from synergy_core.generalize import Simulators
from synergy_core.params import ArmParams, TaskParams
from synergy_core.simulate import open_loop_returns
from synergy_core.task import ReachingTask, effort_cost
from synergy_core.training.policy import load_policy_weights

HERE = Path(__file__).resolve().parents[2] / "results" / "not_shipped"
SHIPPED = HERE.parents[1] / "assets" / "policies"
# compare.json's key: (arm, target set, the not-shipped run's file name under policies/)
RUNS = {
    "original_sagittal": ("original", "sagittal", "original_sagittal_16m"),
    "shorter_horizontal": ("shorter", "horizontal", "shorter_horizontal_8m"),
    "original_sagittal_seed11": ("original", "sagittal", "original_sagittal_seed11"),
    "original_sagittal_relu": ("original", "sagittal", "original_sagittal_relu"),
}


def scores(path: Path, task: TaskParams, arm: ArmParams) -> dict[str, float | int | list[float]]:
    weights, config, sidecar = load_policy_file(path)
    actions = evaluate_policy(load_policy_weights(weights, config), task, arm).actions
    spec = ArmSpec.from_params(arm)
    sims = Simulators.build(spec, ReachingTask.from_params(task, spec), nthread=1)
    g, target_cm, home_cm = open_loop_returns(sims.sim, sims.kin, actions, sims.task.targets, sims.task)
    sims.close()
    effort = effort_cost(actions, sims.task).sum(axis=1)
    rows = {"G": g, "effort": effort, "target_error_cm": target_cm, "home_error_cm": home_cm}
    out: dict[str, float | int | list[float]] = {"steps": sidecar["steps"]}
    out |= {k: [round(float(x), 6) for x in v] for k, v in rows.items()}
    return out | {f"mean_{k}": round(float(v.mean()), 6) for k, v in rows.items()}


def compare(arm: str, target_set: str, longer_run: str) -> dict[str, dict]:
    task, arm_p = TaskParams(target_set=target_set), ArmParams(name=arm)
    return {"shipped": scores(SHIPPED / f"{arm}_{target_set}.pt", task, arm_p), "not_shipped": scores(HERE / "policies" / f"{longer_run}.pt", task, arm_p)}


if __name__ == "__main__":
    print(json.dumps({key: compare(*run) for key, run in RUNS.items()}, indent=1))
