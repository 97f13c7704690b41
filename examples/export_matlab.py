"""Export a gait for MATLAB and sysplotter, and load both back.

The gait here is the paper's loop (4.6), sampled on a uniform grid; any gait works the same
(``Solution.gait`` of a solve, or ``gaitopt.read_gait_npz`` of a gait.npz).  It is written as
gait.csv/json/npz/mat (``write_gait``: gait.mat holds t, alpha1, alpha2, dalpha1, dalpha2, x, y,
beta as column vectors) and as a sysplotter shape-change file (``write_sysplotter``: alpha1,
alpha2 columns and a t row, as sysplotter's gait optimiser saves them; put it in sysplotter's
Shape_Changes folder).  Both are read back (scipy.io.loadmat, ``read_sysplotter``) and the
imported sysplotter gait is simulated with sysplotter's own spline.  Writes under
$GAITOPT_EXAMPLE_OUT (default: a new temporary folder).  About 5 s.
"""

import os
import tempfile
from pathlib import Path

import numpy as np
from scipy.io import loadmat

from gaitopt import Gait, Swimmer, simulate, write_gait
from gaitopt.io.sysplotter import read_sysplotter, write_sysplotter
from gaitopt.physics.motion import loop46

out = Path(os.environ.get("GAITOPT_EXAMPLE_OUT") or tempfile.mkdtemp(prefix="gaitopt_example_"))

swimmer = Swimmer(hydrodynamics="decoupled")      # fast; Swimmer() is the paper's coupled body
loop = loop46()
t = np.linspace(0.0, 2.0 * np.pi, 121)
theta = np.array([loop.theta(tk) for tk in t])
theta[-1] = theta[0]                              # exactly closed
dtheta = np.array([loop.dtheta(tk) for tk in t])
poses = simulate(swimmer, t, loop, rtol=1e-9)     # the middle link's pose (x, y, beta) along the gait
gait = Gait(t, theta, dtheta, poses)

paths = write_gait(out, gait, {"source": "the paper's loop (4.6)", "swimmer": swimmer.as_dict()})
sysplotter_file = write_sysplotter(out / "loop46_sysplotter.mat", gait.t, gait.theta)
print(f"wrote {', '.join(p.name for p in paths.values())} and {sysplotter_file.name} to {out}")

# MATLAB: load gait.mat  ->  plot(alpha1, alpha2); the same with scipy
mat = loadmat(paths["mat"])
assert mat["alpha1"].shape == (t.size, 1) and np.array_equal(mat["alpha1"][:, 0], gait.theta[:, 0])
assert np.array_equal(mat["beta"][:, 0], gait.poses[:, 2])

# sysplotter's file back, simulated through sysplotter's spline (periodic: first sample = last)
shape_change = read_sysplotter(sysplotter_file)
assert shape_change.closed and np.array_equal(shape_change.theta, gait.theta)
again = simulate(swimmer, shape_change.t, shape_change.spline(), rtol=1e-9)
print(f"net motion (x, y, beta): exported {np.round(poses[-1], 5).tolist()}, re-imported {np.round(again[-1], 5).tolist()}")
assert np.allclose(again[-1], poses[-1], atol=1e-3 * np.abs(poses[-1]).max())
