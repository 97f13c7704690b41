"""Jets of the surrogate's splines (values and partial derivatives) against CasADi's derivatives of the same splines."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from scipy.interpolate import BSpline

from gaitopt.surrogate.jets import Basis, basis_derivatives, leibniz, multi_indices, rotate_jet, taylor
from gaitopt.surrogate.splines import GridSpline, Patch, PatchedSpline


def _casadi_jet(f: ca.Function, pts: np.ndarray, order: int) -> np.ndarray:
    """CasADi's partial derivatives of ``f`` (theta -> m) up to ``order`` at ``pts``: (n, P, m)."""
    x = ca.MX.sym("x", 2)
    exprs = {(0, 0): f(x)}
    for a, b in multi_indices(order)[1:]:
        base = exprs[(a - 1, b)] if a else exprs[(a, b - 1)]
        exprs[(a, b)] = ca.jacobian(base, x)[:, 0 if a else 1]
    fun = ca.Function("jet", [x], [exprs[ab] for ab in multi_indices(order)])
    return np.stack([np.stack([np.asarray(v).ravel() for v in fun(p)]) for p in pts], axis=1)


def test_basis_derivatives_match_scipy():
    t = np.r_[[0.0] * 4, np.sort(np.random.default_rng(0).uniform(0, 1, 7)), [1.0] * 4]
    x = np.linspace(0.0, 1.0, 57)
    span, ders = basis_derivatives(t, x, 3)
    fast = Basis(t).derivatives(x, 3)
    assert np.array_equal(fast[0], span)
    for r in range(t.size - 4):  # every basis function, every derivative, against scipy's
        c = np.zeros(t.size - 4)
        c[r] = 1.0
        local = span - 3 + np.arange(4)[:, None] == r  # (4, P): where basis r is one of the four
        for n in range(4):
            ref = BSpline(t, c, 3)(x, nu=n)
            mine = np.where(local.T, ders[n], 0.0).sum(axis=1)
            assert np.allclose(mine, ref, atol=1e-9 * max(1.0, np.abs(ref).max()))
            assert np.allclose(np.where(local.T, fast[1][n], 0.0).sum(axis=1), ref, atol=1e-9 * max(1.0, np.abs(ref).max()))


def test_patched_spline_jet_matches_casadi():
    rng = np.random.default_rng(1)
    g = np.linspace(-2.0, 2.0, 12)
    base = GridSpline(g, g, rng.normal(size=(12, 12, 2)))
    pq = np.linspace(-1.5, 1.5, 10), np.linspace(-1.0, 1.0, 9)
    patch = Patch(*pq, rng.normal(size=(10, 9, 2)), (-1.2, -0.6, 0.6, 1.2), (-0.8, -0.3, 0.3, 0.8))
    spline = PatchedSpline(base, [patch])
    pts = np.vstack([rng.uniform(-1.8, 1.8, (30, 2)), rng.uniform(-0.4, 0.4, (30, 2))])  # some inside the patch
    jet = spline.jet(pts, 3)
    ref = _casadi_jet(spline.casadi("f"), pts, 3)
    scale = np.abs(ref).max(axis=(1, 2), keepdims=True) + 1.0
    assert np.max(np.abs(jet - ref) / scale) < 1e-9
    assert np.allclose(jet[0], spline(pts), atol=1e-12)  # the numpy face's values and slopes
    assert np.allclose(jet[1], spline(pts, dx=1), atol=1e-10)


def test_jet_algebra():
    x = np.array([3.0, 1.0, 0.0, 0.0, 0.0, 0.0])[:, None]  # f = x at x = 3 (order 2)
    y = np.array([2.0, 0.0, 1.0, 0.0, 0.0, 0.0])[:, None]  # g = y at y = 2
    assert leibniz(x, y, 2).ravel().tolist() == [6.0, 2.0, 3.0, 0.0, 1.0, 0.0]  # x y
    # p = y - x, q = x + y as functions of theta = (x, y): the jet of f(p, q) = p in theta
    p_in_pq = np.array([1.0, 1.0, 0.0, 0.0, 0.0, 0.0])[:, None]
    assert rotate_jet(p_in_pq, 2).ravel().tolist() == [1.0, -1.0, 1.0, 0.0, 0.0, 0.0]
    assert taylor([1.0, 2.0, 3.0, 4.0, 5.0, 6.0], (0.1, 0.2), 2) == pytest.approx(1.0 + 0.2 + 0.6 + 0.02 + 0.1 + 0.12, abs=1e-15)
