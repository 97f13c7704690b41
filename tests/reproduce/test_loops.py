"""Theorem 3.1 on the connection, and the gait from straight and the zero-curvature points the report designs with."""

import numpy as np
import pytest

from gaitopt import Swimmer
from gaitopt.errors import UserError
from gaitopt.inspection.design import zero_curvature_points
from gaitopt.physics.motion import loop46, simulate
from gaitopt.reproduce.loops import enclosed_rotation, gait_from_straight
from gaitopt.surrogate.sampled import sample_maps


def test_theorem_31_gait_from_straight_and_zero_points():
    sw = Swimmer(hydrodynamics="decoupled")
    t = np.linspace(0, 2 * np.pi, 721)
    beta_sim = simulate(sw, t, loop46())[-1, 2]
    assert enclosed_rotation(sw, loop46().theta(t)) == pytest.approx(beta_sim, rel=1e-4)
    # the report's kind of model (maps sampled with a reduced gap, as reproduce's geometry studies), not the
    # shared coarse surrogate: the from-straight design is tested on what the report designs with
    sur = sample_maps(sw, np.linspace(-2.9, 2.9, 13), min_gap=0.5 * sw.clearance).surrogate()
    path, period, info = gait_from_straight(sur, sw, 0.5)
    # enclosed_rotation is the chord trapezoid rule, O(h^2): 721 samples of this loop leave 6e-6
    th = path.theta(np.linspace(0, period, 7201))
    assert np.abs(th[0]).max() < 1e-12 and np.abs(th[-1]).max() < 1e-9
    assert enclosed_rotation(sur, th) == pytest.approx(0.5, abs=1e-6)
    assert np.all(sur.clearance(th) >= 0)
    with pytest.raises(UserError, match="straight shape"):
        gait_from_straight(sur, sw, 5.0)
    pts = zero_curvature_points(sur)
    assert pts
    for p in pts:
        g = sur.curvature(np.asarray(p["theta"]))
        assert abs(g[2]) < 1e-8 and abs(g[0]) < 1e-6
