"""Desired paths: speed and curvature (eq. 5.3), re-parametrisation, distances, input validation."""

from __future__ import annotations

import numpy as np
import pytest

from gaitopt.errors import UserError
from gaitopt.tracking.paths import DesiredPath, parse_expression, path_from_config, read_points_csv


def circle(R=50.0, turns=0.25, speed=None):
    return DesiredPath.from_functions(
        lambda t: R * np.sin(t / R), lambda t: R - R * np.cos(t / R), 0.0, 2 * np.pi * R * turns, speed=speed
    )


def test_circle_speed_and_curvature():
    p = circle()
    t = np.linspace(0.0, p.duration, 50)
    np.testing.assert_allclose(p.speed(t), 1.0, atol=1e-9)
    np.testing.assert_allclose(p.curvature(t), 1.0 / 50.0, rtol=1e-6)
    np.testing.assert_allclose(p.length(), 2 * np.pi * 50 / 4, rtol=1e-9)
    # clockwise circle: negative curvature
    q = DesiredPath.from_functions(lambda t: 30 * np.sin(t / 30), lambda t: -30 + 30 * np.cos(t / 30), 0, 40)
    np.testing.assert_allclose(q.curvature(np.linspace(0, 40, 9)), -1 / 30, rtol=1e-6)


def test_reparametrised_to_constant_speed():
    # a parabola traced with non-uniform speed, then followed at speed 2
    p = DesiredPath.from_functions(lambda t: t, lambda t: 0.01 * t**2, 0, 100, speed=2.0)
    t = np.linspace(0.0, p.duration, 200)
    np.testing.assert_allclose(p.speed(t), 2.0, rtol=1e-5)
    L = p.length()
    assert p.duration == pytest.approx(L / 2.0, rel=1e-6)
    # curvature of y = 0.01 x^2 at x = 0 is 0.02, independent of the parametrisation
    assert p.curvature(0.0) == pytest.approx(0.02, rel=1e-4)
    np.testing.assert_allclose(p.position(p.duration), [100.0, 100.0], atol=1e-6)


def test_scaled_path():
    p = circle(R=40.0)
    q = p.scaled(3.0)
    assert q.duration == pytest.approx(3 * p.duration)
    assert q.curvature(q.duration / 2) == pytest.approx(1 / 120.0, rel=1e-6)
    np.testing.assert_allclose(q.speed(np.linspace(0, q.duration, 7)), 1.0, atol=1e-9)


def test_points_follow_at_given_speed():
    s = np.linspace(0, 2 * np.pi, 40)
    pts = np.c_[80 * np.cos(s), 80 * np.sin(s)]
    p = DesiredPath.from_points(pts, speed=1.5)
    t = np.linspace(0, p.duration, 100)
    np.testing.assert_allclose(p.speed(t), 1.5, rtol=1e-4)
    np.testing.assert_allclose(p.curvature(t[5:-5]), 1 / 80, rtol=2e-2)
    # the points lie on the curve
    assert np.max(p.distance(pts)) < 1e-6


def test_distance_to_path_and_end_rays():
    p = DesiredPath.from_functions(lambda t: t, lambda t: 0 * t, 0, 10)
    d = p.distance([[5.0, 2.0], [5.0, -3.0], [12.0, 1.0], [-4.0, -2.0]])
    np.testing.assert_allclose(d, [2.0, 3.0, 1.0, 2.0], atol=1e-9)
    assert p.distance([[12.0, 1.0]], extend=False)[0] == pytest.approx(np.hypot(2.0, 1.0))


def test_self_intersecting_path_is_allowed():
    # a figure eight crosses itself at the origin
    p = DesiredPath.from_functions(lambda t: 60 * np.sin(t / 30), lambda t: 30 * np.sin(t / 15), 0, 60 * np.pi)
    assert p.distance([[0.0, 0.0]])[0] < 1e-6
    k = p.curvature(np.linspace(0, p.duration, 101))
    assert np.all(np.isfinite(k)) and k.max() > 0 > k.min()


def test_parametric_config_and_expressions():
    p = path_from_config({"kind": "parametric", "x": "2 * t", "y": "10 * sin(t / 10)", "t_range": [0, "2*pi"]}, "f.toml")
    assert p.duration == pytest.approx(2 * np.pi)
    f = parse_expression("hypot(t, 3) + pi", "x")
    assert f(np.array([4.0]))[0] == pytest.approx(5 + np.pi)


@pytest.mark.parametrize(
    "expr, fragment",
    [
        ("t + foo", "unknown name 'foo'"),
        ("__import__('os')", "a call of '__import__' is not allowed"),
        ("t.real", "Attribute is not allowed"),
        ("sin(t", "not a valid expression"),
        ("sin + 1", "unknown name 'sin'"),
        ("", "non-empty expression"),
    ],
)
def test_bad_expressions(expr, fragment):
    with pytest.raises(UserError, match="f.toml: path.x") as e:
        path_from_config({"kind": "parametric", "x": expr, "y": "t", "t_range": [0, 10]}, "f.toml")
    assert fragment in str(e.value)


def test_non_finite_parametric_curve():
    with pytest.raises(UserError, match=r"not finite at t = 0\.0"):
        path_from_config({"kind": "parametric", "x": "log(t)", "y": "t", "t_range": [0, 10]}, "f.toml")


def test_path_that_stops_is_rejected():
    with pytest.raises(UserError, match="the path stops or turns back"):
        path_from_config({"kind": "parametric", "x": "(t - 5)**2", "y": "0*t", "t_range": [0, 10]}, "f.toml")


@pytest.mark.parametrize(
    "section, fragment",
    [
        ({"kind": "spiral"}, "path.kind = 'spiral'"),
        ({}, "path.kind = None: this key is required"),
        ({"kind": "points", "points": [[0, 0], [1, 0], [2, 0]], "speed": 1}, "3 point(s) given; at least 4"),
        ({"kind": "points", "points": [[0, 0], [1, 0], [2, "nan"], [3, 0]], "speed": 1}, "path.points[2]"),
        ({"kind": "points", "points": [[0, 0], [1, 0], [1, 0], [3, 0]], "speed": 1}, "points 2 and 3 coincide"),
        ({"kind": "points", "points": [[0, 0], [1, 0], [2, 1], [3, 0]]}, "need a speed"),
        ({"kind": "points", "points": [[0, 0], [1, 0], [2, 1], [3, 0]], "t": [0, 1, 1, 2]}, "not strictly increasing at point 3"),
        ({"kind": "points", "points": [[0, 0], [1, 0], [2, 1], [3, 0]], "speed": -1}, "path.speed = -1"),
        ({"kind": "parametric", "x": "t", "y": "t", "t_range": [3, 1]}, "path.t_range"),
        ({"kind": "parametric", "x": "t", "y": "t", "t_range": [0, 1], "file": "a.csv"}, "path.file = 'a.csv': unknown key"),
        ({"kind": "csv", "file": "missing.csv", "speed": 1}, "missing.csv: no such file"),
    ],
)
def test_bad_path_sections(section, fragment, tmp_path):
    with pytest.raises(UserError) as e:
        path_from_config(section, "f.toml", tmp_path)
    assert fragment in str(e.value)
    assert "\n" not in str(e.value)


def test_csv_points(tmp_path):
    f = tmp_path / "p.csv"
    s = np.linspace(0, np.pi, 30)
    f.write_text("x,y\n" + "\n".join(f"{100 * np.cos(a)},{100 * np.sin(a)}" for a in s) + "\n")
    p = path_from_config({"kind": "csv", "file": "p.csv", "speed": 2.0}, "f.toml", tmp_path)
    assert p.length() == pytest.approx(100 * np.pi, rel=1e-3)
    # with a t column the times are kept
    f.write_text("t,x,y\n" + "\n".join(f"{k},{k * 10.0},{(k % 2) * 3.0}" for k in range(6)) + "\n")
    pts, t = read_points_csv(f)
    assert t is not None and t.tolist() == [0, 1, 2, 3, 4, 5]
    p = path_from_config({"kind": "csv", "file": str(f)}, "f.toml")
    assert p.duration == pytest.approx(5.0)


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("x,y\n0,0\n1,nan\n2,0\n3,1\n", "line 3: y = 'nan' is not finite"),
        ("x,y\n0,0\n1,abc\n", "line 3: y = 'abc' is not a number"),
        ("a,b\n0,0\n", "lacks column(s) x, y"),
        ("x,y\n0,0\n1,1\n2,2\n", "3 point(s) given; at least 4"),
        ("x,y\n0,0\n1\n", "line 3 has 1 values"),
        ("", "empty file"),
    ],
)
def test_bad_csv(tmp_path, text, fragment):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(UserError) as e:
        path_from_config({"kind": "csv", "file": "bad.csv", "speed": 1.0}, "f.toml", tmp_path)
    assert str(f) in str(e.value) and fragment in str(e.value)


def test_smoothing_spline_tames_noisy_points():
    rng = np.random.default_rng(0)
    s = np.linspace(0, 200, 81)
    pts = np.c_[s, 0.2 * rng.standard_normal(s.size)]
    rough = DesiredPath.from_points(pts, speed=1.0)
    smooth = path_from_config({"kind": "points", "points": pts.tolist(), "speed": 1.0, "smoothing": 50.0}, "f.toml")
    k_rough = rough.curvature(np.linspace(0, rough.duration, 2000))
    k_smooth = smooth.curvature(np.linspace(0, smooth.duration, 2000))
    assert np.max(np.abs(k_smooth)) < 0.1 * np.max(np.abs(k_rough))
    assert smooth.length() == pytest.approx(200.0, rel=1e-3)


# -- bounds on what a path may ask for (issue 14, item 4) ------------------------------------
@pytest.mark.parametrize(
    "cfg, says",
    [
        ({"x": "t", "y": "0*t", "t_range": [0, 1e12]}, "path.t_range"),  # allocated terabytes downstream
        ({"x": "t", "y": "0*t", "t_range": [0, 1e300]}, "path.t_range"),  # ValueError traceback before
        ({"x": "t", "y": "9**9**9", "t_range": [0, 10]}, "path.y"),  # hung before
        ({"x": "sin(t, t)", "y": "t", "t_range": [0, 10]}, "path.x"),  # numpy's out argument crashed
        ({"x": "1e6 * t", "y": "t", "t_range": [0, 10]}, "at most 1e+06"),
        ({"x": "t", "y": "0*t", "t_range": [0, 10], "speed": 1e-9}, "time units"),
    ],
)
def test_parametric_path_bounds_are_one_line_errors(cfg, says):
    with pytest.raises(UserError) as err:
        path_from_config({"kind": "parametric", **cfg}, file="p.toml")
    assert says in str(err.value) and "\n" not in str(err.value) and str(err.value).startswith("p.toml")


def test_point_paths_are_bounded_too():
    with pytest.raises(UserError, match="at most"):
        DesiredPath.from_points([[0, 0], [1e300, 0], [2e300, 1], [3e300, 0]], speed=1.0)
    with pytest.raises(UserError, match="time units"):
        DesiredPath.from_points([[0, 0], [1, 0], [2, 1], [3, 0]], t=[0, 1, 2, 1e9])
