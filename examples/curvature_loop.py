"""A hand-drawn shape loop on the curvature map: the motion it predicts (Stokes) and what the direct BEM gives.

The loop is a handful of points in the shape plane (theta1, theta2), as you would click them on
the map; a periodic cubic spline through them, run once in the period 2*pi, is the gait.  Its net
rotation is predicted from the curvature it encloses (Theorem 3.1: beta = -iint gamma_omega) on the
shipped table's surrogate, and checked by integrating s' = -s A(theta) theta' (eq. 2.11) with the
direct boundary-element connection.  Writes curvature_loop.png under $GAITOPT_EXAMPLE_OUT (default:
a new temporary folder).  About 10 s.
"""

import os
import tempfile
from pathlib import Path

import numpy as np

from gaitopt import Swimmer, simulate, surrogate_for
from gaitopt.inspection.loops import loop_samples
from gaitopt.inspection.stokes import predicted_motion
from gaitopt.plotting.common import new_figure, save_figure
from gaitopt.plotting.shape_space import curvature_map, shape_loop

out = Path(os.environ.get("GAITOPT_EXAMPLE_OUT") or tempfile.mkdtemp(prefix="gaitopt_example_"))
out.mkdir(parents=True, exist_ok=True)

swimmer = Swimmer()                      # the paper's three-link body, coupled hydrodynamics
surrogate = surrogate_for(swimmer)       # spline surrogate of A(theta) from the shipped table

# the loop, clockwise in the C-shape corner (theta1 < 0 < theta2), where gamma_omega > 0
points = np.array([[-1.6, 1.0], [-2.0, 1.4], [-1.9, 2.0], [-1.3, 1.9], [-1.0, 1.1]])
predicted = predicted_motion(surrogate, points)

# the gait: the same spline run once in T = 2 pi, integrated with the direct BEM
t = np.linspace(0.0, 2.0 * np.pi, 201)
shapes, _ = loop_samples(points, t.size - 1)
theta = np.vstack([shapes, shapes[:1]])  # closed: the last sample is the first
poses = simulate(swimmer, t, theta, rtol=1e-8)
beta_bem = float(poses[-1, 2])

print(f"predicted from the enclosed curvature: beta = {predicted['beta']:.5f} rad")
print(f"direct BEM simulation:                 beta = {beta_bem:.5f} rad, x = {poses[-1, 0]:.4f}, y = {poses[-1, 1]:.4f}")

fig = new_figure(size=(5.5, 4.5))
ax = fig.axes[0]
curvature_map(ax, surrogate, "omega", theta_max=2.6)
shape_loop(ax, theta, color="k")
ax.plot(*points.T, "ko")
ax.set_title(f"predicted beta {predicted['beta']:.4f}, BEM {beta_bem:.4f}")
save_figure(fig, out / "curvature_loop.png")
print(f"wrote {out / 'curvature_loop.png'}")

# Theorem 3.1 is exact for the rotation: the two differ only by the surrogate's error
assert predicted["beta"] > 0.05, predicted
assert abs(predicted["beta"] - beta_bem) < 2e-3 * abs(beta_bem) + 1e-4, (predicted["beta"], beta_bem)
