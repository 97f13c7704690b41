"""The efficiency objective: most displacement per effort^(1/k), amplitude free, the other components held at 0."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from gaitopt.errors import UserError
from gaitopt.optimal.efficiency import efficiency
from gaitopt.optimal.multistart import solve_once, solve_problem
from gaitopt.optimal.nlp import GaitOCP
from gaitopt.optimal.problem import Problem, Target


@pytest.fixture(scope="module")
def forward(shipped, coarse_surrogate):
    p = shipped("forward_efficiency")
    p = dataclasses.replace(p, gait=dataclasses.replace(p.gait, intervals=24))
    return solve_problem(p, coarse_surrogate, starts=2, workers=1, progress=None).verify()


def test_forward_efficiency_solves_and_verifies_with_the_bem(forward):
    sol = forward
    assert sol.problem.target == Target(y=0.0, beta=0.0) and sol.problem.effort == "path"
    assert sol.success and sol.passed, sol.failed_reason()
    x, y, beta = sol.achieved_bem
    assert x > 10.0 and abs(y) < 1e-6 * x and abs(beta) < 1e-6
    eta = sol.efficiency_report()
    assert eta["value"] == pytest.approx(-sol.objective, rel=2e-3)  # fine grid against the NLP's quadrature
    assert "efficiency: eta = " in sol.summary() and "L/rad" in sol.summary()
    # the optimum runs the loop at constant speed, so eta = x / (path length of the loop)
    g = sol.gait
    speed = np.linalg.norm(g.dtheta, axis=1)
    length = float(np.sum(0.5 * (speed[1:] + speed[:-1]) * np.diff(g.t)))
    assert np.std(speed) < 1e-2 * np.mean(speed)
    assert eta["value"] == pytest.approx(sol.achieved_surrogate[0] / length, rel=1e-3)


def test_the_optimum_beats_minimum_effort_gaits_of_other_amplitudes(forward, coarse_surrogate):
    sol = forward
    x_opt = float(sol.achieved_nlp[0])
    p = dataclasses.replace(sol.problem, objective="path", efficiency=None, target=Target(x=x_opt, y=0.0, beta=0.0))
    ocp = GaitOCP(p, coarse_surrogate)
    for factor in (0.8, 1.25):  # the least path effort for these displacements, the loop scaled by the NLP
        other = solve_once(ocp, target={"x": factor * x_opt, "y": 0.0, "beta": 0.0}, initial_guess=sol.gait)
        assert other.success, other.status
        eta = efficiency(factor * x_opt, other.objective, p.gait.period, 2)
        assert eta < -sol.objective * (1 - 1e-4)


def test_the_period_does_not_change_the_efficiency(forward, coarse_surrogate):
    sol = forward
    p = dataclasses.replace(sol.problem, gait=dataclasses.replace(sol.problem.gait, period=math.pi))
    other = solve_once(GaitOCP(p, coarse_surrogate), initial_guess=sol.gait)
    assert other.success, other.status
    assert other.objective == pytest.approx(sol.objective, rel=1e-6)
    assert other.achieved_nlp[0] == pytest.approx(sol.achieved_nlp[0], rel=1e-4)


def test_problem_file_keys():
    p = Problem.from_dict({"objective": "efficiency", "efficiency": {"direction": "beta", "effort": "torque"}})
    assert p.target == Target(x=0.0, y=0.0) and p.effort == "torque" and p.efficiency.k == 4
    assert p.as_dict()["efficiency"] == {"direction": "beta", "effort": "torque", "max_step": 1.0}
    with pytest.raises(UserError, match=r"p.toml: target = .*not allowed with objective = 'efficiency'"):
        Problem.from_dict({"objective": "efficiency", "target": {"x": 1.0}}, "p.toml")
    with pytest.raises(UserError, match=r"p.toml: efficiency = .*only allowed with objective = 'efficiency'"):
        Problem.from_dict({"efficiency": {"direction": "x"}, "target": {"x": 1.0}}, "p.toml")
    with pytest.raises(UserError, match=r"p.toml: efficiency.direction = 'z'"):
        Problem.from_dict({"objective": "efficiency", "efficiency": {"direction": "z"}}, "p.toml")
