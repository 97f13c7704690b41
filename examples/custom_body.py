"""An optimal gait for a body of your own: stubbier links with a wider hinge gap.

There is no shipped table for this body, so the example samples a small spline surrogate of
its connection directly (``sampled_surrogate``: a coarse grid, decoupled hydrodynamics, so it
takes seconds; for coupled hydrodynamics or real work build a table: ``gaitopt table build``).
The optimum is checked with the direct model of the same body.  Writes gait files under
$GAITOPT_EXAMPLE_OUT (default: a new temporary folder).  About 10 s.
"""

import os
import tempfile
from pathlib import Path

from gaitopt import Problem, sampled_surrogate, solve_problem

out = Path(os.environ.get("GAITOPT_EXAMPLE_OUT") or tempfile.mkdtemp(prefix="gaitopt_example_"))

problem = Problem.from_dict(
    {
        "name": "custom_body",
        "objective": "path",
        "swimmer": {"links": 3, "aspect_ratio": 6, "hinge_gap": 3, "hydrodynamics": "decoupled"},
        "gait": {"period": "2*pi", "intervals": 30, "theta_max": 2.4},
        "target": {"beta": "pi/6"},
        "solver": {"starts": 2},
        "verify": {"samples": 161},
    },
    source="custom_body (example)",
)
body = problem.swimmer
print(f"body: a = {body.semi_major}, b = {body.semi_major / body.aspect_ratio:g}, hinge gap {body.hinge_gap}, "
      f"clearance {body.clearance:g}, {body.hydrodynamics}")

surrogate = sampled_surrogate(body, limit=2.5, step=0.2)  # covers the shape box |theta_i| <= 2.4
solution = solve_problem(problem, surrogate, workers=1, progress=None)
solution.verify()                      # the direct (decoupled) model of this body
print(solution.summary())
solution.export(out)
print(f"wrote the gait files to {out}")

assert solution.success and solution.passed, solution.summary()
