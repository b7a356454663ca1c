#!/bin/sh
# The reproduction, from the repository root, in stretches that resume.
#
# 1. The policies: results/exact_arm/command.sh trains the six shipped policies on the
#    authors' arm with the recipe search's best recipe at 6.4 M steps (assets/policies/*.json
#    record each one's exact command, seed, curve and wall time). The reproduction from the
#    six shipped before (the fast preset at 8 M steps) is kept in results/exact_arm/fast_8m.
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
export OPENBLAS_NUM_THREADS=1
SETS=${SWEEP_SETS:-'["frontal", "upper", "horizontal", "sagittal"]'}
TRANSFER=${ARM_TRANSFER:-true}
.venv/bin/synergy experiment run --preset "${PRESET:-fast}" --seed 0 --out results/paper \
  --params "{${EXTRA:-}\"shipped_policies\": true, \"map_rule\": \"paper\", \"sweep_sets\": $SETS, \"arm_transfer\": $TRANSFER}"
.venv/bin/python scripts/verify_reproduction.py results/paper
