"""The gait NLP: solves meet their targets in a BEM re-simulation, a sweep reuses the built solver,
every objective and scheme solves, bounds hold."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from gaitopt.optimal.multistart import solve_once, solve_problem
from gaitopt.optimal.nlp import GaitOCP


def test_sideways_meets_target_with_bem_and_presses_on_clearance(coarse_surrogate, shipped, swimmer):
    p = shipped("sideways")
    sol = solve_problem(p, coarse_surrogate, starts=1, workers=1, progress=None)
    assert sol.success, sol.status
    sol.verify()
    assert sol.errors["rotation_error"] < 1e-3
    assert sol.errors["displacement_error"] < 1e-3
    assert sol.passed
    assert abs(sol.achieved_bem[1] - 2.0) < 2e-3 and abs(sol.achieved_bem[0]) < 2e-3
    # the optimal gait presses against the contact boundary (the constraint is active)
    assert sol.min_clearance == pytest.approx(swimmer.clearance, abs=0.05)


def test_sweep_reuses_solver_with_warm_start(coarse_surrogate, shipped):
    p = shipped("rotate_pi4")
    ocp = GaitOCP(p, coarse_surrogate)
    first = solve_once(ocp)
    assert first.success
    solver = ocp.solver
    previous, warm_its, cold_its = first, 0, 0
    for beta in (0.75, 0.70, 0.65):
        warm = solve_once(ocp, target={"beta": beta}, initial_guess=previous)
        assert ocp.solver is solver  # built once, the target is a parameter
        assert warm.success and warm.achieved_nlp[2] == pytest.approx(beta, abs=1e-8)
        assert warm.objective < previous.objective  # a smaller rotation costs less effort
        cold = solve_once(ocp, target={"beta": beta})  # same solver, default initial loop
        assert cold.success and warm.objective == pytest.approx(cold.objective, rel=1e-6)
        warm_its += warm.iterations
        cold_its += cold.iterations
        previous = warm
    assert warm_its < cold_its
    with pytest.raises(ValueError, match="components"):
        solve_once(ocp, target={"x": 1.0})


def test_energy_and_torque_problems_solve(coarse_surrogate, shipped):
    for name in ("rotate_pi4_energy", "rotate_pi4_torque"):
        p = shipped(name)
        p = dataclasses.replace(p, gait=dataclasses.replace(p.gait, intervals=24))
        sol = solve_problem(p, coarse_surrogate, starts=1, workers=1, progress=None)
        assert sol.success, (name, sol.status)
        assert sol.achieved_nlp[2] == pytest.approx(math.pi / 4, abs=1e-8)
        assert sol.costs[p.objective] == pytest.approx(sol.objective, rel=2e-2)


def test_radau_scheme_and_rate_bound(coarse_surrogate, shipped):
    p = shipped("rotate_pi4")
    free = solve_problem(p, coarse_surrogate, starts=1, workers=1, progress=None)
    peak = np.max(np.abs(free.trajectory.dtheta(np.linspace(0, p.gait.period, 400))))
    bound = 0.9 * peak
    q = dataclasses.replace(p, gait=dataclasses.replace(p.gait, scheme="radau", rate_max=bound))
    sol = solve_problem(q, coarse_surrogate, starts=2, workers=1, progress=None)
    assert sol.success, sol.status
    assert sol.achieved_nlp[2] == pytest.approx(math.pi / 4, abs=1e-8)
    tr = sol.trajectory
    t_colloc = ((np.arange(tr.N)[:, None] + tr.colloc.tau[None, 1:]) * (tr.T / tr.N)).ravel() - 1e-12
    assert np.max(np.abs(tr.dtheta(t_colloc))) <= bound * (1 + 1e-6)
    assert sol.objective > free.objective  # the bound is active and costs effort



def test_ipopt_passthrough_reaches_the_solver(coarse_surrogate, shipped):
    p = shipped("rotate_pi4")
    p = dataclasses.replace(p, gait=dataclasses.replace(p.gait, intervals=12),
                            solver=dataclasses.replace(p.solver, ipopt={"max_iter": 2, "mu_strategy": "monotone"}))
    ocp = GaitOCP(p, coarse_surrogate)
    raw = ocp.solve_raw(ocp.guess()[0], ocp.parameters())
    assert raw["status"] == "Maximum_Iterations_Exceeded" and raw["iterations"] == 2  # solver.max_iter is 1000


@pytest.mark.parametrize("problem", ["rotate_pi4", "rotate_pi4_torque"])
def test_supplied_derivatives_match_finite_differences(coarse_surrogate, shipped, problem):
    """The NLP's own gradient, Jacobian and Lagrangian Hessian (SX Taylor models of the spline jets)
    against central differences of its values (the splines are C2, the torque cost needs their third derivatives)."""
    p = shipped(problem)
    p = dataclasses.replace(p, gait=dataclasses.replace(p.gait, intervals=6))
    ocp = GaitOCP(p, coarse_surrogate)
    ocp.clearance_points = 1
    ocp.build()
    w, par = ocp.guess()[0], ocp.parameters()
    F = {k: ocp.solver.get_function(k) for k in ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l")}
    lam = np.random.default_rng(0).normal(size=ocp.lbg.size)

    def grad_lagrangian(x):
        return (np.asarray(F["nlp_grad_f"](x, par)[1]).ravel()
                + np.asarray(F["nlp_jac_g"](x, par)[1]).T @ lam)

    jac = np.asarray(F["nlp_jac_g"](w, par)[1])
    grad = np.asarray(F["nlp_grad_f"](w, par)[1]).ravel()
    hess = F["nlp_hess_l"](w, par, 1.0, lam).full()
    hess = np.triu(hess) + np.triu(hess, 1).T
    for v in np.random.default_rng(1).normal(size=(3, w.size)):
        h = 1e-6
        dg = (np.asarray(F["nlp_g"](w + h * v, par)).ravel() - np.asarray(F["nlp_g"](w - h * v, par)).ravel()) / (2 * h)
        df = (float(F["nlp_f"](w + h * v, par)) - float(F["nlp_f"](w - h * v, par))) / (2 * h)
        dL = (grad_lagrangian(w + h * v) - grad_lagrangian(w - h * v)) / (2 * h)
        assert np.allclose(jac @ v, dg, rtol=1e-5, atol=1e-6 * np.abs(dg).max())
        assert df == pytest.approx(grad @ v, rel=1e-5)
        assert np.allclose(hess @ v, dL, rtol=1e-4, atol=1e-5 * np.abs(dL).max())
