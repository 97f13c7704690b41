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

The splines enter as Taylor models.  CasADi's B-spline nodes are ``MX``-only, and IPOPT's exact
Hessian of an ``MX`` graph of mapped splines re-evaluates every spline derivative once per
Hessian colour (the Lagrangian Hessian was 47% of the solve time).  Instead the NLP is one ``SX``
graph in which each spline field at each point is the polynomial
``taylor(Y, theta - theta0)`` of its jet ``Y`` (values and partial derivatives,
:mod:`gaitopt.surrogate.jets`) about ``theta0``; both are function inputs.  Evaluated with
``theta0 = theta`` the polynomial's value and derivatives are the spline's, so the SX
derivatives (gradient, constraint Jacobian, Lagrangian Hessian, built once and passed to IPOPT as
its ``grad_f``, ``jac_g``, ``hess_lag``) are exact.  A :class:`SplineJets` callback computes the
jets of all points at once in numpy (vectorised de Boor), to the order the function needs
(values for ``f`` and ``g``, first derivatives for the Jacobian, second for the Hessian), and
remembers them for the last point.  No table data is baked into generated code.  The targets are
NLP parameters: a sweep over the target reuses one built solver, warm-started from the previous
solution (:func:`gaitopt.optimal.multistart.solve_once`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from gaitopt.errors import UserError
from gaitopt.optimal import efficiency, objectives
from gaitopt.optimal.collocation import Constraints, DirectCollocation, bound_violation, reconstruction_rhs
from gaitopt.optimal.guesses import as_shape_guess, fit_loop, initial_loops, phase_at_max_theta1, reconstruct
from gaitopt.optimal.problem import Problem, Target, joint_bounds
from gaitopt.optimal.trajectory import Trajectory
from gaitopt.surrogate.jets import multi_indices, taylor


@dataclass(frozen=True)
class SplineGroup:
    """A spline field of the surrogate (``A``, ``metric``, ``distance``) with ``m`` components that
    the NLP models to ``order`` (``extra``: one more order, and the first derivatives as fields too)."""

    field: str
    m: int
    order: int
    extra: int = 0

    @property
    def rows(self) -> int:
        """Rows of the jet input: ``m`` per multi-index of the model's order."""
        return self.m * len(multi_indices(self.order + self.extra))


class JetCache:
    """A :class:`SplineGroup`'s jets at the NLP's points, remembered for the last shapes (IPOPT
    evaluates values, gradients and the Hessian at the same point in turn)."""

    def __init__(self, surrogate, group: SplineGroup) -> None:
        self.surrogate, self.group = surrogate, group
        self.key, self.level, self.out = None, -1, None

    def get(self, points: NDArray, level: int) -> NDArray:
        """The jet at ``points`` (P, 2), one row per point (multi-index major, then component), to
        ``level`` orders beyond the values (and the group's ``extra``); the higher entries are zero."""
        key = points.tobytes()
        if key != self.key or level > self.level:
            gr = self.group
            jet = np.zeros((points.shape[0], len(multi_indices(gr.order + gr.extra)), gr.m))
            k = min(gr.order, level) + gr.extra
            jet[:, : len(multi_indices(k))] = self.surrogate.jet(gr.field, points, k).transpose(1, 0, 2)
            self.key, self.level, self.out = key, level, jet.reshape(points.shape[0], gr.rows)
        return self.out


class SplineJets(ca.Callback):
    """CasADi callback ``theta (2 x P) -> jet`` of a :class:`JetCache` at one ``level`` (0: values,
    1: first derivatives, 2: second); never differentiated (the NLP supplies its own derivative functions)."""

    def __init__(self, name: str, cache: JetCache, points: int, level: int) -> None:
        ca.Callback.__init__(self)
        self.cache, self.points, self.level = cache, points, level
        self.construct(name, {})

    def get_n_in(self) -> int:
        return 1

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(2, self.points)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.cache.group.rows, self.points)

    def has_eval_buffer(self) -> bool:
        return True

    def eval_buffer(self, arg, res) -> int:
        # column-major buffers: theta (2 x P) is P rows of (theta1, theta2); the jet is P rows of its entries
        points = np.frombuffer(arg[0], dtype=np.float64).reshape(self.points, 2)
        np.frombuffer(res[0], dtype=np.float64)[:] = self.cache.get(points, self.level).ravel()
        return 0

    # CasADi builds an ``nlp_grad`` function from the NLP graph even when the derivatives are
    # supplied; it is never evaluated (``calc_lam_x`` / ``calc_lam_p`` are off), so the
    # Jacobian here has the true sparsity but refuses to be evaluated.
    def has_jacobian(self) -> bool:
        return True

    def get_jacobian(self, name, inames, onames, opts):
        self._jacobian = _Unevaluable(name, self)
        return self._jacobian


class _Unevaluable(ca.Callback):
    """The Jacobian of a :class:`SplineJets` as a symbol only: evaluating it raises."""

    def __init__(self, name: str, jets: SplineJets) -> None:
        ca.Callback.__init__(self)
        self.jets = jets
        self.construct(name, {})

    def get_n_in(self) -> int:
        return 2

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return self.jets.get_sparsity_in(0) if i == 0 else self.jets.get_sparsity_out(0)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        rows, pts = self.jets.cache.group.rows, self.jets.points
        r, c = np.meshgrid(np.arange(rows), np.arange(2), indexing="ij")
        pt = np.arange(pts)[:, None, None]
        return ca.Sparsity.triplet(rows * pts, 2 * pts, (pt * rows + r).ravel().tolist(), (pt * 2 + c).ravel().tolist())

    def eval(self, arg):
        raise RuntimeError("the spline jets are not differentiated: the NLP supplies its derivative functions")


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
        self.order = 2 if objectives.NEEDS_ACCELERATION[problem.effort] else 1
        self.nq = 2 * self.order
        self.nz = self.nq + 3
        self.N, self.T = self.n, g.period
        self.components = problem.target.components
        #: the gap the NLP imposes (the swimmer's clearance with the safety factor)
        self.clearance = problem.nlp_clearance
        #: extra clearance points per interval, between the collocation points (gaitopt.optimal.feasibility)
        self.clearance_points = 0
        self.length = float(problem.swimmer.l)
        self.pose_scale = np.array([self.length, self.length, 1.0])
        # the NLP minimises J / objective_scale (M_r ~ m l^2 is large for energy and torque)
        m0 = 0.5 * float(np.trace(surrogate.metric(np.zeros(2))))
        self.effort_scale = {"path": 1.0, "energy": m0, "torque": m0 * m0}[problem.effort]
        self.objective_scale = self.effort_scale
        self.efficiency = problem.efficiency if problem.objective == "efficiency" else None
        #: the joint-rate bound: gait.rate_max, for efficiency at most efficiency.max_step per interval
        self.rate_max = efficiency.rate_bound(problem)
        if self.efficiency is not None:  # the NLP minimises -eta l^-1 effort_scale^(1/k) (gaitopt.optimal.efficiency)
            e = self.efficiency
            self.objective_scale = (self.length if e.component < 2 else 1.0) / self.effort_scale ** (1.0 / e.k)
        # phase of a closed loop with only the rotation targeted is free: pin theta_1'(0) = 0
        self.pin_phase = g.closed and g.start is None and not ({0, 1} & set(self.components))
        self.index = np.arange(self.N * (self.d + 1) * self.nz).reshape(self.N, self.d + 1, self.nz)
        self.n_metric = 0 if not objectives.NEEDS_METRIC[problem.effort] else (9 if self.order == 2 else 3)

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
        L = objectives.integrand(self.problem.effort, [rate[0], rate[1]], acc, M, dM)
        return ca.Function("f", [z, u, a], [zdot, L], ["z", "u", "a"], ["zdot", "L"])

    # -- the splines as Taylor models ----------------------------------------------------------
    def spline_groups(self) -> list[SplineGroup]:
        """The spline fields the NLP needs, each at its points: ``A`` and ``M_r`` at the collocation
        points, the pair distances at every point (and the extra clearance points)."""
        groups = [SplineGroup("A", 6, 2)]
        if self.n_metric:
            groups.append(SplineGroup("metric", 3, 2, extra=1 if self.order == 2 else 0))
        groups.append(SplineGroup("distance", len(self.surrogate.jet("distance", np.zeros((1, 2)), 0)[0, 0]), 2))
        return groups

    def _spline_points(self, w):
        """The shapes (2 x P) of each spline group, linear in ``w``: collocation points; all points (+ clearance points)."""
        N, d = self.N, self.d
        th_all = ca.reshape(w, self.nz, N * (d + 1))[0:2, :]
        th_col = th_all[:, self.collocation_columns()]
        th_D = th_all
        if self.clearance_points:  # theta's polynomial at m more points of every interval
            m = self.clearance_points
            K = ca.sparsify(ca.DM(np.kron(np.eye(N), self.colloc.basis((np.arange(m) + 0.5) / m).T)))
            th_D = ca.horzcat(th_all, ca.mtimes(th_all, K))
        return [th_col] * (len(self.spline_groups()) - 1) + [th_D]

    # -- building -------------------------------------------------------------------------------
    def _sx_problem(self, level: int):
        """``(w, p, th0s, Ys, J, g, cons)``: the whole NLP in SX, the splines as Taylor models about ``th0s``.

        ``level``: the derivatives the functions built from it need (0: values, 1: first, 2:
        second); the models stop at that order (plus a group's ``extra``).

        A spline field at a point is ``taylor(Y, theta - th0)`` (:func:`gaitopt.surrogate.jets.taylor`)
        with its jet ``Y`` and expansion shape ``th0`` as inputs; evaluated with ``th0 = theta``
        (:class:`SplineJets` does that) its value and derivatives up to the model's order are the
        spline's, so CasADi's SX derivatives of ``J`` and ``g`` are exact.
        """
        g, N, d, nq, h = self.problem.gait, self.N, self.d, self.nq, self.h
        w = ca.SX.sym("w", self.n_variables)
        p = ca.SX.sym("p", 3)  # target (x, y, beta)
        groups = self.spline_groups()
        th0s, Ys, fields = [], [], {}
        for gr, pts in zip(groups, self._spline_points(w)):
            th0 = ca.SX.sym(f"th0_{gr.field}", 2, pts.shape[1])
            Y = ca.SX.sym(f"Y_{gr.field}", gr.rows, pts.shape[1])
            delta = [ca.repmat(pts[i, :] - th0[i, :], gr.m, 1) for i in range(2)]
            k = min(gr.order, level) + gr.extra
            jet = [Y[i * gr.m : (i + 1) * gr.m, :] for i in range(len(multi_indices(k)))]
            shifts = [(0, 0)] + ([(1, 0), (0, 1)] if gr.extra else [])
            fields[gr.field] = ca.vertcat(*[taylor(jet, delta, k, s) for s in shifts])
            th0s.append(th0)
            Ys.append(Y)
        Zall = ca.reshape(w, self.nz, N * (d + 1))  # column (k, r) = point r of interval k
        dZ = self.slopes(Zall) / h  # polynomial derivatives at the collocation points
        Zend = self.ends(Zall)
        Zc = Zall[:, self.collocation_columns()]
        u = dZ[0:2, :] if self.order == 1 else dZ[2:4, :]  # theta' or theta''
        zdot, Lc = self.dynamics().map(N * d)(Zc, u, ca.vertcat(fields["A"], fields.get("metric", ca.SX(0, N * d))))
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
        self.rate_rows = (len(cons), len(cons) + (2 * N * d if self.rate_max is not None and self.order == 1 else 0))
        if self.rate_max is not None and self.order == 1:
            cons.add(u, -self.rate_max, self.rate_max)
        self.n_core = len(cons)
        cons.add(fields["distance"], self.clearance, math.inf)  # d_pq(theta) >= clearance
        J = ca.mtimes(Lc, ca.DM(self.quadrature_weights() / self.effort_scale))
        if self.efficiency is not None:  # maximise eta = z / (T^(k-1) J)^(1/k), z scaled by l
            J = -efficiency.efficiency(zT[nq + self.efficiency.component], J, self.T, self.efficiency.k)
        return w, p, th0s, Ys, J, cons.expr(), cons

    def _nlp(self) -> tuple[dict, dict]:
        """The NLP (MX: spline jets from :class:`SplineJets` feeding SX functions) and the nlpsol
        options with its exact derivative functions (``grad_f``, ``jac_g``, ``hess_lag``)."""
        sx = {}
        for level in (0, 1, 2):
            w, p, th0s, Ys, J, gx, cons = self._sx_problem(level)
            ins = [w, p, *th0s, *Ys]
            if level == 0:
                sx["f"], sx["g"] = ca.Function("nlp_f", ins, [J]), ca.Function("nlp_g", ins, [gx])
            elif level == 1:
                sx["grad_f"] = ca.Function("nlp_grad_f", ins, [J, ca.gradient(J, w)])
                sx["jac_g"] = ca.Function("nlp_jac_g", ins, [gx, ca.jacobian(gx, w)])
            else:
                lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", gx.shape[0])
                hess = ca.triu(ca.hessian(lam_f * J + ca.dot(lam_g, gx), w)[0])
                sx["hess_lag"] = ca.Function("nlp_hess_l", [*ins, lam_f, lam_g], [hess])
        self.lbg, self.ubg = cons.bounds()
        # the points as a sparse linear map of w, so the MX side needs no SX
        maps = [ca.Function("pts", [w], [ca.vec(pts)]) for pts in self._spline_points(w)]
        groups = self.spline_groups()
        wm, pm, lf, lg = ca.MX.sym("x", w.shape[0]), ca.MX.sym("p", 3), ca.MX.sym("lam_f"), ca.MX.sym("lam_g", gx.shape[0])
        th = [ca.reshape(fm(wm), 2, th0.shape[1]) for fm, th0 in zip(maps, th0s)]
        caches = [JetCache(self.surrogate, gr) for gr in groups]
        self.jets = {(i, level): SplineJets(f"jets_{gr.field}{level}", caches[i], th[i].shape[1], level)
                     for i, gr in enumerate(groups) for level in (0, 1, 2)}
        uses_J = [ca.depends_on(J, Y) for Y in Ys]
        uses_g = [ca.depends_on(gx, Y) for Y in Ys]

        def call(level, fn, uses, extra=()):
            jets = [self.jets[i, level](th[i]) if u else ca.DM.zeros(Y.shape) for i, (u, Y) in enumerate(zip(uses, Ys))]
            return fn(wm, pm, *th, *jets, *extra)

        both = [a or b for a, b in zip(uses_J, uses_g)]
        f0 = call(0, sx["f"], uses_J)
        g0 = call(0, sx["g"], uses_g)
        opts = {
            "grad_f": ca.Function("grad_f", [wm, pm], call(1, sx["grad_f"], uses_J), ["x", "p"], ["f", "grad_f_x"]),
            "jac_g": ca.Function("jac_g", [wm, pm], call(1, sx["jac_g"], uses_g), ["x", "p"], ["g", "jac_g_x"]),
            "hess_lag": ca.Function("hess_lag", [wm, pm, lf, lg], [call(2, sx["hess_lag"], both, (lf, lg))],
                                    ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]),
            "calc_lam_p": False,
            "calc_lam_x": False,
        }
        return {"x": wm, "p": pm, "f": f0, "g": g0}, opts

    def _bounds(self) -> tuple[NDArray, NDArray]:
        """Variable bounds: shape box, ``s(0) = e``, start shape, phase pin / rate bound for order 2."""
        g, nq = self.problem.gait, self.nq
        hi = np.full(self.nz, np.inf)
        hi[0:2] = joint_bounds(g, 2)
        if self.order == 2 and self.rate_max is not None:
            hi[2:4] = self.rate_max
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
        nlp, options = self._nlp()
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
        self.build_solver("gait", nlp, ipopt, sv.ipopt, options)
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
        seeds = efficiency.seed_problem(self.problem)  # efficiency: loops sized for a small displacement
        if self.efficiency is not None:
            target = seeds.target
        if initial_guess is None:
            initial_guess = initial_loops(seeds, self.surrogate, 1)[0]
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
        lim = joint_bounds(self.problem.gait, 2)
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
            "g": res["g"],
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
