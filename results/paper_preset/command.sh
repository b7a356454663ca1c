#!/bin/sh
# Made on the simplified hand (ArmParams geometry "simplified"), the default then; results/simplified_arm/README.md.
# The paper preset's original-arm sagittal policy (the authors' Spinning Up recipe, 30 M
# steps, seed 1 as the plan's), trained in stretches across sessions: 1.8-4.5 k steps/s on
# 2 cores, the 30 M steps 9002 s in all (NOTES.md). Each stretch resumes from the newest
# checkpoint; on a fresh checkout that is the one committed under checkpoint/, and the
# stretch's own newest is copied back there when it ends. The recipe's learning rate and
# clip range are constant, so where a stretch stops does not change the run.
#   sh results/paper_preset/command.sh [STEPS]   # train up to STEPS (default the full 30 M)
# Then the figure of its learning curve beside the fast preset's (and results/paper_preset/probe_scaling.py: the
# same recipe for 2 M steps with scaled inputs and rewards):
#   .venv/bin/python results/paper_preset/paper_preset_curves.py
set -e
export OPENBLAS_NUM_THREADS=1
HERE=results/paper_preset
RUN=runs/paper_preset/original_sagittal
if [ ! -d "$RUN/checkpoints" ] && [ -d "$HERE/checkpoint" ]; then
  mkdir -p "$RUN/checkpoints"
  cp -r "$HERE/checkpoint/"step-* "$RUN/checkpoints/"
fi
.venv/bin/synergy train --preset paper --arm original --target-set sagittal --seed 1 \
  --params '{"arm": {"geometry": "simplified"}}' --steps "${1:-30000000}" --resume --out "$RUN"
newest=$(ls -d "$RUN/checkpoints/"step-* | tail -1)
rm -rf "$HERE/checkpoint" && mkdir -p "$HERE/checkpoint" && cp -r "$newest" "$HERE/checkpoint/"
