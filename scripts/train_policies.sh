#!/bin/sh
# Trains policies to ship with a preset (`fast` unless PRESET says), one after another, from
# the repository root. Each run checkpoints under runs/policies/<arm>_<set>/ and `--resume`
# continues an interrupted one; the finished policy is shipped (its weights, .pt, + sidecar with
# config, seed, learning curve, wall time and this command) to assets/policies/. The seeds
# are the experiment plan's (2 * arm index + target-set index), so with the same step budget
# `synergy experiment run --preset fast` trains the same policies. The shipped six are not
# this script's: they are the pairs the selection chose among `fast` runs at three seeds and
# their snapshots (results/selection; scripts/ship_chosen.py ships them).
# The six this script made before with the `quick` recipe (8 M-step schedules from scratch
# on the authors' arm) are kept in results/exact_arm/fast_8m/policies, each sidecar with its
# command.
# A name may carry a step budget, name:steps, to extend a run past the preset's steps
# (the resumed run keeps its recipe; the learning rate follows the longer schedule). With no
# checkpoint under runs/policies/<name>/ the budget is a schedule from scratch, and its
# sidecar records that one command only (shipped._earlier_stages).
#   sh scripts/train_policies.sh [arm_set[:steps] ...]   e.g. shorter_horizontal longer_sagittal:8000000
# One at a time: two runs side by side on 2 cores each went ~5x slower (their torch and
# physics threads contend), not half as fast. Two side by side with one torch thread each
# run at ~0.7x one run's speed each.
# RUNS (default runs/policies) holds the runs and their checkpoints, SHIP (default
# assets/policies) receives the shipped weights, PRESET (default fast) names the recipe,
# PARAMS adds TrainParams fields as JSON; the previous six on the authors' arm (their
# sidecars say `--preset fast`: the recipe was named so before the search's winner took the
# name), for instance:
#   PRESET=quick RUNS=results/exact_arm/runs SHIP=results/exact_arm/fast_8m/policies \
#     PARAMS='{"arm": {"geometry": "authors"}, "torch_threads": 1}' sh scripts/train_policies.sh shorter_sagittal:8000000
set -e
export OPENBLAS_NUM_THREADS=1
PY=${PY:-.venv/bin/python}
RUNS=${RUNS:-runs/policies}
SHIP=${SHIP:-}
PRESET=${PRESET:-fast}
ALL="original_horizontal original_sagittal shorter_horizontal shorter_sagittal longer_horizontal longer_sagittal"
for item in ${*:-$ALL}; do
  name=${item%%:*}; steps=""
  [ "$item" != "$name" ] && steps="--steps ${item#*:}"
  arm=${name%_*}; set_=${name#*_}
  case $arm in original) a=0;; shorter) a=1;; longer) a=2;; *) echo "unknown arm in $name"; exit 2;; esac
  case $set_ in horizontal) s=0;; sagittal) s=1;; *) echo "unknown target set in $name"; exit 2;; esac
  seed=$((2 * a + s))
  cmd="synergy train --preset $PRESET --arm $arm --target-set $set_ --seed $seed $steps --resume --out $RUNS/$name"
  if [ -n "${PARAMS:-}" ]; then
    $PY -m synergy_cli ${cmd#synergy } --params "$PARAMS"
    cmd="$cmd --params '$PARAMS'"
  else
    $PY -m synergy_cli ${cmd#synergy }
  fi
  $PY -m synergy_core.training.shipped "$RUNS/$name" "$name" "OPENBLAS_NUM_THREADS=1 $cmd" $SHIP
done
