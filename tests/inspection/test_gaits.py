"""Curvature-inspection gaits: enclosed curvature vs simulation, root-found loops, sideways gaits, CLI.

A coarse surrogate sampled from the hydrodynamically decoupled three-link swimmer keeps this
fast; the direct-BEM simulations use the same (decoupled) swimmer, so the differences measured
here are the surrogate's interpolation error, not a modelling difference.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from gaitopt import ShapePath, Swimmer
from gaitopt.cli import main
from gaitopt.inspection import gaits
from gaitopt.physics.motion import simulate


@pytest.fixture(scope="module")
def body():
    sw = Swimmer(hydrodynamics="decoupled")
    return sw, gaits.sampled_surrogate(sw, limit=2.7, step=0.3)


def _loops():
    ph = np.linspace(0.0, 1.0, 60, endpoint=False)
    a = 2 * np.pi * ph
    return {
        "paper (4.6), clockwise": gaits.circle_loop((-1.5, 1.5), 0.46),
        "circle, counter-clockwise": gaits.circle_loop((0.8, -0.4), 0.7, clockwise=False),
        # a wobbly polygon given as samples (not a LoopGait)
        "polygon": np.c_[-1.0 + 0.8 * np.cos(a) + 0.2 * np.cos(3 * a), 0.5 + 0.6 * np.sin(a)],
        # a figure eight: its lobes are traversed in opposite senses, so they count with opposite signs
        "figure eight": np.c_[-1.2 + 0.9 * np.sin(a), 1.2 + 0.5 * np.sin(2 * a)],
    }


@pytest.mark.parametrize("name", list(_loops()))
def test_enclosed_curvature_equals_simulated_rotation(body, name):
    sw, sur = body
    loop = _loops()[name]
    enc = gaits.enclosed_curvature(sur, loop)
    pts, _ = gaits._loop_samples(loop, 512)
    t = np.linspace(0.0, 1.0, 513)
    if isinstance(loop, gaits.LoopGait):
        path = loop.with_period(1.0).path()
    else:  # the same periodic spline through the samples that enclosed_curvature uses
        path = ShapePath.from_samples(np.linspace(0.0, 1.0, loop.shape[0] + 1), np.vstack([loop, loop[:1]]))
    # Theorem 3.1: beta = -iint gamma_omega (ccw-positive) ...
    # ... exactly, for the connection line integral on the same surrogate (eq. 3.2)
    beta_sur = simulate(sur, t, path)[-1, 2]
    assert gaits.enclosed_curvature(sur, pts, method="connection") == pytest.approx(-beta_sur, abs=1e-8)
    # ... up to the splines' interpolation error, for the curvature-spline quadrature
    assert enc == pytest.approx(-beta_sur, abs=5e-3 * max(1.0, abs(beta_sur)))
    # ... and for the direct BEM connection of the swimmer the surrogate was sampled from
    beta_bem = simulate(sw, t, path)[-1, 2]
    assert enc == pytest.approx(-beta_bem, abs=1e-2 * max(1.0, abs(beta_bem)))
    assert abs(beta_bem) > 0.05  # each loop turns the body noticeably: the check has teeth


def test_orientation_flips_sign(body):
    _, sur = body
    cw = gaits.circle_loop((-1.5, 1.5), 0.46, clockwise=True)
    ccw = gaits.circle_loop((-1.5, 1.5), 0.46, clockwise=False)
    a, b = gaits.enclosed_curvature(sur, cw), gaits.enclosed_curvature(sur, ccw)
    assert a < 0 < b  # gamma_omega > 0 about (-1.5, 1.5); clockwise counts negative
    assert a == pytest.approx(-b, rel=1e-10)
    # a start point elsewhere on the loop does not change it (paper Fig. 6)
    shifted = gaits.circle_loop((-1.5, 1.5), 0.46, phase0=0.3)
    assert gaits.enclosed_curvature(sur, shifted) == pytest.approx(a, rel=1e-8)


def test_circle_root_finder_meets_target_in_simulation(body):
    sw, sur = body
    g = gaits.circle_rotation_gait(sur, math.pi / 4, swimmer=sw)
    assert g.params["clockwise"] and g.params["centre"] == [-1.5, 1.5]
    # the root is exact on the surrogate connection (Green's theorem); the curvature spline agrees
    assert g.design["predicted"]["beta_connection"] == pytest.approx(math.pi / 4, abs=1e-9)
    assert g.design["predicted"]["beta"] == pytest.approx(math.pi / 4, abs=5e-3)
    gait = gaits.simulate_gait(sw, g, 65)
    assert gait.poses[-1, 2] == pytest.approx(math.pi / 4, abs=5e-3)
    # a negative target reverses the circle
    g2 = gaits.circle_rotation_gait(sur, -math.pi / 4)
    assert not g2.params["clockwise"] and g2.params["radius"] == pytest.approx(g.params["radius"], rel=1e-8)


def test_rotation_from_straight_starts_straight_and_meets_target(body):
    sw, sur = body
    g = gaits.rotation_gait_from_straight(sur, math.pi / 2, swimmer=sw)
    assert np.abs(g.theta(0.0)).max() < 1e-14 and np.abs(g.theta(g.period)).max() < 1e-12
    gait = gaits.simulate_gait(sw, g, 65)
    assert gait.poses[-1, 2] == pytest.approx(math.pi / 2, abs=1e-2)
    # valid with exact ellipse distances along the whole loop
    d, _ = gaits.exact_min_distance(sw, g.samples(401)[1])
    assert d >= sw.clearance
    # the loop reaches into the C region theta1 = -theta2 (theta1 < 0 < theta2)
    far = g.theta(0.5 * g.period)
    assert far[0] < -1.0 and far[1] > 1.0 and abs(far[0] + far[1]) < 1e-9


def test_unreachable_rotation_is_a_user_error(body):
    _, sur = body
    with pytest.raises(gaits.UserError, match="unreachable"):
        gaits.circle_rotation_gait(sur, 3.0)


def test_zero_curvature_points_are_zeros(body):
    _, sur = body
    pts = gaits.zero_curvature_points(sur)
    assert len(pts) >= 2
    for p in pts:
        gu, gv, gw = sur.curvature(np.array(p["theta"]))
        assert abs(gu) < 1e-8 and abs(gw) < 1e-8 and abs(gv) > 0.1
        assert p["clearance"] >= 0


def test_sideways_parasitic_motion_small_and_shrinking(body):
    sw, sur = body
    rows = gaits.sideways_scaling(sw, sur, [0.4, 0.1, 0.025], point=None)
    for r in rows:
        assert r["y"] == pytest.approx(r["distance"], rel=0.05)  # first-order sizing is close
        assert r["x_over_y"] < 0.1 and r["beta_over_y"] < 0.1
    # parasitic forward motion per lateral motion shrinks with the loop (first order in the radius)
    xr = [r["x_over_y"] for r in rows]
    assert xr[0] > xr[1] > xr[2]
    assert xr[0] / xr[2] > 2.0
    # refining the radius makes the surrogate simulation meet the lateral target exactly; the BEM
    # then differs by the (coarse) surrogate's error only
    g = gaits.sideways_gait(sur, 0.4, refine=True)
    assert simulate(sur, np.array([0.0, g.period]), g.path())[-1, 1] == pytest.approx(0.4, abs=1e-8)
    assert gaits.simulate_gait(sw, g, 65).poses[-1, 1] == pytest.approx(0.4, rel=0.02)


@pytest.fixture()
def cli_surrogate(body, monkeypatch):
    monkeypatch.setattr(gaits, "get_surrogate", lambda sw: body[1])
    return body


def test_cli_inspect_rotate_writes_gait_files(cli_surrogate, tmp_path, capsys):
    out = tmp_path / "rot"
    rc = main(["inspect", "--decoupled", "rotate", "--beta", "0.785398", "--period", "3", "--samples", "101", "--out", str(out)])
    assert rc == 0
    for ext in ("csv", "json", "npz", "mat"):
        assert (out / f"gait.{ext}").is_file()
    info = json.loads((out / "gait.json").read_text())
    assert info["source"] == "inspection" and info["period"] == 3.0
    assert info["achieved_bem"][2] == pytest.approx(0.785398, abs=5e-3)
    assert info["min_clearance"] >= info["swimmer"]["clearance"]
    assert (out / "gait.png").stat().st_size > 1000
    data = np.loadtxt(out / "gait.csv", delimiter=",", skiprows=1)
    assert data.shape == (101, 8) and data[-1, 0] == pytest.approx(3.0)
    # the CSV re-simulates (gaitopt simulate) to the pose stored in the JSON
    rc = main(["simulate", str(out / "gait.csv"), "--decoupled", "--json"])
    final = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["final_pose"]
    assert rc == 0 and np.allclose(final, info["achieved_bem"], atol=2e-3)


def test_cli_bad_input_is_one_line_and_writes_nothing(cli_surrogate, tmp_path, capsys):
    out = tmp_path / "bad"
    rc = main(["inspect", "--decoupled", "rotate", "--beta", "5", "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and "--beta" in err and "allowed" in err
    assert not out.exists()
    rc = main(["inspect", "--decoupled", "sideways", "--distance", "0", "--out", str(out)])
    assert rc == 2 and not out.exists()


def test_cli_inspect_sideways_tables(cli_surrogate, tmp_path):
    out = tmp_path / "side"
    rc = main(["inspect", "sideways", "--decoupled", "--distance", "0.2", "--scaling", "0.2", "0.05", "--all-points",
               "--samples", "65", "--out", str(out)])
    assert rc == 0
    info = json.loads((out / "gait.json").read_text())
    assert info["kind"] == "sideways" and info["achieved_bem"][1] == pytest.approx(0.2, rel=0.05)
    rows = json.loads((out / "scaling.json").read_text())["rows"]
    assert [r["distance"] for r in rows] == [0.2, 0.05] and rows[1]["x_over_y"] < rows[0]["x_over_y"]
    pts = json.loads((out / "points.json").read_text())["rows"]
    chosen = info["params"]["point_index"]
    fitting = [p for p in pts if p["fits"]]
    assert len(fitting) >= 2 and all(abs(p["y"] - 0.2) < 0.05 for p in fitting)
    # the table's row for the chosen crossing is the exported gait
    assert np.allclose([pts[chosen][k] for k in ("x", "y", "beta")], info["achieved_bem"], atol=1e-7)
    assert "| crossing |" in (out / "points.md").read_text()
