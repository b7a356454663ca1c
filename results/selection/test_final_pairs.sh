#!/bin/sh
# What choosing without validation would give: the test cells (test_cells in common.sh) of
# every pair of the runs' final policies (3 horizontal x 3 sagittal seeds), searched as
# test_chosen.sh searches the chosen pair. Output: <arm>/test/final_pairs/<h>__<s>/*.txt (the error line).
#   sh results/selection/test_final_pairs.sh [ARM]
. results/selection/common.sh
ARM=${1:-original}
C=$STORE/$ARM/cache
for h in $(runs $ARM horizontal); do for s in $(runs $ARM sagittal); do
  test_pair $ARM $C/${h}_at_8000000.npz $C/${s}_at_8000000.npz $DIR/$ARM/test/final_pairs/${h}__$s
done; done
grep -H "error at the target" $DIR/$ARM/test/final_pairs/*/*.txt
