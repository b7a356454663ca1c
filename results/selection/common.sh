# Sourced by this folder's commands (run from the repository root): the interpreters, the
# folder, and the store that keeps the candidates' weights out of git.
set -e
export OPENBLAS_NUM_THREADS=1
PY=${PY:-.venv/bin/python}
S=${SYNERGY:-.venv/bin/synergy}
DIR=results/selection
STORE=${SELECTION_STORE:-$HOME/.cache/synergy/selection}
runs() {  # the tags of one target set's runs on arm $1 (runs.txt)
  grep -v '^#' $DIR/runs.txt | grep . | while IFS='|' read -r arm tag set_ rest; do
    [ "$(echo $arm)" = "$1" ] && [ "$(echo $set_)" = "$2" ] && echo $tag
  done
  true
}
# The test cells of an arm's pair, on the original arm: table 3's two paper cells for the
# original arm's, the arm transfer's cell (figure 7) for a shorter or longer arm's.
test_cells() { [ "$1" = original ] && echo "frontal:5:4 upper:5:5" || echo "frontal:4:4"; }
# Search a pair's test cells (test_cells) into <out>/<target>__Lh<L_h>_Ls<L_s>.txt (the
# error line), 3 repeats x 8 targets x 500 generations from 0, seed 0, on the original arm;
# a cell already written is kept.
#   test_pair ARM HORIZONTAL.npz SAGITTAL.npz OUT
test_pair() {
  mkdir -p $4
  for cell in $(test_cells $1); do
    target=${cell%%:*}; lh=$(echo $cell | cut -d: -f2); ls=$(echo $cell | cut -d: -f3)
    txt=$4/${target}__Lh${lh}_Ls${ls}.txt
    [ -s $txt ] || $S generalize --repertory $2:$lh --repertory $3:$ls \
      --target-set $target --repeats 3 --seed 0 --params '{"arm": {"geometry": "authors"}}' 2>/dev/null > $txt
  done
}
