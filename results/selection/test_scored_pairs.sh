#!/bin/sh
# What the validation score ranks: the test cells (test_cells in common.sh) of every pair
# select.sh scored (<arm>/selection.json's pairs, the chosen one among them), searched as
# test_chosen.sh searches the chosen pair, after the choice. The repertories are select.sh's
# cache; one missing there is prepared from its run's snapshot and checked against the
# selection record (scored_repertories.py), so only the runs the pairs use need training.
# Output: <arm>/test/scored_pairs/<h>__<s>/*.txt (the error line), a candidate
# named as its cache file (h_seed20_at_8000000); a pair cut off part-way resumes.
#   sh results/selection/test_scored_pairs.sh [ARM]
. results/selection/common.sh
ARM=${1:-original}
C=$STORE/$ARM/cache
pairs=$($PY $DIR/scored_repertories.py $ARM $STORE)
echo "$pairs" | while read -r h s; do
  test_pair $ARM $C/$h.npz $C/$s.npz $DIR/$ARM/test/scored_pairs/${h}__$s
done
grep -H "error at the target" $DIR/$ARM/test/scored_pairs/*/*.txt
