#!/bin/sh
# The `fast` preset's headline, timed: each run alone on the machine's 2 cores, under the
# preset's own name, at the seeds and torch threads of the six recipe-search lines whose
# medians are the headline (docs/training.md, "The presets"). A run gives its line's learning
# curve and evaluation again bit for bit; what it adds is its wall time with nothing beside
# it. A run whose summary.json is there is skipped, so the same command resumes. Then
# results/fast_headline/fast_headline.py compares each run with its line and writes table.md.
#   sh results/fast_headline/command.sh
set -e
export OPENBLAS_NUM_THREADS=1
PY=${PY:-.venv/bin/python}
DIR=results/fast_headline
# tag | target set | seed | torch threads | the recipe-search line it reruns
grep -v '^#' $DIR/runs.txt | grep . | while IFS='|' read -r tag set_ seed threads line; do
  tag=$(echo $tag); set_=$(echo $set_); seed=$(echo $seed); threads=$(echo $threads)
  [ -f $DIR/$tag/summary.json ] && continue
  mkdir -p $DIR/$tag
  params="{\"arm\": {\"geometry\": \"authors\"}, \"task\": {\"target_set\": \"$set_\"}}"
  echo "$(date -u +%FT%TZ) $tag: scripts/train_fast.py --preset fast --seed $seed --threads $threads --params '$params'"
  $PY scripts/train_fast.py --preset fast --seed $seed --threads $threads --params "$params" --out $DIR/$tag > $DIR/$tag/log.txt 2>&1
done
$PY results/fast_headline/fast_headline.py
