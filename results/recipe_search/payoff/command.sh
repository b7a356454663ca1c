#!/bin/sh
# Table 3's two paper cells, frontal (5, 4) and upper (5, 5), from pairs of policies of the
# recipe kept by the search (the raw-action penalty with log-std -1.3, 4 M steps, on the
# authors' arm): every horizontal seed on disk with every sagittal one. As
# results/exact_arm/table3_cells: synergies extracted on each policy's own plane, every
# search 500 generations from 0, 3 repeats x 8 targets, seed 0, our hand reading. A policy
# (results/recipe_search/<tag>/policy.zip, not in git) is made again by its line of
# candidates.txt, which is deterministic: rm results/recipe_search/<tag>/summary.json, then
# THREADS=1 sh results/recipe_search/command.sh <tag>. An output already there is skipped,
# so the command resumes; extractions and searches are saved beside it. Then crossed pairs, to
# tell which plane's repertory moves the cells: the previous (simplified-hand) pair's
# horizontal repertory with the shipped pair's sagittal one and with each kept sagittal one,
# and the shipped horizontal one with the previous sagittal one. Last, the kept recipe's seed 0
# trained on the simplified hand instead (the hand the previous pair was trained on; 4 M steps,
# two torch threads, about 25 min), with the shipped and the kept seed-1 sagittal ones, to
# tell the hand from the draw. From the repository root:
#   sh results/recipe_search/payoff/command.sh      # then table.md, from the saved .npz
set -e
export OPENBLAS_NUM_THREADS=1
S=${SYNERGY:-.venv/bin/synergy}
R=results/recipe_search
D=$R/payoff
HORIZONTAL="h_raw_4m_ls13 h_raw_4m_ls13_seed10 h_raw_4m_ls13_seed20"
SAGITTAL="s_raw_4m_ls13 s_raw_4m_ls13_seed11 s_raw_4m_ls13_seed21"
params='{"arm": {"geometry": "authors"}}'
synergies() {
  case $1 in
    shipped_*) echo results/exact_arm/table3_cells/${1#shipped_}_synergies.npz ;;
    previous_*) echo results/simplified_arm/paper/synergies/${1#previous_}.npz ;;
    *) echo $D/synergies/$1.npz ;;
  esac
}
mkdir -p $D/synergies
for tag in $HORIZONTAL $SAGITTAL; do
  out=$D/synergies/$tag.npz
  if [ ! -f $out ] && [ -f $R/$tag/policy.zip ]; then $S extract $R/$tag/policy.zip --out $out; fi
done
SIMPLIFIED=simplified_h_raw_4m_ls13
if [ ! -f $D/synergies/$SIMPLIFIED.npz ]; then
  kept=$(grep '^h_raw_4m_ls13 |' $R/candidates.txt | cut -d'|' -f5)   # the kept recipe's flags, as candidates.txt has them
  [ -f $R/$SIMPLIFIED/policy.zip ] || eval "${PY:-.venv/bin/python} scripts/train_fast.py --preset fast --seed 0 --steps 4000000 --threads 2 $kept \
    --params '{\"arm\": {\"geometry\": \"simplified\"}, \"task\": {\"target_set\": \"horizontal\"}}' \
    --out $R/$SIMPLIFIED --checkpoint-dir $R/$SIMPLIFIED/checkpoints"
  $S extract $R/$SIMPLIFIED/policy.zip --out $D/synergies/$SIMPLIFIED.npz
fi
pairs=""
for h in $HORIZONTAL; do for s in $SAGITTAL; do pairs="$pairs $h:$s"; done; done
for s in shipped_sagittal $SAGITTAL; do pairs="$pairs previous_horizontal:$s"; done
for pair in $pairs shipped_horizontal:previous_sagittal $SIMPLIFIED:shipped_sagittal $SIMPLIFIED:s_raw_4m_ls13; do
  h=${pair%%:*}; s=${pair#*:}
  [ -f $(synergies $h) ] && [ -f $(synergies $s) ] || continue
  mkdir -p $D/${h}__$s
  for cell in frontal:5:4 upper:5:5; do
    target=${cell%%:*}; lh=$(echo $cell | cut -d: -f2); ls=$(echo $cell | cut -d: -f3)
    out=$D/${h}__$s/${target}__Lh${lh}_Ls${ls}.npz
    [ -f $out ] || $S generalize --repertory $(synergies $h):$lh --repertory $(synergies $s):$ls \
      --target-set $target --repeats 3 --seed 0 --params "$params" --out $out
  done
done
# Either horizontal repertory alone (L_h = 5, no sagittal synergy) on the new planes.
for h in shipped_horizontal previous_horizontal; do
  mkdir -p $D/$h
  for target in frontal upper; do
    out=$D/$h/${target}__Lh5_Ls0.npz
    [ -f $out ] || $S generalize --repertory $(synergies $h):5 --target-set $target --repeats 3 --seed 0 --params "$params" --out $out
  done
done
.venv/bin/python scripts/analysis/payoff_table.py $D
