#!/bin/sh
# Made on the simplified hand (ArmParams geometry "simplified"), the default then; results/simplified_arm/README.md.
# The paper preset with the authors' effort penalty on the raw sampled action (its default
# now), original arm, sagittal, seed 1 as the plan's, for as many steps as given (default
# 2 M); the learning curve's deterministic errors every 10 updates (100 k steps) are the
# comparison with results/paper_preset, the same recipe with the penalty on the clipped
# action (11.3, 9.9, 7.7, 5.9 cm at 1, 2, 5, 10 M steps).
#   sh results/paper_preset_raw/command.sh [STEPS]
set -e
export OPENBLAS_NUM_THREADS=1
HERE=results/paper_preset_raw
.venv/bin/synergy train --preset paper --arm original --target-set sagittal --seed 1 \
  --params '{"arm": {"geometry": "simplified"}}' --steps "${1:-2000000}" --resume --out runs/paper_preset_raw
cp runs/paper_preset_raw/*.json "$HERE/" 2>/dev/null || true
