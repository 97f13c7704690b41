"""Enclosed curvature (Theorem 3.1) against simulated rotation, and its orientation."""

from __future__ import annotations

import numpy as np
import pytest

from gaitopt import ShapePath
from gaitopt.inspection.loops import LoopGait, circle_loop, loop_samples
from gaitopt.inspection.stokes import enclosed_curvature
from gaitopt.physics.motion import simulate


def _loops():
    ph = np.linspace(0.0, 1.0, 60, endpoint=False)
    a = 2 * np.pi * ph
    return {
        "paper (4.6), clockwise": circle_loop((-1.5, 1.5), 0.46),
        "circle, counter-clockwise": circle_loop((0.8, -0.4), 0.7, clockwise=False),
        # a wobbly polygon given as samples (not a LoopGait)
        "polygon": np.c_[-1.0 + 0.8 * np.cos(a) + 0.2 * np.cos(3 * a), 0.5 + 0.6 * np.sin(a)],
        # a figure eight: its lobes are traversed in opposite senses, so they count with opposite signs
        "figure eight": np.c_[-1.2 + 0.9 * np.sin(a), 1.2 + 0.5 * np.sin(2 * a)],
    }


@pytest.mark.parametrize("name", list(_loops()))
def test_enclosed_curvature_equals_simulated_rotation(body, name):
    sw, sur = body
    loop = _loops()[name]
    enc = enclosed_curvature(sur, loop)
    pts, _ = loop_samples(loop, 512)
    t = np.linspace(0.0, 1.0, 513)
    if isinstance(loop, LoopGait):
        path = loop.with_period(1.0).path()
    else:  # the same periodic spline through the samples that enclosed_curvature uses
        path = ShapePath.from_samples(np.linspace(0.0, 1.0, loop.shape[0] + 1), np.vstack([loop, loop[:1]]))
    # Theorem 3.1: beta = -iint gamma_omega (ccw-positive) ...
    # ... exactly, for the connection line integral on the same surrogate (eq. 3.2)
    beta_sur = simulate(sur, t, path, rtol=1e-12, atol=1e-14)[-1, 2]  # tight: the check is to 1e-8
    assert enclosed_curvature(sur, pts, method="connection") == pytest.approx(-beta_sur, abs=1e-8)
    # ... up to the splines' interpolation error, for the curvature-spline quadrature
    assert enc == pytest.approx(-beta_sur, abs=5e-3 * max(1.0, abs(beta_sur)))
    # ... and for the direct BEM connection of the swimmer the surrogate was sampled from
    beta_bem = simulate(sw, t, path)[-1, 2]
    assert enc == pytest.approx(-beta_bem, abs=1e-2 * max(1.0, abs(beta_bem)))
    assert abs(beta_bem) > 0.05  # each loop turns the body noticeably: the check has teeth


def test_orientation_flips_sign(body):
    _, sur = body
    cw = circle_loop((-1.5, 1.5), 0.46, clockwise=True)
    ccw = circle_loop((-1.5, 1.5), 0.46, clockwise=False)
    a, b = enclosed_curvature(sur, cw), enclosed_curvature(sur, ccw)
    assert a < 0 < b  # gamma_omega > 0 about (-1.5, 1.5); clockwise counts negative
    assert a == pytest.approx(-b, rel=1e-10)
    # a start point elsewhere on the loop does not change it (paper Fig. 6)
    shifted = circle_loop((-1.5, 1.5), 0.46, phase0=0.3)
    assert enclosed_curvature(sur, shifted) == pytest.approx(a, rel=1e-8)
