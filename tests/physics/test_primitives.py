"""The shared physics primitives agree with the independent ways of computing the same thing.

se2.curvature (eq. 4.2) against Swimmer.curvature and against finite differences of the connection;
se2.body_velocity / se2.reconstruction with numpy and with CasADi SX; se2.pose_rate against the
matrix product s * xi^; Swimmer.centroid, as_dict, min_gap; the ConnectionModel protocol.
"""

from __future__ import annotations

import json

import casadi as ca
import numpy as np
import pytest

from gaitopt import Swimmer
from gaitopt.physics import se2
from gaitopt.physics.model import ConnectionModel
from gaitopt.surrogate.store import surrogate_for

SHAPES = [(0.3, -0.5), (-1.2, 0.4), (0.9, 1.1)]
SWIMMERS = [
    Swimmer(),
    Swimmer(links=2),
    Swimmer(hydrodynamics="decoupled"),
    Swimmer(links=2, hydrodynamics="decoupled", aspect_ratio=6.0),
]


def hat(xi):
    """se(2) twist (u, v, omega) as a 3x3 matrix."""
    u, v, w = xi
    return np.array([[0.0, -w, u], [w, 0.0, v], [0.0, 0.0, 0.0]])


def vee(X):
    return np.array([X[0, 2], X[1, 2], X[1, 0]])


def pose_matrix(pose):
    x, y, b = pose
    c, s = np.cos(b), np.sin(b)
    return np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])


@pytest.mark.parametrize("sw", SWIMMERS, ids=lambda s: f"{s.links}-{s.hydrodynamics}")
def test_curvature_matches_swimmer_and_finite_differences(sw):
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


def test_pose_rate_is_the_matrix_product():
    rng = np.random.default_rng(3)
    poses = rng.normal(size=(6, 3)) * [10.0, 10.0, 2.0]
    xis = rng.normal(size=(6, 3))
    rates = se2.pose_rate(poses, xis)
    assert rates.shape == (6, 3)
    for s, xi, rate in zip(poses, xis, rates):
        dS = pose_matrix(s) @ hat(xi)  # s' = s xi^
        R = pose_matrix(s)[:2, :2]
        expected = [dS[0, 2], dS[1, 2], (R.T @ dS[:2, :2])[1, 0]]
        np.testing.assert_allclose(rate, expected, rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(se2.pose_rate(s, xi), rate, rtol=0, atol=0)


@pytest.mark.parametrize("sw", SWIMMERS, ids=lambda s: f"{s.links}-{s.hydrodynamics}")
def test_centroid_is_mean_of_link_centres(sw):
    rng = np.random.default_rng(4)
    thetas = rng.uniform(-1.5, 1.5, size=(5, 2))
    poses = rng.normal(size=(5, 3)) * [30.0, 30.0, 2.0]
    body = sw.centroid(thetas)
    plane = sw.centroid(thetas, poses)
    assert body.shape == plane.shape == (5, 2)
    for th, pose, cb, cp in zip(thetas, poses, body, plane):
        np.testing.assert_allclose(cb, np.mean([e.center for e in sw.ellipses(th)], axis=0), atol=1e-12)
        np.testing.assert_allclose(cp, np.mean([e.center for e in sw.ellipses(th, frame=pose)], axis=0), atol=1e-12)


@pytest.mark.parametrize("sw", SWIMMERS, ids=lambda s: f"{s.links}-{s.hydrodynamics}")
def test_as_dict_round_trip(sw):
    d = sw.as_dict()
    assert Swimmer(**d) == sw
    assert Swimmer(**json.loads(json.dumps(d))) == sw
    assert d["links"] == sw.links and d["hydrodynamics"] == sw.hydrodynamics


def test_min_gap_is_min_of_min_distance():
    sw = Swimmer(hydrodynamics="decoupled")
    rng = np.random.default_rng(5)
    thetas = rng.uniform(-2.2, 2.2, size=(25, 2))
    d, where = sw.min_gap(thetas)
    dists = [sw.min_distance(t) for t in thetas]
    assert d == min(dists)
    np.testing.assert_array_equal(where, thetas[int(np.argmin(dists))])
    d1, w1 = sw.min_gap(thetas[3])  # one shape
    assert d1 == sw.min_distance(thetas[3]) and w1.tolist() == thetas[3].tolist()


def test_connection_model_protocol():
    models = [Swimmer(), Swimmer(hydrodynamics="decoupled"), surrogate_for(Swimmer()), surrogate_for(Swimmer(links=2))]
    th = np.array([[0.3, -0.4], [-0.2, 0.5]])
    for m in models:
        assert isinstance(m, ConnectionModel), type(m)
        assert np.asarray(m.connection(th)).shape == (2, 3, 2)
        assert np.asarray(m.curvature(th)).shape == (2, 3)
        assert np.asarray(m.metric(th)).shape == (2, 2, 2)
    assert not isinstance(object(), ConnectionModel)
    # the shipped table's surrogate is a model of the same body as the direct BEM
    sw, sur = models[0], models[2]
    np.testing.assert_allclose(sur.connection(th), sw.connection(th), rtol=1e-3, atol=1e-4)
