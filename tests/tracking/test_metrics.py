"""Piecewise simulation of a planned shape path (restarts at its kinks) against one integration."""

from __future__ import annotations

import numpy as np

from gaitopt import Swimmer
from gaitopt.physics.motion import simulate
from gaitopt.tracking.family import plan_adiabatic
from gaitopt.tracking.metrics import simulate_piecewise

#: the decoupled swimmer of the coarse surrogate (tests/conftest.py)
SW = Swimmer(hydrodynamics="decoupled")


def test_simulate_piecewise_matches_one_integration(fit, gentle_path):
    path = gentle_path
    plan = plan_adiabatic(path, fit, SW)
    t = np.linspace(0, 8, 17)
    a = simulate_piecewise(SW, t, plan.shape_path(), plan.t, plan.start, rtol=1e-9)
    b = simulate(SW, t, plan.shape_path(), s0=plan.start, rtol=1e-9)
    assert np.count_nonzero((plan.t > 0) & (plan.t < 8)) >= 3  # several restarts
    np.testing.assert_allclose(a, b, atol=1e-5)
