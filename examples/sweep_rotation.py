"""A sweep over the target: the optimal gait for several net rotations, each solve warm-started from the last.

One NLP (``GaitOCP``) is built for the problem; its target is a parameter, so every point of the
sweep reuses it (``solve_once(ocp, target=..., initial_guess=previous)``).  Writes sweep.csv
(beta, cost, status, surrogate rotation) and sweep.png (cost against beta) under
$GAITOPT_EXAMPLE_OUT (default: a new temporary folder).  About 10 s.
"""

import os
import tempfile
from pathlib import Path

import numpy as np

from gaitopt import Problem, surrogate_for
from gaitopt.io.atomic import write_csv
from gaitopt.optimal.multistart import solve_once
from gaitopt.optimal.nlp import GaitOCP
from gaitopt.plotting.common import new_figure, save_figure

out = Path(os.environ.get("GAITOPT_EXAMPLE_OUT") or tempfile.mkdtemp(prefix="gaitopt_example_"))

problem = Problem.from_dict(
    {"name": "sweep", "gait": {"intervals": 30}, "target": {"beta": 0.3}, "solver": {"starts": 1}}, source="sweep (example)"
)
ocp = GaitOCP(problem, surrogate_for(problem.swimmer))

rows, previous = [], None
for beta in np.linspace(0.3, 1.2, 4):
    sol = solve_once(ocp, target={"beta": float(beta)}, initial_guess=previous)
    rows.append({"beta": beta, "cost": sol.objective, "status": sol.status, "beta_surrogate": sol.achieved_surrogate[2]})
    print(f"beta = {beta:.2f}: path cost {sol.objective:.5f} ({sol.status}, {sol.iterations} it)")
    previous = sol if sol.success else previous

write_csv(out / "sweep.csv", rows)
fig = new_figure(size=(4.5, 3.5))
ax = fig.axes[0]
ax.plot([r["beta"] for r in rows], [r["cost"] for r in rows], "o-")
ax.set_xlabel("net rotation per cycle beta (rad)")
ax.set_ylabel("optimal path cost")
save_figure(fig, out / "sweep.png")
print(f"wrote sweep.csv, sweep.png to {out}")

costs = np.array([r["cost"] for r in rows])
assert all(r["status"] == "Solve_Succeeded" for r in rows), rows
assert np.all(np.diff(costs) > 0), costs                      # turning further costs more
assert all(abs(r["beta_surrogate"] - r["beta"]) < 1e-3 for r in rows), rows
