#!/bin/sh
# The PPO recipe search on the authors' arm (the authors' published arm model), from the repository root: one run
# per line of candidates.txt ("tag | target set | seed | steps | train_fast.py flags"), one
# after another (two side by side on 2 cores run ~5x slower). A run whose summary.json is
# there is skipped, so the same command resumes the search. Each run writes
# results/recipe_search/<tag>/ (learning_curve.json, evaluation.json, config.json,
# summary.json, log.txt; policy.zip is left out of git); scripts/analysis/recipe_table.py builds the table and the figure.
#   sh results/recipe_search/command.sh [tag ...]
set -e
export OPENBLAS_NUM_THREADS=1
PY=${PY:-.venv/bin/python}
DIR=results/recipe_search
grep -v '^#' $DIR/candidates.txt | grep . | while IFS='|' read -r tag set_ seed steps flags; do
  tag=$(echo $tag); set_=$(echo $set_); seed=$(echo $seed); steps=$(echo $steps)
  if [ $# -gt 0 ] && ! echo " $* " | grep -q " $tag "; then continue; fi
  [ -f $DIR/$tag/summary.json ] && continue
  mkdir -p $DIR/$tag
  params="{\"arm\": {\"geometry\": \"authors\"}, \"task\": {\"target_set\": \"$set_\"}}"
  echo "$(date -u +%FT%TZ) $tag: scripts/train_fast.py --preset fast --seed $seed --steps $steps $flags --params '$params'"
  eval "$PY scripts/train_fast.py --preset fast --seed $seed --steps $steps $flags --params '$params' --out $DIR/$tag" > $DIR/$tag/log.txt 2>&1
done
