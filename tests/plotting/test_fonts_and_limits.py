"""Figures request only fonts that are installed (no font or glyph warnings, with every non-ASCII
character gaitopt writes) and curvature maps colour the whole range of the drawn data."""

from __future__ import annotations

import logging
import warnings
from pathlib import Path

import matplotlib
import numpy as np
import pytest
from matplotlib import font_manager

from gaitopt import Swimmer
from gaitopt.io.gaitfile import Gait
from gaitopt.plotting.common import figure_png, new_figure
from gaitopt.plotting.gait import gait_figure
from gaitopt.plotting.shape_space import _sample, curvature_map

PACKAGE = Path(__file__).resolve().parents[2] / "gaitopt"


def test_the_configured_fonts_are_installed():
    for family in matplotlib.rcParams["font.family"]:
        # raises (instead of falling back with a warning) when no installed font matches
        assert Path(font_manager.findfont(font_manager.FontProperties(family=[family]), fallback_to_default=False)).is_file()


def test_figures_with_every_character_gaitopt_writes_warn_of_nothing(caplog, coarse_surrogate):
    chars = sorted({ch for f in PACKAGE.rglob("*.py") for ch in f.read_text() if ord(ch) > 127})
    t = np.linspace(0.0, 1.0, 21)
    th = np.c_[-1.5 + 0.4 * np.cos(2 * np.pi * t), 1.5 - 0.4 * np.sin(2 * np.pi * t)]
    gait = Gait(t, th, np.gradient(th, t, axis=0), np.c_[t, -t, 0.3 * t])
    with warnings.catch_warnings(), caplog.at_level(logging.WARNING, logger="matplotlib"):
        warnings.simplefilter("error")
        fig = gait_figure(gait, Swimmer(hydrodynamics="decoupled"), coarse_surrogate, title="".join(chars))
        fig.axes[0].set_xlabel(r"$\gamma_\omega$ (1/rad), $\theta_1$, length/rad$^2$")
        assert figure_png(fig)[:4] == b"\x89PNG"
    assert not [r for r in caplog.records if r.name.startswith("matplotlib")], caplog.text


@pytest.mark.parametrize("component", ["omega", "v"])
def test_curvature_map_colour_bar_spans_the_valid_data(coarse_surrogate, component):
    c = {"omega": 2, "v": 1}[component]
    mesh = curvature_map(new_figure().axes[0], coarse_surrogate, component, theta_max=2.6, n=41)
    _, _, gam, valid = _sample(coarse_surrogate, c, 2.6, 41, None)
    peak = float(np.abs(gam[valid]).max())
    assert mesh.norm.vmax == pytest.approx(peak, rel=1e-12) and mesh.norm.vmin == pytest.approx(-peak, rel=1e-12)
    assert peak > np.percentile(np.abs(gam[valid]), 98)  # a percentile would have clipped the largest values
