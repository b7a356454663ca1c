#!/bin/sh
# Made on the simplified hand (ArmParams geometry "simplified"), the default then; results/simplified_arm/README.md.
# The measured run of the `quick` preset (named `fast` before the recipe search; seed 0, 2 torch threads, 2 MuJoCo threads),
# from the repository root. It writes policy.zip, learning_curve.json, evaluation.json,
# config.json and summary.json here. OPENBLAS_NUM_THREADS=1 stops numpy's idle BLAS
# threads from spinning on the cores torch and the rollout threads need.
OPENBLAS_NUM_THREADS=1 .venv/bin/python scripts/train_fast.py --preset quick --seed 0 --threads 2 --params '{"arm": {"geometry": "simplified"}}' --out results/fast_preset
