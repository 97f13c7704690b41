"""The figures: one gait figure in two styles, curvature maps of surrogates and tables, the paper figures,
all drawn without pyplot and written atomically."""

from __future__ import annotations

import os
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest
from PIL import Image

from gaitopt import Swimmer
from gaitopt.io.gaitfile import Gait
from gaitopt.plotting import paper
from gaitopt.plotting.body import draw_swimmer, link_centres
from gaitopt.plotting.common import component_index, figure_png, new_figure, set_fast, symmetric_limit
from gaitopt.plotting.gait import gait_figure
from gaitopt.plotting.shape_space import curvature_map, shape_loop
from gaitopt.surrogate.store import surrogate_for

SW = Swimmer(hydrodynamics="decoupled")


@pytest.fixture
def loop_gait():
    t = np.linspace(0.0, 1.0, 41)
    w = 2 * np.pi * t
    theta = np.c_[0.4 * np.cos(w), 0.4 * np.sin(w)]
    return Gait(t, theta, np.gradient(theta, t, axis=0), np.c_[2 * t, -t, 0.3 * t])


@pytest.fixture
def maps():
    t1 = np.linspace(-2.5, 2.5, 26)
    t2 = np.linspace(-2.4, 2.4, 25)
    T1, T2 = np.meshgrid(t1, t2, indexing="ij")
    gamma = np.stack([np.sin(T1) * T2, np.cos(T2) - 0.5, T1 - T2], -1)
    valid = np.abs(T1 + T2) < 3.5
    gamma[~valid] = np.nan
    return t1, t2, gamma, valid


@pytest.fixture
def fast():
    was = set_fast(True)
    yield
    set_fast(was)


def png_size(data: bytes) -> tuple[int, int]:
    import io

    with Image.open(io.BytesIO(data)) as im:
        assert im.format == "PNG"
        return im.size


def test_component_index():
    assert [component_index(c) for c in ("u", "v", "omega", "x", "y", "beta", 0, 1, 2)] == [0, 1, 2, 0, 1, 2, 0, 1, 2]
    with pytest.raises(ValueError, match="component must be one of"):
        component_index("w")


def test_symmetric_limit():
    Z = np.array([1.0, -4.0, np.nan, 100.0])
    ok = np.array([True, True, True, False])
    assert symmetric_limit(Z, ok) == 4.0  # invalid and non-finite values ignored
    assert symmetric_limit(Z, np.zeros(4, bool)) == 100.0  # none valid: every finite value
    assert symmetric_limit(np.array([np.nan, 0.0]), np.ones(2, bool)) == 1.0  # nothing to scale by


def test_gait_figure_for_gait_png(loop_gait):
    sw = Swimmer()
    fig = gait_figure(loop_gait, sw, surrogate_for(sw), title="demo", component="v", theta_max=2.0, snapshots=3)
    titles = [ax.get_title() for ax in fig.axes]
    assert "shape loop on the curvature map" in titles
    assert "3 shapes along the gait (body frame, dark to light)" in titles
    assert fig.get_suptitle() == "demo"
    assert png_size(figure_png(fig, dpi=40))[0] == 600  # 15 inches


def test_gait_figure_paper_style(tmp_path, loop_gait, maps):
    t1, t2, gamma, valid = maps
    fig = gait_figure(loop_gait, SW, (t1, t2, gamma[..., 2], valid), title="paper", paper=True)
    titles = [ax.get_title() for ax in fig.axes]
    assert any(t.startswith("rotation of the middle link, net $\\beta$ = 0.3000") for t in titles)
    assert "initial (dotted) and final (solid) configuration" in titles
    f = tmp_path / "fig05.png"
    paper.rotation_figure(f, SW, (t1, t2, gamma[..., 2], valid), loop_gait.t, loop_gait.theta, loop_gait.poses, "x")
    assert png_size(f.read_bytes())[0] == int(16.5 * 110)
    assert os.listdir(tmp_path) == ["fig05.png"]


def test_curvature_map_of_a_table():
    t = np.linspace(-3.0, 3.0, 13)
    T1, T2 = np.meshgrid(t, t, indexing="ij")
    table = SimpleNamespace(theta1=t, theta2=t, gamma=np.stack([T1, T2, T1 * T2], -1), valid=np.abs(T1 - T2) < 4)
    ax = new_figure().axes[0]
    mesh = curvature_map(ax, table, "omega", theta_max=2.0)
    assert mesh.get_array().shape == (9, 9)  # cropped to |theta| <= 2
    assert mesh.norm.vmax == -mesh.norm.vmin > 0
    shape_loop(ax, np.c_[np.cos(t), np.sin(t)], arrows=3)
    png_size(figure_png(ax.figure, dpi=30))


def test_draw_swimmer_styles():
    ax = new_figure().axes[0]
    filled = draw_swimmer(ax, SW, (0.3, -0.2), (5.0, 1.0, 0.4))
    assert len(filled) == 3 and all(p.get_fill() for p in filled)
    np.testing.assert_allclose([p.center for p in filled], link_centres(SW, [((0.3, -0.2), (5.0, 1.0, 0.4))]))
    n_lines = len(ax.lines)
    outlined = draw_swimmer(ax, SW, (0.3, -0.2), outline=True, edgecolor="r")
    assert not any(p.get_fill() for p in outlined)
    assert len(ax.lines) == n_lines + 1  # the cross marking the middle link (and an arrow along its heading)
    assert ax.get_aspect() == 1.0


def test_paper_figures_write_pngs(tmp_path, maps, fast):
    t1, t2, gamma, valid = maps
    th = np.c_[np.cos(np.linspace(0, 6, 30)), np.sin(np.linspace(0, 6, 30))]
    paper.curvature_maps(tmp_path / "maps.png", t1, t2, gamma, valid, title="m", loops=[(th, {"label": "loop"})])
    paper.comparison_maps(tmp_path / "cmp.png", t1, t2, gamma[..., 2], 1.1 * gamma[..., 2], valid, ("a", "b"))
    runs = [{"label": "d0", "color": "C0", "t": np.arange(3.0), "poses": np.eye(3)}]
    paper.group_motion_figure(tmp_path / "group.png", runs, "g")
    paper.diagonal_figure(tmp_path / "diag.png", [{"r": t1, "curves": [("a", t1**2)], "title": "p"}], "d")
    paper.sideways_figure(tmp_path / "side.png", t1, t2, gamma, valid, th, (0.1, 0.2), "s")
    eps = np.array([0.1, 0.2, 0.4])
    st = SimpleNamespace(bases=[(0.1, 0.2)], eps=eps, err2=eps[None] ** 3, err3=eps[None] ** 4, net=eps[None] ** 2,
                         kind="lissajous")
    paper.magnus_figure(tmp_path / "magnus.png", [st], "mg")
    T1, T2 = np.meshgrid(t1, t2, indexing="ij")
    cm = SimpleNamespace(theta1=t1, theta2=t2, valid=valid, span1=np.abs(np.sin(T1)), level=1 + (T1 > 0),
                         degenerate_span2=np.array([0.3]), tol=1e-3, degenerate=np.c_[t1, -t1],
                         gait_span2=np.abs(np.cos(T2)), gait_degenerate=np.zeros((0, 2)))
    paper.controllability_figure(tmp_path / "ctrl.png", cm, "c")
    names = ["cmp.png", "ctrl.png", "diag.png", "group.png", "magnus.png", "maps.png", "side.png"]
    assert sorted(os.listdir(tmp_path)) == names  # no temporary files
    for name in names:
        png_size((tmp_path / name).read_bytes())


def test_plotting_is_headless_and_pyplot_free():
    code = (
        "import sys, numpy as np\n"
        "from gaitopt import Swimmer\n"
        "import gaitopt.plotting.animate, gaitopt.plotting.paper\n"
        "from gaitopt.plotting.common import figure_png, new_figure\n"
        "from gaitopt.plotting.body import draw_swimmer\n"
        "fig = new_figure(); draw_swimmer(fig.axes[0], Swimmer(), (0.1, 0.2))\n"
        "assert figure_png(fig)[:4] == b'\\x89PNG'\n"
        "assert 'matplotlib.pyplot' not in sys.modules\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("MPLBACKEND", "DISPLAY", "WAYLAND_DISPLAY")}
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
