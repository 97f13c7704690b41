"""The optimal tracker: better than the adiabatic plan it starts from, and closed-loop feedback.

Physics: the decoupled swimmer (cheap direct model) and a coarse surrogate sampled from it (conftest).
"""

from __future__ import annotations

import numpy as np
import pytest

from gaitopt import Swimmer
from gaitopt.tracking.family import fit_family, plan_adiabatic
from gaitopt.tracking.paths import DesiredPath
from gaitopt.tracking.runner import run_method
from gaitopt.tracking.tracker import CollocationTracker, TrackerOptions, track_optimal

#: the decoupled swimmer of the coarse surrogate (tests/conftest.py)
SW = Swimmer(hydrodynamics="decoupled")


def test_gentle_path_adiabatic_small_and_optimal_smaller(coarse_surrogate, fit, gentle_path):
    path = gentle_path
    plan = plan_adiabatic(path, fit, SW)
    assert not plan.saturated.any()
    period = path.duration / plan.cycles()
    t = np.linspace(0, path.duration, int(48 * plan.cycles()) + 1)
    # omega (5.4): the plan covers the path's length in whole cycles of delta(B)
    assert plan.cycles() == pytest.approx(path.length() / fit.delta[fit.offsets == 0][0], rel=0.05)
    ad = run_method("adiabatic", path, SW, plan.shape_path(), plan.start, t, period, model=SW, breaks=plan.t)
    opts = TrackerOptions(intervals_per_cycle=12)
    opt = track_optimal(path, coarse_surrogate, SW, plan, opts)
    assert all(w["success"] for w in opt["windows"])
    op = run_method("optimal", path, SW, opt["shape"].shape_path(), plan.start, t, period, model=SW, breaks=opt["shape"].t0)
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


class _Biased:
    """A surrogate with the connection scaled by 0.85: a model that is wrong, on purpose."""

    def __init__(self, coarse_surrogate, f=0.85):
        self.sur, self.f = coarse_surrogate, f

    def connection(self, th):
        return self.f * self.sur.connection(th)

    def casadi(self):
        import casadi as ca

        fns = dict(self.sur.casadi())
        x = ca.MX.sym("theta", 2)
        fns["A"] = ca.Function("A", [x], [self.f * fns["A"](x)])
        return fns


def test_feedback_corrects_a_wrong_model(coarse_surrogate):
    wrong = _Biased(coarse_surrogate)
    fit = fit_family(wrong, SW, 0.5, offsets=np.linspace(-0.8, 0.8, 9), degree=5)
    path = DesiredPath.from_functions(lambda t: t, lambda t: 5 * (1 - np.cos(np.pi * t / 60)), 0, 60, speed=2.0)
    plan = plan_adiabatic(path, fit, SW, extra_time=30.0)
    t = np.linspace(0, path.duration, 400)
    period = path.duration / plan.cycles()
    rms = {}
    for fb in (False, True):
        opts = TrackerOptions(horizon_cycles=1.5, step_cycles=0.5, intervals_per_cycle=8, feedback=fb)
        opt = track_optimal(path, wrong, SW, plan, opts, bem=SW)
        r = run_method("optimal", path, SW, opt["shape"].shape_path(), plan.start, t, period, model=SW,
                          breaks=opt["shape"].t0)
        rms[fb] = r.metrics["rms_time_error"]
    # open loop on a model 15% too weak falls behind; closing the loop on the true motion keeps up
    assert rms[False] > 3.0 and rms[True] < 0.5 * rms[False]


def test_ipopt_pass_through_reaches_the_tracker_solver(coarse_surrogate):
    n, d = 4, 3
    tr = CollocationTracker(coarse_surrogate, SW, n, 0.5, TrackerOptions(degree=d, ipopt={"max_iter": 1}))
    x0 = np.array([0.3, -0.3, 0.0, 0.0, 0.0, 0.0, 0.0])
    guess = (np.tile(x0[:, None], (1, n + 1)), np.tile(x0[:, None], (1, n * d)), np.zeros((2, n)))
    res = tr.solve(x0, np.tile([[1.0], [0.0]], (1, n * d)), guess)
    assert res["iterations"] == 1 and res["status"] == "Maximum_Iterations_Exceeded"  # opts.max_iter is 1000
