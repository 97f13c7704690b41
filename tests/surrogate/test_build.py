"""Building a table: valid and computed nodes, physics at the nodes, mirror symmetry, the grid options."""

from __future__ import annotations

import numpy as np
import pytest

from gaitopt import Swimmer
from gaitopt.errors import UserError
from gaitopt.surrogate.build import build_table
from gaitopt.surrogate.table import physics_gap

DEC = Swimmer(hydrodynamics="decoupled")


def test_valid_and_computed_flags(tiny):
    d = DEC.min_distances(np.stack(np.meshgrid(tiny.theta1, tiny.theta2, indexing="ij"), -1))
    np.testing.assert_array_equal(tiny.valid, d >= DEC.clearance)
    np.testing.assert_array_equal(tiny.computed, d >= physics_gap(DEC))
    # the vectorised distances against the scalar exact ones, at nodes near the clearance
    rng = np.random.default_rng(0)
    sel = np.argwhere(np.abs(d - DEC.clearance) < 2.0)
    for i, j in sel[rng.choice(len(sel), 15, replace=False)]:
        exact = DEC.min_distance((tiny.theta1[i], tiny.theta2[j]))
        assert d[i, j] == pytest.approx(exact, abs=1e-9)
        assert tiny.valid[i, j] == DEC.is_valid((tiny.theta1[i], tiny.theta2[j]))
    assert 0 < tiny.valid.sum() < tiny.valid.size  # the corners of the grid are invalid
    assert not np.any(tiny.valid & ~tiny.computed)
    for v in (tiny.A, tiny.gamma, tiny.metric):
        assert np.all(np.isfinite(v))


def test_nodes_hold_direct_bem_values(tiny):
    idx = np.argwhere(tiny.computed)[::7][:8]
    for i, j in idx:
        th = (tiny.theta1[i], tiny.theta2[j])
        np.testing.assert_allclose(tiny.A[i, j], DEC.connection(th, check=False), atol=1e-12)
        np.testing.assert_allclose(tiny.gamma[i, j], DEC.curvature(th, check=False), atol=1e-11)
        np.testing.assert_allclose(tiny.metric[i, j], DEC.metric(th, check=False), rtol=1e-12)


def test_coupled_tiny_table_and_symmetry():
    """A small coupled table: nodes equal the direct BEM (connection, curvature, metric), and the
    mirror symmetry used to halve the work holds for the BEM itself."""
    sw = Swimmer()
    tab = build_table(sw, theta_range=(-2.0, 2.0), step=0.8, workers=1, progress=False, patches=False)
    assert tab.meta["symmetry"]
    for i, j in [(1, 2), (4, 3), (0, 5)]:  # (4, 3) and (0, 5) are mirror images of computed ones
        th = (tab.theta1[i], tab.theta2[j])
        np.testing.assert_allclose(tab.A[i, j], sw.connection(th), rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(tab.gamma[i, j], sw.curvature(th), rtol=1e-8, atol=1e-8)
        np.testing.assert_allclose(tab.metric[i, j], sw.metric(th), rtol=1e-9)
    th = np.array([-1.1, 0.6])
    np.testing.assert_allclose(sw.connection(-th), np.diag([-1.0, 1.0, 1.0]) @ sw.connection(th), atol=1e-9)
    np.testing.assert_allclose(sw.curvature(-th), np.array([1.0, -1.0, -1.0]) * sw.curvature(th), atol=1e-8)


def test_symmetry_gives_same_table(tiny, tiny_options):
    plain = build_table(DEC, symmetry=False, **tiny_options)
    assert tiny.meta["symmetry"] and not plain.meta["symmetry"]
    for name in ("A", "gamma", "metric", "valid", "computed"):
        np.testing.assert_allclose(getattr(tiny, name), getattr(plain, name), atol=1e-12)


def test_surrogate_interpolates_the_nodes(tiny):
    s = tiny.surrogate()
    T = np.stack(np.meshgrid(tiny.theta1, tiny.theta2, indexing="ij"), -1)
    np.testing.assert_allclose(s.connection(T), tiny.A, atol=1e-11)
    np.testing.assert_allclose(s.curvature(T), tiny.gamma, atol=1e-11)


def test_decoupled_tables_need_no_patches(tiny):
    assert tiny.patches == [] and tiny.meta["patches"] == []


def test_bad_grid_options():
    for kw in (dict(theta_range=(1.0, -1.0)), dict(step=-0.1), dict(step=float("nan")), dict(step=3.0), dict(theta_range=(-4.0, 4.0))):
        with pytest.raises(UserError):
            build_table(DEC, **{"workers": 1, "progress": False, **kw})
