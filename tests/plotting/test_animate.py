"""Tracking pictures: the animated GIF (links as ellipses, shape-space inset) and the figures."""

from __future__ import annotations

import numpy as np
from PIL import Image

from gaitopt import Swimmer
from gaitopt.plotting.animate import animate_tracking, figure_fit, figure_limits
from gaitopt.tracking.family import FamilyFit
from gaitopt.tracking.paths import DesiredPath


def test_tiny_gif(tmp_path):
    sw = Swimmer(hydrodynamics="decoupled")
    t = np.linspace(0, 2 * np.pi, 30)
    th = np.c_[0.5 * np.cos(t), 0.5 * np.sin(t)]
    poses = np.c_[-2 * t, 0 * t, 0.05 * t]
    path = DesiredPath.from_functions(lambda s: -s, lambda s: 0 * s, 0, 13)
    f = tmp_path / "tiny.gif"
    animate_tracking(f, sw, path, t, th, poses, frames=5, dpi=30, title="tiny")
    with Image.open(f) as im:
        assert im.format == "GIF" and im.n_frames == 5
        first = np.asarray(im.convert("RGB")).copy()
        im.seek(4)
        last = np.asarray(im.convert("RGB"))
    assert not np.array_equal(first, last)  # the swimmer moved
    assert f.stat().st_size < 200_000
    assert not list(tmp_path.glob(".tiny.gif*"))  # no temporary left behind


def test_figures(tmp_path):
    B = np.linspace(-1.5, 1.5, 11)
    z = np.zeros_like(B)
    kappa = 0.04 * B
    delta = 14 - B**2
    fit = FamilyFit(0.5, B, delta, 2 * np.arcsin(kappa * delta / 2), z, np.c_[z, z], kappa, degree=3)
    figure_fit(tmp_path / "fit.png", fit)
    rows = [{"delta_over_radius": x, "min_radius": 100.0, "max_error": 100 * x**2, "rms_error": 50 * x**2,
             "max_heading_error": x, "rms_heading_error": x / 2} for x in (0.05, 0.1, 0.3)]
    figure_limits(tmp_path / "limits.png", rows, title="t")
    for name in ("fit.png", "limits.png"):
        with Image.open(tmp_path / name) as im:
            assert im.format == "PNG" and im.size[0] > 300
