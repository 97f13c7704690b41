"""Geometry studies along the C-shape line."""

import numpy as np
import pytest

from gaitopt import Swimmer
from gaitopt.theory.studies import (
    DiagonalStudy,
    aspect_study,
    diagonal_curvature,
    diagonal_shapes,
    gap_study,
    link_study,
)

DEC = Swimmer(hydrodynamics="decoupled")


def test_diagonal_shapes_are_c_shapes_at_distance_r():
    P = diagonal_shapes([0.0, 1.0, 2.5])
    np.testing.assert_allclose(P[:, 0], -P[:, 1])
    np.testing.assert_allclose(np.linalg.norm(P, axis=1), [0.0, 1.0, 2.5])
    assert np.all(P[1:, 0] < 0)  # the quadrant of loop (4.6)


def test_diagonal_curvature_matches_swimmer_and_stops_at_contact():
    r = np.array([0.5, 1.5, 3.5, 1.0])  # 3.5 rad is past contact; everything after it is dropped
    g, ok = diagonal_curvature(DEC, r)
    assert ok.tolist() == [True, True, False, False]
    assert np.isnan(g[2:]).all()
    for k in range(2):
        assert g[k] == pytest.approx(DEC.curvature(diagonal_shapes(r[k]))[2], rel=1e-12)


def test_studies_build_the_requested_bodies():
    gs = gap_study((1.0, 4.0), r=[0.5, 1.0], hydrodynamics="decoupled")
    assert [sw.hinge_gap for sw in gs.swimmers] == [1.0, 4.0]
    assert all(sw.aspect_ratio == 10.0 for sw in gs.swimmers)
    a = aspect_study((5.0, 20.0), r=[0.5], hinge_gap=2.0, overall_length=128.0, hydrodynamics="decoupled")
    assert [sw.semi_major for sw in a.swimmers] == [20.0, 20.0]  # fixed gap and length fix a
    assert [sw.b for sw in a.swimmers] == [4.0, 1.0]
    with pytest.raises(ValueError, match="too short"):
        aspect_study(overall_length=8.0, hinge_gap=2.0)
    ls = link_study(r=[0.5], hydrodynamics="decoupled")
    assert [sw.links for sw in ls.swimmers] == [3, 2]
    assert ls.values.shape == (2, 1) and np.all(np.isfinite(ls.values))


def test_ordering_detects_monotone_and_non_monotone_families():
    r = np.array([0.0, 0.5, 1.0, 1.5])
    inc = np.array([[0, 1, 2, 3], [0, 2, 3, 4], [0, 3, 4, 5.0]])
    ok = np.ones_like(inc, bool)
    st = DiagonalStudy("t", "p", [1, 2, 3], r, inc, ok, [])
    o = st.ordering(r_min=0.2)
    assert o["increasing_fraction"] == 1.0 and o["common_r"] == 3
    mixed = inc.copy()
    mixed[2, 3] = 0.0
    assert DiagonalStudy("t", "p", [1, 2, 3], r, mixed, ok, []).ordering(0.2)["increasing_fraction"] == pytest.approx(2 / 3)
    none = ok.copy()
    none[0, 1:] = False
    assert DiagonalStudy("t", "p", [1, 2, 3], r, inc, none, []).ordering(0.2)["increasing_fraction"] is None
