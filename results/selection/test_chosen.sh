#!/bin/sh
# The test, once, for the pair `select.sh` chose (read from <arm>/selection.json), on the
# original arm, 3 repeats x 8 targets x 500 generations from 0, seed 0, as results/paper
# and the payoff table search them: the original arm's pair at table 3's two paper cells,
# frontal (5, 4) and upper (5, 5); a shorter or longer arm's pair at the arm transfer's
# cell, frontal (4, 4) (figure 7). The repertories are the candidates' own, from
# select.sh's cache.
#   sh results/selection/test_chosen.sh [ARM]
. results/selection/common.sh
ARM=${1:-original}
stem() { $PY -c "import json,sys; c=json.load(open('$DIR/$ARM/selection.json'))['chosen'][sys.argv[1]]; print(c.replace('/', '__').replace('@', '_at_'))" $1; }
H=$STORE/$ARM/cache/$(stem horizontal).npz
V=$STORE/$ARM/cache/$(stem sagittal).npz
mkdir -p $DIR/$ARM/test
for cell in $(test_cells $ARM); do
  target=${cell%%:*}; lh=$(echo $cell | cut -d: -f2); ls=$(echo $cell | cut -d: -f3)
  out=$DIR/$ARM/test/${target}__Lh${lh}_Ls${ls}.npz
  [ -f $out ] || $S generalize --repertory $H:$lh --repertory $V:$ls --target-set $target --repeats 3 --seed 0 \
    --params '{"arm": {"geometry": "authors"}}' --out $out 2>/dev/null | tee $DIR/$ARM/test/${target}__Lh${lh}_Ls${ls}.txt
done
