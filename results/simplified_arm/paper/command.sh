#!/bin/sh
# Made on the simplified hand (ArmParams geometry "simplified"), the default then; results/simplified_arm/README.md.
# The reproduction, from the repository root, in stretches that resume.
#
# 1. The policies: scripts/train_policies.sh trains the six shipped policies with the
#    `fast` preset (assets/policies/*.json record each one's exact command, seed, curve
#    and wall time). The original arm's two policies are 8 M-step runs from scratch, made by
#    results/longer_training_8m/command.sh, whose frontal and upper maps this run replays
#    (copy that run's maps/*_activations.npz here on a fresh start).
#
# 2. The experiment from the shipped policies, every search under the paper's rule (500
#    generations from 0: "map_rule": "paper"; the fast preset alone would stop converged
#    searches early and warm-start the maps' cells from their neighbours). Every map saves each finished chunk's
#    activations to results/paper/maps/<set>_activations.npz; running the same command
#    again replays the saved cells exactly (same params, same synergies) and searches only
#    the rest, so the long sweeps can span several stretches of work. Each stretch rewrites
#    summary.json, the figures and run.json from everything done so far.
#
#    Saved cells are reused by any later grid, so the stretches can grow the work:
#    a. table 3's new-plane rows first (the paper's cells, 3 repeats), minutes:
#      PRESET=demo EXTRA='"repeats": 3, ' ARM_TRANSFER=false SWEEP_SETS='["frontal", "upper"]' sh results/paper/command.sh
#    b. the new planes' whole maps:
#      SWEEP_SETS='["frontal", "upper"]' ARM_TRANSFER=false sh results/paper/command.sh
#    c. everything (the learned planes' maps and the arm transfer):
#      sh results/paper/command.sh
#    A report of the work so far (saved cells replayed, the others left blank):
#      EXTRA='"saved_cells_only": true, ' SWEEP_SETS='["frontal", "upper"]' ARM_TRANSFER=false sh results/paper/command.sh
set -e
# A record of what ran, not a command to rerun from this checkout: it loads assets/policies and writes results/paper, both the authors' hand's now.
[ "${RERUN_ARCHIVED:-}" = 1 ] || { echo "$0 is archived (results/simplified_arm/README.md); RERUN_ARCHIVED=1 runs it anyway" >&2; exit 2; }
export OPENBLAS_NUM_THREADS=1
SETS=${SWEEP_SETS:-'["frontal", "upper", "horizontal", "sagittal"]'}
TRANSFER=${ARM_TRANSFER:-true}
.venv/bin/synergy experiment run --preset "${PRESET:-fast}" --seed 0 --out results/paper \
  --params "{${EXTRA:-}\"shipped_policies\": true, \"map_rule\": \"paper\", \"sweep_sets\": $SETS, \"arm_transfer\": $TRANSFER}"
.venv/bin/python scripts/verify_reproduction.py results/paper
