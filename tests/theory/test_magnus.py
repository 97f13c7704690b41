"""Magnus expansion (4.7)-(4.8) for s' = s xi, xi = -A theta': iterated integrals, coefficients, the bracket sign."""

import numpy as np
import pytest

from gaitopt import Swimmer
from gaitopt.physics import se2
from gaitopt.physics.motion import simulate
from gaitopt.theory.convergence import SIM_ATOL, SIM_RTOL, circle
from gaitopt.theory.magnus import iterated_integrals, magnus_coefficients, magnus_terms, net_twist, predict_small_loop

SW = Swimmer(hydrodynamics="decoupled")  # cheap, smooth; prediction and simulation use the same model
BASES = [(-1.5, 1.5), (0.8, 0.4)]


def _slope(eps, err):
    return np.polyfit(np.log(eps), np.log(err), 1)[0]


def test_iterated_integrals_of_circles():
    R, c, phi = 0.3, np.array([0.2, -0.1]), 0.7
    ccw = iterated_integrals(circle(c, R, phase=phi))
    cw = iterated_integrals(circle(c, R, phase=phi, clockwise=True))
    assert ccw.area == pytest.approx(np.pi * R**2, rel=1e-5)
    assert cw.area == pytest.approx(-np.pi * R**2, rel=1e-5)
    # closed loop: symmetric part of S2 vanishes; shuffle identities of level 3
    np.testing.assert_allclose(ccw.S2 + ccw.S2.T, 0.0, atol=1e-12)
    S3 = ccw.S3
    assert S3[0, 0, 1] == pytest.approx(S3[1, 0, 0], abs=1e-12)
    assert S3[0, 1, 0] == pytest.approx(-2 * S3[0, 0, 1], abs=1e-12)
    # first moment of the disc about the start point is (centre - start) * area
    start = c + R * np.array([np.cos(phi), np.sin(phi)])
    np.testing.assert_allclose(ccw.moment_start, (c - start) * np.pi * R**2, rtol=1e-4)
    np.testing.assert_allclose(ccw.moment(c), 0.0, atol=1e-9)
    np.testing.assert_allclose(ccw.centroid(), c, atol=1e-6)


def test_samples_and_callable_agree_and_validation():
    path = circle([-1.5, 1.5], 0.1, phase=0.3)
    t = np.linspace(0, 1, 2001)[:-1]
    p_call = predict_small_loop(SW, path, base=[-1.5, 1.5])
    p_samp = predict_small_loop(SW, path.theta(t), base=[-1.5, 1.5])
    np.testing.assert_allclose(p_samp.xi, p_call.xi, rtol=1e-4, atol=1e-8)
    np.testing.assert_allclose(p_call.pose, se2.exp(p_call.xi))
    # default base is the start point
    assert np.allclose(predict_small_loop(SW, path, order=2).base, path.theta(0.0))
    with pytest.raises(ValueError, match="order"):
        predict_small_loop(SW, path, order=4)
    with pytest.raises(ValueError, match="finite"):
        iterated_integrals(np.array([[0.0, 0.0], [np.nan, 1.0], [1.0, 0.0]]))
    with pytest.raises(ValueError, match="at least 3"):
        iterated_integrals(np.zeros((2, 2)))


def test_second_order_term_is_minus_area_times_curvature():
    base = np.array([-1.0, 0.8])
    p = predict_small_loop(SW, circle(base, 0.05), base=base, order=2)
    np.testing.assert_allclose(p.xi, -p.area * SW.curvature(base), rtol=1e-5)


def test_paper_sign_of_bracket_term_does_not_reach_fourth_order():
    """With the [A_i, F_jk] sign printed in (4.7) the error stays O(eps^3)."""
    eps = np.array([0.05, 0.025])
    base = np.array(BASES[0])
    ours, paper = [], []
    for r in eps:
        path = circle(base, r, phase=0.3)
        sim = net_twist(simulate(SW, [0.0, 1.0], path, rtol=SIM_RTOL, atol=SIM_ATOL))
        p = predict_small_loop(SW, path, base=base, samples=2048)
        alt = magnus_terms(p.coefficients, p.integrals, bracket_sign=-1.0)
        ours.append(np.linalg.norm(sim - p.xi))
        paper.append(np.linalg.norm(sim - alt[2] - alt[3]))
    assert _slope(eps, paper) < 3.3
    assert _slope(eps, ours) > 3.6
    assert paper[-1] > 5 * ours[-1]


def test_curvature_sources_agree_for_a_swimmer():
    c1 = magnus_coefficients(SW, [0.3, -0.6], source="connection")
    c2 = magnus_coefficients(SW, [0.3, -0.6], source="curvature")
    np.testing.assert_allclose(c1.gamma, c2.gamma, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(c1.dgamma, c2.dgamma, rtol=1e-4, atol=1e-6)
    with pytest.raises(ValueError, match="source"):
        magnus_coefficients(SW, [0.0, 0.0], source="table")
