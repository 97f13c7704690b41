"""Building a table: valid and computed nodes, physics at the nodes, mirror symmetry, the grid options."""

from __future__ import annotations

import numpy as np
import pytest

from gaitopt import Swimmer
from gaitopt.errors import UserError
from gaitopt.surrogate.build import build_table
from gaitopt.surrogate.sampling import sample_physics
from gaitopt.surrogate.table import TABLE_BEM_TOL, bem_swimmer, physics_gap, symmetry_image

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
    """A small coupled table: nodes equal the direct BEM at the table's tolerance (connection,
    curvature, metric), and the mirror and swap symmetries used to cut the work hold for the BEM itself."""
    sw = Swimmer()
    tab = build_table(sw, theta_range=(-2.0, 2.0), step=0.8, workers=1, progress=False, patches=False)
    assert tab.meta["symmetry"]
    ref = bem_swimmer(sw)
    # (1, 2) computed, (0, 5) a mirror image (the mirror is exact in the BEM's discretisation)
    for i, j in [(1, 2), (0, 5)]:
        th = (tab.theta1[i], tab.theta2[j])
        np.testing.assert_allclose(tab.A[i, j], ref.connection(th), rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(tab.gamma[i, j], ref.curvature(th), rtol=1e-8, atol=1e-8)
        np.testing.assert_allclose(tab.metric[i, j], ref.metric(th), rtol=1e-9)
    # swap images of (1, 2): (2, 1), and (3, 4) with the mirror; the swap holds to the BEM's
    # accuracy (its nodes turn with the middle link), within 1% of the 2e-6 goal as the samples
    goal = 1e-2 * 2e-6 * np.abs(tab.A).max()
    for i, j in [(2, 1), (3, 4)]:
        th = (tab.theta1[i], tab.theta2[j])
        np.testing.assert_allclose(tab.A[i, j], sw.connection(th), rtol=0, atol=goal)
        np.testing.assert_allclose(tab.gamma[i, j], sw.curvature(th), rtol=0, atol=10 * goal)
        np.testing.assert_allclose(tab.metric[i, j], sw.metric(th), rtol=1e-2 * 2e-6)
    th = np.array([-1.1, 0.6])
    for s in (sw, Swimmer(links=2)):
        A, G, M = (v[None] for v in (s.connection(th), s.curvature(th), s.metric(th)))
        for mirror, swap, image in ((True, False, -th), (False, True, th[::-1]), (True, True, -th[::-1])):
            a, g, m = symmetry_image(A, G, M, mirror, swap)
            np.testing.assert_allclose(a[0], s.connection(image), atol=1e-9)
            np.testing.assert_allclose(g[0], s.curvature(image), atol=1e-8)
            np.testing.assert_allclose(m[0], s.metric(image), rtol=1e-10)


def test_table_bem_tolerance_is_far_below_the_spline_goal():
    """The table's BEM tolerance changes A by well under 1% of the 2e-6 (of max |A|) accuracy goal,
    at shapes with the links close (many terms) and apart."""
    sw = Swimmer()
    th = np.array([[1.9, -2.2], [2.05, -2.05], [0.3, -0.4], [-1.5, 1.5]])
    assert [sw.min_distance(t) > physics_gap(sw) for t in th] == [True] * 4
    A, G, _ = sample_physics(sw, th, workers=1, progress=False)
    At, Gt, _ = sample_physics(bem_swimmer(sw), th, workers=1, progress=False)
    assert bem_swimmer(sw).tol == TABLE_BEM_TOL > sw.tol
    assert np.abs(At - A).max() < 1e-2 * 2e-6 * 23.85  # 23.85: max |A| of the paper body's table
    assert np.abs(Gt - G).max() < 1e-2 * 2e-6 * 57.7 * 10  # gamma: its errors are ~10x those of A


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
