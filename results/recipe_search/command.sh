#!/bin/sh
# The PPO recipe search on the authors' arm (the authors' published arm model), from the repository root: one run
# per line of candidates.txt ("tag | target set | seed | steps | train_fast.py flags"), one
# after another; THREADS (default 2) sets torch's threads, 1 to run two searches side by side. A run whose summary.json is
# there is skipped, so the same command resumes the search. Each run writes
# results/recipe_search/<tag>/ (learning_curve.json, evaluation.json, config.json,
# summary.json, log.txt; policy.zip and its sidecar policy.json are left out of git) and its checkpoints: a run cut short
# resumes from its latest one, exactly. results/recipe_search/recipe_table.py builds the table and the figure.
#   sh results/recipe_search/command.sh [tag ...]
set -e
export OPENBLAS_NUM_THREADS=1
PY=${PY:-.venv/bin/python}
THREADS=${THREADS:-2}
DIR=results/recipe_search
grep -v '^#' $DIR/candidates.txt | grep . | while IFS='|' read -r tag set_ seed steps flags; do
  tag=$(echo $tag); set_=$(echo $set_); seed=$(echo $seed); steps=$(echo $steps)
  if [ $# -gt 0 ] && ! echo " $* " | grep -q " $tag "; then continue; fi
  [ -f $DIR/$tag/summary.json ] && continue
  mkdir -p $DIR/$tag
  params="{\"arm\": {\"geometry\": \"authors\"}, \"task\": {\"target_set\": \"$set_\"}}"
  echo "$(date -u +%FT%TZ) $tag: scripts/train_fast.py --preset quick --seed $seed --steps $steps --threads $THREADS $flags --params '$params'"
  eval "$PY scripts/train_fast.py --preset quick --seed $seed --steps $steps --threads $THREADS $flags --params '$params' --out $DIR/$tag --checkpoint-dir $DIR/$tag/checkpoints" >> $DIR/$tag/log.txt 2>&1
done
