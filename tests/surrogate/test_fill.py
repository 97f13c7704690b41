"""Smooth fill of the nodes without physics."""

from __future__ import annotations

import numpy as np

from gaitopt.surrogate.fill import smooth_fill


def test_smooth_fill_reproduces_quadratics_and_stays_bounded():
    x = np.linspace(0, 1, 15)
    X, Y = np.meshgrid(x, x, indexing="ij")
    v = np.stack([1 + X - 2 * Y + X * Y + 3 * X**2, np.cos(X + Y)], axis=-1)
    known = np.ones(X.shape, bool)
    known[4:9, 5:11] = False
    out = smooth_fill(v, known, (x[1], x[1]))
    np.testing.assert_allclose(out[..., 0], v[..., 0], atol=1e-8)  # a quadratic is its own fill
    np.testing.assert_array_equal(out[known], v[known])
    # a large hole far from the data: harmonic beyond the band, so within the data's range
    known = (X + Y < 0.3)
    out = smooth_fill(v, known, (x[1], x[1]), band=2)
    assert np.all(np.isfinite(out))
    assert np.abs(out[..., 1]).max() <= 1.5 * np.abs(v[known][:, 1]).max()
