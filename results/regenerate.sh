#!/usr/bin/env bash
# Regenerate everything in results/ (run from the repository root after `pip install .`).
# Every command names results/ with --out: by default they write gaitopt-out/ (git-ignored).
# Single-threaded BLAS: faster for the small dense solves on small machines.
set -euo pipefail
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MPLBACKEND=Agg
python benchmarks/bem_convergence.py                      # results/bem_convergence.md
python benchmarks/paper_rotations.py                      # results/paper_rotations.md
gaitopt table check --samples 600 --seed 1 --out results  # results/surrogate_accuracy.md
python benchmarks/bench_surrogate.py                      # results/bench_surrogate.md
for p in rotate_pi4 rotate_pi2_from_straight sideways segment rotate_pi4_2link \
         rotate_pi2_from_straight_2link rotate_pi4_energy rotate_pi4_torque; do
  gaitopt solve "problems/$p.toml" --out "results/$p"     # results/<problem>/
done
for p in rotate_pi4 rotate_pi2_from_straight sideways rotate_pi4_2link \
         rotate_pi2_from_straight_2link sideways_2link; do
  [ -f "problems/$p.toml" ] && gaitopt compare "problems/$p.toml" --out "results/compare_$p"   # results/compare_<problem>/
done
for p in problems/track_*.toml; do
  gaitopt track "$p" --out "results/$(basename "$p" .toml)"   # results/track_<name>/ (name = the file's stem)
done
gaitopt solve problems/forward_efficiency.toml --out results/forward_efficiency   # the efficiency objective
# N-link chains (the direct BEM in the optimiser's loop; ~12 min per 4-link start, longer for 5 links)
for p in rotate_pi4_4link rotate_pi4_5link sideways_4link rotate_pi4_fish; do
  gaitopt solve "problems/$p.toml" --out "results/$p"     # results/<problem>/
done
gaitopt chains --links 2,3,4,5 --starts 1 --out results/chains   # results/chains/chains.md: cost of pi/4 against N
python -c "from gaitopt.physics.chain import compare_frames as c; from gaitopt.io.atomic import write_json; \
write_json('results/frames/frames.json', {h: c(h) for h in ('decoupled', 'coupled')})"   # min-perturbation frame
gaitopt reproduce --out results                           # results/REPORT.md, results/report/
python benchmarks/run.py                                  # results/benchmarks.md/.json
