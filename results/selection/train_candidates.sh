#!/bin/sh
# Train the selection's candidates (runs.txt). Each run writes its curve, evaluation and
# summary to results/selection/<arm>/<tag>/ (in git) and its heavy files, the policy's
# weights every 1 M steps (snapshots/: the candidates along the run) and its checkpoints,
# under $SELECTION_STORE/<arm>/<tag>/ (not in git; ~8 MB a run). The same command resumes a
# run cut off part-way, bit for bit, from its latest checkpoint, and skips a finished one
# and one another copy of the command is training (its pid in <tag>/.running), so two
# copies side by side share the list: a one-thread run leaves a core free.
#   sh results/selection/train_candidates.sh
. results/selection/common.sh
SNAPSHOT_EVERY=${SNAPSHOT_EVERY:-1000000}
grep -v '^#' $DIR/runs.txt | grep . | while IFS='|' read -r arm tag set_ seed threads; do
  arm=$(echo $arm); tag=$(echo $tag); set_=$(echo $set_); seed=$(echo $seed); threads=$(echo $threads)
  out=$DIR/$arm/$tag
  [ -f $out/summary.json ] && continue
  if [ -f $out/.running ] && kill -0 "$(cat $out/.running)" 2>/dev/null; then continue; fi
  mkdir -p $out $STORE/$arm/$tag
  echo $$ > $out/.running
  params="{\"arm\": {\"geometry\": \"authors\", \"name\": \"$arm\"}, \"task\": {\"target_set\": \"$set_\"}}"
  echo "$(date -u +%FT%TZ) $arm/$tag: train_fast.py --preset fast --seed $seed --threads $threads"
  $PY scripts/train_fast.py --preset fast --seed $seed --threads $threads --params "$params" \
    --snapshot-every $SNAPSHOT_EVERY --snapshot-dir $STORE/$arm/$tag/snapshots \
    --checkpoint-dir $STORE/$arm/$tag/checkpoints --out $out >> $out/log.txt 2>&1
  rm -f $out/.running
done
