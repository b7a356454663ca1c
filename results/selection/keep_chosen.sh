#!/bin/sh
# Keep the chosen pair's weights in git (read from <arm>/selection.json): the snapshot files
# of the two chosen candidates, copied from the store into <arm>/chosen/<plane>.pt and its
# sidecar (<plane>.json: the config and steps), with their sha256 in <arm>/chosen/SHA256SUMS;
# a candidate whose run's weights are not in the store is named and left out.
# The store is lost with the machine, and a run trained again reproduces its weights only
# on the CPU model it was trained on, so the chosen ones are kept as soon as they are known.
#   sh results/selection/keep_chosen.sh [ARM]
. results/selection/common.sh
ARM=${1:-original}
mkdir -p $DIR/$ARM/chosen
for plane in horizontal sagittal; do
  name=$($PY -c "import json,sys; print(json.load(open('$DIR/$ARM/selection.json'))['chosen'][sys.argv[1]])" $plane)
  run=${name%@*}; steps=${name#*@}
  src=$STORE/$ARM/$run/snapshots/step-$(printf %012d $steps)
  [ -f $src.pt ] || { echo "$plane: $name is not in the store (train its run: RUNS='$ARM | $run' sh $DIR/train_candidates.sh)"; continue; }
  cp $src.pt $DIR/$ARM/chosen/$plane.pt
  cp $src.json $DIR/$ARM/chosen/$plane.json
  echo "$plane: $name"
done
(cd $DIR/$ARM/chosen && sha256sum $(ls *.pt *.json) > SHA256SUMS)
