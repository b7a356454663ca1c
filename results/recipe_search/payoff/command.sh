#!/bin/sh
# Table 3's two paper cells, frontal (5, 4) and upper (5, 5), from pairs of policies of the
# recipe kept by the search (the raw-action penalty with log-std -1.3, 4 M steps, on the
# authors' arm), of the same recipe with 128 x 128 hidden units (6.4 M steps) and of that one
# with a log-std schedule and tail averaging, and of that one with a discount of 1: every
# horizontal seed on disk with every sagittal one of its recipe. As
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
    *_authors_arm) echo $D/synergies/$1.npz ;;
    shipped_*) echo results/exact_arm/fast_8m/table3_cells/${1#shipped_}_synergies.npz ;;
    previous_*) echo results/simplified_arm/paper/synergies/${1#previous_}.npz ;;
    *) echo $D/synergies/$1.npz ;;
  esac
}
FAST_8M="h_fast_8m_seed10 h_fast_8m_seed20"   # the shipped recipe (fast, 8 M steps) at two more seeds
# The kept recipe with 128 x 128 hidden units, 6.4 M steps (what fits in 15 min on 2 cores).
W128_HORIZONTAL="h_raw_ls13_w128_6m4 h_raw_ls13_w128_6m4_seed10 h_raw_ls13_w128_6m4_seed20"
W128_SAGITTAL="s_raw_ls13_w128_6m4 s_raw_ls13_w128_6m4_seed11 s_raw_ls13_w128_6m4_seed21"
# The same with the log-std schedule (down to -4.6) and the last quarter's weights averaged.
AVG25_HORIZONTAL="h_raw_ls13_w128_6m4_lsf46_avg25 h_raw_ls13_w128_6m4_lsf46_avg25_seed10 h_raw_ls13_w128_6m4_lsf46_avg25_seed20"
AVG25_SAGITTAL="s_raw_ls13_w128_6m4_lsf46_avg25 s_raw_ls13_w128_6m4_lsf46_avg25_seed11 s_raw_ls13_w128_6m4_lsf46_avg25_seed21"
# The same with a discount of 1 (gamma=1.0).
G1_HORIZONTAL="h_raw_ls13_w128_6m4_lsf46_avg25_g1 h_raw_ls13_w128_6m4_lsf46_avg25_g1_seed10 h_raw_ls13_w128_6m4_lsf46_avg25_g1_seed20"
G1_SAGITTAL="s_raw_ls13_w128_6m4_lsf46_avg25_g1 s_raw_ls13_w128_6m4_lsf46_avg25_g1_seed11 s_raw_ls13_w128_6m4_lsf46_avg25_g1_seed21"
mkdir -p $D/synergies
for tag in $HORIZONTAL $SAGITTAL $FAST_8M $W128_HORIZONTAL $W128_SAGITTAL $AVG25_HORIZONTAL $AVG25_SAGITTAL $G1_HORIZONTAL $G1_SAGITTAL; do
  out=$D/synergies/$tag.npz
  if [ ! -f $out ] && [ -f $R/$tag/policy.zip ]; then $S extract $R/$tag/policy.zip --out $out; fi
done
SIMPLIFIED=simplified_h_raw_4m_ls13
if [ ! -f $D/synergies/$SIMPLIFIED.npz ]; then
  kept=$(grep '^h_raw_4m_ls13 |' $R/candidates.txt | cut -d'|' -f5)   # the kept recipe's flags, as candidates.txt has them
  [ -f $R/$SIMPLIFIED/policy.zip ] || eval "${PY:-.venv/bin/python} scripts/train_fast.py --preset quick --seed 0 --steps 4000000 --threads 2 $kept \
    --params '{\"arm\": {\"geometry\": \"simplified\"}, \"task\": {\"target_set\": \"horizontal\"}}' \
    --out $R/$SIMPLIFIED --checkpoint-dir $R/$SIMPLIFIED/checkpoints"
  $S extract $R/$SIMPLIFIED/policy.zip --out $D/synergies/$SIMPLIFIED.npz
fi
# Two policies trained on the simplified hand, their trials rolled out again on the authors'
# arm (`extract --params` with the arm): the previous pair's horizontal policy, and the fast
# recipe's 4 M-step one of results/longer_training; their own errors on the authors' arm beside.
mkdir -p $D/own_plane
for pair in previous_horizontal_authors_arm:results/simplified_arm/policies/original_horizontal.pt \
            longer_training_horizontal_authors_arm:results/longer_training/policies/original_horizontal.zip; do
  name=${pair%%:*}; policy=${pair#*:}
  [ -f $D/synergies/$name.npz ] || $S extract $policy --params "$params" --out $D/synergies/$name.npz
  [ -f $D/own_plane/$name.npz ] || $S evaluate $policy --params "$params" --out $D/own_plane/$name.npz
done
pairs=""
for h in $HORIZONTAL; do for s in $SAGITTAL; do pairs="$pairs $h:$s"; done; done
for h in $W128_HORIZONTAL; do for s in $W128_SAGITTAL; do pairs="$pairs $h:$s"; done; done
for h in $AVG25_HORIZONTAL; do for s in $AVG25_SAGITTAL; do pairs="$pairs $h:$s"; done; done
for h in $G1_HORIZONTAL; do for s in $G1_SAGITTAL; do pairs="$pairs $h:$s"; done; done
for s in shipped_sagittal $SAGITTAL; do pairs="$pairs previous_horizontal:$s"; done
pairs="$pairs previous_horizontal_authors_arm:s_raw_4m_ls13"
# Every horizontal repertory beside the same sagittal one, the shipped, to tell what sets the cells.
EVERY_HORIZONTAL="shipped_horizontal previous_horizontal previous_horizontal_authors_arm longer_training_horizontal_authors_arm $HORIZONTAL $SIMPLIFIED $FAST_8M $W128_HORIZONTAL"
for h in $EVERY_HORIZONTAL; do pairs="$pairs $h:shipped_sagittal"; done
cells() {  # cells H.npz S.npz DIR: the two paper cells of one pair of repertories, into DIR
  mkdir -p $3
  for cell in frontal:5:4 upper:5:5; do
    target=${cell%%:*}; lh=$(echo $cell | cut -d: -f2); ls=$(echo $cell | cut -d: -f3)
    out=$3/${target}__Lh${lh}_Ls${ls}.npz
    [ -f $out ] || $S generalize --repertory $1:$lh --repertory $2:$ls \
      --target-set $target --repeats 3 --seed 0 --params "$params" --out $out
  done
}
for pair in $pairs shipped_horizontal:previous_sagittal $SIMPLIFIED:s_raw_4m_ls13; do
  h=${pair%%:*}; s=${pair#*:}
  [ -f $(synergies $h) ] && [ -f $(synergies $s) ] || continue
  cells $(synergies $h) $(synergies $s) $D/${h}__$s
done
# Either horizontal repertory alone (L_h = 5, no sagittal synergy) on the new planes.
for h in shipped_horizontal previous_horizontal; do
  mkdir -p $D/$h
  for target in frontal upper; do
    out=$D/$h/${target}__Lh5_Ls0.npz
    [ -f $out ] || $S generalize --repertory $(synergies $h):5 --target-set $target --repeats 3 --seed 0 --params "$params" --out $out
  done
done
# Every horizontal repertory alone on its own plane (L_h = 5, the horizontal targets).
for h in $EVERY_HORIZONTAL; do
  out=$D/own_plane/${h}__horizontal_Lh5.npz
  [ -f $(synergies $h) ] && [ ! -f $out ] || continue
  $S generalize --repertory $(synergies $h):5 --target-set horizontal --repeats 3 --seed 0 --params "$params" --out $out
done
# The same torques factorised again from other NMF starts (results/recipe_search/payoff/nmf_starts.py;
# the extraction's own start is nndsvd): four horizontal X (the previous, the shipped, two of
# the seeds above) at L = 5 beside the shipped sagittal repertory, the shipped sagittal X at
# L = 4 and 5 beside the shipped horizontal one.
N=$D/nmf_starts
refit() { [ -f $N/$2__$4.npz ] || ${PY:-.venv/bin/python} results/recipe_search/payoff/nmf_starts.py $1 $N/$2 $3 $4; }
for start in nndsvda random0 random1 random2; do refit $(synergies previous_horizontal) previous_horizontal 5 $start; done
for start in nndsvda random0 random1 random2 random3 random4 random5 random6 random7; do refit $(synergies shipped_horizontal) shipped_horizontal 5 $start; done
for start in random0 random2; do refit $(synergies shipped_sagittal) shipped_sagittal 4,5 $start; done
for start in random0 random2 random3; do refit $(synergies h_fast_8m_seed10) h_fast_8m_seed10 5 $start; done
refit $(synergies h_raw_4m_ls13) h_raw_4m_ls13 5 random2
for f in $N/*__*.npz; do
  case $(basename $f) in
    *_sagittal__*) cells $(synergies shipped_horizontal) $f ${f%.npz} ;;
    *) cells $f $(synergies shipped_sagittal) ${f%.npz} ;;
  esac
done
.venv/bin/python results/recipe_search/payoff/payoff_table.py $D
