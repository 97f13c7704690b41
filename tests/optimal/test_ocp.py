"""The collocation NLP: solves meet their targets in a BEM re-simulation, sweeps reuse the solver,
multistart is reproducible, infeasible targets fail cleanly, objectives follow their formulas."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from _coarse import coarse_surrogate
from scipy.integrate import trapezoid

from gaitopt import Swimmer
from gaitopt.cli import main
from gaitopt.optimal.objectives import gait_costs, torques
from gaitopt.optimal.ocp import Collocation, GaitOCP, initial_loops, solve_problem
from gaitopt.optimal.problem import load_problem

ROOT = Path(__file__).resolve().parents[2]
SWIMMER = Swimmer(hydrodynamics="decoupled")


@pytest.fixture(scope="module")
def surrogate():
    return coarse_surrogate(SWIMMER)


def shipped(name: str, **verify):
    """A shipped problem with the decoupled swimmer (the coarse table's) and a lighter output grid."""
    p = load_problem(ROOT / "problems" / f"{name}.toml")
    return dataclasses.replace(p, swimmer=SWIMMER, verify=dataclasses.replace(p.verify, samples=129, **verify))


def test_collocation_quadrature_exact():
    for scheme, exact_degree in (("legendre", 5), ("radau", 4)):
        c = Collocation(3, scheme)
        for k in range(exact_degree + 1):  # int_0^1 s^k ds through the interpolating polynomial
            assert c.B @ c.tau**k == pytest.approx(1.0 / (k + 1), abs=1e-12)
        # the derivative matrix differentiates cubics exactly: C[r, j] = l_r'(tau_j)
        assert np.allclose(c.C.T @ c.tau**3, 3 * c.tau**2)


def test_rotate_pi4_multistart_meets_target_with_bem(surrogate):
    p = shipped("rotate_pi4")
    lines = []
    sol = solve_problem(p, surrogate, starts=2, workers=2, progress=lines.append)
    assert sol.success, sol.status
    assert len(sol.starts) == 2 and len(lines) == 3  # one line per start + summary
    assert all("it, J =" in line for line in lines[:2])
    assert 1 <= len(sol.local_minima) <= 2 and sol.local_minima[0]["objective"] == pytest.approx(sol.objective)
    assert sol.achieved_nlp[2] == pytest.approx(math.pi / 4, abs=1e-8)
    assert sol.achieved_surrogate[2] == pytest.approx(math.pi / 4, abs=1e-4)
    sol.verify()
    assert sol.errors["rotation_error"] < 1e-3 and sol.passed
    # the collocation constraints hold on the surrogate at every point of the NLP
    tr = sol.trajectory
    th = tr.Z[:, :, 0:2].reshape(-1, 2)
    assert np.min(surrogate.distances(th)) >= SWIMMER.clearance - 1e-6
    assert np.max(np.abs(th)) <= p.gait.theta_max + 1e-9
    # closed loop and the path objective agrees with the fine-grid evaluation of the same gait
    assert np.allclose(tr.theta(np.array([0.0])), tr.theta(np.array([tr.T])), atol=1e-8)
    assert sol.costs["path"] == pytest.approx(sol.objective, rel=2e-3)


def test_sideways_meets_target_with_bem_and_presses_on_clearance(surrogate):
    p = shipped("sideways")
    sol = solve_problem(p, surrogate, starts=1, workers=1, progress=None)
    assert sol.success, sol.status
    sol.verify()
    assert sol.errors["rotation_error"] < 1e-3
    assert sol.errors["displacement_error"] < 1e-3
    assert sol.passed
    assert abs(sol.achieved_bem[1] - 2.0) < 2e-3 and abs(sol.achieved_bem[0]) < 2e-3
    # the optimal gait presses against the contact boundary (the constraint is active)
    assert sol.min_clearance == pytest.approx(SWIMMER.clearance, abs=0.05)


def test_sweep_reuses_solver_with_warm_start(surrogate):
    p = shipped("rotate_pi4")
    ocp = GaitOCP(p, surrogate)
    first = ocp.solve()
    assert first.success
    solver = ocp._solver
    previous, warm_its, cold_its = first, 0, 0
    for beta in (0.75, 0.70, 0.65):
        warm = ocp.solve(target={"beta": beta}, initial_guess=previous)
        assert ocp._solver is solver  # built once, the target is a parameter
        assert warm.success and warm.achieved_nlp[2] == pytest.approx(beta, abs=1e-8)
        assert warm.objective < previous.objective  # a smaller rotation costs less effort
        cold = ocp.solve(target={"beta": beta})  # same solver, default initial loop
        assert cold.success and warm.objective == pytest.approx(cold.objective, rel=1e-6)
        warm_its += warm.iterations
        cold_its += cold.iterations
        previous = warm
    assert warm_its < cold_its
    with pytest.raises(ValueError, match="components"):
        ocp.solve(target={"x": 1.0})


def test_initial_loops_reproducible_and_valid(surrogate):
    p = shipped("rotate_pi4")
    t = np.linspace(0, p.gait.period, 50)
    a = [g.theta(t) for g in initial_loops(p, surrogate, 4)]
    b = [g.theta(t) for g in initial_loops(p, surrogate, 4)]
    c = [g.theta(t) for g in initial_loops(p, surrogate, 4, seed=7)]
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not np.allclose(a[1], c[1])
    for th in a:
        assert np.max(np.abs(th)) <= p.gait.theta_max
        assert np.min(surrogate.distances(th)) >= SWIMMER.clearance
    start = dataclasses.replace(p, gait=dataclasses.replace(p.gait, start=(0.0, 0.0)))
    for g in initial_loops(start, surrogate, 3):
        assert np.allclose(g.theta(np.array([0.0, start.gait.period])), 0.0, atol=1e-12)


def test_user_initial_guess_is_used(surrogate):
    p = shipped("rotate_pi4")
    t = np.linspace(0, 2 * np.pi, 101)
    guess = (t, np.c_[-1.5 + 0.46 * np.cos(t), 1.5 - 0.46 * np.sin(t)])  # the paper's loop (4.6)
    u = np.linspace(0, 1, 40, endpoint=False)  # unclosed samples on another time scale
    guess2 = (u, np.c_[-1.5 + 0.46 * np.cos(2 * np.pi * u), 1.5 - 0.46 * np.sin(2 * np.pi * u)])
    sol = solve_problem(p, surrogate, starts=0, workers=1, initial_guesses=[guess, guess2], progress=None)
    assert sol.success and len(sol.starts) == 2 and all(s["status"] == "Solve_Succeeded" for s in sol.starts)
    assert sol.starts[0]["objective"] == pytest.approx(sol.starts[1]["objective"], rel=1e-6)
    assert sol.achieved_nlp[2] == pytest.approx(math.pi / 4, abs=1e-8)
    # the loop stays near where it was seeded: theta1 < 0 < theta2
    centre = sol.local_minima[0]["centre"]
    assert centre[0] < 0 < centre[1]


def test_infeasible_target_fails_cleanly(surrogate, tmp_path, monkeypatch, capsys):
    path = tmp_path / "far.toml"
    path.write_text(
        '[swimmer]\nhydrodynamics = "decoupled"\n[gait]\nintervals = 20\ntheta_max = 0.1\n[target]\nbeta = 1.0\n'
        "[solver]\nstarts = 1\nmax_iter = 150\n"
    )
    import gaitopt.optimal.ocp

    monkeypatch.setattr(gaitopt.optimal.ocp, "default_surrogate", lambda problem: surrogate)
    out = tmp_path / "out"
    code = main(["solve", str(path), "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1
    assert len(err) == 1 and err[0].startswith("gaitopt: far: no start converged: ")
    status = err[0].split(": ")[3]
    assert status in ("Infeasible_Problem_Detected", "Maximum_Iterations_Exceeded", "Restoration_Failed")
    assert not out.exists()


def test_torque_formula_matches_euler_lagrange():
    """tau = d/dt (M v) - 1/2 v^T dM/dtheta v, by finite differences along a path."""

    def metric(th):
        a, b = th[..., 0], th[..., 1]
        m = np.empty(th.shape[:-1] + (2, 2))
        m[..., 0, 0] = 2 + np.sin(a) * np.cos(b)
        m[..., 0, 1] = m[..., 1, 0] = 0.3 * np.cos(a + 2 * b)
        m[..., 1, 1] = 1.5 + 0.5 * np.sin(b) ** 2 + 0.1 * a
        return m

    def dmetric(th, k, h=1e-6):
        e = np.zeros(2)
        e[k] = h
        return (metric(th + e) - metric(th - e)) / (2 * h)

    def path(t):
        return np.stack([0.7 * np.sin(t) + 0.2, 0.5 * np.cos(2 * t)], -1)

    t, h = 0.83, 1e-5
    th = path(np.array(t))
    v = (path(np.array(t + h)) - path(np.array(t - h))) / (2 * h)
    a = (path(np.array(t + h)) - 2 * th + path(np.array(t - h))) / h**2

    def momentum(s):
        vv = (path(np.array(s + h)) - path(np.array(s - h))) / (2 * h)
        return metric(path(np.array(s))) @ vv

    dp = (momentum(t + 1e-4) - momentum(t - 1e-4)) / 2e-4
    dL = np.array([0.5 * v @ dmetric(th, k) @ v for k in range(2)])
    expected = dp - dL
    M = metric(th)
    dM = [dmetric(th, k) for k in range(2)]
    got = torques([[M[0, 0], M[0, 1]], [M[1, 0], M[1, 1]]],
                  [[[d[0, 0], d[0, 1]], [d[1, 0], d[1, 1]]] for d in dM], list(v), list(a))
    assert np.allclose(got, expected, rtol=1e-5, atol=1e-6)


def test_gait_costs_energy_and_torque_consistency(surrogate):
    # a loop traversed at constant metric-free speed: energy equals the metric-weighted path,
    # and the torque of the time-reversed loop is the same
    t = np.linspace(0, 2 * np.pi, 801)
    th = np.c_[-1.0 + 0.3 * np.cos(t), 1.0 - 0.3 * np.sin(t)]
    dth = np.c_[-0.3 * np.sin(t), -0.3 * np.cos(t)]
    ddth = np.c_[-0.3 * np.cos(t), 0.3 * np.sin(t)]
    c = gait_costs(t, th, dth, surrogate, ddtheta=ddth)
    assert c["path"] == pytest.approx(2 * np.pi * 0.09, rel=1e-9)
    M = surrogate.metric(th)
    assert c["energy"] == pytest.approx(trapezoid(np.einsum("ni,nij,nj->n", dth, M, dth), t), rel=1e-5)
    rev = gait_costs(t, th[::-1], -dth[::-1], surrogate, ddtheta=ddth[::-1])
    assert rev["torque"] == pytest.approx(c["torque"], rel=1e-9)
    c2 = gait_costs(t, th, dth, surrogate)  # accelerations by finite differences
    assert c2["torque"] == pytest.approx(c["torque"], rel=1e-3)


def test_energy_and_torque_problems_solve(surrogate):
    for name in ("rotate_pi4_energy", "rotate_pi4_torque"):
        p = shipped(name)
        p = dataclasses.replace(p, gait=dataclasses.replace(p.gait, intervals=24))
        sol = solve_problem(p, surrogate, starts=1, workers=1, progress=None)
        assert sol.success, (name, sol.status)
        assert sol.achieved_nlp[2] == pytest.approx(math.pi / 4, abs=1e-8)
        assert sol.costs[p.objective] == pytest.approx(sol.objective, rel=2e-2)


def test_radau_scheme_and_rate_bound(surrogate):
    p = shipped("rotate_pi4")
    free = solve_problem(p, surrogate, starts=1, workers=1, progress=None)
    peak = np.max(np.abs(free.trajectory.dtheta(np.linspace(0, p.gait.period, 400))))
    bound = 0.9 * peak
    q = dataclasses.replace(p, gait=dataclasses.replace(p.gait, scheme="radau", rate_max=bound))
    sol = solve_problem(q, surrogate, starts=2, workers=1, progress=None)
    assert sol.success, sol.status
    assert sol.achieved_nlp[2] == pytest.approx(math.pi / 4, abs=1e-8)
    tr = sol.trajectory
    t_colloc = ((np.arange(tr.N)[:, None] + tr.colloc.tau[None, 1:]) * (tr.T / tr.N)).ravel() - 1e-12
    assert np.max(np.abs(tr.dtheta(t_colloc))) <= bound * (1 + 1e-6)
    assert sol.objective > free.objective  # the bound is active and costs effort
