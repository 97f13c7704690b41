#!/usr/bin/env bash
# Regenerate everything in results/ (run from the repository root after `pip install .`).
# Single-threaded BLAS: faster for the small dense solves on small machines.
set -euo pipefail
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MPLBACKEND=Agg
python benchmarks/bem_convergence.py                      # results/bem_convergence.md
python benchmarks/paper_rotations.py                      # results/paper_rotations.md
gaitopt table check --samples 600 --seed 1 --out results  # results/surrogate_accuracy.md
python benchmarks/bench_surrogate.py                      # results/bench_surrogate.md
for p in rotate_pi4 rotate_pi2_from_straight sideways segment rotate_pi4_2link \
         rotate_pi2_from_straight_2link rotate_pi4_energy rotate_pi4_torque; do
  gaitopt solve "problems/$p.toml"                        # results/<problem>/
done
for p in rotate_pi4 rotate_pi2_from_straight sideways rotate_pi4_2link \
         rotate_pi2_from_straight_2link sideways_2link; do
  [ -f "problems/$p.toml" ] && gaitopt compare "problems/$p.toml"   # results/compare_<problem>/
done
for p in problems/track_*.toml; do
  gaitopt track "$p"                                      # results/track_<name>/
done
gaitopt reproduce                                         # results/REPORT.md, results/report/
python benchmarks/run.py                                  # results/benchmarks.md/.json
