#!/bin/sh
# The six policies shipped before the selection chose the shipped ones (results/selection;
# these six are in assets/policies at commit 9b14dba, and results/paper there was computed
# from them), on the authors' arm (ArmParams geometry "authors", spec §9a), from
# the repository root, into results/exact_arm/policies (SHIP; not in git): the recipe
# search's best recipe (results/recipe_search/candidates.txt,
# the *_raw_ls13_w128_6m4_lsf46_avg25 lines: raw-action effort, 128 x 128 tanh, log sigma
# scheduled from -1.3 to -4.6, the mean of the weights over the last quarter of 6.4 M steps),
# at the experiment plan's seeds (2 * arm index + target-set index), one torch thread each so
# two lanes run side by side on 2 cores. Each policy is the line <plane>_<arm>_<recipe>
# (--arm names the arm); every run checkpoints under results/recipe_search/<tag>/checkpoints,
# so the same command goes on exactly where a stretch stopped. A policy whose shipped sidecar
# already records its run's command is skipped. A run whose record is committed but whose
# policy.zip is not here (a fresh clone: policies are not in git) is trained again: on the
# same CPU model that reproduces its committed files bit for bit; on another one it is another
# draw of the same recipe (torch picks its floating-point kernels by CPU: the seed-0 line,
# run on an AMD EPYC, parted from its rerun on an Intel Xeon within 70 k steps).
#   sh results/exact_arm/command.sh
# RECIPE names another recipe of the search and SHIP another folder for its six; the original
# arm's lines of a recipe may leave the arm's name out of their tags (the search ran on that arm
# first). The `fast` preset's recipe, the search's winner (8 M steps, the last tenth averaged,
# a discount of 1), at the same seeds, shipped beside the others in results/exact_arm/fast_winner:
#   RECIPE=raw_ls13_w128_8m_lsf46_avg10_g1 SHIP=results/exact_arm/fast_winner/policies sh results/exact_arm/command.sh
# The six shipped before (the fast preset at 8 M steps, from which the previous reproduction
# was computed) are kept, each sidecar with its command, in results/exact_arm/fast_8m (in git history: results/README.md).
set -e
export OPENBLAS_NUM_THREADS=1
PY=${PY:-.venv/bin/python}
SEARCH=results/recipe_search
SHIP=${SHIP:-results/exact_arm/policies}
RECIPE=${RECIPE:-raw_ls13_w128_6m4_lsf46_avg25}

ship_search_run() {  # name tag
  cmd="THREADS=1 sh $SEARCH/command.sh $2"
  grep -qF "\"command\": \"$cmd\"" $SHIP/$1.json 2>/dev/null && return 0
  [ -f $SEARCH/$2/policy.zip ] || rm -f $SEARCH/$2/summary.json
  THREADS=1 sh $SEARCH/command.sh $2
  $PY -m synergy_core.training.shipped $SEARCH/$2 $1 "$cmd" $SHIP
}

lane() {  # plane (h or s), then its arm names
  plane=$1; shift
  for arm in "$@"; do
    case $plane in h) set_=horizontal;; s) set_=sagittal;; esac
    tag=${plane}_${arm}_$RECIPE
    grep -q "^$tag |" $SEARCH/candidates.txt || tag=${plane}_$RECIPE
    ship_search_run ${arm}_$set_ $tag
  done
}

mkdir -p $SHIP
lane h original shorter longer > results/exact_arm/lane_horizontal.log 2>&1 &
lane s original shorter longer > results/exact_arm/lane_sagittal.log 2>&1
wait
