#!/bin/sh
# Made on the simplified hand (ArmParams geometry "simplified"), the default then; results/simplified_arm/README.md.
# Longer-trained policies (4 M PPO steps each, fast preset otherwise, seeds 0 and 1 as the
# plan's), then the demo preset's cells on the new planes (1 repeat): does more training give
# better repertories? Output: summary.json, r2_curves.json, maps/, run.json, the two policies.
set -e
export OPENBLAS_NUM_THREADS=1
.venv/bin/synergy experiment run --preset demo --seed 0 --out runs/long4m \
  --params '{"arm_geometry": "simplified", "shipped_policies": false, "train_steps": 4000000, "arm_transfer": false, "sweep_sets": ["frontal", "upper"]}'
