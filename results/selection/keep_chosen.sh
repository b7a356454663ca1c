#!/bin/sh
# Keep the chosen pair's weights in git (read from <arm>/selection.json): the snapshot files
# of the two chosen candidates, copied from the store into <arm>/chosen/<plane>.pt and its
# sidecar (<plane>.json: the config and steps), with their sha256 in <arm>/chosen/SHA256SUMS.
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
  cp $src.pt $DIR/$ARM/chosen/$plane.pt
  cp $src.json $DIR/$ARM/chosen/$plane.json
  echo "$plane: $name"
done
(cd $DIR/$ARM/chosen && sha256sum horizontal.pt horizontal.json sagittal.pt sagittal.json > SHA256SUMS)
