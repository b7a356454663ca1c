# Sourced by this folder's commands (run from the repository root): the interpreters, the
# folder, and the store that keeps the candidates' weights out of git.
set -e
export OPENBLAS_NUM_THREADS=1
PY=${PY:-.venv/bin/python}
S=${SYNERGY:-.venv/bin/synergy}
DIR=results/selection
STORE=${SELECTION_STORE:-$HOME/.cache/synergy/selection}
