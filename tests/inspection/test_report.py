"""Sideways gaits simulated with the direct BEM: parasitic motion small and shrinking with the loop."""

from __future__ import annotations

import pytest

from gaitopt.inspection.report import sideways_scaling


def test_sideways_parasitic_motion_small_and_shrinking(body):
    sw, sur = body
    rows = sideways_scaling(sw, sur, [0.4, 0.1, 0.025], point=None)
    for r in rows:
        assert r["y"] == pytest.approx(r["distance"], rel=0.05)  # first-order sizing is close
        assert r["x_over_y"] < 0.1 and r["beta_over_y"] < 0.1
    # parasitic forward motion per lateral motion shrinks with the loop (first order in the radius)
    xr = [r["x_over_y"] for r in rows]
    assert xr[0] > xr[1] > xr[2]
    assert xr[0] / xr[2] > 2.0
