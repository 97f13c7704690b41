"""The gait NLP: direct collocation of a :class:`~gaitopt.optimal.problem.Problem`, built once, solved by IPOPT.

The optimal control problem (fixed period ``T``; the system has no drift, so with a free ``T``
the effort would simply fall as ``1/T``)::

    minimise    J = int_0^T L(theta, theta', theta'') dt               (gaitopt.optimal.objectives)
    subject to  s' = s xi,   xi = -A(theta) theta'                     (eqs. 2.9-2.11)
                s(0) = e,    s(T)_i = target_i  (constrained components)
                theta(T) = theta(0)  (closed loop)  or  theta(0), theta(T) given (segment)
                |theta_i| <= theta_max,   d_pq(theta) >= clearance  (every link pair)
                |theta_i'| <= rate_max  (optional)

with ``s = (x, y, beta)`` the middle link's pose.  Transcription
(:class:`~gaitopt.optimal.collocation.DirectCollocation`): ``N`` intervals of length ``h = T/N``;
the state ``z = (q, s)`` with ``q = theta`` for the ``path`` and ``energy`` objectives, where the
control ``u = theta'`` is the derivative of its polynomial; for ``torque`` ``q = (theta, omega)``
with ``theta' = omega`` collocated and the control ``u = theta'' = omega'``.  So ``theta`` is
continuous (for ``torque``, ``C^1``), and the collocation equations

    (1/h) sum_r C[r, j] Z[k, r] = f(Z[k, j], u[k, j])        j = 1..d

hold for ``s`` (and ``theta`` for ``torque``); the cost is ``sum_k sum_j B[j] h L(k, j)``; the
clearance is imposed at every collocation point and at every interval start.  ``f`` (the state
rate and ``L``) is one CasADi function of the point (:meth:`GaitOCP.dynamics`).

The bicubic splines of the surrogate are CasADi ``MX``-only nodes, so the NLP is an ``MX``
graph of mapped spline functions (``A`` for the dynamics, ``M_r`` and ``dM_r`` for the cost,
the pair distances; each at all its points at once) feeding two ``SX`` functions that hold
everything else: the constraints (collocation, continuity, targets) and the cost (which for the
path objective needs no spline at all).  The targets are NLP parameters: a sweep over the
target reuses one built solver, warm-started from the previous solution
(:func:`gaitopt.optimal.multistart.solve_once`).
"""

from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from gaitopt.errors import UserError
from gaitopt.optimal import objectives
from gaitopt.optimal.collocation import Constraints, DirectCollocation, bound_violation, reconstruction_rhs
from gaitopt.optimal.guesses import as_shape_guess, fit_loop, initial_loops, phase_at_max_theta1, reconstruct
from gaitopt.optimal.problem import Problem, Target
from gaitopt.optimal.trajectory import Trajectory


class GaitOCP(DirectCollocation):
    """The direct-collocation NLP of a :class:`~gaitopt.optimal.problem.Problem`, built once.

    The IPOPT solver is built by :meth:`build` (the solves call it); the targets are
    parameters, so solves with another target of the same components reuse it.

    Parameters
    ----------
    problem
        The problem (transcription, bounds, objective, solver settings).
    surrogate
        A :class:`~gaitopt.surrogate.splines.Surrogate` with distance functions; its grid must cover the
        shape box ``|theta_i| <= problem.gait.theta_max``.

    Examples
    --------
    >>> ocp = GaitOCP(problem, surrogate)  # doctest: +SKIP
    >>> raw = ocp.solve_raw(ocp.guess()[0], ocp.parameters())  # doctest: +SKIP
    >>> raw["status"], raw["objective"]  # doctest: +SKIP
    ('Solve_Succeeded', 0.7778...)
    """

    def __init__(self, problem: Problem, surrogate) -> None:
        g = problem.gait
        super().__init__(g.intervals, g.degree, g.scheme, g.period / g.intervals)
        self.problem = problem
        self.surrogate = surrogate
        grid_lim = min(-surrogate.theta1[0], surrogate.theta1[-1], -surrogate.theta2[0], surrogate.theta2[-1])
        if g.theta_max > grid_lim + 1e-12:
            raise UserError(
                f"{problem.source}: gait.theta_max = {g.theta_max!r}: the table grid covers |theta| <= {grid_lim:g}; "
                f"values up to {grid_lim:g} are allowed"
            )
        if "distance" not in surrogate.casadi():
            raise ValueError("the surrogate has no CasADi distance function (build it from a table)")
        self.order = 2 if objectives.NEEDS_ACCELERATION[problem.objective] else 1
        self.nq = 2 * self.order
        self.nz = self.nq + 3
        self.N, self.T = self.n, g.period
        self.components = problem.target.components
        #: the gap the NLP imposes (the swimmer's clearance with the safety factor)
        self.clearance = problem.nlp_clearance
        self.length = float(problem.swimmer.l)
        self.pose_scale = np.array([self.length, self.length, 1.0])
        # the NLP minimises J / objective_scale (M_r ~ m l^2 is large for energy and torque)
        m0 = 0.5 * float(np.trace(surrogate.metric(np.zeros(2))))
        self.objective_scale = {"path": 1.0, "energy": m0, "torque": m0 * m0}[problem.objective]
        # phase of a closed loop with only the rotation targeted is free: pin theta_1'(0) = 0
        self.pin_phase = g.closed and g.start is None and not ({0, 1} & set(self.components))
        self.index = np.arange(self.N * (self.d + 1) * self.nz).reshape(self.N, self.d + 1, self.nz)
        self.n_metric = 0 if not objectives.NEEDS_METRIC[problem.objective] else (9 if self.order == 2 else 3)

    # -- layout ---------------------------------------------------------------------------------
    @property
    def n_variables(self) -> int:
        """Length of the NLP vector (every state value at every point)."""
        return int(self.index.size)

    def trajectory(self, w: NDArray) -> Trajectory:
        """The solution polynomials of an NLP vector (poses unscaled)."""
        Z = np.asarray(w, dtype=float)[self.index]
        Z[:, :, self.nq :] *= self.pose_scale
        return Trajectory(self.T, Z, self.colloc, self.order)

    # -- the point function and the splines -----------------------------------------------------
    def dynamics(self) -> ca.Function:
        """``f(z, u, a) -> (zdot, L)`` at one point (SX): the state rate and the integrand.

        ``z`` is the scaled state, ``u`` the control, ``a`` the spline values at the shape: ``A``
        column-major (6), then ``M_r``'s entries (00, 01, 11) and for torque their
        ``theta``-derivatives (column-major 3 x 2), when the objective needs them.
        """
        z, u = ca.SX.sym("z", self.nz), ca.SX.sym("u", 2)
        a = ca.SX.sym("a", 6 + self.n_metric)
        rate = z[2:4] if self.order == 2 else u  # theta'
        sdot = reconstruction_rhs(a[0:6], rate, z[self.nq + 2], (self.length, self.length, 1.0))
        zdot = ca.vertcat(rate, u, sdot) if self.order == 2 else ca.vertcat(u, sdot)
        M = dM = None
        if self.n_metric:
            m = a[6:]
            M = [[m[0], m[1]], [m[1], m[2]]]
            if self.order == 2:
                dM = [[[m[3 + 3 * k], m[4 + 3 * k]], [m[4 + 3 * k], m[5 + 3 * k]]] for k in range(2)]
        acc = [u[0], u[1]] if self.order == 2 else None
        L = objectives.integrand(self.problem.objective, [rate[0], rate[1]], acc, M, dM)
        return ca.Function("f", [z, u, a], [zdot, L], ["z", "u", "a"], ["zdot", "L"])

    def splines(self) -> tuple[ca.Function, ca.Function | None]:
        """MX functions of one shape: the values of ``A`` (6) and, when needed, of ``M_r`` (and ``dM_r``)."""
        F = self.surrogate.casadi()
        th = ca.MX.sym("theta", 2)
        spline_A = ca.Function("A_values", [th], [ca.vec(F["A"](th))])
        if not self.n_metric:
            return spline_A, None
        Mth = F["metric"](th)
        m = ca.vertcat(Mth[0, 0], Mth[0, 1], Mth[1, 1])
        outs = [m] + ([ca.vec(ca.jacobian(m, th))] if self.order == 2 else [])
        return spline_A, ca.Function("M_values", [th], [ca.vertcat(*outs)])

    # -- building -------------------------------------------------------------------------------
    def _sx_functions(self) -> tuple[ca.Function, ca.Function, Constraints]:
        """The SX parts: ``core(w, VA, p) -> g`` (collocation, continuity, ends, targets) and ``cost(w, VM) -> J``."""
        g, N, d, nq, h = self.problem.gait, self.N, self.d, self.nq, self.h
        w = ca.SX.sym("w", self.n_variables)
        Zall = ca.reshape(w, self.nz, N * (d + 1))  # column (k, r) = point r of interval k
        VA = ca.SX.sym("VA", 6, N * d)  # A at the collocation points
        VM = ca.SX.sym("VM", self.n_metric, N * d)  # M_r (, dM_r)
        p = ca.SX.sym("p", 3)  # target (x, y, beta)
        dZ = self.slopes(Zall) / h  # polynomial derivatives at the collocation points
        Zend = self.ends(Zall)
        Zc = Zall[:, self.collocation_columns()]
        u = dZ[0:2, :] if self.order == 1 else dZ[2:4, :]  # theta' or theta''
        f = self.dynamics().map(N * d)
        zdot, _ = f(Zc, u, ca.vertcat(VA, ca.DM.zeros(self.n_metric, N * d)))
        _, Lc = f(Zc, u, ca.vertcat(ca.DM.zeros(6, N * d), VM))
        cons = Constraints()
        cons.add(dZ[nq:, :] - zdot[nq:, :], 0.0, 0.0)  # s' = s xi at every collocation point
        if self.order == 2:
            cons.add(dZ[0:2, :] - zdot[0:2, :], 0.0, 0.0)  # theta' = omega
        cons.add(self.continuity(Zall, Zend), 0.0, 0.0)
        zT = Zend[:, N - 1]
        if g.closed:
            cons.add(zT[0:nq] - Zall[0:nq, 0], 0.0, 0.0)
        elif g.end is not None:
            cons.add(zT[0:2] - ca.DM(g.end), 0.0, 0.0)
        for i in self.components:
            cons.add(zT[nq + i] - (p[i] / self.length if i < 2 else p[i]), 0.0, 0.0)
        if self.pin_phase and self.order == 1:
            cons.add(ca.mtimes(Zall[0, 0 : d + 1], ca.DM(self.colloc.C[:, 0])) / h, 0.0, 0.0)
        if g.rate_max is not None and self.order == 1:
            cons.add(u, -g.rate_max, g.rate_max)
        J = ca.mtimes(Lc, ca.DM(self.quadrature_weights() / self.objective_scale))
        cost = ca.Function("cost", [w, VM], [J], ["w", "VM"], ["J"])
        core = ca.Function("core", [w, VA, p], [cons.expr()], ["w", "VA", "p"], ["g"])
        return core, cost, cons

    def _nlp(self) -> dict:
        """The MX graph: splines mapped over the points feeding the SX functions; sets the g bounds."""
        N, d = self.N, self.d
        core, cost, cons = self._sx_functions()
        spline_A, spline_M = self.splines()
        wm, pm = ca.MX.sym("w", self.n_variables), ca.MX.sym("p", 3)
        theta_idx = self.index[:, :, 0:2]  # (N, d+1, 2)
        th_col = ca.reshape(wm[theta_idx[:, 1:, :].reshape(-1).tolist()], 2, N * d)
        th_all = ca.reshape(wm[theta_idx.reshape(-1).tolist()], 2, N * (d + 1))
        gm = core(wm, spline_A.map(N * d)(th_col), pm)
        Jm = cost(wm, ca.MX(0, N * d) if spline_M is None else spline_M.map(N * d)(th_col))
        Dm = self.surrogate.casadi()["distance"].map(N * (d + 1))(th_all)
        self.n_core = len(cons)
        cons.lower.extend([self.clearance] * (Dm.numel()))
        cons.upper.extend([math.inf] * (Dm.numel()))
        self.lbg, self.ubg = cons.bounds()
        return {"x": wm, "p": pm, "f": Jm, "g": ca.vertcat(gm, ca.vec(Dm))}

    def _bounds(self) -> tuple[NDArray, NDArray]:
        """Variable bounds: shape box, ``s(0) = e``, start shape, phase pin / rate bound for order 2."""
        g, nq = self.problem.gait, self.nq
        hi = np.full(self.nz, np.inf)
        hi[0:2] = g.theta_max
        if self.order == 2 and g.rate_max is not None:
            hi[2:4] = g.rate_max
        lbx, ubx = (b.reshape(self.index.shape) for b in self.state_bounds(-hi, hi, self.N * (self.d + 1)))
        lbx[0, 0, nq:] = ubx[0, 0, nq:] = 0.0
        if g.start is not None:
            lbx[0, 0, 0:2] = ubx[0, 0, 0:2] = g.start
        if self.pin_phase and self.order == 2:
            lbx[0, 0, 2] = ubx[0, 0, 2] = 0.0
        return lbx.reshape(-1), ubx.reshape(-1)

    def build(self, print_level: int | None = None) -> None:
        """Build the NLP and the IPOPT solver (once); ``[solver.ipopt]`` options are applied last."""
        if self.solver is not None:
            return
        sv = self.problem.solver
        t0 = time.perf_counter()
        nlp = self._nlp()
        self.lbx, self.ubx = self._bounds()
        ipopt = {
            "sb": "yes",
            "mu_strategy": "adaptive",
            "tol": sv.tol,
            "constr_viol_tol": sv.constr_viol_tol,
            "max_iter": sv.max_iter,
            "print_level": sv.print_level if print_level is None else print_level,
        }
        t1 = time.perf_counter()
        self.build_solver("gait", nlp, ipopt, sv.ipopt)
        t2 = time.perf_counter()
        self.timings = {"graph_s": t1 - t0, "nlpsol_s": t2 - t1, "build_s": t2 - t0}

    # -- guesses --------------------------------------------------------------------------------
    def guess(self, initial_guess=None, target: Target | None = None) -> tuple[NDArray, dict]:
        """The NLP start vector from a guess; returns ``(w0, warm)`` with ``warm`` multipliers.

        ``initial_guess``: None (first seeded loop), a :class:`~gaitopt.optimal.guesses.ShapeGuess`, a
        :class:`~gaitopt.io.gaitfile.Gait`, a ``(t, theta)`` pair of samples, a solved result of
        this OCP with ``nlp_vector`` and ``multipliers`` (a :class:`~gaitopt.optimal.solution.Solution`:
        warm start with its multipliers), or a start vector.
        """
        target = self.problem.target if target is None else target
        if initial_guess is None:
            initial_guess = initial_loops(self.problem, self.surrogate, 1)[0]
        if getattr(initial_guess, "nlp_vector", None) is not None:
            w = np.asarray(initial_guess.nlp_vector, dtype=float)
            if w.size == self.n_variables:
                return w, dict(initial_guess.multipliers or {})
            initial_guess = initial_guess.gait
        if isinstance(initial_guess, np.ndarray) and initial_guess.ndim == 1:
            if initial_guess.size != self.n_variables:
                raise ValueError(f"start vector has {initial_guess.size} entries, the NLP has {self.n_variables}")
            return initial_guess.astype(float), {}
        guess = as_shape_guess(initial_guess, self.T, self.problem.gait.closed, self.pin_phase)
        if guess.scaled is not None:
            guess = fit_loop(guess, self.problem, self.surrogate, target)
        if self.pin_phase:
            guess = phase_at_max_theta1(guess, self.T)
        lim = self.problem.gait.theta_max
        tt = self.times()
        tu = np.unique(np.concatenate([tt.reshape(-1), np.linspace(0.0, self.T, 20 * self.N + 1)]))
        th_u = np.clip(guess.theta(tu), -lim, lim)
        dth_u = guess.dtheta(tu)
        s_u = reconstruct(self.surrogate, tu, th_u, dth_u)
        pos = np.searchsorted(tu, tt.reshape(-1))
        Z = np.zeros((self.N, self.d + 1, self.nz))
        Z[:, :, 0:2] = th_u[pos].reshape(self.N, self.d + 1, 2)
        if self.order == 2:
            Z[:, :, 2:4] = dth_u[pos].reshape(self.N, self.d + 1, 2)
        Z[:, :, self.nq :] = (s_u[pos] / self.pose_scale).reshape(self.N, self.d + 1, 3)
        return Z.reshape(-1), {}

    # -- solving --------------------------------------------------------------------------------
    def parameters(self, target=None) -> NDArray:
        """The parameter vector ``p = (x, y, beta)`` of a target (Target, dict or None)."""
        if target is None:
            target = self.problem.target
        if isinstance(target, dict):
            target = Target(**target)
        if target.components != self.components:
            raise ValueError(
                f"target constrains components {target.components}, this OCP was built for {self.components}"
            )
        return np.array(target.vector())

    def solve_raw(self, w0: NDArray, p: NDArray, warm: dict | None = None, capture: bool = True) -> dict:
        """One IPOPT solve from ``w0``: a picklable dict (vector, multipliers, status, log, times)."""
        self.build()
        args = {"x0": w0, "p": p, "lbx": self.lbx, "ubx": self.ubx, "lbg": self.lbg, "ubg": self.ubg}
        if warm:
            args.update({k: v for k, v in warm.items() if k in ("lam_x0", "lam_g0")})
        res = self.solve_nlp(args, capture)
        w = res["x"]
        return {
            "w": w,
            "lam_x": res["lam_x"],
            "lam_g": res["lam_g"],
            "objective": res["f"] * self.objective_scale,
            "status": res["status"],
            "success": res["success"],
            "iterations": res["iterations"],
            "constraint_violation": max(bound_violation(res["g"], self.lbg, self.ubg),
                                        bound_violation(w, self.lbx, self.ubx)),
            "log": res["log"],
            "solve_s": res["solve_s"],
            "function_s": res["function_s"],
        }
