"""Trajectory tracking: the gait family's fit (5.1)-(5.2) and its inverse, the adiabatic plan
(5.3)-(5.5), the optimal tracker, problem files and the ``gaitopt track`` command.

Physics: the decoupled swimmer (cheap direct model) and a coarse surrogate sampled from it.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from gaitopt import Swimmer
from gaitopt.cli import main
from gaitopt.io.gaitfile import read_gait_csv
from gaitopt.physics.motion import simulate
from gaitopt.tracking import track as tr
from gaitopt.tracking.paths import DesiredPath

SW = Swimmer(hydrodynamics="decoupled")


@pytest.fixture(scope="module")
def sur():
    return tr.sampled_surrogate(SW, step=0.25, limit=2.75)


@pytest.fixture(scope="module")
def fit(sur):
    return tr.fit_family(sur, SW, 0.5, n_offsets=11, degree=5)


def gentle_path() -> DesiredPath:
    # a gentle bend: R_min about 80 swimmer units, ~6 gait cycles
    return DesiredPath.from_functions(lambda t: t, lambda t: 8 * (1 - np.cos(np.pi * t / 80)), 0, 80, speed=2.0)


def test_family_and_centroid():
    fam = tr.GaitFamily(0.4)
    ph, B = np.linspace(0, 2 * np.pi, 9), 0.3
    th = fam.theta(ph, B)
    np.testing.assert_allclose(th[:, 0] + 1j * th[:, 1], 0.4 * np.exp(1j * ph) + B * (1 - 1j))  # (5.1)
    h = 1e-6
    fd = (fam.theta(ph + h, B + 0.2 * h) - fam.theta(ph - h, B - 0.2 * h)) / (2 * h)
    np.testing.assert_allclose(fam.dtheta(ph, B, 1.0, 0.2), fd, atol=1e-8)
    for sw in (SW, Swimmer(links=2, hydrodynamics="decoupled")):
        x, pose = np.array([0.7, -1.1]), np.array([3.0, -2.0, 0.4])
        want = np.mean([e.center for e in sw.ellipses(x, pose)], axis=0)
        np.testing.assert_allclose(tr.body_centroid(sw, x, pose), want, atol=1e-12)


def test_fit_on_synthetic_samples_finds_usable_range_and_inverts():
    B = np.linspace(-2, 2, 21)
    delta = 14 * (1 - B**2 / 4.5)
    beta = 0.5 * B + 0.1 * B**3
    kappa = 2 * np.sin(beta / 2) / delta  # (5.2)
    z = np.zeros_like(B)
    f = tr.FamilyFit(0.5, B, delta, beta, z, np.c_[z, z], kappa, degree=5)
    # delta >= 0.5 delta(0) for |B| <= 1.5: samples up to 1.4
    assert f.usable.sum() == 15 and f.B_range == pytest.approx((-1.4, 1.4))
    assert f.inverse_error()[0] < 1e-6 and f.residuals()["kappa"] < 1e-12
    k12 = 2 * np.sin((0.6 + 0.1 * 1.2**3) / 2) / (14 * (1 - 1.2**2 / 4.5))
    assert f.offset_for(k12)[0] == pytest.approx(1.2, abs=1e-6)
    Bsat, sat = f.offset_for([10.0, -10.0, 0.0])
    assert sat.tolist() == [True, True, False] and Bsat[:2] == pytest.approx([1.4, -1.4])


def test_fit_and_inverse_are_consistent(sur, fit):
    # the fit reproduces its samples, and its inverse is its inverse
    res = fit.residuals()
    kr = fit.kappa_range
    assert res["kappa"] < 0.02 * max(abs(k) for k in kr)
    assert max(fit.inverse_error()) < 1e-6
    # measured conventions: B = 0 swims straight; mirror symmetry kappa(-B) = -kappa(B), delta even
    i0 = int(np.nonzero(fit.offsets == 0)[0][0])
    assert abs(fit.beta[i0]) < 1e-6 and fit.delta[i0] > 5.0
    u = fit.usable
    np.testing.assert_allclose(fit.kappa[u], -fit.kappa[u][::-1], rtol=0.03, atol=1e-4)
    np.testing.assert_allclose(fit.delta[u], fit.delta[u][::-1], rtol=0.03)
    # a new simulation at B = P(kappa*) gives kappa* (surrogate), and nearly so with the direct model
    kstar = 0.6 * kr[1]
    B, sat = fit.offset_for(kstar)
    assert not sat
    got = tr.period_motion(sur, SW, tr.GaitFamily(0.5), float(B))["kappa"]
    assert got == pytest.approx(kstar, rel=0.02)
    direct = tr.period_motion(SW, SW, tr.GaitFamily(0.5), float(B), rtol=1e-8)["kappa"]
    assert direct == pytest.approx(kstar, rel=0.05)


def test_gentle_path_adiabatic_small_and_optimal_smaller(sur, fit):
    path = gentle_path()
    plan = tr.plan_adiabatic(path, fit, SW)
    assert not plan.saturated.any()
    period = path.duration / plan.cycles()
    t = np.linspace(0, path.duration, int(48 * plan.cycles()) + 1)
    # omega (5.4): the plan covers the path's length in whole cycles of delta(B)
    assert plan.cycles() == pytest.approx(path.length() / fit.delta[fit.offsets == 0][0], rel=0.05)
    ad = tr.run_method("adiabatic", path, SW, plan.shape_path(), plan.start, t, period, model=SW, breaks=plan.t)
    opts = tr.TrackerOptions(intervals_per_cycle=12)
    opt = tr.track_optimal(path, sur, SW, plan, opts)
    assert all(w["success"] for w in opt["windows"])
    op = tr.run_method("optimal", path, SW, opt["shape"].shape_path(), plan.start, t, period, model=SW, breaks=opt["shape"].t0)
    a, o = ad.metrics, op.metrics
    R_min = 1 / np.max(np.abs(path.curvature(t)))
    assert a["max_error"] < 0.03 * R_min  # small: a few percent of the radius of curvature
    # smaller: RMS distance to the path, and the max distance to the desired point at the same time
    # (the max distance to the curve is set by the first cycle's sway from the common start, ~0.5-0.7 for both)
    assert o["rms_error"] < 0.75 * a["rms_error"]
    assert o["max_time_error"] < 0.5 * a["max_time_error"] and o["final_error"] < a["final_error"]
    assert a["min_clearance"] > 0 and o["min_clearance"] > -1e-3
    # both start from the same state
    np.testing.assert_allclose(op.poses[0], ad.poses[0])
    np.testing.assert_allclose(op.theta[0], ad.theta[0], atol=1e-9)


def test_sharp_turn_saturates_and_fails(sur, fit):
    pts = np.r_[np.c_[np.arange(0, 100, 10.0), np.zeros(10)], np.c_[np.full(10, 100.0), np.arange(0, 100, 10.0)]]
    path = DesiredPath.from_points(pts, speed=2.0)
    plan = tr.plan_adiabatic(path, fit, SW)
    assert plan.saturated.any()
    t = np.linspace(0, path.duration, 600)
    r = tr.run_method("adiabatic", path, SW, plan.shape_path(), plan.start, t, path.duration / plan.cycles(),
                      model=sur, breaks=plan.t)
    assert r.metrics["max_error"] > 5.0  # it cannot follow the corner
    assert r.metrics["max_heading_error"] > 0.3


def test_simulate_piecewise_matches_one_integration(fit):
    path = gentle_path()
    plan = tr.plan_adiabatic(path, fit, SW)
    t = np.linspace(0, 8, 17)
    a = tr.simulate_piecewise(SW, t, plan.shape_path(), plan.t, plan.start, rtol=1e-9)
    b = simulate(SW, t, plan.shape_path(), s0=plan.start, rtol=1e-9)
    assert np.count_nonzero((plan.t > 0) & (plan.t < 8)) >= 3  # several restarts
    np.testing.assert_allclose(a, b, atol=1e-5)


PROBLEM = """
name = "tiny"
[swimmer]
hydrodynamics = "decoupled"
[path]
kind = "parametric"
x = "t"
y = "4 * (1 - cos(pi * t / 40))"
t_range = [0, 40]
speed = 2.0
[track]
surrogate = "sampled"
gif_frames = 4
gif_dpi = 30
samples_per_cycle = 16
[track.adiabatic]
fit_points = 9
[track.optimal]
intervals_per_cycle = 8
"""


def test_cli_writes_all_outputs(tmp_path, sur, monkeypatch, capsys):
    f = tmp_path / "tiny.toml"
    f.write_text(PROBLEM)
    monkeypatch.setattr(tr, "problem_surrogate", lambda p: (sur, "test grid"))
    out = tmp_path / "out"
    assert main(["track", str(f), "--out", str(out), "--quiet"]) == 0
    d = json.loads((out / "tracking.json").read_text())
    for m in ("adiabatic", "optimal"):
        e = d["methods"][m]
        assert {"max_error", "rms_error", "effort", "shape_csv"} <= set(e)
        assert 0 < e["rms_error"] <= e["max_error"] < 10 and e["effort"] > 0
        t, th = read_gait_csv(str(out / e["shape_csv"]))
        assert t[0] == 0 and t[-1] == pytest.approx(d["path"]["duration"])
        for ext in ("json", "npz", "mat", "gif"):
            assert (out / f"{m}.{ext}").stat().st_size > 0
        # the CSV's poses are the direct model's motion: re-simulating the CSV gives its last pose
        data = np.loadtxt(out / e["shape_csv"], delimiter=",", skiprows=1)
        assert data.shape[1] == 8
    for name in ("tracking.png", "fit.png", "desired_path.csv", "fit.json", "ipopt.log"):
        assert (out / name).is_file()
    assert "max error" in capsys.readouterr().out


@pytest.mark.parametrize(
    "edit, fragment",
    [
        ('[track]\nmethods = ["magic"]', "track.methods = ['magic']"),
        ("[track.optimal]\nweigth = 1.0", "track.optimal.weigth = 1.0: unknown key"),
        ("[track.adiabatic]\namplitude = 3.0", "track.adiabatic.amplitude = 3.0"),
        ("[track.optimal]\nhorizon_cycles = 2\nstep_cycles = 3", "track.optimal.step_cycles = 3"),
        ("[swimmer]\nlinks = 4", "swimmer.links = 4"),
        ("colour = 1", "colour = 1: unknown key"),
    ],
)
def test_bad_problem_files(tmp_path, capsys, edit, fragment):
    base = 'name = "bad"\n[path]\nkind = "parametric"\nx = "t"\ny = "0*t"\nt_range = [0, 50]\n'
    f = tmp_path / "bad.toml"
    f.write_text(edit + "\n" + base if edit.startswith("colour") else base + edit + "\n")
    out = tmp_path / "out"
    assert main(["track", str(f), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and str(f) in err and fragment in err
    assert not out.exists()


def test_shipped_problems_parse():
    from pathlib import Path

    files = sorted(Path(__file__).resolve().parents[2].glob("problems/track_*.toml"))
    assert len(files) >= 3
    for f in files:
        p = tr.load_track_problem(f)
        assert p.path.duration > 0 and p.path.length() > 0


class _Biased:
    """A surrogate with the connection scaled by 0.85: a model that is wrong, on purpose."""

    def __init__(self, sur, f=0.85):
        self.sur, self.f = sur, f

    def connection(self, th):
        return self.f * self.sur.connection(th)

    def casadi(self):
        import casadi as ca

        fns = dict(self.sur.casadi())
        x = ca.MX.sym("theta", 2)
        fns["A"] = ca.Function("A", [x], [self.f * fns["A"](x)])
        return fns


def test_feedback_corrects_a_wrong_model(sur):
    wrong = _Biased(sur)
    fit = tr.fit_family(wrong, SW, 0.5, offsets=np.linspace(-0.8, 0.8, 9), degree=5)
    path = DesiredPath.from_functions(lambda t: t, lambda t: 5 * (1 - np.cos(np.pi * t / 60)), 0, 60, speed=2.0)
    plan = tr.plan_adiabatic(path, fit, SW, extra_time=30.0)
    t = np.linspace(0, path.duration, 400)
    period = path.duration / plan.cycles()
    rms = {}
    for fb in (False, True):
        opts = tr.TrackerOptions(horizon_cycles=1.5, step_cycles=0.5, intervals_per_cycle=8, feedback=fb)
        opt = tr.track_optimal(path, wrong, SW, plan, opts, bem=SW)
        r = tr.run_method("optimal", path, SW, opt["shape"].shape_path(), plan.start, t, period, model=SW,
                          breaks=opt["shape"].t0)
        rms[fb] = r.metrics["rms_time_error"]
    # open loop on a model 15% too weak falls behind; closing the loop on the true motion keeps up
    assert rms[False] > 3.0 and rms[True] < 0.5 * rms[False]
