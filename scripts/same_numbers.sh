#!/bin/sh
# Do two source trees give the same numbers? Runs the same small pipeline on the base tree
# (its packages first on PYTHONPATH; the same interpreter, libraries and assets) and on this
# one, then compares every output byte for byte: an evaluation, two extractions and a
# search from the shipped policies, a short PPO run (its weights), and a smoke experiment
# (summary.json, maps, every .npz and every figure).
#   git archive <commit> --prefix=base/ | tar -x -C /tmp
#   sh scripts/same_numbers.sh /tmp/base [OUT]        (from the repository root; ~10 min on 2 cores)
set -e
BASE=$1; OUT=${2:-/tmp/same_numbers}
export OPENBLAS_NUM_THREADS=1
PY=.venv/bin/python
run() {  # run OUT_DIR PYTHONPATH
  o=$1; mkdir -p $o
  PYTHONPATH=$2 $PY -m synergy_cli evaluate assets/policies/original_horizontal.pt --target-set frontal --out $o/ev.npz > /dev/null
  PYTHONPATH=$2 $PY -m synergy_cli extract assets/policies/original_horizontal.pt --max-synergies 3 --out $o/ex_h.npz > /dev/null
  PYTHONPATH=$2 $PY -m synergy_cli extract assets/policies/original_sagittal.pt --max-synergies 3 --out $o/ex_s.npz > /dev/null
  PYTHONPATH=$2 $PY -m synergy_cli generalize --repertory $o/ex_h.npz:3 --repertory $o/ex_s.npz:2 --target-set upper \
    --generations 40 --repeats 1 --out $o/g.npz > /dev/null 2>&1
  PYTHONPATH=$2 $PY -m synergy_cli train --preset smoke --steps 3000 --seed 3 --params '{"torch_threads": 1}' --out $o/train > /dev/null 2>&1
  PYTHONPATH=$2 $PY -m synergy_cli experiment run --preset smoke --params '{"train_steps": 1000, "generations": 3, "grid_max": 1}' \
    --out $o/smoke > /dev/null 2>&1
}
rm -rf $OUT; mkdir -p $OUT
run $OUT/base "$BASE/shared:$BASE/cli:$BASE/services/api:$BASE/services/worker"
run $OUT/this ""
$PY - "$OUT" <<'EOF'
import sys, zipfile
from pathlib import Path
import numpy as np
out = Path(sys.argv[1])
base, this = out / "base", out / "this"
# Timing records (run.json, the policies' sidecars: wall times, dates) are not numbers of
# the method; SB3's zip keeps the wall-clock start in its "data" member, so of a policy the
# weights are compared.
timing = {"run.json", "policy.json"}
files = [p.relative_to(base) for p in sorted(base.rglob("*")) if p.is_file() and "checkpoints" not in p.parts and p.suffix in {".npz", ".json", ".png"}]
files = [f for f in files if f.name not in timing and "policies" not in f.parts]


def same(f: Path) -> bool:
    if f.suffix == ".npz":  # the arrays (map cells are saved in the order they finish), not the zip
        a, b = np.load(base / f), np.load(this / f)
        return sorted(a.files) == sorted(b.files) and all(np.array_equal(a[k], b[k]) for k in a.files)
    return (base / f).read_bytes() == (this / f).read_bytes()


differ = [str(f) for f in files if not same(f)]
weights = zipfile.ZipFile(base / "train" / "policy.zip").read("policy.pth") == zipfile.ZipFile(this / "train" / "policy.zip").read("policy.pth")
print(f"{len(files) - len(differ)} of {len(files)} outputs identical; trained weights identical: {weights}")
for f in differ:
    print("differs:", f)
sys.exit(1 if differ or not weights else 0)
EOF
