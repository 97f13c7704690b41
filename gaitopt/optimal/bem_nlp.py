"""The gait NLP with the direct BEM in the loop: no table, any number ``n`` of shape variables.

The same optimal control problem as :mod:`gaitopt.optimal.nlp` (closed gaits or segments, fixed
period, targets on any subset of ``x, y, beta`` as NLP parameters, the shape box
``|theta_k| <= theta_max``, the exact gap of every link pair at every point) on the same
transcription (:class:`~gaitopt.optimal.collocation.DirectCollocation`, state ``z = (theta, s)``,
control ``theta'``), but the connection at the collocation points and the link gaps at all points
come from the body's spectral BEM through CasADi callbacks with exact Jacobians
(:mod:`gaitopt.optimal.bem_model`).  The dynamics and the integrand are one CasADi function of
the point (:meth:`BemOCP.dynamics`, as :meth:`gaitopt.optimal.nlp.GaitOCP.dynamics`).  IPOPT
uses the exact Hessian of the Lagrangian, the BEM's second shape derivatives by central
differences of its exact first derivatives (:data:`BEM_IPOPT`); ``[solver.ipopt]
hessian_approximation = "limited-memory"`` selects the quasi-Newton Hessian instead (no second
derivatives; many more iterations, :data:`LBFGS_IPOPT`).

Objectives: ``path`` (``int |theta'|^2``) and ``energy`` (``int theta'^T M_r theta'``, the
metric from the same BEM solve, its shape derivatives by central differences).

Initial loops without a table: travelling waves (:func:`wave_loops`).  The solves (multistart,
the polish of a surrogate optimum, the ``[solver] model`` dispatch) are in
:mod:`gaitopt.optimal.bem_solve`.

Examples
--------
>>> ocp = BemOCP(load_problem("problems/rotate_pi4.toml"))  # doctest: +SKIP
>>> raw = ocp.solve_raw(ocp.guess()[0], ocp.parameters())  # doctest: +SKIP
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from gaitopt.errors import UserError
from gaitopt.optimal import objectives
from gaitopt.optimal.bem_model import BemModel, FieldCallback, PointFields, n_shape
from gaitopt.optimal.collocation import Constraints, DirectCollocation, reconstruction_rhs
from gaitopt.optimal.guesses import ShapeGuess, as_shape_guess, phase_at_max_theta1, reconstruct
from gaitopt.optimal.nlp import GaitOCP
from gaitopt.optimal.problem import BEM_OBJECTIVES, Problem, Target, joint_bounds
from gaitopt.optimal.trajectory import Trajectory

#: IPOPT options of the BEM model (the ``[solver.ipopt]`` pass-through still wins): the exact
#: Hessian, the BEM's second shape derivatives by central differences of its exact first ones
#: (:meth:`~gaitopt.optimal.bem_model.PointFields.hessian`, ``2 n`` more BEM solves per point and
#: iteration).  On rotate_pi4 (decoupled, 10 intervals, from the best wave loop) it converges in 15
#: iterations (4 s); the quasi-Newton Hessian (``hessian_approximation = "limited-memory"``) had not
#: converged after 250 (24 s, J 5e-4 above the optimum).
BEM_IPOPT = {"hessian_approximation": "exact"}
#: added with ``[solver.ipopt] hessian_approximation = "limited-memory"``: its dual infeasibility
#: stalls at 1e-6..1e-5 long after the objective has converged, so five iterations with the error
#: below 1e-5 and the objective changing by less than 1e-9 end the solve (the constraints held to
#: ``solver.constr_viol_tol``): from the surrogate optimum 97 iterations instead of 245, J within
#: 6e-10 (relative) of the 245-iteration value.
LBFGS_IPOPT = {"acceptable_tol": 1e-5, "acceptable_iter": 5, "acceptable_obj_change_tol": 1e-9}


#: exact-gap points per interval between the collocation points (the gaps only: no BEM solve there)
CLEARANCE_POINTS = 4


@dataclass
class ChainTrajectory(Trajectory):
    """A :class:`~gaitopt.optimal.trajectory.Trajectory` of ``n_shape`` joint angles (state ``(theta, s)``).

    Examples
    --------
    >>> from gaitopt.optimal.collocation import Collocation
    >>> Z = np.zeros((2, 4, 6)); Z[..., 1] = 0.5
    >>> ChainTrajectory(1.0, Z, Collocation(3, "legendre"), 1, 3).theta(np.array([0.2])).round(12).tolist()
    [[0.0, 0.5, 0.0]]
    """

    n_shape: int = 2

    def theta(self, t: NDArray) -> NDArray:
        """Shapes at ``t``: (..., n)."""
        return self._eval(t, 0, slice(0, self.n_shape))

    def dtheta(self, t: NDArray) -> NDArray:
        """Shape rates at ``t``."""
        return self._eval(t, 1, slice(0, self.n_shape))

    def ddtheta(self, t: NDArray) -> NDArray:
        """Shape accelerations at ``t``."""
        return self._eval(t, 2, slice(0, self.n_shape))


def body_length(body) -> float:
    """The length unit of the NLP's poses: the hinge distance ``l`` (paper bodies), else the mean link length."""
    length = getattr(body, "l", None)
    return float(length) if length is not None else float(body.total_length) / int(body.n_links)


class BemOCP(DirectCollocation):
    """The direct-collocation NLP of a :class:`~gaitopt.optimal.problem.Problem` on the direct BEM, built once.

    Same layout as :class:`~gaitopt.optimal.nlp.GaitOCP` for two angles (``z = (theta, s)`` at
    every point, poses in units of :func:`body_length`), so a surrogate optimum's NLP vector is a
    start vector here.  :meth:`parameters` and :meth:`solve_raw` are GaitOCP's.

    Parameters
    ----------
    problem
        The problem (objective ``path`` or ``energy``).
    body
        The body (default ``problem.swimmer``): a :class:`~gaitopt.Swimmer` or an N-link chain.

    Examples
    --------
    >>> ocp = BemOCP(problem)  # doctest: +SKIP
    >>> raw = ocp.solve_raw(ocp.guess()[0], ocp.parameters())  # doctest: +SKIP
    """

    parameters = GaitOCP.parameters
    solve_raw = GaitOCP.solve_raw
    n_variables = GaitOCP.n_variables

    def __init__(self, problem: Problem, body=None) -> None:
        g = problem.gait
        super().__init__(g.intervals, g.degree, g.scheme, g.period / g.intervals)
        if problem.objective not in BEM_OBJECTIVES:
            raise UserError(f"{problem.source}: objective = {problem.objective!r}: with the direct BEM "
                            f"(solver.model = \"bem\" or solver.polish = \"bem\") {' or '.join(BEM_OBJECTIVES)} is allowed")
        self.problem, self.body = problem, problem.swimmer if body is None else body
        self.ns = n_shape(self.body)
        self.order, self.nq, self.nz = 1, self.ns, self.ns + 3
        self.N, self.T = self.n, g.period
        self.components = problem.target.components
        self.clearance = problem.nlp_clearance
        self.length = body_length(self.body)
        self.pose_scale = np.array([self.length, self.length, 1.0])
        self.energy = problem.objective == "energy"
        #: the model a Solution of this OCP integrates and draws with
        self.surrogate = BemModel(self.body, g.theta_max)
        self.fields = PointFields(self.body, metric=self.energy)
        m0 = 0.5 * float(np.trace(self.surrogate.metric(np.zeros(self.ns)))) if self.energy else 1.0
        self.objective_scale = m0
        self.pin_phase = g.closed and g.start is None and not ({0, 1} & set(self.components))
        self.index = np.arange(self.N * (self.d + 1) * self.nz).reshape(self.N, self.d + 1, self.nz)

    def trajectory(self, w: NDArray) -> ChainTrajectory:
        """The solution polynomials of an NLP vector (poses unscaled)."""
        Z = np.asarray(w, dtype=float)[self.index]
        Z[:, :, self.nq :] *= self.pose_scale
        return ChainTrajectory(self.T, Z, self.colloc, 1, self.ns)

    def dynamics(self) -> ca.Function:
        """``f(z, u, a) -> (zdot, L)`` at one point: ``a`` is ``A`` column-major (3n), then for
        ``energy`` the upper triangle of ``M_r`` (row-major)."""
        n = self.ns
        z, u = ca.SX.sym("z", self.nz), ca.SX.sym("u", n)
        a = ca.SX.sym("a", self.fields.m_connection)
        sdot = reconstruction_rhs(a[0 : 3 * n], u, z[n + 2], (self.length, self.length, 1.0))
        v = [u[k] for k in range(n)]
        M = None
        if self.energy:
            M = [[None] * n for _ in range(n)]
            for e, (i, j) in enumerate(zip(*np.triu_indices(n))):
                M[i][j] = M[j][i] = a[3 * n + e]
        L = objectives.integrand(self.problem.objective, v, None, M)
        return ca.Function("f", [z, u, a], [ca.vertcat(u, sdot), L], ["z", "u", "a"], ["zdot", "L"])

    def _nlp(self) -> dict:
        """The NLP in MX: the BEM callbacks on the points, the rest as in GaitOCP."""
        g, N, d, n, h = self.problem.gait, self.N, self.d, self.ns, self.h
        w, p = ca.MX.sym("w", self.n_variables), ca.MX.sym("p", 3)
        Zall = ca.reshape(w, self.nz, N * (d + 1))
        dZ, Zend = self.slopes(Zall) / h, self.ends(Zall)
        Zc = Zall[:, self.collocation_columns()]
        u = dZ[0:n, :]
        # the exact gaps at every point and at CLEARANCE_POINTS more per interval (no BEM there: cheap), so
        # that the gap between the points holds too (the gait runs along the clearance)
        m = CLEARANCE_POINTS
        K = ca.sparsify(ca.DM(np.kron(np.eye(N), self.colloc.basis((np.arange(m) + 0.5) / m).T)))
        th_D = ca.horzcat(Zall[0:n, :], ca.mtimes(Zall[0:n, :], K))
        self.callbacks = {"A": FieldCallback("bem_A", self.fields, "connection", N * d),
                          "distance": FieldCallback("bem_distance", self.fields, "distance", N * (d + 1 + m))}
        zdot, Lc = self.dynamics().map(N * d)(Zc, u, self.callbacks["A"](Zc[0:n, :]))
        cons = Constraints()
        cons.add(dZ[n:, :] - zdot[n:, :], 0.0, 0.0)  # s' = s xi at every collocation point (eqs. 2.9-2.11)
        cons.add(self.continuity(Zall, Zend), 0.0, 0.0)
        zT = Zend[:, N - 1]
        if g.closed:
            cons.add(zT[0:n] - Zall[0:n, 0], 0.0, 0.0)
        elif g.end is not None:
            cons.add(zT[0:n] - ca.DM(g.end), 0.0, 0.0)
        for i in self.components:
            cons.add(zT[n + i] - (p[i] / self.length if i < 2 else p[i]), 0.0, 0.0)
        if self.pin_phase:
            cons.add(ca.mtimes(Zall[0, 0 : d + 1], ca.DM(self.colloc.C[:, 0])) / h, 0.0, 0.0)
        if g.rate_max is not None:
            cons.add(u, -g.rate_max, g.rate_max)
        cons.add(self.callbacks["distance"](th_D), self.clearance, math.inf)  # every pair, every point
        self.lbg, self.ubg = cons.bounds()
        J = ca.mtimes(Lc, ca.DM(self.quadrature_weights() / self.objective_scale))
        return {"x": w, "p": p, "f": J, "g": cons.expr()}

    def _bounds(self) -> tuple[NDArray, NDArray]:
        """Shape box, ``s(0) = e`` and the start shape."""
        g, n = self.problem.gait, self.ns
        hi = np.full(self.nz, np.inf)
        hi[0:n] = joint_bounds(g, n)
        lbx, ubx = (b.reshape(self.index.shape) for b in self.state_bounds(-hi, hi, self.N * (self.d + 1)))
        lbx[0, 0, n:] = ubx[0, 0, n:] = 0.0
        if g.start is not None:
            lbx[0, 0, 0:n] = ubx[0, 0, 0:n] = g.start
        return lbx.reshape(-1), ubx.reshape(-1)

    def build(self, print_level: int | None = None) -> None:
        """Build the NLP and IPOPT (once), with :data:`BEM_IPOPT` (and the ``[solver.ipopt]`` pass-through)."""
        if self.solver is not None:
            return
        sv = self.problem.solver
        t0 = time.perf_counter()
        nlp = self._nlp()
        self.lbx, self.ubx = self._bounds()
        ipopt = {"sb": "yes", "mu_strategy": "adaptive", "tol": sv.tol, "constr_viol_tol": sv.constr_viol_tol,
                 "max_iter": sv.max_iter, "print_level": sv.print_level if print_level is None else print_level,
                 **BEM_IPOPT}
        if sv.ipopt.get("hessian_approximation") == "limited-memory":
            ipopt.update(LBFGS_IPOPT, acceptable_constr_viol_tol=sv.constr_viol_tol)
        t1 = time.perf_counter()
        # shapes where links overlap give NaN (IPOPT cuts the step); CasADi would print a warning for each
        self.build_solver("gait_bem", nlp, ipopt, sv.ipopt, {"show_eval_warnings": False})
        t2 = time.perf_counter()
        self.timings = {"graph_s": t1 - t0, "nlpsol_s": t2 - t1, "build_s": t2 - t0}

    def guess(self, initial_guess=None, target: Target | None = None) -> tuple[NDArray, dict]:
        """The NLP start vector ``(w0, {})`` from a guess: None (the best :func:`wave_loops` loop), a
        solution (its NLP vector when the layout matches, else its trajectory), a
        :class:`~gaitopt.optimal.guesses.ShapeGuess`, a Gait, ``(t, theta)`` samples or a start vector."""
        if initial_guess is None:
            initial_guess = wave_loops(self.problem, self.surrogate, 1, target)[0]
        if getattr(initial_guess, "nlp_vector", None) is not None:
            w = np.asarray(initial_guess.nlp_vector, dtype=float)
            if w.size == self.n_variables:
                return w.copy(), {}
            tr = initial_guess.trajectory
            initial_guess = ShapeGuess(lambda t: tr.theta(np.mod(t, self.T)), lambda t: tr.dtheta(np.mod(t, self.T)))
        if isinstance(initial_guess, np.ndarray) and initial_guess.ndim == 1:
            if initial_guess.size != self.n_variables:
                raise ValueError(f"start vector has {initial_guess.size} entries, the NLP has {self.n_variables}")
            return initial_guess.astype(float), {}
        guess = as_shape_guess(initial_guess, self.T, self.problem.gait.closed, self.pin_phase)
        if self.pin_phase:
            guess = phase_at_max_theta1(guess, self.T)
        lim = joint_bounds(self.problem.gait, self.ns)
        tt = self.times()
        tu = np.unique(np.concatenate([tt.reshape(-1), np.linspace(0.0, self.T, 8 * self.N + 1)]))
        th_u = np.clip(guess.theta(tu), -lim, lim)
        s_u = reconstruct(self.surrogate, tu, th_u, guess.dtheta(tu))
        pos = np.searchsorted(tu, tt.reshape(-1))
        Z = np.zeros((self.N, self.d + 1, self.nz))
        Z[:, :, 0 : self.ns] = th_u[pos].reshape(self.N, self.d + 1, self.ns)
        Z[:, :, self.ns :] = (s_u[pos] / self.pose_scale).reshape(self.N, self.d + 1, 3)
        return Z.reshape(-1), {}


def wave_loop(centre: NDArray, amplitude: float, phase: float, period: float, label: str = "") -> ShapeGuess:
    """The travelling wave ``theta_k(t) = c_k + amp sin(2 pi t / T - k phase)`` (k = 0..n-1).

    Examples
    --------
    >>> g = wave_loop(np.zeros(3), 0.5, np.pi / 2, 1.0)
    >>> (g.theta(np.array([0.0])).round(6) + 0.0).tolist()   # sin(-k pi/2)
    [[0.0, -0.5, 0.0]]
    """
    c = np.asarray(centre, dtype=float)
    k = np.arange(c.size)
    w = 2.0 * np.pi / period

    def theta(t):
        return c + amplitude * np.sin(w * np.asarray(t, dtype=float)[..., None] - k * phase)

    def dtheta(t):
        return amplitude * w * np.cos(w * np.asarray(t, dtype=float)[..., None] - k * phase)

    return ShapeGuess(theta, dtheta, label)


def wave_loops(problem: Problem, model: BemModel, count: int, target: Target | None = None,
               samples: int = 65) -> list[ShapeGuess]:
    """The ``count`` travelling-wave loops (:func:`wave_loop`) whose cheaply reconstructed final
    pose (:func:`~gaitopt.optimal.guesses.reconstruct` on the BEM) is closest to the target.

    Candidates: centres at the straight shape and at bends ``+-b (1, ..., 1)`` and
    ``+-b (1, -1, 1, ...)`` (``b = theta_max / 2``; a "C" in one of the two angle conventions),
    amplitudes ``0.2, 0.4`` of ``theta_max``, phases ``+-pi/2``; loops leaving the shape box or the
    clearance are dropped.  Deterministic.
    """
    g, n = problem.gait, model.n
    target = problem.target if target is None else target
    idx = list(target.components)
    want = np.array(target.vector())[idx]
    scale = np.array([body_length(model.body)] * 2 + [1.0])[idx]
    tt = np.linspace(0.0, g.period, samples)
    alt = (-1.0) ** np.arange(n)
    box = joint_bounds(g, n)
    centres = [np.zeros(n)] + [s * 0.5 * box * v for v in (np.ones(n), alt) for s in (1.0, -1.0)]
    scored = []
    for c in centres:
        for amp in (0.2 * box.min(), 0.4 * box.min()):
            for phase in (np.pi / 2, -np.pi / 2):
                loop = wave_loop(c, amp, phase, g.period, f"wave centre {np.round(c, 2).tolist()} amp {amp:.2f}")
                th = loop.theta(tt)
                if np.any(np.abs(th) > box) or np.min(model.body.link_distances(th)) < problem.nlp_clearance:
                    continue
                end = reconstruct(model, tt, th, loop.dtheta(tt))[-1, idx]
                if np.all(np.isfinite(end)):
                    scored.append((float(np.linalg.norm((end - want) / scale)), len(scored), loop))
    if not scored:
        raise UserError(f"{problem.source}: no travelling-wave loop fits the shape box gait.theta_max = "
                        f"{g.theta_max:g} and the clearance; give an initial guess or a larger theta_max")
    return [loop for _, _, loop in sorted(scored, key=lambda s: s[:2])[:count]]
