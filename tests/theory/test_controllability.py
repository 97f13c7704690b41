"""Lie algebra rank condition: bracket definitions checked against Jacobi-Lie brackets of vector fields."""

import numpy as np
import pytest

from gaitopt import Swimmer
from gaitopt.physics import se2
from gaitopt.surrogate.sampled import sample_maps
from gaitopt.theory.controllability import bracket_elements, controllability_map, span_measure


class Toy:
    """A smooth analytic connection (rows u, v, omega; columns theta1, theta2)."""

    def __init__(self, rotation: bool = True):
        self.rotation = rotation

    def connection(self, theta):
        th = np.asarray(theta, dtype=float)
        t1, t2 = th[..., 0], th[..., 1]
        k = 1.0 if self.rotation else 0.0
        A = np.stack(
            [
                np.stack([1 + 0.3 * np.sin(t2), 0.5 * np.cos(t1)], -1),
                np.stack([0.2 * t1 * t2, -0.7 + 0.1 * t1**2], -1),
                np.stack([k * (0.4 + 0.2 * np.cos(t1 + t2)), -k * 0.3 * np.sin(t1)], -1),
            ],
            -2,
        )
        return A


def _field(model, i):
    """Control vector field X_i = d/dtheta_i - (A_i)^L on (theta1, theta2, x, y, beta)."""

    def X(q):
        out = np.zeros(5)
        out[i] = 1.0
        out[2:] = se2.pose_rate(q[2:], -model.connection(q[:2])[:, i])
        return out

    return X


def _lie(X, Y, h):
    """Jacobi-Lie bracket [X, Y] = DY X - DX Y by central differences."""

    def Z(q):
        def D(F, v):
            return (F(q + h * v) - F(q - h * v)) / (2 * h)

        return D(Y, X(q)) - D(X, Y(q))

    return Z


def test_brackets_are_minus_curvature_and_its_covariant_derivative():
    toy = Toy()
    X1, X2 = _field(toy, 0), _field(toy, 1)
    X12 = _lie(X1, X2, 1e-5)
    for q in (np.array([0.3, -0.2, 1.0, 2.0, 0.7]), np.array([-1.1, 0.9, -3.0, 0.5, -2.0])):
        e = bracket_elements(toy, q[:2], source="connection")
        z = X12(q)
        np.testing.assert_allclose(z[:2], 0.0, atol=1e-8)
        np.testing.assert_allclose(z[2:], se2.pose_rate(q[2:], -e["gamma"]), atol=1e-7)
        for k, Xk in enumerate((X1, X2)):
            zk = _lie(Xk, X12, 1e-3)(q)
            np.testing.assert_allclose(zk[:2], 0.0, atol=1e-6)
            np.testing.assert_allclose(zk[2:], se2.pose_rate(q[2:], -e["D"][k]), atol=2e-5)


def test_span_measure():
    assert span_measure(np.eye(3), 1.0) == pytest.approx(1.0)
    assert span_measure(np.array([[1.0, 0, 0], [0, 1, 0], [1, 1, 0]]), 1.0) == pytest.approx(0.0, abs=1e-12)
    # translation rows are scaled by the length: a tiny rotation is still a direction
    assert span_measure(np.array([[10.0, 0, 0], [0, 10, 0], [0, 0, 1e-3]]), 10.0) == pytest.approx(1.0)


def test_pure_translation_connection_never_spans():
    g = np.linspace(-1, 1, 5)
    cm = controllability_map(Toy(rotation=False), g, g, length=1.0, source="connection")
    assert np.all(cm.level == 3)  # all brackets of translations vanish: rank <= 2
    assert np.all(cm.gait_level == 4)


def test_decoupled_swimmer_map():
    sw = Swimmer(hydrodynamics="decoupled")
    g = np.linspace(-2.0, 2.0, 9)
    # sampled on the map's own grid: the map needs the validity mask of exactly these nodes
    m = sample_maps(sw, g, min_gap=0.5 * sw.clearance)
    cm = controllability_map(m.surrogate(), g, g, valid=m.valid, length=sw.l)
    s = cm.summary()
    assert s["valid_shapes"] == int(m.valid.sum())
    assert np.all(cm.level[~m.valid] == -1)
    # the paper: the first bracket suffices at most shapes, second-order brackets at the rest
    assert s["fibre_first_bracket_fraction"] > 0.8
    assert s["fibre_not_spanned_fraction"] == 0.0
    assert s["fibre_degenerate_points"] > 0
    assert s["fibre_min_span1_at_degenerate"] < 0.05  # the contour really is where the rank drops
    assert s["fibre_min_span2_at_degenerate"] > cm.tol
    # the gait condition never holds with the first bracket alone (one element)
    assert np.all(cm.span1[m.valid] >= 0) and np.all(cm.gait_level[m.valid] >= 2)
