"""Body geometry: ellipses, the swimmer's link poses (conventions: docs/theory.md), exact distances."""

import numpy as np
import pytest
from scipy.optimize import minimize

from gaitopt import Ellipse, InvalidShapeError, Swimmer
from gaitopt.physics import se2
from gaitopt.physics.distance import (
    distance_lower_bound,
    ellipse_distance,
    ellipse_distances,
    point_ellipse_signed_distance,
)
from gaitopt.physics.geometry import link_poses, link_velocity_jacobian, rigid_inertia

L = 22.0  # a + hinge_gap of the paper's body


def mat(g):
    x, y, b = g
    c, s = np.cos(b), np.sin(b)
    return np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])


# -- Ellipse ----------------------------------------------------------------------------------


def test_ellipse_mass_properties_and_boundary():
    e = Ellipse(3.0, 0.5, center=(1.0, -2.0), angle=0.4)
    assert e.area == pytest.approx(np.pi * 1.5)
    assert e.mass(2.0) == pytest.approx(2.0 * np.pi * 1.5)
    assert e.moment_of_inertia() == pytest.approx(np.pi * 1.5 * (9.0 + 0.25) / 4.0)
    np.testing.assert_allclose(np.diag(rigid_inertia(e)), [e.area, e.area, e.moment_of_inertia()])
    t = np.linspace(0.0, 2.0 * np.pi, 17)
    w = e.to_local(e.boundary(t))
    np.testing.assert_allclose((w.real / 3.0) ** 2 + (w.imag / 0.5) ** 2, 1.0, atol=1e-14)
    # the ellipse's own x axis points along angle 0.4
    assert np.angle(e.boundary(0.0) - e.zc) == pytest.approx(0.4)


@pytest.mark.parametrize("a,b", [(0.0, 1.0), (1.0, -1.0), (np.nan, 1.0), (1.0, np.inf)])
def test_ellipse_rejects_bad_axes(a, b):
    with pytest.raises(ValueError):
        Ellipse(a, b)


# -- link poses -------------------------------------------------------------------------------


def test_link_poses_hinges_and_clockwise_angles():
    th = np.array([0.7, -0.3])
    p1, p2, p3 = link_poses(th, L, 3)
    np.testing.assert_allclose(p3, 0.0)
    ax1 = np.array([np.cos(p1[2]), np.sin(p1[2])])
    ax2 = np.array([np.cos(p2[2]), np.sin(p2[2])])
    # hinges H1 = (+l, 0), H2 = (-l, 0) lie on each link's major axis, l from its centroid
    np.testing.assert_allclose(p1[:2] - L * ax1, [L, 0.0], atol=1e-13)
    np.testing.assert_allclose(p2[:2] + L * ax2, [-L, 0.0], atol=1e-13)
    # angles measured clockwise: th1 > 0 turns link 1 below the x axis, axis angle -th1
    assert p1[2] == pytest.approx(-0.7) and p1[1] < 0
    assert p2[2] == pytest.approx(0.3) and p2[1] < 0  # th2 < 0 also puts link 2 below


def test_c_and_s_shapes():
    c = link_poses([0.9, -0.9], L, 3)
    # "C": mirror image about the y axis, both outer links on the same side
    np.testing.assert_allclose(c[0, :2] * [-1, 1], c[1, :2], atol=1e-13)
    assert np.sign(c[0, 1]) == np.sign(c[1, 1]) != 0
    s = link_poses([0.9, 0.9], L, 3)
    # "S": point symmetric about the middle centroid, outer links on opposite sides
    np.testing.assert_allclose(s[0, :2], -s[1, :2], atol=1e-13)
    assert s[0, 2] == pytest.approx(s[1, 2])
    assert np.sign(s[0, 1]) == -np.sign(s[1, 1]) != 0


def test_link_poses_vectorised_and_two_links():
    th = np.array([[0.1, 0.2], [0.3, -0.4], [-1.0, 2.0]])
    P = link_poses(th, L, 3)
    assert P.shape == (3, 3, 3)
    np.testing.assert_allclose(P[2], link_poses(th[2], L, 3))
    P2 = link_poses(th, L, 2)
    assert P2.shape == (3, 2, 3)
    np.testing.assert_allclose(P2, P[:, :2])


@pytest.mark.parametrize("links", [2, 3])
def test_link_velocity_jacobian_matches_finite_differences(links):
    # zeta_j = x_j^-1 x_j' (velocity of link j relative to the middle link, own frame)
    th, dth, h = np.array([0.8, -1.3]), np.array([0.37, -1.1]), 1e-6
    Z = link_velocity_jacobian(L, links)
    p0 = link_poses(th, L, links)
    pp, pm = link_poses(th + h * dth, L, links), link_poses(th - h * dth, L, links)
    zeta = Z @ dth
    for j in range(links):
        dX = (mat(pp[j]) - mat(pm[j])) / (2 * h)
        X = np.linalg.inv(mat(p0[j])) @ dX
        np.testing.assert_allclose(zeta[3 * j : 3 * j + 3], [X[0, 2], X[1, 2], X[1, 0]], atol=1e-7)


# -- distances --------------------------------------------------------------------------------


def brute_point_distance(e, z):
    t = np.linspace(0.0, 2.0 * np.pi, 20001)
    k = int(np.argmin(np.abs(e.boundary(t) - z)))
    res = minimize(lambda s: abs(e.boundary(s[0]) - z), [t[k]], method="Nelder-Mead", options={"xatol": 1e-13, "fatol": 1e-15})
    w = e.to_local(z)
    inside = (w.real / e.a) ** 2 + (w.imag / e.b) ** 2 < 1
    return -res.fun if inside else res.fun


@pytest.mark.parametrize(
    "e",
    [Ellipse(20.0, 2.0), Ellipse(1.0, 3.0, (1.0, 2.0), 0.5), Ellipse(2.0, 2.0, (-1.0, 0.0)), Ellipse(5.0, 1.0, (0, 0), -2.0)],
)
def test_point_distance_against_brute_force(e):
    rng = np.random.default_rng(3)
    z = e.zc + (rng.normal(size=12) + 1j * rng.normal(size=12)) * max(e.a, e.b)
    z = np.append(z, [e.zc, e.zc + 0.3 * np.exp(1j * e.angle)])  # centre, inside near the axis
    d = point_ellipse_signed_distance(e, z)
    ref = np.array([brute_point_distance(e, p) for p in z])
    np.testing.assert_allclose(d, ref, atol=1e-8)


def brute_distance(e1, e2):
    t = np.linspace(0.0, 2.0 * np.pi, 1500, endpoint=False)
    D = np.abs(e1.boundary(t)[:, None] - e2.boundary(t)[None, :])
    i, j = np.unravel_index(np.argmin(D), D.shape)
    res = minimize(lambda x: abs(e1.boundary(x[0]) - e2.boundary(x[1])), [t[i], t[j]], method="Nelder-Mead",
                   options={"xatol": 1e-12, "fatol": 1e-14, "maxiter": 4000})
    return res.fun


@pytest.mark.parametrize(
    "e1,e2",
    [
        (Ellipse(20.0, 2.0), Ellipse(20.0, 2.0, (44.0, -3.0), -0.7)),
        (Ellipse(20.0, 2.0), Ellipse(20.0, 2.0, (5.0, 5.0), 0.1)),  # flank to flank, gap ~1
        (Ellipse(1.0, 1.0), Ellipse(2.0, 0.5, (3.6, 0.0), 0.0)),
        (Ellipse(3.0, 1.0, (0, 0), 0.3), Ellipse(1.0, 3.0, (4.0, 4.5), 1.0)),
    ],
)
def test_ellipse_distance_against_brute_force(e1, e2):
    d = ellipse_distance(e1, e2)
    assert d > 0
    assert d == pytest.approx(brute_distance(e1, e2), abs=1e-7)
    assert ellipse_distance(e2, e1) == pytest.approx(d, abs=1e-9)
    lb = distance_lower_bound(e1, e2)
    assert lb <= d + 1e-12
    # the vectorised function itself, both orders in one call, against brute force
    v = ellipse_distances(
        e1.a, e1.b, np.array([e1.zc, e1.zc]), np.array([e1.angle, e1.angle]),
        e2.a, e2.b, np.array([e2.zc, e2.zc]), np.array([e2.angle, e2.angle]),
    )
    w = ellipse_distances(e2.a, e2.b, e2.zc, e2.angle, e1.a, e1.b, e1.zc, e1.angle)
    np.testing.assert_allclose(v, brute_distance(e1, e2), rtol=0, atol=1e-7)
    assert float(w) == pytest.approx(d, abs=1e-9)


def test_ellipse_distances_cases():
    # separated along x and y, touching, and overlapping (depth of the deeper boundary point)
    z2 = np.array([5 + 0j, 3j, 4 + 0j, 3 + 0j])
    d = ellipse_distances(2.0, 1.0, np.zeros(4, complex), np.zeros(4), 2.0, 1.0, z2, np.zeros(4))
    np.testing.assert_allclose(d[:3], [1.0, 1.0, 0.0], atol=1e-12)
    assert d[3] == pytest.approx(ellipse_distance(Ellipse(2.0, 1.0), Ellipse(2.0, 1.0, (3.0, 0.0))), abs=1e-9)
    assert d[3] < 0
    # a rotated pair against the one-pair routine
    e1, e2 = Ellipse(3.0, 0.5, (0.0, 0.0), 0.3), Ellipse(2.0, 0.7, (2.0, 2.5), -1.1)
    v = ellipse_distances(3.0, 0.5, np.array([0j]), np.array([0.3]), 2.0, 0.7, np.array([2 + 2.5j]), np.array([-1.1]))
    assert v[0] == pytest.approx(ellipse_distance(e1, e2), abs=1e-12)


def test_overlapping_ellipses_have_negative_distance():
    e1 = Ellipse(20.0, 2.0)
    for y in (3.0, 1.0, 0.0):
        e2 = Ellipse(20.0, 2.0, (10.0, y), 0.2)
        # brute force: some boundary point of e2 is inside e1
        assert np.min(point_ellipse_signed_distance(e1, e2.boundary(np.linspace(0, 2 * np.pi, 4000)))) < 0
        assert ellipse_distance(e1, e2) < 0
        assert distance_lower_bound(e1, e2) <= 0
    # continuous through contact: slide a circle across the flank of e1
    ds = [ellipse_distance(e1, Ellipse(1.0, 1.0, (0.0, y))) for y in (3.1, 3.0, 2.9)]
    np.testing.assert_allclose(ds, [0.1, 0.0, -0.1], atol=1e-9)


# -- the swimmer's shape checks ---------------------------------------------------------------


def test_straight_swimmer_distances():
    sw = Swimmer()
    d = sw.distances([0.0, 0.0])
    # tips 2 * hinge_gap apart next to each hinge; outer links 2 (l + hinge_gap)
    assert d[(1, 3)] == pytest.approx(4.0) and d[(2, 3)] == pytest.approx(4.0)
    assert d[(1, 2)] == pytest.approx(2 * (L + 2.0))
    assert list(Swimmer(links=2).distances([0.3, 0.2])) == [(1, 2)]


@pytest.mark.parametrize(
    "theta,pair",
    [((2.2, -2.2), (1, 2)), ((2.45, 0.0), (1, 3)), ((0.0, -2.45), (2, 3))],
)
def test_check_shape_names_shape_and_links(theta, pair):
    sw = Swimmer()
    el = sw.ellipses(theta)
    assert brute_distance(el[pair[0] - 1], el[pair[1] - 1]) < sw.clearance
    assert not sw.is_valid(theta)
    with pytest.raises(InvalidShapeError) as err:
        sw.check_shape(theta)
    msg = str(err.value)
    assert f"links {pair[0]} and {pair[1]}" in msg and f"{theta[0]:.6g}" in msg and "\n" not in msg
    with pytest.raises(InvalidShapeError):
        sw.connection(theta)


def test_valid_shapes_pass_and_clearance_is_half_b():
    sw = Swimmer()
    assert sw.clearance == pytest.approx(0.5 * sw.b)
    for th in [(0.0, 0.0), (-1.5, 1.5), (2.0, -2.0), (2.3, 0.0), (1.0, 1.0)]:
        el = sw.ellipses(th)
        gaps = [brute_distance(el[i - 1], el[j - 1]) for i, j in sw.link_pairs()]
        assert min(gaps) > sw.clearance
        assert sw.is_valid(th)
        sw.check_shape(th)


def test_swimmer_ellipses_in_a_frame():
    sw = Swimmer()
    frame = np.array([3.0, -1.0, 0.8])
    body = sw.ellipses([0.4, 0.9])
    world = sw.ellipses([0.4, 0.9], frame=frame)
    for eb, ew in zip(body, world):
        np.testing.assert_allclose(mat(se2.compose(frame, [*eb.center, eb.angle])), mat([*ew.center, ew.angle]), atol=1e-12)


def test_lower_bounds_of_many_pairs_equal_the_one_pair_bound_and_bound_the_gap():
    from gaitopt.physics.distance import lower_bounds

    rng = np.random.default_rng(3)
    z2 = rng.uniform(-8, 8, 50) + 1j * rng.uniform(-8, 8, 50)
    ang1, ang2 = rng.uniform(-3, 3, 50), rng.uniform(-3, 3, 50)
    lb = lower_bounds(3.0, 1.0, np.zeros(50, complex), np.exp(1j * ang1), 2.0, 0.5, z2, np.exp(1j * ang2))
    gaps = ellipse_distances(3.0, 1.0, np.zeros(50, complex), ang1, 2.0, 0.5, z2, ang2)
    for k in range(50):
        e1, e2 = Ellipse(3.0, 1.0, (0.0, 0.0), ang1[k]), Ellipse(2.0, 0.5, (z2[k].real, z2[k].imag), ang2[k])
        assert lb[k] == pytest.approx(distance_lower_bound(e1, e2), abs=1e-12)
    assert np.all(lb <= gaps + 1e-12) and np.any(lb > 0) and np.any(gaps < 0)  # both separated and overlapping pairs
