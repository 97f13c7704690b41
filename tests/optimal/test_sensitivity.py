"""Active constraints after a solve and their multipliers as sensitivities of the optimal cost."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gaitopt.optimal.multistart import solve_once
from gaitopt.optimal.nlp import GaitOCP


def _boxed(shipped, theta_max: float, clearance: float | None = None):
    p = shipped("rotate_pi4")
    gait = dataclasses.replace(p.gait, theta_max=theta_max, intervals=24)
    swimmer = p.swimmer if clearance is None else p.swimmer.with_(clearance=clearance)
    return dataclasses.replace(p, gait=gait, swimmer=swimmer)


def test_optimum_on_theta_max_is_named_and_its_sensitivity_matches_resolves(shipped, coarse_surrogate):
    theta_max, delta = 1.6, 0.01  # the free optimum reaches |theta| = 2.2: the box is active
    sol = solve_once(GaitOCP(_boxed(shipped, theta_max), coarse_surrogate))
    assert sol.success, sol.status
    box = sol.active["theta_max"]
    assert box["active"] and box["value"] == theta_max
    assert sum(g["points"] for g in box["where"]) >= 1
    assert all(g["where"].startswith(("theta1", "theta2")) and 0.0 <= g["t_min"] <= g["t_max"] <= sol.problem.gait.period
               for g in box["where"])
    assert "theta_max = 1.6 (" in sol.summary() and "dJ/dtheta_max" in sol.summary()
    assert box["d_objective"] < 0.0  # a larger box can only lower the cost
    costs = []
    for tm in (theta_max - delta, theta_max + delta):
        other = solve_once(GaitOCP(_boxed(shipped, tm), coarse_surrogate), initial_guess=sol.gait)
        assert other.success, other.status
        costs.append(other.objective)
    fd = (costs[1] - costs[0]) / (2 * delta)
    assert box["d_objective"] == pytest.approx(fd, rel=0.03)


def test_clearance_sensitivity_matches_a_resolve_with_shifted_rows(shipped, coarse_surrogate):
    ocp = GaitOCP(_boxed(shipped, 2.6, clearance=2.0), coarse_surrogate)  # the decoupled optimum keeps gaps > 1
    sol = solve_once(ocp)
    assert sol.success, sol.status
    c = sol.active["clearance"]
    assert c["active"] and c["where"][0]["where"].startswith("links ")
    assert not sol.active["theta_max"]["active"]
    delta = 0.01
    base = np.array(ocp.lbg, dtype=float)
    costs = []
    for sign in (-1.0, 1.0):  # the swimmer's clearance moved by +-delta: the NLP's by (1 + safety) times that
        ocp.lbg = base.copy()
        ocp.lbg[ocp.n_core:] += sign * delta * (1.0 + sol.problem.gait.clearance_safety)
        raw = ocp.solve_raw(np.asarray(sol.nlp_vector), ocp.parameters(), dict(sol.multipliers))
        assert raw["success"], raw["status"]
        costs.append(raw["objective"])
    ocp.lbg = base
    fd = (costs[1] - costs[0]) / (2 * delta)
    assert c["d_objective"] > 0.0
    assert c["d_objective"] == pytest.approx(fd, rel=0.03)


def test_a_per_joint_bound_is_named_with_its_own_sensitivity(shipped, coarse_surrogate):
    """``gait.theta_max = [2.6, 1.6]``: theta2 sits on its own bound 1.6 (below the box 2.6), the
    report names ``theta_max[2]``, and only joint 2's bound has a sensitivity (joint 1 is free)."""
    p = shipped("rotate_pi4")
    p = dataclasses.replace(p, gait=dataclasses.replace(p.gait, theta_max=2.6, joint_max=(2.6, 1.6), intervals=24))
    sol = solve_once(GaitOCP(p, coarse_surrogate))
    assert sol.success, sol.status
    box = sol.active["theta_max"]
    assert box["active"] and box["value"] == [2.6, 1.6]
    assert {g["where"] for g in box["where"]} <= {"theta2 = +theta_max[2]", "theta2 = -theta_max[2]"}
    d1, d2 = box["d_objective_per_joint"]
    assert d2 < 0.0 and abs(d1) < 1e-6 * abs(d2)
    th = sol.trajectory.theta(np.linspace(0.0, p.gait.period, 257))
    assert np.abs(th[:, 0]).max() > 1.7  # joint 1 is not held at 1.6
    assert "theta_max = [2.6, 1.6] (theta2 = " in sol.summary()
