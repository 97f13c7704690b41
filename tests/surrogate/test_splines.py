"""The spline surrogate: numpy and CasADi faces agree; patches blend smoothly; accuracy vs the BEM."""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np
import pytest

from gaitopt import Swimmer
from gaitopt.physics.motion import simulate
from gaitopt.surrogate.accuracy import accuracy_shapes
from gaitopt.surrogate.build import build_table
from gaitopt.surrogate.sampling import sample_physics
from gaitopt.surrogate.splines import Bump, GridSpline, Patch, PatchedSpline, Surrogate, rotated, unrotated
from gaitopt.surrogate.store import DATA_DIR
from gaitopt.surrogate.table import Table


def _field(th):
    x, y = th[..., 0], th[..., 1]
    return np.stack([np.sin(3 * x) * np.cos(2 * y), x**2 * y + 0.3 * y**3], axis=-1)


def test_gridspline_faces_agree_with_derivatives():
    g1, g2 = np.linspace(-1, 1, 13), np.linspace(-0.5, 1.5, 11)
    T = np.stack(np.meshgrid(g1, g2, indexing="ij"), -1)
    s = GridSpline(g1, g2, _field(T))
    f = s.casadi("f")
    x = ca.MX.sym("x", 2)
    J = ca.Function("J", [x], [ca.jacobian(f(x), x)])
    H = ca.Function("H", [x], [ca.hessian(f(x)[0], x)[0]])
    rng = np.random.default_rng(0)
    P = np.c_[rng.uniform(-1, 1, 40), rng.uniform(-0.5, 1.5, 40)]
    np.testing.assert_allclose(s(P), np.array([np.array(f(p)).ravel() for p in P]), rtol=0, atol=1e-12)
    Jc = np.array([np.array(J(p)) for p in P])
    np.testing.assert_allclose(s(P, dx=1), Jc[:, :, 0], rtol=0, atol=1e-11)
    np.testing.assert_allclose(s(P, dy=1), Jc[:, :, 1], rtol=0, atol=1e-11)
    Hc = np.array([np.array(H(p)) for p in P])
    np.testing.assert_allclose(s(P, dx=2)[:, 0], Hc[:, 0, 0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(s(P, dx=1, dy=1)[:, 0], Hc[:, 0, 1], rtol=0, atol=1e-9)
    # interpolating: exact at the nodes
    np.testing.assert_allclose(s(T), _field(T), rtol=0, atol=1e-12)


def test_bump_is_c2_and_faces_agree():
    w = Bump(0.0, 0.3, 0.5, 1.0)
    x = np.linspace(-0.2, 1.2, 701)
    f = w.casadi("w")
    np.testing.assert_allclose(w(x), [float(f(v)) for v in x], rtol=0, atol=1e-14)
    assert np.all(w(x[(x <= 0) | (x >= 1)]) == 0) and np.allclose(w(x[(x >= 0.3) & (x <= 0.5)]), 1.0)
    for nu in (1, 2):  # slope and curvature vanish at the ends: the extension by zero is C2
        np.testing.assert_allclose(w(np.array([0.0, 1.0]), nu), 0.0, atol=1e-12)
    assert np.all((w(x) >= 0) & (w(x) <= 1 + 1e-15))
    with pytest.raises(ValueError):
        Bump(0.0, 0.0, 0.5, 1.0)


def _patched():
    g = np.linspace(-1, 1, 21)
    T = np.stack(np.meshgrid(g, g, indexing="ij"), -1)
    base = GridSpline(g, g, _field(T))
    p, q = np.linspace(-0.5, 0.5, 41), np.linspace(-0.6, 0.6, 31)
    PQ = np.stack(np.meshgrid(p, q, indexing="ij"), -1)
    patch = Patch(p, q, _field(unrotated(PQ)) + 0.01, (-0.45, -0.2, 0.2, 0.45), (-0.55, -0.3, 0.3, 0.55))
    return base, patch, PatchedSpline(base, [patch])


def test_patched_spline_blend_and_faces():
    base, patch, S = _patched()
    rng = np.random.default_rng(1)
    P = rng.uniform(-0.9, 0.9, (600, 2))
    pq = rotated(P)
    w = patch.weight(pq)[0]
    v = S(P)
    # core: the patch; outside the weight's support: the base; in between: a convex blend
    core = np.abs(w - 1.0) < 1e-14
    out = w == 0.0
    assert core.sum() > 10 and out.sum() > 10
    np.testing.assert_allclose(v[core], patch.spline(pq[core]), atol=1e-13)
    np.testing.assert_allclose(v[out], base(P[out]), atol=1e-13)
    F = S.casadi("S")
    x = ca.MX.sym("x", 2)
    J = ca.Function("J", [x], [ca.jacobian(F(x), x)])
    np.testing.assert_allclose(v, np.array([np.array(F(p)).ravel() for p in P]), rtol=0, atol=1e-12)
    Jc = np.array([np.array(J(p)) for p in P])
    np.testing.assert_allclose(S(P, dx=1), Jc[:, :, 0], rtol=0, atol=1e-11)
    np.testing.assert_allclose(S(P, dy=1), Jc[:, :, 1], rtol=0, atol=1e-11)
    # first derivatives against central differences of the numpy face
    h = 1e-6
    fd = (S(P + [h, 0]) - S(P - [h, 0])) / (2 * h)
    np.testing.assert_allclose(S(P, dx=1), fd, atol=1e-6)


def test_rotated_roundtrip():
    th = np.random.default_rng(2).normal(size=(5, 2))
    np.testing.assert_allclose(unrotated(rotated(th)), th, atol=1e-15)


@functools.lru_cache(maxsize=1)
def _decoupled_surrogate():
    sw = Swimmer(hydrodynamics="decoupled")
    return sw, build_table(sw, theta_range=(-2.9, 2.9), step=0.1, workers=1, progress=False).surrogate()


def test_surrogate_faces_and_methods():
    sw, s = _decoupled_surrogate()
    F = s.casadi()
    assert set(F) == {"A", "gamma", "metric", "distance"}
    assert s.clearance_required == sw.clearance
    rng = np.random.default_rng(3)
    th = rng.uniform(-2.5, 2.5, (20, 2))
    A, G, M, D = s.connection(th), s.curvature(th), s.metric(th), s.distances(th)
    assert A.shape == (20, 3, 2) and G.shape == (20, 3) and M.shape == (20, 2, 2) and D.shape == (20, 3)
    for k in range(5):
        np.testing.assert_allclose(np.array(F["A"](th[k])), A[k], atol=1e-12)
        np.testing.assert_allclose(np.array(F["gamma"](th[k])).ravel(), G[k], atol=1e-12)
        np.testing.assert_allclose(np.array(F["metric"](th[k])), M[k], atol=1e-9)
        np.testing.assert_allclose(np.array(F["distance"](th[k])).ravel(), D[k], atol=1e-12)
    np.testing.assert_allclose(s.clearance(th), D.min(axis=1) - sw.clearance)
    np.testing.assert_allclose(M, np.swapaxes(M, -1, -2))


def test_decoupled_surrogate_accuracy_and_loop():
    """A 0.1-rad decoupled table: A within 1e-4 of max |A| at valid off-grid shapes (3.6e-5
    measured), and loop (4.6) rotates the body like the direct model."""
    sw, s = _decoupled_surrogate()
    rng = np.random.default_rng(4)
    th = rng.uniform(-2.4, 2.4, (60, 2))
    th = th[[sw.is_valid(t) for t in th]][:25]
    A, G, _ = sample_physics(sw, th, workers=1, progress=False)
    scale = np.abs(s.connection(np.stack(np.meshgrid(s.theta1, s.theta2, indexing="ij"), -1))).max()
    assert np.abs(s.connection(th) - A).max() / scale < 1e-4
    t = np.linspace(0, 2 * np.pi, 65)
    loop = np.c_[-1.5 + 0.46 * np.cos(t), 1.5 - 0.46 * np.sin(t)]
    assert simulate(s, t, loop)[-1, 2] == pytest.approx(simulate(sw, t, loop)[-1, 2], abs=1e-5)


@pytest.mark.parametrize("name", ["three_link_coupled.npz", "two_link_coupled.npz"])
def test_shipped_surrogate_against_bem(name):
    """Off-grid valid shapes (half near the clearance): the goal is 1e-5 of max |A|."""
    path = DATA_DIR / name
    if not path.is_file():
        pytest.skip(f"{name} not built")
    tab = Table.load(path)
    th = accuracy_shapes(tab, 12, seed=11)
    A, G, M = sample_physics(tab.swimmer, th, workers=1, progress=False)
    s = tab.surrogate()
    scale = tab.meta["max_abs_A"]
    assert np.abs(s.connection(th) - A).max() / scale < 1e-5
    gscale = np.abs(tab.gamma[tab.computed]).max()
    assert np.abs(s.curvature(th) - G).max() / gscale < 1e-3
    np.testing.assert_allclose(s.metric(th), M, rtol=1e-5, atol=1e-5 * np.abs(M).max())


def test_surrogate_without_distances_raises():
    g = np.linspace(-1, 1, 6)
    A = np.zeros((6, 6, 3, 2))
    s = Surrogate(g, g, A, np.zeros((6, 6, 3)), np.tile(np.eye(2), (6, 6, 1, 1)))
    with pytest.raises(RuntimeError):
        s.distances([0.0, 0.0])
    assert "distance" not in s.casadi()
