#!/bin/sh
# The measurement of docs/performance.md, "Error maps in a fraction of the evaluations",
# from the repository root: a few paper-rule cells (bit equality with results/simplified_arm/paper), a
# block of paper-rule cells batched as a map is (the paper rule's seconds per step in this
# run), the four maps under converged + neighbour, the report.
set -e
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1
PY=${PY:-.venv/bin/python}
# Stretches resume: the paper cells and block are measured once, each map goes on from its
# partial file. The wall times are only comparable with nothing else running beside them.
[ -f bench/results/map_rules/paper_cells.json ] || $PY bench/map_rules.py paper-cells frontal:5,4 upper:5,5 sagittal:8,7
[ -f bench/results/map_rules/paper_block.json ] || $PY bench/map_rules.py paper-block frontal 4,5 2,3,4,5,6
$PY bench/map_rules.py maps frontal upper horizontal sagittal
$PY bench/map_rules.py report
