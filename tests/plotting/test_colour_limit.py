"""Every signed map's colour bar spans its data: the largest |Z| over the valid shapes (one helper)."""

from __future__ import annotations

import numpy as np

from gaitopt.plotting.common import new_figure, symmetric_limit
from gaitopt.plotting.shape_space import map_panel


def _field():
    t = np.linspace(-2.0, 2.0, 21)
    Z = np.exp(2.0 * np.add.outer(t, t)) - 1.0  # steep towards a corner, as the curvature is towards contact
    valid = np.ones_like(Z, dtype=bool)
    valid[-1, -1] = False  # the largest value is an invalid shape
    return t, Z, valid


def test_the_limit_is_the_valid_maximum():
    _, Z, valid = _field()
    lim = symmetric_limit(Z, valid)
    assert lim == np.abs(Z[valid]).max() and lim < np.abs(Z).max()
    assert lim > np.percentile(np.abs(Z[valid]), 99.5)  # not the percentile the maps used to clip at
    assert symmetric_limit(Z, np.zeros_like(valid)) == np.abs(Z).max()  # nothing valid: all finite values


def test_map_panel_uses_it():
    t, Z, valid = _field()
    mesh = map_panel(new_figure().axes[0], t, t, Z, valid, "gamma", "1/rad^2")
    assert mesh.norm.vmax == symmetric_limit(Z, valid) and mesh.norm.vmin == -mesh.norm.vmax
