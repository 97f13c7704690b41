"""SE(2) machinery against the matrix Lie group it represents (3x3 homogeneous matrices), and the
connection formulas written once: curvature (eq. 4.2), body velocity and reconstruction (eq. 2.11)."""

import casadi as ca
import numpy as np
import pytest
from scipy.linalg import expm, logm

from gaitopt.physics import se2

RNG = np.random.default_rng(12345)


def hat(xi):
    """Twist (u, v, omega) -> se(2) matrix [[omega J, v], [0, 0]]."""
    u, v, w = xi
    return np.array([[0.0, -w, u], [w, 0.0, v], [0.0, 0.0, 0.0]])


def vee(X):
    return np.array([X[0, 2], X[1, 2], X[1, 0]])


def mat(g):
    """Pose (x, y, beta) -> homogeneous matrix."""
    x, y, b = g
    c, s = np.cos(b), np.sin(b)
    return np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])


def unmat(G):
    return np.array([G[0, 2], G[1, 2], np.arctan2(G[1, 0], G[0, 0])])


def random_pose():
    return np.array([*RNG.normal(size=2) * 3.0, RNG.uniform(-np.pi, np.pi)])


def random_twist(scale=1.0):
    return RNG.normal(size=3) * scale


@pytest.mark.parametrize("k", range(5))
def test_bracket_is_matrix_commutator(k):
    a, b = random_twist(), random_twist()
    ref = vee(hat(a) @ hat(b) - hat(b) @ hat(a))
    np.testing.assert_allclose(se2.bracket(a, b), ref, atol=1e-14)


def test_bracket_vectorised_and_antisymmetric():
    a, b = RNG.normal(size=(4, 3)), RNG.normal(size=(4, 3))
    out = se2.bracket(a, b)
    assert out.shape == (4, 3)
    np.testing.assert_allclose(out, -se2.bracket(b, a), atol=1e-14)
    for i in range(4):
        np.testing.assert_allclose(out[i], se2.bracket(a[i], b[i]), atol=1e-14)


@pytest.mark.parametrize("k", range(5))
def test_adjoint_is_conjugation(k):
    g, xi = random_pose(), random_twist()
    G = mat(g)
    ref = vee(G @ hat(xi) @ np.linalg.inv(G))
    np.testing.assert_allclose(se2.adjoint(g) @ xi, ref, atol=1e-12)


@pytest.mark.parametrize("k", range(5))
def test_compose_inverse_are_group_operations(k):
    g1, g2 = random_pose(), random_pose()
    np.testing.assert_allclose(mat(se2.compose(g1, g2)), mat(g1) @ mat(g2), atol=1e-12)
    np.testing.assert_allclose(mat(se2.inverse(g1)), np.linalg.inv(mat(g1)), atol=1e-12)
    np.testing.assert_allclose(se2.compose(g1, se2.inverse(g1)), np.zeros(3), atol=1e-12)


@pytest.mark.parametrize("scale", [1e-14, 1e-3, 0.7, 2.5])
def test_exp_is_matrix_exponential(scale):
    for _ in range(3):
        xi = random_twist(scale)
        G = expm(hat(xi))
        got = se2.exp(xi)
        np.testing.assert_allclose(mat(got), G, atol=1e-13)
        assert got[2] == pytest.approx(xi[2], abs=1e-15)  # beta = omega (paper eq. 4.4)


@pytest.mark.parametrize("scale", [1e-13, 1e-3, 0.5, 2.0])
def test_log_inverts_exp(scale):
    for _ in range(3):
        xi = random_twist(scale)
        xi[2] = np.clip(xi[2], -3.0, 3.0)
        np.testing.assert_allclose(se2.log(se2.exp(xi)), xi, atol=1e-12 * max(1.0, scale))
        g = unmat(expm(hat(xi)))
        np.testing.assert_allclose(hat(se2.log(g)), np.real(logm(mat(g))), atol=1e-9)


def test_pose_rate_is_left_translation():
    # s' = s xi  <=>  d/dt mat(s) = mat(s) hat(xi)
    g, xi = random_pose(), random_twist()
    G = mat(g)
    dG = G @ hat(xi)
    rate = se2.pose_rate(g, xi)
    np.testing.assert_allclose(rate[:2], dG[:2, 2], atol=1e-13)
    assert rate[2] == pytest.approx(xi[2])
    # vectorised over leading axes
    gs, xis = np.stack([g, g]), np.stack([xi, 2 * xi])
    np.testing.assert_allclose(se2.pose_rate(gs, xis)[1], se2.pose_rate(g, 2 * xi), atol=1e-14)


def test_constant_twist_flow_is_exp():
    # integrating s' = s xi with constant xi from the identity for unit time gives exp(xi)
    from scipy.integrate import solve_ivp

    xi = np.array([1.3, -0.4, 0.9])
    sol = solve_ivp(lambda t, s: se2.pose_rate(s, xi), (0.0, 1.0), np.zeros(3), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(sol.y[:, -1], se2.exp(xi), atol=1e-10)


# -- the connection's curvature (eq. 4.2) and the reconstruction (eq. 2.11), written once ------------
SHAPES = [(0.3, -0.5), (-1.2, 0.4), (0.9, 1.1)]


def test_curvature_matches_swimmer_and_finite_differences(swimmer_variant):
    sw = swimmer_variant
    h = 1e-5
    shapes = [np.array(th) for th in SHAPES if sw.is_valid(th)]
    assert len(shapes) >= 2
    for th in shapes:
        A, dA1, dA2 = sw.connection_and_derivatives(th)
        gamma = sw.curvature(th)
        np.testing.assert_allclose(se2.curvature(A, dA1, dA2), gamma, rtol=1e-13, atol=1e-15)
        # independent: central differences of the connection, the bracket as a matrix commutator
        fd = [(sw.connection(th + h * e) - sw.connection(th - h * e)) / (2 * h) for e in np.eye(2)]
        np.testing.assert_allclose(fd[0], dA1, rtol=1e-6, atol=1e-7 * np.abs(dA1).max())
        np.testing.assert_allclose(fd[1], dA2, rtol=1e-6, atol=1e-7 * np.abs(dA2).max())
        X1, X2 = hat(A[:, 0]), hat(A[:, 1])
        by_hand = fd[0][:, 1] - fd[1][:, 0] - vee(X1 @ X2 - X2 @ X1)
        np.testing.assert_allclose(se2.curvature(A, *fd), gamma, rtol=1e-6, atol=1e-7 * np.abs(gamma).max())
        np.testing.assert_allclose(by_hand, gamma, rtol=1e-6, atol=1e-7 * np.abs(gamma).max())


def test_curvature_is_vectorised():
    rng = np.random.default_rng(1)
    A, dA1, dA2 = rng.normal(size=(3, 4, 5, 3, 2))
    out = se2.curvature(A, dA1, dA2)
    assert out.shape == (4, 5, 3)
    for i in range(4):
        for j in range(5):
            np.testing.assert_array_equal(out[i, j], se2.curvature(A[i, j], dA1[i, j], dA2[i, j]))


def test_body_velocity_and_reconstruction_numpy_equals_casadi():
    rng = np.random.default_rng(2)
    A_num = rng.normal(size=(3, 2))
    dth_num = rng.normal(size=2)
    beta_num = 0.7
    # numpy scalars
    xi_np = se2.body_velocity(A_num.tolist(), dth_num.tolist())
    rate_np = se2.reconstruction(beta_num, xi_np)
    np.testing.assert_allclose(xi_np, -A_num @ dth_num, rtol=1e-14)
    # CasADi SX, evaluated at the same numbers
    A_sx = ca.SX.sym("A", 3, 2)
    dth_sx = ca.SX.sym("dth", 2)
    beta_sx = ca.SX.sym("beta")
    xi_sx = se2.body_velocity([[A_sx[i, j] for j in range(2)] for i in range(3)], [dth_sx[0], dth_sx[1]])
    rate_sx = se2.reconstruction(beta_sx, xi_sx)
    f = ca.Function("f", [A_sx, dth_sx, beta_sx], [ca.vertcat(*xi_sx), ca.vertcat(*rate_sx)])
    xi_ca, rate_ca = (np.asarray(v).ravel() for v in f(A_num, dth_num, beta_num))
    np.testing.assert_allclose(xi_ca, xi_np, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(rate_ca, rate_np, rtol=1e-14, atol=1e-15)
    # numpy arrays of samples (a whole trajectory at once)
    As = rng.normal(size=(7, 3, 2))
    dths = rng.normal(size=(7, 2))
    betas = rng.normal(size=7)
    xi_vec = se2.body_velocity([[As[:, i, j] for j in range(2)] for i in range(3)], [dths[:, 0], dths[:, 1]])
    rate_vec = se2.reconstruction(betas, xi_vec)
    for k in range(7):
        rate_k = np.asarray(f(As[k], dths[k], betas[k])[1]).ravel()
        np.testing.assert_allclose([r[k] for r in rate_vec], rate_k, rtol=1e-13, atol=1e-15)
