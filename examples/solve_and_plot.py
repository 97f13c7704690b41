"""Solve a gait problem from Python, check it with the direct BEM, and plot it.

The problem is a dict with the keys of a problem file (docs/problem-files.md): here the shipped
rotate_pi4 with one start instead of eight and a coarser output grid, so it runs in seconds.  The optimum
is re-simulated with the direct boundary-element connection (``Solution.verify``) and drawn on
the curvature map.  Writes gait.csv/json/npz/mat/png under $GAITOPT_EXAMPLE_OUT (default: a new
temporary folder).  About 10 s.
"""

import os
import tempfile
from pathlib import Path

from gaitopt import Problem, solve_problem, surrogate_for
from gaitopt.io.shipped import resolve_problem
from gaitopt.io.toml import read_toml

out = Path(os.environ.get("GAITOPT_EXAMPLE_OUT") or tempfile.mkdtemp(prefix="gaitopt_example_"))

# the shipped problem (gaitopt problems lists them), made smaller; a dict of your own works the same
settings = read_toml(resolve_problem("rotate_pi4"))
settings["solver"]["starts"] = 1
settings["verify"] = {"samples": 161}
problem = Problem.from_dict(settings, source="rotate_pi4 (example)")

solution = solve_problem(problem, surrogate_for(problem.swimmer), workers=1, progress=None)
solution.verify()                        # direct-BEM re-simulation of the optimal gait
print(solution.summary())

paths = solution.export(out)             # gait.csv/json/npz/mat, gait.png (the loop on the curvature map), ipopt.log
print(f"wrote {', '.join(sorted(p.name for p in paths.values()))} to {out}")

assert solution.success and solution.passed, solution.summary()
assert abs(solution.achieved_bem[2] - problem.target.beta) < problem.verify.rotation_tol
