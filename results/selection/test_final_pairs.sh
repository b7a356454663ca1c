#!/bin/sh
# What choosing without validation would give: table 3's two paper cells for every pair of
# the runs' final policies (3 horizontal x 3 sagittal seeds), searched as test_chosen.sh
# searches the chosen pair. Output: <arm>/test/final_pairs/<h>__<s>/*.txt (the error line).
#   sh results/selection/test_final_pairs.sh [ARM]
. results/selection/common.sh
ARM=${1:-original}
C=$STORE/$ARM/cache
for h in h_seed0 h_seed10 h_seed20; do for s in s_seed1 s_seed11 s_seed21; do
  out=$DIR/$ARM/test/final_pairs/${h}__$s
  mkdir -p $out
  for cell in frontal:5:4 upper:5:5; do
    target=${cell%%:*}; lh=$(echo $cell | cut -d: -f2); ls=$(echo $cell | cut -d: -f3)
    txt=$out/${target}__Lh${lh}_Ls${ls}.txt
    [ -s $txt ] || $S generalize --repertory $C/${h}_at_8000000.npz:$lh --repertory $C/${s}_at_8000000.npz:$ls \
      --target-set $target --repeats 3 --seed 0 --params '{"arm": {"geometry": "authors"}}' 2>/dev/null > $txt
  done
done; done
grep -H "error at the target" $DIR/$ARM/test/final_pairs/*/*.txt
