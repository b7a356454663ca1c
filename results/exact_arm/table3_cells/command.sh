#!/bin/sh
# Table 3 at the paper's cells, on the authors' arm, from the original arm's two shipped
# policies (POLICIES, default assets/policies: the pair the selection chose), under both hand readings
# (TaskParams.hand_reading): ours ("after_step", the default) and the authors' ("authors":
# the pose one step late, as their mujoco-py loop read it). The policies are the same under
# both; only the evaluation and the CMA-ES objective read the hand differently. Every
# search: 500 generations from 0, 3 repeats x 8 targets, seed 0 (the paper's rule). A row
# whose .npz is there is skipped, so the command resumes. From the repository root:
#   sh results/exact_arm/table3_cells/command.sh      # then table.md, from the saved .npz
# The same for the fast preset's six shipped before (results/exact_arm/fast_8m/README.md, in git history: results/README.md):
#   POLICIES=results/exact_arm/fast_8m/policies OUT=results/exact_arm/fast_8m/table3_cells sh results/exact_arm/table3_cells/command.sh
set -e
export OPENBLAS_NUM_THREADS=1
S=${SYNERGY:-.venv/bin/synergy}
D=${OUT:-results/exact_arm/table3_cells}
P=${POLICIES:-assets/policies}
for set_ in horizontal sagittal; do
  [ -f $D/${set_}_synergies.npz ] || $S extract $P/original_$set_.pt --out $D/${set_}_synergies.npz
done
for reading in after_step authors; do
  mkdir -p $D/$reading
  params="{\"arm\": {\"geometry\": \"authors\"}, \"task\": {\"hand_reading\": \"$reading\"}}"
  for target in frontal upper; do
    for set_ in horizontal sagittal; do
      out=$D/$reading/${target}__policy_$set_.npz
      [ -f $out ] || $S evaluate $P/original_$set_.pt --target-set $target --params "$params" --out $out
    done
  done
  for cell in frontal:5:4 frontal:5:0 frontal:0:8 upper:5:5 upper:8:0 upper:0:6; do
    target=${cell%%:*}; lh=$(echo $cell | cut -d: -f2); ls=$(echo $cell | cut -d: -f3)
    out=$D/$reading/${target}__Lh${lh}_Ls${ls}.npz
    reps=""
    [ $lh -gt 0 ] && reps="--repertory $D/horizontal_synergies.npz:$lh"
    [ $ls -gt 0 ] && reps="$reps --repertory $D/sagittal_synergies.npz:$ls"
    [ -f $out ] || $S generalize $reps --target-set $target --repeats 3 --seed 0 --params "$params" --out $out
  done
done
# Beside them, the combined cells from the previous policies' synergies (results/simplified_arm/paper's,
# trained on the simplified hand), searched on the authors' arm under our reading.
mkdir -p $D/previous_policies
params='{"arm": {"geometry": "authors"}}'
for cell in frontal:5:4 upper:5:5; do
  target=${cell%%:*}; lh=$(echo $cell | cut -d: -f2); ls=$(echo $cell | cut -d: -f3)
  out=$D/previous_policies/${target}__Lh${lh}_Ls${ls}.npz
  [ -f $out ] || $S generalize --repertory results/simplified_arm/paper/synergies/horizontal.npz:$lh --repertory results/simplified_arm/paper/synergies/sagittal.npz:$ls \
    --target-set $target --repeats 3 --seed 0 --params "$params" --out $out
done
.venv/bin/python results/exact_arm/table3_cells/table3_cells.py $D
