#!/bin/sh
# PPO runs that were not shipped. Session 6's longer runs, each the shipped run's recipe and
# seed (fast preset) on a longer schedule from scratch, 2 cores:
#   original_sagittal 16 M steps (shipped: 8 M), 2344 s: 1.130 cm on its plane (shipped 1.065);
#   shorter_horizontal 8 M steps (shipped: 2 M), 1097 s: 1.006 cm (shipped 0.934).
# Both earned a higher return G and missed by more (compare.json). train_policies.sh ships
# what it trains, so each result is moved here and the shipped policy put back (also if a
# step fails). Each run starts from scratch: a checkpoint left in runs/policies/<name>/ would
# be resumed, so the script refuses; the finished run is moved to runs/policies/<name>_<tag>/
# so that a later train_policies.sh <name> does not resume (and ship) it.
set -e
export OPENBLAS_NUM_THREADS=1
restore() { git checkout -- "assets/policies/$1.zip" "assets/policies/$1.json"; }
for run in original_sagittal:16000000 shorter_horizontal:8000000; do
  name=${run%%:*}; tag=$(( ${run#*:} / 1000000 ))m
  [ ! -e "runs/policies/$name" ] || { echo "runs/policies/$name exists: move it aside first"; exit 2; }
  trap "restore $name" EXIT
  sh scripts/train_policies.sh "$run"
  cp "assets/policies/$name.zip" "results/not_shipped/policies/${name}_$tag.zip"
  sed "s/\"policy_zip\": \"$name.zip\"/\"policy_zip\": \"${name}_$tag.zip\"/" \
    "assets/policies/$name.json" > "results/not_shipped/policies/${name}_$tag.json"
  restore "$name"; trap - EXIT
  mv "runs/policies/$name" "runs/policies/${name}_$tag"
done
# Session 8: the shipped original_sagittal run's recipe and budget (fast preset, 8 M steps
# from scratch) with seed 11 instead of the plan's 1, to see whether its 1.065 cm was the
# seed's: 2527 s on 2 cores, 1.062 cm (compare.json's original_sagittal_seed11).
.venv/bin/synergy train --preset fast --arm original --target-set sagittal --seed 11 \
  --steps 8000000 --resume --out runs/seed11/original_sagittal
.venv/bin/python -m synergy_core.training.shipped runs/seed11/original_sagittal original_sagittal_seed11 \
  "OPENBLAS_NUM_THREADS=1 synergy train --preset fast --arm original --target-set sagittal --seed 11 --steps 8000000 --resume --out runs/seed11/original_sagittal" \
  results/not_shipped/policies
.venv/bin/python results/not_shipped/compare.py > results/not_shipped/compare.json
# The arm transfer with the 8 M-step shorter_horizontal in place of the shipped one (the
# frontal map replayed from results/paper, the two transfer searches run; under a minute):
# shorter arm's synergies 1.054 cm on the original arm's frontal targets (shipped: 1.398).
mkdir -p runs/transfer_8m/maps
cp results/paper/maps/frontal_activations.npz runs/transfer_8m/maps/
trap "restore shorter_horizontal" EXIT
cp results/not_shipped/policies/shorter_horizontal_8m.zip assets/policies/shorter_horizontal.zip
cp results/not_shipped/policies/shorter_horizontal_8m.json assets/policies/shorter_horizontal.json
.venv/bin/synergy experiment run --preset fast --seed 0 --out runs/transfer_8m \
  --params '{"shipped_policies": true, "sweep_sets": ["frontal"], "arm_transfer": true}'
cp runs/transfer_8m/summary.json runs/transfer_8m/r2_curves.json runs/transfer_8m/run.json \
  results/not_shipped/transfer_shorter_horizontal_8m/
# Session 9: the shipped original_sagittal run's recipe, budget and seed (fast preset, 8 M
# steps, seed 1) with ReLU in place of tanh, the authors' command's activation: 1169 s on
# 2 cores, 1.699 cm and a lower G (compare.json's original_sagittal_relu).
.venv/bin/synergy train --preset fast --arm original --target-set sagittal --seed 1 \
  --steps 8000000 --resume --out runs/relu/original_sagittal --params '{"activation": "relu"}'
.venv/bin/python -m synergy_core.training.shipped runs/relu/original_sagittal original_sagittal_relu \
  "OPENBLAS_NUM_THREADS=1 synergy train --preset fast --arm original --target-set sagittal --seed 1 --steps 8000000 --resume --out runs/relu/original_sagittal --params '{\"activation\": \"relu\"}'" \
  results/not_shipped/policies
.venv/bin/python results/not_shipped/compare.py > results/not_shipped/compare.json
