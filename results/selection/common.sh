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
