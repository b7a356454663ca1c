#!/bin/sh
# Every pair of the recipe search's payoff table scored on the validation planes, beside its
# test cells (score_pairs.py). The payoff folders left the tree; they are read from the commit
# that had them. Resumes: pairs already in scores.json are skipped.
#   sh results/selection/payoff_validation/command.sh
set -e
export OPENBLAS_NUM_THREADS=1
PY=${PY:-.venv/bin/python}
COMMIT=5eeea1aa11604bcd8350fe2d1a633e534539a7c5
ROOT=${ROOT:-/tmp/synergy-payoff-$COMMIT}
if [ ! -d $ROOT/results ]; then
  mkdir -p $ROOT
  git archive $COMMIT results/recipe_search/payoff results/exact_arm/fast_8m/table3_cells results/simplified_arm/paper/synergies | tar -x -C $ROOT
fi
$PY results/selection/payoff_validation/score_pairs.py $ROOT results/selection/payoff_validation
