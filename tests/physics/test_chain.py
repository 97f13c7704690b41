"""The N-link chain (gaitopt.physics.chain): the paper bodies, impulse, limits, derivatives, Stokes, errors."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

from gaitopt import Swimmer
from gaitopt.physics import se2
from gaitopt.physics.chain import Chain, InvalidShapeError, Link, SwimmerParameterError
from gaitopt.physics.distance import ellipse_distance
from gaitopt.physics.linkage import ad_inverse
from gaitopt.physics.motion import simulate

S = np.diag([1.0, -1.0])  # (theta1, theta2)_paper = (theta_1, -theta_2)
SHAPES = np.array([[0.3, -0.7], [1.2, 0.4], [-0.5, -1.1]])


def _close(x, y, rel=1e-12):
    x, y = np.asarray(x), np.asarray(y)
    np.testing.assert_allclose(x, y, rtol=0, atol=rel * max(1.0, float(np.max(np.abs(y)))))


@pytest.mark.parametrize("links", [3, 2])
@pytest.mark.parametrize("hyd", ["coupled", "decoupled"])
def test_paper_chain_equals_swimmer(links, hyd):
    sw = Swimmer(links=links, hydrodynamics=hyd)
    ch = Chain.paper(links, hydrodynamics=hyd)
    _close(ch.connection(SHAPES @ S) @ S, sw.connection(SHAPES))
    _close(ch.metric(SHAPES @ S), S @ sw.metric(SHAPES) @ S)
    _close(-ch.curvature(SHAPES[:2] @ S), sw.curvature(SHAPES[:2]))
    A, dA, M = ch.connection_and_derivatives(S @ SHAPES[1], metric=True)
    a, d1, d2, m = sw.connection_and_derivatives(SHAPES[1], metric=True)
    _close(dA[0] @ S, d1)
    _close(-dA[1] @ S, d2)
    order = [1, 0, 2] if links == 3 else [0]  # the Swimmer's pairs (1, 2), (1, 3), (2, 3) are the chain's (1, 3), (1, 2), (3, 2)
    _close(ch.link_distances(SHAPES @ S)[:, order], sw.link_distances(SHAPES))
    assert ch.clearance == sw.clearance


def test_link_poses_hinges_and_angles():
    ch = Chain(links=(Link(20, 2, 3), Link(15, 3, 1), Link(10, 1, 2), Link(8, 2, 0)), hydrodynamics="decoupled",
               frame="link:2")
    th = np.array([0.4, -0.3, 0.9])
    P = ch.link_poses(th)
    np.testing.assert_allclose(P[:, 2], [P[1, 2] - th[0], 0.0, th[1], th[1] + th[2]], atol=1e-15)
    a, g = ch.a, [lk.hinge_gap for lk in ch.links]
    for k in range(3):  # hinge k seen from link k and from link k+1
        h1 = P[k, :2] - (a[k] + g[k]) * np.array([np.cos(P[k, 2]), np.sin(P[k, 2])])
        h2 = P[k + 1, :2] + (a[k + 1] + g[k]) * np.array([np.cos(P[k + 1, 2]), np.sin(P[k + 1, 2])])
        np.testing.assert_allclose(h1, h2, atol=1e-12)
    assert ch.total_length == pytest.approx(2 * (20 + 15 + 10 + 8) + 2 * (3 + 1 + 2))


def test_all_pair_distances_exact_and_errors_name_links():
    ch = Chain.equal(4, hydrodynamics="decoupled")
    assert ch.link_pairs() == [(1, 2), (1, 3), (1, 4), (2, 3), (2, 4), (3, 4)]
    th = np.array([[1.6, 1.5, 0.2], [0.2, -0.3, 0.1]])
    d = ch.link_distances(th)
    el = ch.ellipses(th[0])
    want = [ellipse_distance(el[i - 1], el[j - 1]) for i, j in ch.link_pairs()]
    np.testing.assert_allclose(d[0], want, atol=1e-9)
    np.testing.assert_allclose(ch.min_distances(th), d.min(axis=1))
    with pytest.raises(InvalidShapeError, match=r"invalid shape theta=\(1.9, 1.9, 1.9\): links 1 and 4 overlap"):
        ch.check_shapes([[0.0, 0.0, 0.0], [1.9, 1.9, 1.9]])  # the neighbours 2.1 apart, the ends overlap
    ch.check_shapes(th[1:])


def test_impulse_is_conserved_along_a_simulated_4_link_motion():
    """The world-frame impulse of body + fluid, from link velocities differentiated along the
    simulated motion (independent of the connection's algebra), stays zero."""
    ch = Chain.equal(4, tol=1e-9)  # coupled; the centroid frame (even N)
    T = 2 * np.pi

    def theta(t):
        return np.stack([0.8 * np.sin(t), 0.6 * np.sin(t + 1.0), 0.7 * np.cos(t)], axis=-1)

    def dtheta(t):
        return np.stack([0.8 * np.cos(t), 0.6 * np.cos(t + 1.0), -0.7 * np.sin(t)], axis=-1)

    def rhs(t, s):
        return se2.pose_rate(s, -ch.connection(theta(t), check=False) @ dtheta(t))

    ts = np.linspace(0, T, 161)
    s = solve_ivp(rhs, (0, T), np.zeros(3), t_eval=ts, rtol=1e-11, atol=1e-11, method="DOP853").y.T
    world = np.stack([np.stack([se2.compose(s[k], p) for p in ch.link_poses(theta(t))]) for k, t in enumerate(ts)])
    world[..., 2] = np.unwrap(world[..., 2], axis=0)
    rate = CubicSpline(ts, world, axis=0)(ts, 1)
    scale = ch.masses.sum() * np.abs(rate[..., :2]).max()
    for k in range(20, 141, 30):
        t = ts[k]
        I = ch.total_inertia(theta(t), check=False)  # the physical links, own frames (eq. 2.5)
        # body velocity of link j: R^T (x', y'), phi'; impulse in the world: sum Ad_{g_j^-1}^T (I Xi)_j
        Xi = np.concatenate([[*se2.rotate(-world[k, j, 2], *rate[k, j, :2]), rate[k, j, 2]] for j in range(4)])
        h = sum(ad_inverse(world[k, j]).T @ (I @ Xi)[3 * j:3 * j + 3] for j in range(4))
        assert np.all(np.abs(h[:2]) < 1e-5 * scale), (t, h, scale)
        assert abs(h[2]) < 1e-5 * scale * ch.total_length
    assert np.abs(s[-1]).max() > 1e-3  # it moved


def test_decoupled_approaches_coupled_as_the_links_part():
    th = np.array([0.5, -0.4, 0.3])
    errs = []
    for gap in (2.0, 20.0, 200.0):
        c = Chain.equal(4, hinge_gap=gap, frame="link:2", tol=1e-8)
        d = Chain.equal(4, hinge_gap=gap, frame="link:2", hydrodynamics="decoupled")
        Ac, Ad = c.connection(th), d.connection(th)
        errs.append(np.abs(Ac - Ad).max() / np.abs(Ad).max())
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 1e-3  # relative, with gaps of 10 semi-major axes


@pytest.mark.parametrize("frame", ["link:1", "link:3", "centroid"])
def test_exact_derivatives_match_finite_differences(frame):
    ch = Chain(links=(Link(20, 2, 3), Link(15, 2.5, 2), Link(12, 1.5, 2), Link(10, 2, 0)), frame=frame, tol=1e-12)
    th = np.array([0.4, -0.6, 0.5])
    A, dA, M = ch.connection_and_derivatives(th, metric=True)
    np.testing.assert_allclose(A, ch.connection(th), atol=1e-11)
    np.testing.assert_allclose(M, ch.metric(th), rtol=1e-12)
    h = 1e-5
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        fd = (ch.connection(th + e) - ch.connection(th - e)) / (2 * h)
        np.testing.assert_allclose(dA[k], fd, atol=1e-6 * np.abs(A).max())


@pytest.mark.parametrize("pair", [(0, 1), (1, 2)])
def test_stokes_on_a_slice_rotation_equals_enclosed_curvature(pair):
    """The net rotation of a loop in two joints (the third fixed) is -(integral of gamma_omega on that slice)."""
    ch = Chain.equal(4, hydrodynamics="decoupled")
    c, r, fixed = np.array([0.3, -0.4]), 0.5, 0.6

    def shape(p, value=fixed):
        th = np.full(3, value)
        th[list(pair)] = p
        return th

    def path(t):
        return shape(c + r * np.array([np.cos(t), np.sin(t)])), shape(r * np.array([-np.sin(t), np.cos(t)]), 0.0)

    def rhs(t, s):
        th, dth = path(t)
        return se2.pose_rate(s, -ch.connection(th, check=False) @ dth)

    beta = solve_ivp(rhs, (0, 2 * np.pi), np.zeros(3), rtol=1e-11, atol=1e-12, method="DOP853").y[2, -1]
    x, w = np.polynomial.legendre.leggauss(8)
    rho, wr = 0.5 * r * (x + 1), 0.5 * r * w
    phi = 2 * np.pi * np.arange(16) / 16
    pts = np.array([shape(c + q * np.array([np.cos(p), np.sin(p)])) for q in rho for p in phi])
    gam = ch.curvature(pts, pair=pair)[:, 2].reshape(8, 16)
    integral = np.sum(wr[:, None] * rho[:, None] * gam) * 2 * np.pi / 16
    assert abs(beta) > 1e-3
    assert beta == pytest.approx(-integral, rel=1e-7)


def test_as_dict_round_trips_through_json():
    ch = Chain(links=(Link(20, 2, 3), Link(15, 2.5, 2, True), Link(12, 1.5, 0)), hydrodynamics="decoupled",
               frame="centroid")
    d = json.loads(json.dumps(ch.as_dict()))
    assert Chain.from_dict(d) == ch
    assert d["links"][1]["virtual"] is True and "clockwise" in d["angle_convention"]


@pytest.mark.parametrize(("kw", "key"), [
    (dict(links=(Link(),) * 7), "links"),
    (dict(links=(Link(), Link(-1.0, 2.0, 2.0), Link())), r"semi_major\[2\]"),
    (dict(links=(Link(), Link(20.0, 0.1, 2.0), Link())), r"semi_minor\[2\]"),
    (dict(links=(Link(), Link(20.0, 2.0, 0.5), Link())), r"hinge_gap\[2\]"),  # closer than 0.5 b everywhere
    (dict(links=(Link(), Link(20.0, 2.0, float("nan")), Link())), r"hinge_gap\[2\]"),
    (dict(links=(Link(),) * 3, clearance=5.0), "clearance"),
    (dict(links=(Link(),) * 4, frame="min-perturbation"), "frame"),
    (dict(links=(Link(),) * 4, frame="link:5"), "frame"),
    (dict(links=(Link(), Link(virtual=True), Link(virtual=True))), "virtual"),
    (dict(links=(Link(),) * 3, hydrodynamics="potential"), "hydrodynamics"),
])
def test_bad_bodies_give_one_line_errors_naming_the_key(kw, key):
    with pytest.raises(SwimmerParameterError, match=key) as err:
        Chain(**kw)
    assert "\n" not in str(err.value)


def test_simulate_takes_a_chain_and_its_magnus_matches_the_reference():
    ch = Chain.equal(4, hydrodynamics="decoupled")
    t = np.linspace(0, 2 * np.pi, 65)
    th = np.stack([0.8 * np.sin(t), 0.6 * np.sin(t + 1.0), 0.7 * np.cos(t)], axis=-1)
    s, ref = simulate(ch, t, th), simulate(ch, t, th, method="DOP853", rtol=1e-11, atol=1e-11)
    assert np.abs(s[-1, :2]).max() > 1.0  # it swims
    np.testing.assert_allclose(s, ref, atol=1e-7)


# A, gamma and M_r of the paper's bodies from the implementation before the chain existed (commit
# 33edf0a, printed with repr): the presets must keep them to 1e-12 (issue 12).  Swimmer now delegates to
# Chain, so comparing the two live classes alone would be circular.
PRE_CHAIN = {
    (3, (0.7, -1.1)): ([3.4233670254477016, -9.061128687030525, -6.278834329019982, 6.779003651886257, -0.3550672990029449, -0.13780726927131698],
                       [19.4795959830599, 3.741544984461462, -0.43659907026921896],
                       [192716.98709667998, -174525.08351108167, -174525.08351108167, 232553.3012541487]),
    (3, (-1.9, 0.4)): ([19.364053557405537, -6.245361740289526, -1.3480479242267187, 1.3535661409572315, 0.07451180675226776, -0.497805629006582],
                       [-6.89568910122303, -3.209977294382769, -0.22356730373429728],
                       [242926.3063674569, -97185.75878450622, -97185.75878450622, 93802.0733389029]),
    (2, (0.7, -1.1)): ([1.4969886808355666, -7.267021759060519, -14.051900199203367, 15.15335058107698, -0.29112794156575444, -0.22300792554709173],
                       [9.4975598297111, 5.557237282210863, -0.15666195188257565],
                       [81979.06676319405, -70776.68264027027, -70776.68264027027, 106017.94823386951]),
    (2, (-1.9, 0.4)): ([21.89258926785147, -7.453306849507448, -1.9835049260935507, 5.030146727063761, 0.09477632881397637, -0.4627547102035744],
                       [-6.233917462310241, 6.378753680664845, -0.12970348188350317],
                       [189558.67008422338, -79972.25279362094, -79972.25279362094, 64506.533428709954]),
}


@pytest.mark.parametrize("links, theta", list(PRE_CHAIN), ids=[f"{n}-link-{t}" for n, t in PRE_CHAIN])
def test_paper_presets_keep_the_pre_chain_numbers(links, theta):
    A, gamma, M = (np.array(v) for v in PRE_CHAIN[links, theta])
    sw = Swimmer(links=links)
    np.testing.assert_allclose(sw.connection(theta).ravel(), A, rtol=1e-12, atol=1e-12 * np.abs(A).max())
    np.testing.assert_allclose(sw.curvature(theta), gamma, rtol=1e-12, atol=1e-12 * np.abs(gamma).max())
    np.testing.assert_allclose(sw.metric(theta).ravel(), M, rtol=1e-12)
