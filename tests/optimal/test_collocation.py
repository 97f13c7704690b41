"""The collocation core: exact quadrature and differentiation, constraint accumulation, the shared transcription base."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from gaitopt.optimal.collocation import Collocation, Constraints, DirectCollocation
from gaitopt.optimal.trajectory import Trajectory


def test_collocation_quadrature_exact():
    for scheme, exact_degree in (("legendre", 5), ("radau", 4)):
        c = Collocation(3, scheme)
        for k in range(exact_degree + 1):  # int_0^1 s^k ds through the interpolating polynomial
            assert c.B @ c.tau**k == pytest.approx(1.0 / (k + 1), abs=1e-12)
        # the derivative matrix differentiates cubics exactly: C[r, j] = l_r'(tau_j)
        assert np.allclose(c.C.T @ c.tau**3, 3 * c.tau**2)


def test_slopes_ends_and_continuity_of_a_polynomial():
    # x(t) = t^3 on 4 intervals of length h: slopes h x'(t_kj), ends x(t_k+1), continuity 0
    dc = DirectCollocation(4, 3, "legendre", 0.5)
    t = dc.times()
    X = ca.DM(t.reshape(1, -1) ** 3)
    tc = t[:, 1:].reshape(-1)
    assert np.allclose(np.asarray(dc.slopes(X)).ravel(), dc.h * 3 * tc**2)
    ends = dc.ends(X)
    assert np.allclose(np.asarray(ends).ravel(), (dc.h * np.arange(1, 5)) ** 3)
    assert np.allclose(np.asarray(dc.continuity(X, ends)), 0.0)
    assert dc.quadrature_weights() @ tc**5 == pytest.approx(2.0**6 / 6)


def test_trajectory_samples_the_polynomials():
    c = Collocation(3, "radau")
    N, T = 3, 1.5
    h = T / N
    t = (np.arange(N)[:, None] + c.tau[None, :]) * h
    Z = np.zeros((N, 4, 5))
    Z[..., 0], Z[..., 1], Z[..., 4] = t**2, -t, 2 * t
    tr = Trajectory(T, Z, c, 1)
    s = np.array([0.1, 0.7, 1.4])
    assert np.allclose(tr.theta(s), np.c_[s**2, -s]) and np.allclose(tr.dtheta(s), np.c_[2 * s, -np.ones(3)])
    assert np.allclose(tr.ddtheta(s)[:, 0], 2.0) and np.allclose(tr.pose(s)[:, 2], 2 * s)
    assert tr.final_pose()[2] == pytest.approx(2 * T)


def test_constraints_accumulate_in_order():
    x = ca.SX.sym("x", 3)
    g = Constraints()
    g.add(x[0:2], 0.0, 0.0)
    g.add(x[2], [-1.0], [np.inf])
    lo, hi = g.bounds()
    assert len(g) == 3 and lo.tolist() == [0.0, 0.0, -1.0] and hi.tolist() == [0.0, 0.0, np.inf]
    assert g.expr().shape == (3, 1)
