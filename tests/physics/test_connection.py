"""The mechanical connection A(theta), curvature gamma(theta), metric: body symmetries, a hand
derivation of the decoupled connection, energy and impulse identities.

Symmetry relations (derived here; rows of A are (u, v, omega), columns (th1, th2), xi = -A th').

Mirror.  Reflect the plane in the middle link's x axis, (x, y) -> (x, -y).  Link 1's centroid
``H1 + l (cos th1, -sin th1)`` becomes that of shape ``-th1`` (likewise link 2), and every
ellipse is symmetric about its own axes, so the reflected motion is the motion of shape path
``-theta(t)``.  A reflection maps a body twist (u, v, omega) to ``P (u, v, omega)`` with
``P = diag(1, -1, -1)``.  Hence ``-A(-th)(-th') = P (-A(th) th')`` for all th', i.e.

    A(-th) = -P A(th) = diag(-1, 1, 1) A(th)

(as one-forms, ``A dth -> P A dth``: the issue's "A -> diag(1, -1, -1) A").  ``P`` is a Lie
algebra automorphism, ``[P x, P y] = P [x, y]``, and the pullback of ``dth1 ^ dth2`` under
``th -> -th`` is ``+dth1 ^ dth2``; from gamma = d_1 A_2 - d_2 A_1 - [A_1, A_2]:

    gamma(-th) = P gamma(th).

Front-back swap.  Rotate the whole picture by pi about the middle centroid and relabel links
1 <-> 2.  In the rotated frame old link 1 sits at ``-(l + l cos th1, -l sin th1) = H2 - l(cos th1,
-sin th1)`` with axis angle ``-th1 + pi`` (same ellipse): it is link 2 of shape ``sigma th =
(th2, th1)``.  A rotation by pi maps body twists by ``Q = diag(-1, -1, 1)`` and shape rates by the
swap ``sigma``.  Hence ``-A(sigma th) sigma th' = Q (-A(th) th')``, i.e.

    A(th2, th1) = Q A(th1, th2) sigma      (columns swapped, u and v rows negated).

Column-wise ``A_1(sigma th) = Q A_2(th)``, ``A_2(sigma th) = Q A_1(th)``; the chain rule gives
``(d_1 A_2 - d_2 A_1)(sigma th) = -Q (d_1 A_2 - d_2 A_1)(th)`` and ``[Q A_2, Q A_1] = -Q [A_1, A_2]``, so

    gamma(th2, th1) = -Q gamma(th1, th2) = diag(1, 1, -1) gamma(th1, th2).
"""

import numpy as np
import pytest

from gaitopt import Swimmer
from gaitopt.physics import se2
from gaitopt.physics.swimmer import InvalidShapeError

P = np.diag([1.0, -1.0, -1.0])
Q = np.diag([-1.0, -1.0, 1.0])
SIGMA = np.array([[0.0, 1.0], [1.0, 0.0]])

SWIMMERS = {
    f"{links}-{hyd}": Swimmer(links=links, hydrodynamics=hyd) for links in (3, 2) for hyd in ("coupled", "decoupled")
}
SHAPES = [(0.0, 0.0), (0.7, -0.2), (-1.5, 1.5), (1.1, 0.4), (2.0, -1.9)]


@pytest.mark.parametrize("name", SWIMMERS)
def test_mirror_symmetry(name):
    sw = SWIMMERS[name]
    for th in SHAPES:
        th = np.array(th)
        A, Am = sw.connection(th), sw.connection(-th)
        scale = np.abs(A).max()
        np.testing.assert_allclose(Am, -P @ A, atol=1e-9 * scale)
        if np.any(th):
            g, gm = sw.curvature(th), sw.curvature(-th)
            np.testing.assert_allclose(gm, P @ g, atol=1e-8 * np.abs(g).max())
    # at a generic shape every entry is nonzero, so the relation is not trivially true
    assert np.all(np.abs(sw.connection((0.7, -0.2))) > 1e-3 * scale)
    assert np.all(np.abs(sw.curvature((0.7, -0.2))) > 1e-6)


@pytest.mark.parametrize("name", SWIMMERS)
def test_front_back_swap_symmetry(name):
    sw = SWIMMERS[name]
    for th in SHAPES:
        th = np.array(th)
        A, As = sw.connection(th), sw.connection(th[::-1])
        scale = np.abs(A).max()
        np.testing.assert_allclose(As, Q @ A @ SIGMA, atol=1e-9 * scale)
        if th[0] != th[1]:
            g, gs = sw.curvature(th), sw.curvature(th[::-1])
            np.testing.assert_allclose(gs, -Q @ g, atol=1e-8 * np.abs(g).max())


@pytest.mark.parametrize("name", SWIMMERS)
def test_straight_shape_consequences(name):
    # mirror at th = 0: no surge (u row zero); swap at 0: A_v2 = -A_v1, A_w2 = A_w1
    A = SWIMMERS[name].connection((0.0, 0.0))
    s = np.abs(A).max()
    np.testing.assert_allclose(A[0], 0.0, atol=1e-10 * s)
    assert A[1, 1] == pytest.approx(-A[1, 0], rel=1e-9) and A[2, 1] == pytest.approx(A[2, 0], rel=1e-9)


# -- decoupled connection by hand ---------------------------------------------------------------


def link_constants(sw):
    a, b, l = sw.a, sw.b, sw.l
    m = np.pi * a * b
    return a, b, l, m + np.pi * b * b, m + np.pi * a * a, m * (a * a + b * b) / 4 + np.pi * (a * a - b * b) ** 2 / 8


def test_decoupled_straight_shape_closed_form():
    """Straight shape, 3 links, decoupled.  All link frames are parallel to the body frame;
    centroids at (2l, 0), (-2l, 0), (0, 0).  Each link's total inertia is diag(m_u, m_v, J) with
    m_u = m + pi b^2, m_v = m + pi a^2, J = m (a^2 + b^2)/4 + pi (a^2 - b^2)^2/8, m = pi a b.
    Link 1 turns at -th1' about H1 = (l, 0): its centroid moves by (0, -l th1'); link 2 turns at
    -th2' about (-l, 0): centroid moves by (0, +l th2').  With middle-link twist (u, v, w):

      v1 = (u, v + 2 l w - l th1'),  w1 = w - th1';  v2 = (u, v - 2 l w + l th2'),  w2 = w - th2'.

    Zero impulse: x-momentum 3 m_u u = 0; y-momentum m_v (3 v - l th1' + l th2') = 0; angular
    momentum about the middle centroid
      J (3 w - th1' - th2') + 2 l m_v (v + 2 l w - l th1') - 2 l m_v (v - 2 l w + l th2') = 0.
    So u = 0, v = l (th1' - th2')/3, w = k (th1' + th2') with k = (J + 2 l^2 m_v)/(3 J + 8 l^2 m_v),
    and xi = -A th' gives A = [[0, 0], [-l/3, l/3], [-k, -k]].
    Two links (no middle link): v = l (th1' - th2')/2, k = (J + 2 l^2 m_v)/(2 J + 8 l^2 m_v).
    """
    for links, n in ((3, 3.0), (2, 2.0)):
        sw = Swimmer(links=links, hydrodynamics="decoupled")
        a, b, l, mu, mv, J = link_constants(sw)
        k = (J + 2 * l * l * mv) / (n * J + 8 * l * l * mv)
        ref = np.array([[0.0, 0.0], [-l / n, l / n], [-k, -k]])
        np.testing.assert_allclose(sw.connection((0.0, 0.0)), ref, rtol=1e-13, atol=1e-13)


def decoupled_connection_by_momentum(sw, th):
    """Independent explicit formula (no Ad, no B, no Z): centroids c_j and axis angles alpha_j
    written from the convention of docs/theory.md; each link's momentum R_j diag(m_u, m_v) R_j^T V_j and
    angular momentum J w_j + c_j x p_j about the middle centroid, V_j = (u, v) + w J c_j + c_j',
    w_j = w + alpha_j'.  Zero total impulse is 3 linear equations for (u, v, w)."""
    a, b, l, mu, mv, J = link_constants(sw)
    t1, t2 = th
    c = [np.array([l + l * np.cos(t1), -l * np.sin(t1)]), np.array([-l - l * np.cos(t2), l * np.sin(t2)]), np.zeros(2)]
    alpha = [-t1, -t2, 0.0]
    dc = [[np.array([-l * np.sin(t1), -l * np.cos(t1)]), np.zeros(2)], [np.zeros(2), np.array([l * np.sin(t2), l * np.cos(t2)])], [np.zeros(2)] * 2]
    dalpha = [[-1.0, 0.0], [0.0, -1.0], [0.0, 0.0]]
    links = range(sw.links) if sw.links == 3 else range(2)

    def impulse(u, v, w, dth):
        p_tot, L_tot = np.zeros(2), 0.0
        for j in links:
            R = np.array([[np.cos(alpha[j]), -np.sin(alpha[j])], [np.sin(alpha[j]), np.cos(alpha[j])]])
            V = np.array([u, v]) + w * np.array([-c[j][1], c[j][0]]) + dth[0] * dc[j][0] + dth[1] * dc[j][1]
            wj = w + dth[0] * dalpha[j][0] + dth[1] * dalpha[j][1]
            p = R @ np.diag([mu, mv]) @ R.T @ V
            p_tot += p
            L_tot += J * wj + c[j][0] * p[1] - c[j][1] * p[0]
        return np.array([*p_tot, L_tot])

    K = np.column_stack([impulse(*e, (0.0, 0.0)) for e in np.eye(3)])
    A = np.empty((3, 2))
    for i, dth in enumerate(np.eye(2)):
        A[:, i] = np.linalg.solve(K, impulse(0.0, 0.0, 0.0, dth))  # xi = -K^-1 f  =>  A = K^-1 f
    return A


@pytest.mark.parametrize("links", [3, 2])
@pytest.mark.parametrize("th", [(0.0, 0.0), (0.8, -1.3), (-1.5, 1.5), (2.0, 0.3)])
def test_decoupled_matches_momentum_formula(links, th):
    sw = Swimmer(links=links, hydrodynamics="decoupled")
    np.testing.assert_allclose(sw.connection(th), decoupled_connection_by_momentum(sw, th), rtol=1e-12, atol=1e-12)


def test_decoupled_inertia_is_lamb_plus_body():
    sw = Swimmer(hydrodynamics="decoupled")
    a, b, l, mu, mv, J = link_constants(sw)
    I = sw.total_inertia((0.4, -0.9))
    np.testing.assert_allclose(I, np.kron(np.eye(3), np.diag([mu, mv, J])), rtol=1e-14)


# -- energy, impulse, metric --------------------------------------------------------------------


@pytest.mark.parametrize("name", ["3-coupled", "2-coupled", "3-decoupled"])
def test_zero_impulse_velocity_minimises_energy(name):
    # h = dT/dxi3 = B^T I Xi = 0 at xi3 = -A th'; T is convex in xi3, so any other xi3 costs energy,
    # and T = 1/2 th'^T M_r th' there.
    sw = SWIMMERS[name]
    th, dth = np.array([0.9, -0.4]), np.array([0.3, 1.1])
    I = sw.total_inertia(th)
    xi = -sw.connection(th) @ dth

    def T(x):
        X = sw.link_velocities(th, dth, x)
        return 0.5 * X @ I @ X

    assert T(xi) == pytest.approx(0.5 * dth @ sw.metric(th) @ dth, rel=1e-10)
    rng = np.random.default_rng(0)
    for _ in range(5):
        d = rng.normal(size=3) * np.array([1.0, 1.0, 0.02])
        assert T(xi + 1e-3 * d) > T(xi)
        assert T(xi + 1e-3 * d) - T(xi) == pytest.approx(0.5e-6 * d @ sw.locked_inertia(th) @ d, rel=1e-5)


@pytest.mark.parametrize("name", ["3-coupled", "2-coupled"])
def test_inertia_and_metric_symmetric_positive_definite(name):
    sw = SWIMMERS[name]
    for th in [(0.0, 0.0), (2.1, -2.1), (-1.5, 1.5)]:
        for M in (sw.total_inertia(th), sw.locked_inertia(th), sw.metric(th)):
            np.testing.assert_allclose(M, M.T, atol=1e-10 * np.abs(M).max())
            assert np.linalg.eigvalsh(M).min() > 0


def test_coupling_changes_the_answer():
    # coupled and decoupled differ by more than discretisation error (the BEM is really used)
    th = (-1.5, 1.5)
    Ac, Ad = SWIMMERS["3-coupled"].connection(th), SWIMMERS["3-decoupled"].connection(th)
    assert np.abs(Ac - Ad).max() > 1e-2 * np.abs(Ad).max()


def test_curvature_against_independent_finite_differences():
    sw = SWIMMERS["3-coupled"]
    th, h = np.array([-1.2, 1.7]), 2e-3

    def dA(i):
        e = np.zeros(2)
        e[i] = h
        return (sw.connection(th + e) - sw.connection(th - e)) / (2 * h)

    A = sw.connection(th)
    g = dA(0)[:, 1] - dA(1)[:, 0] - se2.bracket(A[:, 0], A[:, 1])
    np.testing.assert_allclose(sw.curvature(th), g, rtol=1e-4, atol=1e-4 * np.abs(g).max())


def test_vectorised_over_leading_dimensions():
    sw = SWIMMERS["3-decoupled"]
    th = np.array([[[0.1, 0.2], [0.5, -0.4]], [[-1.0, 1.0], [1.5, 0.3]]])
    A, g, M = sw.connection(th), sw.curvature(th), sw.metric(th)
    assert A.shape == (2, 2, 3, 2) and g.shape == (2, 2, 3) and M.shape == (2, 2, 2, 2)
    np.testing.assert_allclose(A[1, 0], sw.connection(th[1, 0]))
    np.testing.assert_allclose(g[0, 1], sw.curvature(th[0, 1]))


def test_invalid_shape_is_rejected_everywhere():
    sw = SWIMMERS["3-coupled"]
    for f in (sw.connection, sw.curvature, sw.total_inertia, sw.metric):
        with pytest.raises(InvalidShapeError, match="links 1 and 2"):
            f((2.3, -2.3))
