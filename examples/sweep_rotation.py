"""A sweep over the target: the optimal gait for several net rotations, each solve warm-started from its neighbour.

``gaitopt.optimal.sweep`` sets a problem-file key (here ``target.beta``) to each value of a range,
validates every point as the problem file would be, solves the first with a multistart and every
next one from its neighbour's solution on the same built NLP (the target is an NLP parameter),
and verifies each with the direct BEM.  The command line does the same:
``gaitopt sweep rotate_pi4 --set target.beta=0.3:1.2:4``.  Writes sweep.csv, sweep.json,
sweep.png (cost against beta) and one gait folder per point under $GAITOPT_EXAMPLE_OUT (default:
a new temporary folder).  About 20 s.
"""

import os
import tempfile
from pathlib import Path

import numpy as np

from gaitopt.optimal.sweep import parse_axis, solve_sweep, sweep_points

out = Path(os.environ.get("GAITOPT_EXAMPLE_OUT") or tempfile.mkdtemp(prefix="gaitopt_example_"))

problem = {"name": "sweep", "gait": {"intervals": 30}, "target": {"beta": 0.3}, "solver": {"starts": 1}}
axes = [parse_axis("target.beta=0.3:1.2:4")]
result = solve_sweep(sweep_points(problem, axes, source="sweep (example)"), axes, progress=None)

rows = result.rows()
for r in rows:
    print(f"beta = {r['target.beta']:.2f}: path cost {r['cost']:.5f} ({r['status']}, {r['iterations']} it, "
          f"{r['start']} start), BEM beta = {r['beta']:.5f}")
result.export(out)
print(f"wrote sweep.csv, sweep.json, sweep.png and {len(rows)} gait folders to {out}")

costs = np.array([r["cost"] for r in rows])
assert result.passed, [result.line(i) for i in range(len(rows))]  # converged, and the BEM meets each target
assert np.all(np.diff(costs) > 0), costs                           # turning further costs more
assert [r["start"] for r in rows] == ["cold", "warm", "warm", "warm"], rows
