#!/bin/sh
# Train the selection's candidates (runs.txt). Each run writes its curve, evaluation and
# summary to results/selection/<arm>/<tag>/ (in git) and its heavy files, the policy's
# weights every 1 M steps (snapshots/: the candidates along the run) and its checkpoints,
# under $SELECTION_STORE/<arm>/<tag>/ (not in git; ~8 MB a run). The same command resumes a
# run cut off part-way, bit for bit, from its latest checkpoint, and skips a finished one
# and one another copy of the command is training (its pid in <tag>/.running), so two
# copies side by side share the list: a one-thread run leaves a core free. A finished run
# whose weights are not in the store (a fresh machine) is trained again to make them, its
# files written under the store and checked against the committed evaluation, which they
# must match byte for byte. RUNS, a grep pattern on
# "<arm> | <tag>", limits the list (RUNS='original | h_seed20' makes one run).
#   sh results/selection/train_candidates.sh
. results/selection/common.sh
SNAPSHOT_EVERY=${SNAPSHOT_EVERY:-1000000}
grep -v '^#' $DIR/runs.txt | grep . | grep -- "${RUNS:-.}" | while IFS='|' read -r arm tag set_ seed threads; do
  arm=$(echo $arm); tag=$(echo $tag); set_=$(echo $set_); seed=$(echo $seed); threads=$(echo $threads)
  out=$DIR/$arm/$tag
  [ -f $out/summary.json ] && [ -f $STORE/$arm/$tag/snapshots/.done ] && continue
  if [ -f $out/.running ] && kill -0 "$(cat $out/.running)" 2>/dev/null; then continue; fi
  mkdir -p $out $STORE/$arm/$tag
  echo $$ > $out/.running
  dest=$out; [ -f $out/summary.json ] && dest=$STORE/$arm/$tag/again
  params="{\"arm\": {\"geometry\": \"authors\", \"name\": \"$arm\"}, \"task\": {\"target_set\": \"$set_\"}}"
  mkdir -p $dest
  echo "$(date -u +%FT%TZ) $arm/$tag: train_fast.py --preset fast --seed $seed --threads $threads"
  $PY scripts/train_fast.py --preset fast --seed $seed --threads $threads --params "$params" \
    --snapshot-every $SNAPSHOT_EVERY --snapshot-dir $STORE/$arm/$tag/snapshots \
    --checkpoint-dir $STORE/$arm/$tag/checkpoints --out $dest >> $dest/log.txt 2>&1
  [ $dest = $out ] || cmp $out/evaluation.json $dest/evaluation.json
  touch $STORE/$arm/$tag/snapshots/.done
  rm -f $out/.running
done
