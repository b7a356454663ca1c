#!/bin/sh
# The six policies on the authors' arm (ArmParams geometry "authors", spec §9a), from the
# repository root: the `fast` preset at 8 M steps, the experiment plan's seeds (2 * arm
# index + target-set index), one torch thread each so two lanes run side by side on 2 cores.
# Every run checkpoints under results/exact_arm/runs/<name>/checkpoints (committed while a
# run was unfinished), so the same command goes on exactly where a stretch stopped; a policy
# already shipped to assets/policies is skipped.
#   The original arm's two are the recipe search's h_fast_8m and s_fast_8m (the same
#   params), shipped from results/recipe_search; the other four are scripts/train_policies.sh's.
#   sh results/exact_arm/command.sh
set -e
export OPENBLAS_NUM_THREADS=1
PY=${PY:-.venv/bin/python}
DIR=results/exact_arm
export RUNS=$DIR/runs SHIP=assets/policies PARAMS='{"arm": {"geometry": "authors"}, "torch_threads": 1}'

ship_search_run() {  # name tag
  [ -f $SHIP/$1.json ] && return 0
  THREADS=1 sh results/recipe_search/command.sh $2
  $PY -m synergy_core.training.shipped results/recipe_search/$2 $1 "THREADS=1 sh results/recipe_search/command.sh $2" $SHIP
}

lane() {  # names trained one after another
  for name in "$@"; do
    [ -f $SHIP/$name.json ] || sh scripts/train_policies.sh $name:8000000
  done
}

{ ship_search_run original_horizontal h_fast_8m; lane shorter_horizontal longer_horizontal; } > $DIR/lane_horizontal.log 2>&1 &
{ ship_search_run original_sagittal s_fast_8m; lane shorter_sagittal longer_sagittal; } > $DIR/lane_sagittal.log 2>&1
wait
