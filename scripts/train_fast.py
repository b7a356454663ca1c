"""Train one policy with a preset (optionally overriding hyperparameters) and record it.

    .venv/bin/python scripts/train_fast.py --preset fast --seed 0 --out results/fast_preset
    .venv/bin/python scripts/train_fast.py --set n_epochs=10 --set learning_rate=5e-4 --out /tmp/run

Writes to --out: learning_curve.json, evaluation.json (per-target errors of the
deterministic policy on the training targets), policy.zip with its sidecar policy.json (as
`synergy train` writes them, so the policy can be shipped), config.json, summary.json.
With --checkpoint-dir it saves a checkpoint every 10 updates there and, run again, resumes
from the latest one exactly as the uninterrupted run would have gone on. With
--snapshot-every N it keeps the policy's weights every N steps under --snapshot-dir
(default OUT/snapshots).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from synergy_core.evaluation import evaluate_policy
from synergy_core.experiment.files import save_policy
from synergy_core.params import TrainParams
from synergy_core.progress import Reporter
from synergy_core.training import PPOHyperparams, latest_checkpoint, load_policy, resolve, train_policy


def parse_value(text: str):
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--preset", default="fast")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--steps", type=int, default=None)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--activation", default=None)
    ap.add_argument("--params", default="{}", help="TrainParams fields as JSON, e.g. arm and task")
    ap.add_argument("--arm", default=None, help="the arm's name (paper table 4: original, shorter, longer), merged into --params' arm")
    ap.add_argument("--set", action="append", default=[], help="hyperparameter override key=json")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--checkpoint-dir", type=Path, default=None, help="save checkpoints here; resume from the latest one there")
    ap.add_argument("--snapshot-every", type=int, default=None, help="keep the policy's weights every N steps (candidates along the run)")
    ap.add_argument("--snapshot-dir", type=Path, default=None, help="where --snapshot-every keeps them (default OUT/snapshots)")
    args = ap.parse_args()

    extra = {"activation": args.activation} if args.activation else {}
    fields = json.loads(args.params)
    if args.arm:
        fields["arm"] = fields.get("arm", {}) | {"name": args.arm}
    params = TrainParams.model_validate({"preset": args.preset, "seed": args.seed, "total_steps": args.steps, "torch_threads": args.threads, **extra, **fields})
    hp = resolve(params)
    for item in args.set:
        key, value = item.split("=", 1)
        if key not in PPOHyperparams.model_fields:
            raise SystemExit(f"unknown hyperparameter {key}")
        hp = hp | {key: parse_value(value)}
    print(json.dumps(hp.record()), flush=True)

    def progress(fraction, message, metrics=None):
        ev = ""
        if metrics and "eval_target_error_cm" in metrics:
            ev = f" | eval {metrics['eval_target_error_cm']:.2f} / {metrics['eval_home_error_cm']:.2f} cm"
        wall = metrics.get("wall_s", 0) if metrics else 0
        std = metrics.get("action_std", float("nan")) if metrics else float("nan")
        print(f"{time.strftime('%H:%M:%S')} {wall:7.1f}s cpu {time.process_time():7.1f}s std {std:.3f} {message}{ev}", flush=True)

    ckpt = args.checkpoint_dir
    resume = latest_checkpoint(ckpt) if ckpt is not None and ckpt.is_dir() else None
    snapshots = (args.snapshot_dir or args.out / "snapshots") if args.snapshot_every else None
    result = train_policy(params, Reporter(progress), hyperparams=hp, checkpoint_dir=ckpt, resume_from=resume, snapshot_dir=snapshots, snapshot_every=args.snapshot_every)
    evaluation = evaluate_policy(load_policy(result.policy_zip, result.config), params.task, params.arm)

    save_policy(args.out, "policy", result)
    (args.out / "learning_curve.json").write_text(json.dumps(result.learning_curve, indent=1))
    (args.out / "config.json").write_text(json.dumps(result.config, indent=1))
    per_target = {
        "targets_m": evaluation.targets.tolist(),
        "target_error_cm": evaluation.target_error_cm.tolist(),
        "home_error_cm": evaluation.home_error_cm.tolist(),
        "summary": evaluation.summary(),
    }
    (args.out / "evaluation.json").write_text(json.dumps(per_target, indent=1))
    summary = {"wall_time_s": result.wall_time_s, "steps": result.steps, "seed": args.seed, **evaluation.summary()}
    (args.out / "summary.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps(summary), flush=True)


if __name__ == "__main__":
    main()
