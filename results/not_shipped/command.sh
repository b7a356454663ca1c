#!/bin/sh
# Made on the simplified hand (ArmParams geometry "simplified"), the default then; results/simplified_arm/README.md.
# PPO runs that were not shipped. The longer runs, each the shipped run's recipe and
# seed (fast preset) on a longer schedule from scratch, 2 cores:
#   original_sagittal 16 M steps (shipped: 8 M), 2344 s: 1.130 cm on its plane (shipped 1.065);
#   shorter_horizontal 8 M steps (shipped: 2 M), 1097 s: 1.006 cm (shipped 0.934).
# Both earned a higher return G and missed by more (compare.json). train_policies.sh ships
# what it trains, so each result is moved here and the shipped policy put back (also if a
# step fails). Each run starts from scratch: a checkpoint left in runs/policies/<name>/ would
# be resumed, so the script refuses; the finished run is moved to runs/policies/<name>_<tag>/
# so that a later train_policies.sh <name> does not resume (and ship) it.
set -e
# A record of what ran, not a command to rerun from this checkout: it swaps files in assets/policies, which holds the authors' hand's policies now.
[ "${RERUN_ARCHIVED:-}" = 1 ] || { echo "$0 is archived (results/simplified_arm/README.md); RERUN_ARCHIVED=1 runs it anyway" >&2; exit 2; }
export OPENBLAS_NUM_THREADS=1
restore() { git checkout -- "assets/policies/$1.pt" "assets/policies/$1.json" assets/policies/SHA256SUMS; }
for run in original_sagittal:16000000 shorter_horizontal:8000000; do
  name=${run%%:*}; tag=$(( ${run#*:} / 1000000 ))m
  [ ! -e "runs/policies/$name" ] || { echo "runs/policies/$name exists: move it aside first"; exit 2; }
  trap "restore $name" EXIT
  sh scripts/train_policies.sh "$run"
  cp "assets/policies/$name.pt" "results/not_shipped/policies/${name}_$tag.pt"
  sed "s/\"weights\": \"$name.pt\"/\"weights\": \"${name}_$tag.pt\"/" \
    "assets/policies/$name.json" > "results/not_shipped/policies/${name}_$tag.json"
  .venv/bin/python -m synergy_core.training.shipped --sums results/not_shipped/policies
  restore "$name"; trap - EXIT
  mv "runs/policies/$name" "runs/policies/${name}_$tag"
done
# Variants of the shipped original_sagittal run (fast preset, 8 M steps from scratch), each
# trained into runs/<tag>/ and kept as policies/original_sagittal_<tag> with its command:
# - seed 11 instead of the plan's 1, to see whether its 1.065 cm was the seed's:
#   2527 s on 2 cores, 1.062 cm (compare.json's original_sagittal_seed11);
# - ReLU in place of tanh, the authors' command's activation: 1169 s on 2 cores,
#   1.699 cm and a lower G (compare.json's original_sagittal_relu).
variant() {  # TAG 'EXTRA ARGS': the command is run as written and recorded as run
  cmd="synergy train --preset quick --arm original --target-set sagittal --steps 8000000 --resume --out runs/$1/original_sagittal $2"
  eval ".venv/bin/$cmd"
  .venv/bin/python -m synergy_core.training.shipped "runs/$1/original_sagittal" "original_sagittal_$1" \
    "OPENBLAS_NUM_THREADS=1 $cmd" results/not_shipped/policies
}
variant seed11 "--seed 11"
variant relu "--seed 1 --params '{\"activation\": \"relu\"}'"
.venv/bin/python scripts/analysis/compare_not_shipped.py > results/not_shipped/compare.json
# The arm transfer with the 8 M-step shorter_horizontal in place of the shipped one (the
# frontal map replayed from results/paper, the two transfer searches run; under a minute):
# shorter arm's synergies 1.054 cm on the original arm's frontal targets (shipped: 1.398).
mkdir -p runs/transfer_8m/maps
cp results/paper/maps/frontal_activations.npz runs/transfer_8m/maps/
trap "restore shorter_horizontal" EXIT
cp results/not_shipped/policies/shorter_horizontal_8m.pt assets/policies/shorter_horizontal.pt
sed 's/"weights": "shorter_horizontal_8m.pt"/"weights": "shorter_horizontal.pt"/' \
  results/not_shipped/policies/shorter_horizontal_8m.json > assets/policies/shorter_horizontal.json
.venv/bin/python -m synergy_core.training.shipped --sums
.venv/bin/synergy experiment run --preset fast --seed 0 --out runs/transfer_8m \
  --params '{"shipped_policies": true, "sweep_sets": ["frontal"], "arm_transfer": true}'
cp runs/transfer_8m/summary.json runs/transfer_8m/r2_curves.json runs/transfer_8m/run.json \
  results/not_shipped/transfer_shorter_horizontal_8m/
