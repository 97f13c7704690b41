"""Exact pair distances of a swimmer and the smooth per-pair distance splines (gaitopt.surrogate.distances)."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from gaitopt import Swimmer
from gaitopt.surrogate.build import build_table
from gaitopt.surrogate.distances import pair_distances, pair_variables, radius_of_curvature
from gaitopt.surrogate.splines import unrotated
from gaitopt.surrogate.store import DATA_DIR
from gaitopt.surrogate.table import Table


def _random_shapes(sw, n, seed, near=None):
    rng = np.random.default_rng(seed)
    th = rng.uniform(-2.9, 2.9, (20 * n, 2))
    if near is not None:  # keep shapes whose closest pair is within `near` of contact
        d = np.array([min(sw.distances(t).values()) for t in th[: 6 * n]])
        th = th[: 6 * n][np.abs(d) < near]
    return th[:n]


@pytest.mark.parametrize("links", [3, 2])
def test_pair_distances_match_scalar_exact(links):
    sw = Swimmer(links=links)
    th = np.vstack([_random_shapes(sw, 40, 1), _random_shapes(sw, 25, 2, near=1.5)])
    for pair in sw.link_pairs():
        d = pair_distances(sw, th, pair)
        ex = np.array([sw.distances(t)[pair] for t in th])
        apart = ex > -0.5 * sw.b  # disjoint, touching or shallow overlap: both exact
        assert apart.sum() > 30
        np.testing.assert_allclose(d[apart], ex[apart], rtol=0, atol=1e-9)
        # deep overlaps (a smooth continuation only): both are sampled-and-refined depths, refined
        # differently where the depth has kinks (medial axis); they agree closely
        np.testing.assert_allclose(d[~apart], ex[~apart], rtol=0, atol=1e-4)


def test_radius_of_curvature():
    assert radius_of_curvature(20.0, 2.0, 0.0) == pytest.approx(0.2)  # tip: b^2 / a
    assert radius_of_curvature(20.0, 2.0, np.pi / 2) == pytest.approx(200.0)  # side: a^2 / b


def test_pair_variables():
    assert pair_variables(3, (1, 3)) == (0,)
    assert pair_variables(3, (2, 3)) == (1,)
    assert pair_variables(3, (1, 2)) == (0, 1)
    assert pair_variables(2, (1, 2)) == (0, 1)
    sw = Swimmer()
    # pair (1, 3) really depends on theta1 only, (2, 3) on theta2 only
    a = pair_distances(sw, np.array([[1.1, -2.0], [1.1, 0.7]]), (1, 3))
    b = pair_distances(sw, np.array([[-2.0, 0.4], [1.3, 0.4]]), (2, 3))
    assert a[0] == a[1] and b[0] == b[1]


@functools.lru_cache(maxsize=1)
def _tiny_table():
    sw = Swimmer(hydrodynamics="decoupled")
    return build_table(sw, theta_range=(-2.9, 2.9), step=0.2, workers=1, progress=False)


def test_distance_splines_numpy_casadi_and_gradient():
    import casadi as ca

    tab = _tiny_table()
    dist = tab.pair_distances()
    rng = np.random.default_rng(3)
    th = rng.uniform(-2.7, 2.7, (50, 2))
    f = dist.casadi()
    v = dist(th)
    vc = np.array([np.array(f(t)).ravel() for t in th])
    np.testing.assert_allclose(v, vc, rtol=0, atol=1e-12)
    x = ca.MX.sym("x", 2)
    J = ca.Function("J", [x], [ca.jacobian(f(x), x)])
    g = dist.gradient(th)
    gc = np.array([np.array(J(t)) for t in th])
    np.testing.assert_allclose(g, gc, rtol=0, atol=1e-10)
    # pair (1, 3) has no theta2 dependence, (2, 3) none on theta1
    assert np.all(g[:, 1, 1] == 0) and np.all(g[:, 2, 0] == 0)


def test_distance_splines_against_exact_tiny_table():
    """On the tiny test grid (pair (1, 2) sampled at 0.1 rad) the splines track the exact signed
    distance closely where it matters: within a few link widths of contact."""
    tab = _tiny_table()
    sw = tab.swimmer
    dist = tab.pair_distances()
    th = _random_shapes(sw, 60, 4)
    ex = np.array([[sw.distances(t)[p] for p in sw.link_pairs()] for t in th])
    v = dist(th)
    # the 1-D pairs are sampled at 0.0125 rad: tight everywhere
    np.testing.assert_allclose(v[:, 1:], ex[:, 1:], atol=1e-5)
    assert np.all(np.isfinite(v))
    # signed: negative where the links overlap
    assert np.all(np.sign(v[ex < -0.1]) < 0)


@pytest.mark.parametrize("name,links", [("three_link_coupled.npz", 3), ("two_link_coupled.npz", 2)])
def test_shipped_distance_splines_near_contact(name, links):
    """Shipped splines against exact distances at random shapes near contact (documented error)."""
    path = DATA_DIR / name
    if not path.is_file():
        pytest.skip(f"{name} not built")
    tab = Table.load(path)
    sw = tab.swimmer
    dist = tab.pair_distances()
    rng = np.random.default_rng(5)
    # uniform shapes, and shapes in the C-shape bands where links 1 and 2 meet tip to tip
    band = unrotated(np.c_[rng.choice([-1, 1], 3000) * rng.uniform(3.9, 4.5, 3000), rng.uniform(-1.5, 1.5, 3000)])
    cand = np.vstack([rng.uniform(-2.6, 2.6, (1500, 2)), band[np.all(np.abs(band) <= 2.6, axis=1)]])
    d = np.stack([pair_distances(sw, cand, p) for p in sw.link_pairs()], axis=-1)
    # some pair between contact and b beyond the clearance: where the constraints act
    near = np.any((d >= 0) & (d < sw.clearance + sw.b), axis=1)
    th, ex = cand[near], d[near]
    err = np.abs(dist(th) - ex)
    feasible = (ex >= sw.clearance) & (ex < sw.clearance + sw.b)
    apart = (ex >= 0) & (ex < sw.clearance)
    assert feasible[:, 0].sum() > 50 and feasible.sum() > 100 and apart.sum() > 20
    # at the constraint boundary and above: far below the clearance (2.8e-7 measured)
    assert err[feasible].max() < 1e-5 * sw.clearance
    # links apart but too close (only infeasible iterates see this): ~1e-4 measured where the
    # other links already overlap and no patch reaches
    assert err[apart].max() < 1e-3 * sw.clearance
