#!/bin/sh
# The paper's experiment on each built-in body beside the authors' torque-driven arm, with
# the fast preset: its PPO recipe and budgets at the experiment's seeds (horizontal 0,
# sagittal 1), then table 3's rows and the two new planes' error maps (frontal, upper)
# under the converged rule, no arm transfer (the question here is the body, not its size).
#   sh results/bodies/command.sh train BODY     the two policies side by side, one torch thread each
#   sh results/bodies/command.sh analyse BODY   synergies, maps, table 3 and figures from them
#   sh results/bodies/command.sh report BODY    the same from the map cells saved so far (the others blank)
# All resume: a training from its checkpoints, the maps from their saved cells.
set -e
export OPENBLAS_NUM_THREADS=1
step=$1; body=$2; out=results/bodies/$body
S=.venv/bin/synergy
mkdir -p $out
case $step in
train)
  for plane in horizontal:0 sagittal:1; do
    set_=${plane%%:*}; seed=${plane##*:}
    resume=""; [ -d $out/$set_/checkpoints ] && resume=--resume
    $S train --preset fast --seed $seed --target-set $set_ --body $body --params '{"torch_threads": 1}' $resume --out $out/$set_ \
      2>&1 | tr '\r' '\n' | grep -v '%|' > $out/$set_.log &
  done
  wait
  tail -n 1 $out/horizontal.log $out/sagittal.log;;
analyse|report)
  extra=""; [ $step = report ] && extra='"saved_cells_only": true, '
  $S experiment run --preset fast --seed 0 --body $body --out $out \
    --horizontal-policy $out/horizontal/policy.zip --sagittal-policy $out/sagittal/policy.zip \
    --params "{$extra\"arm_transfer\": false, \"sweep_sets\": [\"frontal\", \"upper\"]}" 2>&1 | tr '\r' '\n' | grep -v '%|' > $out/experiment.log
  tail -n 20 $out/experiment.log;;
*) echo "usage: $0 train|analyse|report BODY" >&2; exit 2;;
esac
