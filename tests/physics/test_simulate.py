"""Reconstruction s' = -s A(theta) theta' (eq. 2.11): exact cases, Stokes (Theorem 3.1), small
loops, start-point dependence (paper Fig. 6) and conservation of the total impulse."""

import numpy as np
import pytest
from scipy.integrate import quad

from gaitopt import ShapePath, Swimmer
from gaitopt.physics import se2
from gaitopt.physics.motion import simulate

DEC3 = Swimmer(hydrodynamics="decoupled")
COUP3 = Swimmer()
TWO_PI = 2.0 * np.pi


def loop(centre, r, delta=0.0, clockwise=True):
    """Circle of radius r about centre; clockwise like the paper's loop (4.6) by default."""
    s = -1.0 if clockwise else 1.0
    c0, c1 = centre
    return ShapePath(
        lambda t: np.array([c0 + r * np.cos(t + delta), c1 + s * r * np.sin(t + delta)]),
        lambda t: np.array([-r * np.sin(t + delta), s * r * np.cos(t + delta)]),
    )


PAPER_LOOP = loop((-1.5, 1.5), 0.46)  # eq. (4.6): th1 = -1.5 + .46 cos t, th2 = 1.5 - .46 sin t


def disk_integral(sw, centre, r, nr, nphi):
    """Gauss-Legendre (in radius) x trapezoid (in angle) quadrature of gamma over a disk."""
    x, w = np.polynomial.legendre.leggauss(nr)
    rr, wr = 0.5 * r * (x + 1.0), 0.5 * r * w
    phi = TWO_PI * np.arange(nphi) / nphi
    pts = np.array([[centre[0] + ri * np.cos(p), centre[1] + ri * np.sin(p)] for ri in rr for p in phi])
    g = sw.curvature(pts).reshape(nr, nphi, 3)
    return np.einsum("i,ijk->k", wr * rr, g) * TWO_PI / nphi


# -- exact cases ------------------------------------------------------------------------------


class ConstantConnection:
    def __init__(self, A):
        self.A = np.asarray(A, dtype=float)

    def connection(self, theta):
        return self.A


def test_constant_connection_straight_path_is_exponential():
    # xi = -A d is constant along theta = theta0 + t d, so s(T) = s0 exp(-T A d)
    A = np.array([[0.3, -1.0], [2.0, 0.5], [0.4, 0.7]])
    d = np.array([0.2, -0.1])
    s0 = np.array([1.0, -2.0, 0.3])
    path = ShapePath(lambda t: np.array([0.1, 0.2]) + t * d, lambda t: d)
    t = np.linspace(0.0, 3.0, 7)
    s = simulate(ConstantConnection(A), t, path, s0=s0)
    for tk, sk in zip(t, s):
        np.testing.assert_allclose(sk, se2.compose(s0, se2.exp(-tk * A @ d)), atol=1e-9)


def test_rotation_is_minus_the_line_integral_of_A_omega():
    # the SO(2) part is Abelian: beta(T) = -int A_w(theta) theta' dt (eq. 3.8), by quadrature
    ref, _ = quad(lambda t: -DEC3.connection(PAPER_LOOP.theta(t))[2] @ PAPER_LOOP.dtheta(t), 0.0, TWO_PI, epsabs=1e-13, limit=200)
    beta = simulate(DEC3, [0.0, TWO_PI], PAPER_LOOP)[-1, 2]
    assert beta == pytest.approx(ref, abs=1e-9)


def test_samples_spline_converges_to_the_exact_path():
    # the CLI's route: a periodic cubic spline through samples of the loop; the net motion
    # converges to that of the exact path at (at least) third order in the sample spacing
    exact = simulate(DEC3, [0.0, TWO_PI], PAPER_LOOP)[-1]
    errs = []
    for n in (17, 33):
        t = np.linspace(0.0, TWO_PI, n)
        th = np.array([PAPER_LOOP.theta(tk) for tk in t])
        errs.append(np.abs(simulate(DEC3, t, th)[-1] - exact).max())
    assert errs[-1] < 1e-4 * np.abs(exact).max()
    assert all(e1 / e2 > 8.0 for e1, e2 in zip(errs, errs[1:])), errs


def test_shape_path_from_samples_periodicity_and_errors():
    t = np.linspace(0.0, TWO_PI, 40)
    closed = np.c_[np.cos(t), np.sin(t)]
    sp = ShapePath.from_samples(t, closed)
    np.testing.assert_allclose(sp.dtheta(0.0), sp.dtheta(TWO_PI), atol=1e-12)  # periodic spline
    opened = ShapePath.from_samples(t, np.c_[t, t**2])
    np.testing.assert_allclose(opened.theta(1.3), [1.3, 1.69], atol=1e-10)  # not-a-knot is exact on quadratics
    with pytest.raises(ValueError, match="increasing"):
        ShapePath.from_samples(t[::-1], closed)
    with pytest.raises(ValueError, match="shape"):
        ShapePath.from_samples(t, closed[:, 0])  # samples (m, n_shape): any n (a chain's N - 1), never 1-D
    with pytest.raises(ValueError, match="shape"):
        ShapePath.from_samples(t[:-1], closed)
    with pytest.raises(ValueError):
        simulate(DEC3, [0.0, 0.0], PAPER_LOOP)


# -- Theorem 3.1 (Stokes) and the start point (Fig. 6) -----------------------------------------


@pytest.mark.parametrize("sw,nr,nphi", [(DEC3, 10, 20), (COUP3, 12, 24)], ids=["decoupled", "coupled"])
def test_net_rotation_is_area_integral_of_gamma_omega(sw, nr, nphi):
    """Loop (4.6) is clockwise in the (th1, th2) plane, so beta = -oint A_w dth = +iint gamma_w."""
    beta = simulate(sw, [0.0, TWO_PI], PAPER_LOOP)[-1, 2]
    area = disk_integral(sw, (-1.5, 1.5), 0.46, nr, nphi)[2]
    assert beta == pytest.approx(area, abs=1e-9)
    assert beta > 0.5  # the paper's clockwise loop turns the body counterclockwise


def test_reversed_loop_reverses_rotation():
    cw = simulate(DEC3, [0.0, TWO_PI], PAPER_LOOP)[-1]
    ccw = simulate(DEC3, [0.0, TWO_PI], loop((-1.5, 1.5), 0.46, clockwise=False))[-1]
    assert ccw[2] == pytest.approx(-cw[2], abs=1e-9)


def test_rotation_independent_of_start_point_translation_not():
    ends = np.array([simulate(DEC3, [0.0, TWO_PI], loop((-1.5, 1.5), 0.46, delta))[-1] for delta in (0.0, 1.0, 2.5, 4.0)])
    np.testing.assert_allclose(ends[:, 2], ends[0, 2], atol=1e-9)
    # translations differ by a sizeable fraction of the net displacement (paper Fig. 6a)
    d = np.linalg.norm(ends[:, :2] - ends[0, :2], axis=1)
    assert d[1:].min() > 0.1 * np.linalg.norm(ends[0, :2]) > 0.1


# -- small loops --------------------------------------------------------------------------------


def test_small_loops_rate():
    """ccw circle of radius r (area eps = pi r^2) about th0: log s(T) = -eps gamma(th0) + error.

    Expected orders.  Rotation (Abelian): error = -iint (gamma_w - gamma_w(th0)) = O(r^4) for a
    disk centred at th0 (the linear term integrates to zero), so error_w / eps = O(eps).
    Translation: the holonomy based at the start point th0 + (r, 0) is the one based at th0
    conjugated by the transport over a distance r, exp(O(r)); that changes log s by a bracket
    O(r) x O(eps) = O(eps^1.5), so error / eps = O(eps^0.5).
    """
    th0 = np.array([0.6, -0.9])  # generic: all components of gamma are nonzero
    g0 = DEC3.curvature(th0)
    assert np.all(np.abs(g0) > 0.1)
    eps, err, err_w = [], [], []
    for r in (0.1, 0.05, 0.025, 0.0125):
        e = np.pi * r * r
        s = simulate(DEC3, [0.0, TWO_PI], loop(th0, r, clockwise=False), rtol=1e-12, atol=1e-14)[-1]
        d = se2.log(s) + e * g0
        eps.append(e)
        err.append(np.linalg.norm(d) / e)
        err_w.append(abs(d[2]) / e)
    rate = np.polyfit(np.log(eps), np.log(err), 1)[0]
    rate_w = np.polyfit(np.log(eps), np.log(err_w), 1)[0]
    print(f"\nsmall loops: error/eps ~ eps^{rate:.3f} (expected 0.5), rotation ~ eps^{rate_w:.3f} (expected 1)")
    print("  eps:", " ".join(f"{e:.2e}" for e in eps), "\n  error/eps:", " ".join(f"{e:.2e}" for e in err))
    assert err[-1] < 0.01 * np.linalg.norm(g0)  # -eps gamma is the leading term
    assert 0.45 <= rate <= 0.7
    assert rate_w >= 0.9


# -- impulse conservation ---------------------------------------------------------------------


def spatial_impulse(sw, path, s, times, h=3e-3):
    """Total spatial impulse of body + fluid at ``times`` from finite differences of the world
    poses of every link along the simulated motion (never from A).

    Xi_j = g_j^-1 g_j' (4th-order central differences of g_j = s x_j(theta)); body momenta
    mu = I Xi (I = total inertia, blocks in each link's frame); in the inertial frame
    (Ad*_{g_j^-1}) the linear momentum is R_j mu_j[:2] and the angular momentum about the origin
    mu_j[2] + x_j p_y - y_j p_x.  Returns (sum over links, largest single-link value) per time.
    """
    off = np.array([-2.0, -1.0, 1.0, 2.0]) * h
    T = np.sort(np.r_[times, (times[:, None] + off).ravel()])
    S = s(T)

    def poses(k):
        return np.array([[*e.center, e.angle] for e in sw.ellipses(path.theta(T[k]), frame=S[k])])

    tot, big = [], []
    for t in times:
        k = int(np.argmin(np.abs(T - t)))
        G = [poses(k + o) for o in (-2, -1, 1, 2)]
        g0 = poses(k)
        dG = (8.0 * (G[2] - G[1]) - (G[3] - G[0])) / (12.0 * h)
        Xi = []
        for (_, _, b), (dx, dy, db) in zip(g0, dG):
            c, sn = np.cos(b), np.sin(b)
            Xi += [c * dx + sn * dy, -sn * dx + c * dy, db]
        mu = sw.total_inertia(path.theta(t)) @ np.array(Xi)
        parts = []
        for j, (x, y, b) in enumerate(g0):
            c, sn = np.cos(b), np.sin(b)
            p = np.array([c * mu[3 * j] - sn * mu[3 * j + 1], sn * mu[3 * j] + c * mu[3 * j + 1]])
            parts.append([p[0], p[1], mu[3 * j + 2] + x * p[1] - y * p[0]])
        parts = np.array(parts)
        tot.append(parts.sum(axis=0))
        big.append(np.abs(parts).max(axis=0))
    return np.array(tot), np.array(big)


@pytest.mark.parametrize("sw", [COUP3, Swimmer(links=2), DEC3], ids=["3-coupled", "2-coupled", "3-decoupled"])
def test_total_impulse_stays_zero(sw):
    times = np.linspace(0.4, TWO_PI - 0.4, 7)
    s0 = np.array([5.0, -3.0, 0.7])  # start anywhere: the inertial impulse is still zero

    def run(T):
        return simulate(sw, np.r_[0.0, T], PAPER_LOOP, s0=s0, rtol=1e-11, atol=1e-12)[1:]

    tot, big = spatial_impulse(sw, PAPER_LOOP, run, times)
    assert np.all(np.abs(tot) <= 1e-7 * big), np.abs(tot / big).max()


def test_impulse_check_detects_a_wrong_sign():
    # negative control: integrating s' = +s A theta' (wrong sign) does not conserve the impulse
    class Flipped:
        def connection(self, theta):
            return -DEC3.connection(theta)

    times = np.linspace(0.4, TWO_PI - 0.4, 3)

    def run(T):
        return simulate(Flipped(), np.r_[0.0, T], PAPER_LOOP, rtol=1e-11, atol=1e-12)[1:]

    tot, big = spatial_impulse(DEC3, PAPER_LOOP, run, times)
    assert np.abs(tot / big).max() > 0.1
