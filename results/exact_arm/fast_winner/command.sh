#!/bin/sh
# The `fast` preset's recipe (the recipe search's winner: 8 M steps, the last tenth averaged, a
# discount of 1) at the six shipped policies' seeds, and what its original-arm pair gives at
# table 3's paper cells. From the repository root; every step skips what is already there.
# 1. The six, two lanes of one torch thread each (about 70 min on 2 cores), shipped into
#    policies/ with their sidecars; the original arm's two are the search's own seed-0 and
#    seed-1 lines, trained again (policies are not in git). On the AMD EPYC they first ran on,
#    they gave their committed learning curves and evaluations again, bit for bit.
#      RECIPE=raw_ls13_w128_8m_lsf46_avg10_g1 SHIP=results/exact_arm/fast_winner/policies sh results/exact_arm/command.sh
# 2. Each policy's synergies on its own plane (synergies/<name>.npz: W, H and R² for L = 1..8).
# 3. Table 3's paper cells from the original pair, both hand readings (as results/exact_arm/table3_cells).
# 4. Which repertory moves the cells: each of the pair's repertories beside the shipped
#    pair's other one, and each alone on its own plane (L_h = 5 horizontal, L_s = 4 sagittal);
#    500 generations from 0, 3 repeats x 8 targets, seed 0, our hand reading.
#   sh results/exact_arm/fast_winner/command.sh
set -e
export OPENBLAS_NUM_THREADS=1
S=${SYNERGY:-.venv/bin/synergy}
D=results/exact_arm/fast_winner
RECIPE=raw_ls13_w128_8m_lsf46_avg10_g1 SHIP=$D/policies sh results/exact_arm/command.sh
mkdir -p $D/synergies
for p in $D/policies/*.pt; do
  name=$(basename $p .pt)
  [ -f $D/synergies/$name.npz ] || $S extract $p --out $D/synergies/$name.npz
done
mkdir -p $D/table3_cells   # the original pair's synergies, extracted once (the same bytes)
for set_ in horizontal sagittal; do
  [ -f $D/table3_cells/${set_}_synergies.npz ] || cp $D/synergies/original_$set_.npz $D/table3_cells/${set_}_synergies.npz
done
POLICIES=$D/policies OUT=$D/table3_cells sh results/exact_arm/table3_cells/command.sh
params='{"arm": {"geometry": "authors"}}'
NEW=$D/table3_cells; SHIPPED=results/exact_arm/table3_cells
search() {  # out target-set repertory...
  out=$1; target=$2; shift 2
  [ -f $out ] || $S generalize "$@" --target-set $target --repeats 3 --seed 0 --params "$params" --out $out
}
mkdir -p $D/crossed
for cell in frontal:5:4 upper:5:5; do
  target=${cell%%:*}; lh=$(echo $cell | cut -d: -f2); ls=$(echo $cell | cut -d: -f3)
  search $D/crossed/${target}__fast_horizontal__shipped_sagittal.npz $target \
    --repertory $NEW/horizontal_synergies.npz:$lh --repertory $SHIPPED/sagittal_synergies.npz:$ls
  search $D/crossed/${target}__shipped_horizontal__fast_sagittal.npz $target \
    --repertory $SHIPPED/horizontal_synergies.npz:$lh --repertory $NEW/sagittal_synergies.npz:$ls
done
for pair in horizontal:5 sagittal:4; do
  set_=${pair%%:*}; l=${pair#*:}
  search $D/crossed/${set_}__fast_${set_}_alone.npz $set_ --repertory $NEW/${set_}_synergies.npz:$l
  search $D/crossed/${set_}__shipped_${set_}_alone.npz $set_ --repertory $SHIPPED/${set_}_synergies.npz:$l
done
# 5. Another sagittal draw of the recipe, the search's seed-11 line (its policy.zip is not in
#    git: rm results/recipe_search/$S11/summary.json, then THREADS=1 sh
#    results/recipe_search/command.sh $S11, which gives its committed records again), beside
#    the pair's horizontal repertory and the shipped one.
S11=s_raw_ls13_w128_8m_lsf46_avg10_g1_seed11
if [ -f results/recipe_search/$S11/policy.zip ]; then
  [ -f $D/synergies/$S11.npz ] || $S extract results/recipe_search/$S11/policy.zip --out $D/synergies/$S11.npz
  for cell in frontal:5:4 upper:5:5; do
    target=${cell%%:*}; lh=$(echo $cell | cut -d: -f2); ls=$(echo $cell | cut -d: -f3)
    for h in fast:$NEW shipped:$SHIPPED; do
      search $D/crossed/${target}__${h%%:*}_horizontal__$S11.npz $target \
        --repertory ${h#*:}/horizontal_synergies.npz:$lh --repertory $D/synergies/$S11.npz:$ls
    done
  done
fi
${PY:-.venv/bin/python} results/exact_arm/fast_winner/fast_winner_table.py $D
