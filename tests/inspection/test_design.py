"""Root-found inspection loops: rotation gaits (circle, from straight), zero-curvature points, sideways gaits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gaitopt.errors import UserError
from gaitopt.inspection.design import (
    circle_rotation_gait,
    rotation_gait_from_straight,
    sideways_gait,
    zero_curvature_points,
)
from gaitopt.inspection.report import simulate_gait
from gaitopt.physics.motion import simulate


def test_circle_root_finder_meets_target_in_simulation(body):
    sw, sur = body
    g = circle_rotation_gait(sur, math.pi / 4, swimmer=sw)
    assert g.params["clockwise"] and g.params["centre"] == [-1.5, 1.5]
    # the root is exact on the surrogate connection (Green's theorem); the curvature spline agrees
    assert g.design["predicted"]["beta_connection"] == pytest.approx(math.pi / 4, abs=1e-9)
    assert g.design["predicted"]["beta"] == pytest.approx(math.pi / 4, abs=5e-3)
    gait = simulate_gait(sw, g, 65)
    assert gait.poses[-1, 2] == pytest.approx(math.pi / 4, abs=5e-3)
    # a negative target reverses the circle
    g2 = circle_rotation_gait(sur, -math.pi / 4)
    assert not g2.params["clockwise"] and g2.params["radius"] == pytest.approx(g.params["radius"], rel=1e-8)


def test_rotation_from_straight_starts_straight_and_meets_target(body):
    sw, sur = body
    g = rotation_gait_from_straight(sur, math.pi / 2, swimmer=sw)
    assert np.abs(g.theta(0.0)).max() < 1e-14 and np.abs(g.theta(g.period)).max() < 1e-12
    gait = simulate_gait(sw, g, 65)
    assert gait.poses[-1, 2] == pytest.approx(math.pi / 2, abs=1e-2)
    # valid with exact ellipse distances along the whole loop
    d, _ = sw.min_gap(g.samples(401)[1])
    assert d >= sw.clearance
    # the loop reaches into the C region theta1 = -theta2 (theta1 < 0 < theta2)
    far = g.theta(0.5 * g.period)
    assert far[0] < -1.0 and far[1] > 1.0 and abs(far[0] + far[1]) < 1e-9


def test_unreachable_rotation_is_a_user_error(body):
    _, sur = body
    with pytest.raises(UserError, match="unreachable"):
        circle_rotation_gait(sur, 3.0)


def test_zero_curvature_points_are_zeros(body):
    _, sur = body
    pts = zero_curvature_points(sur)
    assert len(pts) >= 2
    for p in pts:
        gu, gv, gw = sur.curvature(np.array(p["theta"]))
        assert abs(gu) < 1e-8 and abs(gw) < 1e-8 and abs(gv) > 0.1
        assert p["clearance"] >= 0


def test_refined_sideways_gait_meets_target(body):
    sw, sur = body
    # refining the radius makes the surrogate simulation meet the lateral target exactly; the BEM
    # then differs by the (coarse) surrogate's error only
    g = sideways_gait(sur, 0.4, refine=True)
    assert simulate(sur, np.array([0.0, g.period]), g.path())[-1, 1] == pytest.approx(0.4, abs=1e-8)
    assert simulate_gait(sw, g, 65).poses[-1, 1] == pytest.approx(0.4, rel=0.02)
