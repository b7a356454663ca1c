"""Is it the raw inputs and rewards? The paper preset (Spinning Up update, seed 1, original
arm, sagittal) for 2 M steps with the fast preset's fixed observation scaling and rewards
x 20, everything else the paper's; its deterministic error at 2 M steps against the
faithful run's 9.9 cm (learning curve in probe_scaling.json):

    OPENBLAS_NUM_THREADS=1 .venv/bin/python results/paper_preset/probe_scaling.py
"""

from __future__ import annotations

import json
from pathlib import Path

from synergy_core.params import ArmParams, TaskParams, TrainParams
from synergy_core.training import PPO_PRESETS, resolve, train_policy

STEPS = 2_000_000


def main() -> None:
    params = TrainParams(preset="paper", arm=ArmParams(name="original"), task=TaskParams(target_set="sagittal"), seed=1, total_steps=STEPS)
    scaling = {k: PPO_PRESETS["fast"][k] for k in ("normalize_obs", "reward_scale")}
    result = train_policy(params, hyperparams=resolve(params) | scaling)
    evals = [{k: r[k] for k in ("steps", "eval_target_error_cm", "eval_home_error_cm")} for r in result.learning_curve if "eval_target_error_cm" in r]
    out = {"changed": scaling, "steps": result.steps, "wall_time_s": round(result.wall_time_s, 1), "evaluations": evals}
    (Path(__file__).resolve().parents[2] / "results" / "paper_preset" / "probe_scaling.json").write_text(json.dumps(out, indent=1))
    print(json.dumps(evals[-3:]))


if __name__ == "__main__":
    main()
