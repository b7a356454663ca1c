#!/bin/sh
# Choose an arm's pair (the original by default) among its candidates (runs.txt; every
# snapshot of every run) by `synergy select`'s rule, fixed before any test cell is seen:
# qualify on the own plane within 1 cm, score on lower and tilted at (5, 5), 2 repeats x 8
# targets x 500 generations from 0, seed 0; rounds, then the top 3 x 3. Writes
# <arm>/selection.json (every candidate, every pair scored, the choice) and
# <arm>/selection.log; each candidate's repertory is kept under
# $SELECTION_STORE/<arm>/cache, so a second run searches only.
#   sh results/selection/select.sh [ARM]
. results/selection/common.sh
ARM=${1:-original}
H=$(for t in $(runs $ARM horizontal); do echo $STORE/$ARM/$t; done)
V=$(for t in $(runs $ARM sagittal); do echo $STORE/$ARM/$t; done)
# The arm the searches run on: the original one, whose validation planes every arm's
# repertories are scored on (as the arm transfer uses them).
$S select --horizontal $H --sagittal $V --cache $STORE/$ARM/cache --out $DIR/$ARM/selection.json \
  --params '{"arm": {"geometry": "authors", "name": "original"}}' 2>&1 | tr '\r' '\n' | grep -v '‰\|%|' > $DIR/$ARM/selection.log
tail -n 25 $DIR/$ARM/selection.log
