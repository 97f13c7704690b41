"""The direct BEM in the optimiser's loop: the callbacks' Jacobians, agreement with the surrogate
optimum within the surrogate error, the polish, problem settings, and a 4-link (3 shape angles) solve."""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gaitopt import Swimmer
from gaitopt.errors import UserError
from gaitopt.optimal.bem_model import FieldCallback, PointFields
from gaitopt.optimal.bem_nlp import BemOCP, wave_loop
from gaitopt.optimal.bem_solve import polish, solve, solve_bem
from gaitopt.optimal.multistart import solve_problem
from gaitopt.optimal.problem import Problem, Target
from gaitopt.physics import se2


def _fd_jacobian(cb: FieldCallback, theta: np.ndarray, step: float = 1e-6) -> np.ndarray:
    """Central differences of the callback's values, (m P) x (n P) in CasADi's vec order."""
    x = theta.ravel(order="F")
    cols = []
    for i in range(x.size):
        e = np.zeros(x.size)
        e[i] = step
        hi, lo = (np.asarray(cb((x + s * e).reshape(theta.shape, order="F"))).ravel(order="F") for s in (1, -1))
        cols.append((hi - lo) / (2 * step))
    return np.stack(cols, axis=1)


@pytest.mark.parametrize("body", [Swimmer(), Swimmer(links=2, hydrodynamics="decoupled")], ids=["3-coupled", "2-decoupled"])
def test_callback_jacobians_match_finite_differences(body):
    theta = np.array([[0.3, -0.2], [1.0, 0.5], [-1.2, 1.4]]).T  # n x P
    fields = PointFields(body, metric=True)
    x = ca.MX.sym("x", *theta.shape)
    for field in ("connection", "distance"):
        cb = FieldCallback(field, fields, field, theta.shape[1])
        jac = np.asarray(ca.Function("j", [x], [ca.jacobian(ca.vec(cb(x)), ca.vec(x))])(theta))
        fd = _fd_jacobian(cb, theta)
        assert jac.shape == fd.shape == (cb.m * 3, 2 * 3)
        # block diagonal: a point's field depends on its own shape only
        mask = np.kron(np.eye(3), np.ones((cb.m, 2))) == 0
        assert np.all(jac[mask] == 0.0)
        scale = np.maximum(np.abs(fd).max(axis=1, keepdims=True), 1.0)  # per row: A, M_r and gaps differ in size
        assert np.max(np.abs(jac - fd) / scale) < 2e-6, field


def test_callback_hessians_match_differences_of_the_gradient():
    """The second derivatives (IPOPT's exact Hessian) of a weighted sum of the fields."""
    theta = np.array([[0.3, -0.2], [1.0, 0.5], [-1.2, 1.4]]).T
    fields = PointFields(Swimmer())
    x = ca.MX.sym("x", *theta.shape)
    for field, tol in (("connection", 1e-6), ("distance", 1e-4)):
        cb = FieldCallback(field, fields, field, 3)
        weights = np.random.default_rng(1).normal(size=(cb.m, 3))
        H, g = ca.hessian(ca.sum1(ca.sum2(ca.DM(weights) * cb(x))), ca.vec(x))
        F = ca.Function("F", [x], [H, g])
        x0 = theta.ravel(order="F")
        grad = lambda v, F=F: np.asarray(F(v.reshape(theta.shape, order="F"))[1]).ravel()  # noqa: E731
        fd = np.stack([(grad(x0 + 1e-5 * e) - grad(x0 - 1e-5 * e)) / 2e-5 for e in np.eye(x0.size)], axis=1)
        assert np.max(np.abs(np.asarray(F(theta)[0]) - fd)) < tol * max(1.0, np.abs(fd).max()), field


def test_chain_connection_derivatives_through_the_callback():
    chain = pytest.importorskip("gaitopt.physics.chain").Chain.equal(4, hydrodynamics="decoupled")
    theta = np.array([[0.3, -0.2, 0.1], [-0.4, 0.5, 0.6]]).T
    cb = FieldCallback("A", PointFields(chain), "connection", 2)
    x = ca.MX.sym("x", *theta.shape)
    jac = np.asarray(ca.Function("j", [x], [ca.jacobian(ca.vec(cb(x)), ca.vec(x))])(theta))
    assert cb.m == 9
    assert np.max(np.abs(jac - _fd_jacobian(cb, theta))) < 1e-6 * max(1.0, np.abs(jac).max())


@pytest.fixture(scope="module")
def small_rotate(shipped):
    """rotate_pi4 on the decoupled body with 10 intervals."""
    p = shipped("rotate_pi4")
    return dataclasses.replace(p, gait=dataclasses.replace(p.gait, intervals=10))


@pytest.fixture(scope="module")
def surrogate_and_polished(small_rotate, coarse_surrogate):
    sur = solve_problem(small_rotate, coarse_surrogate, starts=1, workers=1, progress=None)
    return sur, polish(sur, progress=None)


def test_bem_and_surrogate_optima_agree_within_the_surrogate_error(surrogate_and_polished, small_rotate):
    sur, bem = surrogate_and_polished
    assert sur.success and bem.success, (sur.status, bem.status)
    assert bem.label.startswith("BEM polish")
    beta = small_rotate.target.beta
    assert bem.achieved_nlp[2] == pytest.approx(beta, abs=1e-8)
    sur.verify()
    # the surrogate optimum misses the target on the BEM by its error e; J scales about like beta,
    # so the optima may differ by about e / beta relative, and no more than a few times that
    e = sur.errors["rotation_error"]
    assert 0.0 < abs(bem.objective / sur.objective - 1.0) < 3.0 * e / beta
    ts = np.linspace(0.0, small_rotate.gait.period, 200)
    assert np.max(np.abs(bem.trajectory.theta(ts) - sur.trajectory.theta(ts))) < 0.05  # the same loop


def test_polish_lowers_the_bem_verified_target_error(surrogate_and_polished):
    sur, bem = surrogate_and_polished
    sur.verify()
    bem.verify()
    assert bem.errors["rotation_error"] < 0.2 * sur.errors["rotation_error"]
    assert bem.passed and bem.clearance_ok
    assert bem.feasibility["held"] and bem.timings["polish_s"] > 0.0
    assert bem.timings["polish_iterations"] < 30  # the exact Hessian from the surrogate optimum: a few Newton steps


def test_bem_model_in_the_loop_from_a_wave_and_settings(small_rotate):
    p = dataclasses.replace(small_rotate, solver=dataclasses.replace(small_rotate.solver, model="bem"))
    assert p.model == "bem" and small_rotate.model == "surrogate"
    sol = solve(p, starts=1, progress=None)  # dispatched to solve_bem
    assert sol.success, sol.status
    assert sol.achieved_nlp[2] == pytest.approx(math.pi / 4, abs=1e-8)
    assert sol.timings["bem_calls"] > 0
    d = {"target": {"beta": "pi/4"}, "solver": {"model": "bem"}}
    assert Problem.from_dict(d).solver.model == "bem"
    for key, value in (("model", "table"), ("polish", "yes")):
        with pytest.raises(UserError, match=f"solver.{key} = '{value}'"):
            Problem.from_dict({"target": {"beta": 0.5}, "solver": {key: value}}, "p.toml")
    with pytest.raises(UserError, match="solver.polish"):
        Problem.from_dict({"target": {"beta": 0.5}, "solver": {"model": "bem", "polish": "bem"}}, "p.toml")
    with pytest.raises(UserError, match="objective = 'torque'"):
        BemOCP(dataclasses.replace(small_rotate, objective="torque"))


def test_wave_loop_is_a_travelling_wave():
    g = wave_loop(np.array([0.1, 0.2, 0.3]), 0.5, math.pi / 3, 2.0)
    t = np.linspace(0.0, 2.0, 9)
    th = g.theta(t)
    assert th.shape == (9, 3)
    np.testing.assert_allclose(th[0], th[-1], atol=1e-12)  # closed
    np.testing.assert_allclose(th[:, 1], 0.2 + 0.5 * np.sin(np.pi * t - math.pi / 3), atol=1e-12)
    dt = 1e-6
    np.testing.assert_allclose(g.dtheta(t), (g.theta(t + dt) - g.theta(t - dt)) / (2 * dt), atol=1e-7)


def test_four_links_three_shape_angles_converge_and_hit_the_target(small_rotate):
    chain = pytest.importorskip("gaitopt.physics.chain").Chain.equal(4, hydrodynamics="decoupled")
    p = dataclasses.replace(small_rotate, swimmer=chain, gait=dataclasses.replace(small_rotate.gait, intervals=6),
                            target=Target(beta=math.pi / 8))
    sol = solve_bem(p, starts=1, progress=None)
    assert sol.success, sol.status
    assert sol.trajectory.theta(np.array([0.0])).shape == (1, 3)
    tr = sol.trajectory
    assert np.all(np.abs(tr.theta(np.linspace(0.0, p.gait.period, 129))) <= p.gait.theta_max + 1e-9)

    def rate(t, s):  # s' = s xi, xi = -A theta' on the direct BEM (eqs. 2.9-2.11), through the NLP's polynomials
        return se2.pose_rate(s, -chain.connection(tr.theta(t), check=False) @ tr.dtheta(t))

    end = solve_ivp(rate, (0.0, p.gait.period), np.zeros(3), method="DOP853", rtol=1e-8, atol=1e-10).y[:, -1]
    assert end[2] == pytest.approx(math.pi / 8, abs=1e-3)
    assert sol.feasibility["exact_gap"] >= 0.99 * chain.clearance


def test_energy_polish_removes_the_surrogate_error(tiny, shipped):
    """The energy objective on the BEM (metric from the same solves): the tiny table's optimum misses the
    target by its error on the BEM, the polish hits it, and its NLP cost matches the fine-grid BEM cost."""
    p = shipped("rotate_pi4_energy")
    p = dataclasses.replace(p, gait=dataclasses.replace(p.gait, intervals=10))
    sur = solve_problem(p, tiny.surrogate(), starts=1, workers=1, progress=None)
    bem = polish(sur, progress=None)
    assert bem is not sur and bem.success, bem.status
    sur.verify()
    bem.verify()
    assert bem.errors["rotation_error"] < 0.1 * sur.errors["rotation_error"]
    assert bem.passed
    # BemModel.metric on the 129-sample grid (Simpson: 1.5e-4 off here, 4e-6 with 401 samples)
    assert bem.costs["energy"] == pytest.approx(bem.objective, rel=1e-3)


def test_per_joint_bounds_hold_at_the_points_and_only_on_their_joint():
    """``gait.theta_max`` as a list bounds each joint on its own: the middle joint sits on its bound
    of 0.25 rad (active), the outer joints swing far beyond 0.25."""
    p = Problem.from_dict({"swimmer": {"links": 4, "hydrodynamics": "decoupled"},
                           "gait": {"intervals": 6, "theta_max": [2.6, 0.25, 2.6]}, "target": {"beta": "pi/8"}})
    assert p.gait.joint_max == (2.6, 0.25, 2.6) and p.gait.theta_max == 2.6
    sol = solve_bem(p, starts=1, progress=None)
    assert sol.success, sol.status
    at_points = np.abs(sol.trajectory.Z[:, :, 0:3]).reshape(-1, 3).max(axis=0)
    assert at_points[1] == pytest.approx(0.25, abs=1e-6)  # active on its bound
    assert np.all(at_points[[0, 2]] > 1.0)  # the other joints are not held by it
