#!/bin/sh
# Made on the simplified hand (ArmParams geometry "simplified"), the default then; results/simplified_arm/README.md.
# The original arm's two policies trained for 8 M PPO steps each (the fast preset otherwise,
# seeds 0 and 1 as the plan's: the same runs as results/longer_training's 4 M, on a schedule
# twice as long), then the full 9 x 9 error maps of the two new planes (3 repeats x 8 targets
# x 500 generations per cell). Output: summary.json, r2_curves.json, maps/, run.json,
# trajectories/; the two policies are shipped as their weights, assets/policies/original_*.pt,
# and results/paper replays these maps. Rerunning resumes: training from
# runs/long8m/checkpoints, the maps from maps/*_activations.npz (copy them into
# runs/long8m/maps/ on a fresh checkout).
set -e
export OPENBLAS_NUM_THREADS=1
.venv/bin/synergy experiment run --preset fast --seed 0 --out runs/long8m \
  --params '{"arm_geometry": "simplified", "train_preset": "quick", "shipped_policies": false, "train_steps": 8000000, "arm_transfer": false, "sweep_sets": ["frontal", "upper"]}'
