"""Optimal gaits by direct collocation: the NLP, its IPOPT solver, and multistart.

The optimal control problem (fixed period ``T``; the system has no drift, so with a free ``T``
the effort would simply fall as ``1/T``)::

    minimise    J = int_0^T L(theta, theta', theta'') dt               (gaitopt.optimal.objectives)
    subject to  s' = s xi,   xi = -A(theta) theta'                     (eqs. 2.9-2.11)
                s(0) = e,    s(T)_i = target_i  (constrained components)
                theta(T) = theta(0)  (closed loop)  or  theta(0), theta(T) given (segment)
                |theta_i| <= theta_max,   d_pq(theta) >= clearance  (every link pair)
                |theta_i'| <= rate_max  (optional)

with ``s = (x, y, beta)`` the middle link's pose.  Transcription (as CasADi's
``direct_collocation.py`` example): ``N`` intervals of length ``h = T/N``; on interval ``k`` the
state ``z = (q, s)`` is the Lagrange polynomial through its values ``Z[k, r]`` at
``tau_0 = 0`` and the ``d`` collocation points ``tau_1..tau_d`` (``casadi.collocation_points``,
Legendre or Radau).  The shape part ``q`` is ``theta`` for the ``path`` and ``energy``
objectives, and the control ``u = theta'`` is the derivative of its polynomial; for ``torque``
``q = (theta, omega)`` with ``theta' = omega`` collocated and the control ``u = theta'' =
omega'``.  So ``theta`` is continuous (for ``torque``, ``C^1``), and the collocation equations

    (1/h) sum_r C[r, j] Z[k, r] = f(Z[k, j], u[k, j]),        j = 1..d

hold for ``s`` (and ``theta`` for ``torque``); continuity ``Z[k+1, 0] = sum_r D[r] Z[k, r]``;
the cost is ``sum_k sum_j B[j] h L(k, j)``.  The clearance is imposed at every collocation
point and at every interval start.

The bicubic splines of the surrogate are CasADi ``MX``-only nodes, so the NLP is an ``MX``
graph of mapped spline functions (``A`` for the dynamics, ``M_r`` and ``dM_r`` for the cost,
the pair distances; each at all its points at once) feeding two ``SX`` functions that hold
everything else: the constraints (collocation, continuity, targets) and the cost (which for the
path objective needs no spline at all).  The targets are NLP parameters: a sweep over the
target reuses one built solver, warm-started from the previous solution.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from gaitopt.errors import UserError
from gaitopt.optimal import objectives
from gaitopt.optimal.problem import Problem, Target

#: IPOPT return statuses counted as a converged local minimum
SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")

#: one-line explanations of IPOPT's other return statuses
STATUS_EXPLAINED = {
    "Infeasible_Problem_Detected": "IPOPT converged to a point of local infeasibility: the target cannot be reached "
    "within the shape bounds and the clearance at this period (try a smaller target, a larger theta_max, or more starts)",
    "Restoration_Failed": "IPOPT's restoration phase failed to find a feasible point: the target is probably "
    "unreachable from these initial loops (try a smaller target or more starts)",
    "Maximum_Iterations_Exceeded": "IPOPT reached solver.max_iter without converging (raise solver.max_iter or add starts)",
    "Maximum_CpuTime_Exceeded": "IPOPT ran out of its CPU-time limit",
    "Maximum_WallTime_Exceeded": "IPOPT ran out of its wall-time limit",
    "Search_Direction_Becomes_Too_Small": "IPOPT's steps became too small before convergence (a badly scaled or degenerate problem)",
    "Diverging_Iterates": "IPOPT's iterates diverged",
    "Error_In_Step_Computation": "IPOPT could not compute a step (singular KKT system)",
    "Invalid_Number_Detected": "IPOPT met NaN or Inf in the problem functions (a shape left the table grid?)",
    "User_Requested_Stop": "the solve was interrupted",
    "Not_Enough_Degrees_Of_Freedom": "the problem has more equality constraints than variables",
}


def explain_status(status: str) -> str:
    """One line explaining an IPOPT return status.

    Examples
    --------
    >>> explain_status("Solve_Succeeded")
    'converged to a local minimum'
    """
    if status in SUCCESS:
        return "converged to a local minimum" + (" (acceptable level)" if status != "Solve_Succeeded" else "")
    return STATUS_EXPLAINED.get(status, f"IPOPT stopped without converging ({status})")


# ---------------------------------------------------------------------------------------------
# Collocation polynomials
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Collocation:
    """Lagrange basis on ``[0, 1]`` through ``tau_0 = 0`` and ``d`` collocation points.

    ``C[r, j]`` is the derivative of basis polynomial ``r`` at ``tau_j``, ``D[r]`` its value at
    1 and ``B[r]`` its integral over ``[0, 1]`` (the quadrature weights).

    Examples
    --------
    >>> c = Collocation(3, "legendre")
    >>> round(float(c.B.sum()), 12), round(float(c.D.sum()), 12)
    (1.0, 1.0)
    """

    degree: int
    scheme: str
    tau: NDArray = field(init=False)
    C: NDArray = field(init=False)
    D: NDArray = field(init=False)
    B: NDArray = field(init=False)

    def __post_init__(self) -> None:
        import casadi as ca

        tau = np.append(0.0, ca.collocation_points(self.degree, self.scheme))
        n = tau.size
        C, D, B = np.zeros((n, n)), np.zeros(n), np.zeros(n)
        polys = []
        for r in range(n):
            p = np.poly1d([1.0])
            for q in range(n):
                if q != r:
                    p *= np.poly1d([1.0, -tau[q]]) / (tau[r] - tau[q])
            polys.append(p)
            D[r] = p(1.0)
            C[r] = np.polyder(p)(tau)
            B[r] = np.polyint(p)(1.0)
        for name, v in (("tau", tau), ("C", C), ("D", D), ("B", B)):
            object.__setattr__(self, name, v)
        object.__setattr__(self, "_polys", polys)

    def basis(self, s: NDArray, deriv: int = 0) -> NDArray:
        """Basis polynomials (or their ``deriv``-th derivatives) at local times ``s``: (len(s), d+1)."""
        return np.stack([np.polyder(p, deriv)(s) if deriv else p(s) for p in self._polys], axis=-1)


@dataclass
class Trajectory:
    """The collocation solution as piecewise polynomials on ``[0, T]``.

    Attributes
    ----------
    Z : ndarray (N, d+1, nz)
        Values at the points of each interval; ``nz = 5`` (theta, s) or 7 (theta, omega, s).
    """

    T: float
    Z: NDArray
    colloc: Collocation
    order: int

    @property
    def N(self) -> int:
        return int(self.Z.shape[0])

    def _eval(self, t: NDArray, deriv: int, rows: slice) -> NDArray:
        t = np.asarray(t, dtype=float)
        if t.ndim == 0:
            return self._eval(t[None], deriv, rows)[0]
        h = self.T / self.N
        k = np.clip(np.floor(t / h).astype(int), 0, self.N - 1)
        s = t / h - k
        basis = self.colloc.basis(s, deriv) / h**deriv  # (n, d+1)
        return np.einsum("nr,nri->ni", basis, self.Z[k][:, :, rows])

    def theta(self, t: NDArray) -> NDArray:
        return self._eval(t, 0, slice(0, 2))

    def dtheta(self, t: NDArray) -> NDArray:
        return self._eval(t, 1, slice(0, 2)) if self.order == 1 else self._eval(t, 0, slice(2, 4))

    def ddtheta(self, t: NDArray) -> NDArray:
        return self._eval(t, 2, slice(0, 2)) if self.order == 1 else self._eval(t, 1, slice(2, 4))

    def pose(self, t: NDArray) -> NDArray:
        return self._eval(t, 0, slice(-3, None))

    def final_pose(self) -> NDArray:
        """``s(T)`` of the NLP (end of the last interval's polynomial)."""
        return self.colloc.D @ self.Z[-1, :, -3:]


# ---------------------------------------------------------------------------------------------
# Initial guesses
# ---------------------------------------------------------------------------------------------


@dataclass
class ShapeGuess:
    """An initial shape path: ``theta(t)`` and ``theta'(t)`` (vectorised callables).

    ``scaled(f)``, when given, returns the same loop with its radii scaled by ``f`` (used to
    size generated loops to the target).
    """

    theta: Callable[[NDArray], NDArray]
    dtheta: Callable[[NDArray], NDArray]
    label: str = ""
    scaled: Callable[[float], ShapeGuess] | None = None


def reconstruct(surrogate, t: NDArray, theta: NDArray, dtheta: NDArray) -> NDArray:
    """Cheap poses along a sampled path: ``beta = int omega``, ``(x, y) = int R(beta) (u, v)``.

    The exact structure of ``s' = s xi`` on SE(2) (eq. 2.11) with the trapezoidal rule; used
    for initial guesses only (the solution is integrated by :func:`gaitopt.physics.motion.simulate`).
    """
    from scipy.integrate import cumulative_trapezoid

    xi = -np.einsum("nij,nj->ni", surrogate.connection(theta), dtheta)
    beta = cumulative_trapezoid(xi[:, 2], t, initial=0.0)
    c, s = np.cos(beta), np.sin(beta)
    x = cumulative_trapezoid(c * xi[:, 0] - s * xi[:, 1], t, initial=0.0)
    y = cumulative_trapezoid(s * xi[:, 0] + c * xi[:, 1], t, initial=0.0)
    return np.stack([x, y, beta], axis=-1)


def loop_guess(centre, radii, angle, T, direction=1, through=None, end=None, label="") -> ShapeGuess:
    """An elliptic loop ``c + R(angle) (r1 cos wt, r2 sin wt)`` with ``w = 2 pi direction / T``.

    With ``through`` the loop passes through that shape at ``t = 0`` (and ``T``); with ``end``
    too it is an open path from ``through`` to ``end`` with the loop added (zero at both ends).
    """
    c, s = math.cos(angle), math.sin(angle)
    R = np.array([[c, -s], [s, c]])
    r = np.asarray(radii, dtype=float)
    w = 2.0 * math.pi * direction / T
    centre = np.asarray(centre, dtype=float)
    start = None if through is None else np.asarray(through, dtype=float)
    stop = start if end is None else np.asarray(end, dtype=float)

    def theta(t):
        t = np.asarray(t, dtype=float)[..., None]
        if start is None:
            loc = np.concatenate([r[0] * np.cos(w * t), r[1] * np.sin(w * t)], -1)
            return centre + loc @ R.T
        loc = np.concatenate([r[0] * (np.cos(w * t) - 1.0), r[1] * np.sin(w * t)], -1)
        return start + (stop - start) * (t / T) + loc @ R.T

    def dtheta(t):
        t = np.asarray(t, dtype=float)[..., None]
        loc = np.concatenate([-r[0] * w * np.sin(w * t), r[1] * w * np.cos(w * t)], -1)
        drift = 0.0 if start is None else (stop - start) / T
        return drift + loc @ R.T

    def scaled(f: float) -> ShapeGuess:
        return loop_guess(centre, r * f, angle, T, direction, through, end, label)

    return ShapeGuess(theta, dtheta, label, scaled)


def _component_of_interest(target: Target) -> int:
    """Curvature component (0 u, 1 v, 2 omega) that drives the target most directly."""
    if target.beta is not None and target.beta != 0:
        return 2
    if target.y is not None and target.y != 0:
        return 1
    if target.x is not None and target.x != 0:
        return 0
    return 2


def curvature_loop(problem: Problem, surrogate, step: float = 0.04) -> ShapeGuess | None:
    """The smallest circle whose enclosed curvature reaches the target (Stokes' theorem).

    To first order a closed loop's net motion is the curvature integrated over the area it
    encloses (paper eq. 4.1-4.3): ``beta ~ int int gamma_omega dA``.  For radii growing from 0.1
    rad, the disk integrals ``I(c, r)`` of the driving curvature component are computed for all
    centres ``c`` at once (FFT convolution on a grid); the first radius at which a valid disk
    reaches ``|I| >= |target|`` gives the circle (through the start shape, if there is one).
    Returns None for open segments or a zero target.
    """
    from scipy.signal import fftconvolve

    g, target = problem.gait, problem.target
    comp = _component_of_interest(target)
    want = abs(target.vector()[comp])
    if not g.closed or want == 0.0:
        return None
    lim = g.theta_max
    ax = np.arange(-lim, lim + 1e-9, step)
    grid = np.stack(np.meshgrid(ax, ax, indexing="ij"), -1)
    valid = _margin(surrogate, grid, float(problem.swimmer.clearance) * (1.0 + g.clearance_safety)) >= 0.0
    gam = np.where(valid, surrogate.curvature(grid)[..., comp], 0.0)
    invalid = np.pad(~valid, 1, constant_values=True).astype(float)  # the box edge counts as invalid
    for r in np.arange(0.1, lim, 0.05):
        m = int(np.ceil(r / step)) + 1
        u = np.arange(-m, m + 1) * step
        disk = (u[:, None] ** 2 + u[None, :] ** 2 <= r * r).astype(float)
        integral = fftconvolve(gam, disk, mode="same") * step * step
        fits = fftconvolve(invalid, disk, mode="same")[1:-1, 1:-1] < 0.5
        if g.start is not None:  # centres on the circle of radius r around the start shape
            phi = np.linspace(0.0, 2.0 * np.pi, 72, endpoint=False)
            c = np.asarray(g.start) + r * np.c_[np.cos(phi), np.sin(phi)]
            ij = np.clip(np.rint((c + lim) / step).astype(int), 0, ax.size - 1)
            score = np.where(fits[ij[:, 0], ij[:, 1]], np.abs(integral[ij[:, 0], ij[:, 1]]), 0.0)
            k = int(np.argmax(score))
            if score[k] >= want:
                return loop_guess(None, (r, r), phi[k] + np.pi, g.period, through=g.start, label="curvature circle")
        else:
            score = np.where(fits, np.abs(integral), 0.0)
            i, j = np.unravel_index(int(np.argmax(score)), score.shape)
            if score[i, j] >= want:
                return loop_guess(grid[i, j], (r, r), 0.0, g.period, label="curvature circle")
    return None


def initial_loops(problem: Problem, surrogate, starts: int, seed: int | None = None) -> list[ShapeGuess]:
    """Seeded, reproducible initial loops for the multistart (start ``k`` uses ``rng(seed, k)``).

    Start 0 is the :func:`curvature_loop` circle when there is one.  The others: closed loops
    without a start shape are elliptic loops centred at valid shapes drawn with
    probability proportional to the square root of the curvature component that drives the
    target, random radii (0.2-0.7 rad), axis ratio and orientation; a loop that leaves the valid
    region is shrunk (at most three times by 0.7), else another centre is drawn.
    With a start shape the loop passes through it; open segments add the loop to the straight
    line from start to end.  The traversal direction is chosen later (:meth:`GaitOCP.guess`).

    Examples
    --------
    >>> loops = initial_loops(problem, surrogate, 8)  # doctest: +SKIP
    """
    g = problem.gait
    seed = problem.solver.seed if seed is None else seed
    lim = g.theta_max
    comp = _component_of_interest(problem.target)
    # candidate centres on a grid, weighted by |gamma_comp|
    ax = np.linspace(-lim, lim, 41)
    grid = np.stack(np.meshgrid(ax, ax, indexing="ij"), -1).reshape(-1, 2)
    clearance = float(problem.swimmer.clearance) * (1.0 + g.clearance_safety)
    ok = _margin(surrogate, grid, clearance) > 0
    weight = np.sqrt(np.abs(surrogate.curvature(grid)[:, comp])) * ok
    weight = weight / weight.sum() if weight.sum() > 0 else ok / max(ok.sum(), 1)
    tt = np.linspace(0.0, g.period, 65)
    out = []
    first = curvature_loop(problem, surrogate) if starts > 0 else None
    if first is not None:
        out.append(first)
    for k in range(len(out), starts):
        rng = np.random.default_rng([seed, k])
        for _attempt in range(50):
            centre = grid[rng.choice(len(grid), p=weight)] + rng.uniform(-0.05, 0.05, 2)
            radius = rng.uniform(0.2, 0.7)
            radii = (radius, radius * rng.uniform(0.4, 1.0))
            angle = rng.uniform(0.0, math.pi)
            phase_angle = rng.uniform(0.0, 2.0 * math.pi)
            for _shrink in range(4):
                if g.start is None and g.closed:
                    guess = loop_guess(centre, radii, angle, g.period, label=f"loop {k}")
                else:
                    start = g.start if g.start is not None else tuple(centre)
                    # orient the loop from the start point towards a random direction
                    guess = loop_guess(None, radii, phase_angle, g.period, through=start, end=g.end, label=f"loop {k}")
                th = guess.theta(tt)
                inside = np.all(np.abs(th) <= lim)
                if inside and np.all(_margin(surrogate, th, clearance) >= 0.0):
                    break
                radii = (0.7 * radii[0], 0.7 * radii[1])
            else:
                continue
            break
        out.append(guess)
    return out


def _margin(surrogate, theta: NDArray, clearance: float) -> NDArray:
    """Smallest smooth pair distance minus the clearance (all ones when the surrogate has none)."""
    try:
        return np.min(surrogate.distances(theta), axis=-1) - clearance
    except RuntimeError:
        return np.ones(np.shape(theta)[:-1])


# ---------------------------------------------------------------------------------------------
# The NLP
# ---------------------------------------------------------------------------------------------


def default_surrogate(problem: Problem):
    """The surrogate of the problem's swimmer from :func:`gaitopt.surrogate.tables.get_table`."""
    from gaitopt.surrogate.tables import get_table

    return get_table(problem.swimmer).surrogate()


class GaitOCP:
    """The direct-collocation NLP of a :class:`~gaitopt.optimal.problem.Problem`, built once.

    The IPOPT solver is built on the first :meth:`solve` (or :meth:`build`); the targets are
    parameters, so :meth:`solve` with another ``target`` of the same components reuses it.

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
    >>> sol = ocp.solve()  # doctest: +SKIP
    >>> sweep = [ocp.solve(target={"beta": b}, initial_guess=sol) for b in (0.5, 0.6)]  # doctest: +SKIP
    """

    def __init__(self, problem: Problem, surrogate) -> None:
        self.problem = problem
        self.surrogate = surrogate
        g = problem.gait
        grid_lim = min(-surrogate.theta1[0], surrogate.theta1[-1], -surrogate.theta2[0], surrogate.theta2[-1])
        if g.theta_max > grid_lim + 1e-12:
            raise UserError(
                f"{problem.source}: gait.theta_max = {g.theta_max!r}: the table grid covers |theta| <= {grid_lim:g}; "
                f"values up to {grid_lim:g} are allowed"
            )
        if "distance" not in surrogate.casadi():
            raise ValueError("the surrogate has no CasADi distance function (build it from a table)")
        self.colloc = Collocation(g.degree, g.scheme)
        self.order = 2 if objectives.NEEDS_ACCELERATION[problem.objective] else 1
        self.nq = 2 * self.order
        self.nz = self.nq + 3
        self.N, self.d, self.T = g.intervals, g.degree, g.period
        self.h = self.T / self.N
        self.components = problem.target.components
        #: the gap the NLP imposes (the swimmer's clearance with the safety factor)
        self.clearance = float(problem.swimmer.clearance) * (1.0 + g.clearance_safety)
        self.length = float(problem.swimmer.l)
        self._s_scale = np.array([self.length, self.length, 1.0])
        # the NLP minimises J / objective_scale (M_r ~ m l^2 is large for energy and torque)
        m0 = 0.5 * float(np.trace(surrogate.metric(np.zeros(2))))
        self.objective_scale = {"path": 1.0, "energy": m0, "torque": m0 * m0}[problem.objective]
        # phase of a closed loop with only the rotation targeted is free: pin theta_1'(0) = 0
        self.pin_phase = g.closed and g.start is None and not ({0, 1} & set(self.components))
        self.index = np.arange(self.N * (self.d + 1) * self.nz).reshape(self.N, self.d + 1, self.nz)
        self._solver = None
        self.timings: dict[str, float] = {}

    # -- layout ---------------------------------------------------------------------------------
    @property
    def n_variables(self) -> int:
        return int(self.index.size)

    def times(self) -> NDArray:
        """Times of all points, shape (N, d+1)."""
        return (np.arange(self.N)[:, None] + self.colloc.tau[None, :]) * self.h

    def trajectory(self, w: NDArray) -> Trajectory:
        """The solution polynomials of an NLP vector (poses unscaled)."""
        Z = np.asarray(w, dtype=float)[self.index]
        Z[:, :, self.nq :] *= self._s_scale
        return Trajectory(self.T, Z, self.colloc, self.order)

    # -- building -------------------------------------------------------------------------------
    def build(self, print_level: int | None = None) -> None:
        """Build the NLP and the IPOPT solver (once)."""
        if self._solver is not None:
            return
        import casadi as ca

        t0 = time.perf_counter()
        pr, g, sv = self.problem, self.problem.gait, self.problem.solver
        N, d, nz, nq, h, col = self.N, self.d, self.nz, self.nq, self.h, self.colloc
        obj = pr.objective
        F = self.surrogate.casadi()

        # spline values at one shape: A (6, column-major) for the dynamics; M_r (and dM_r/dtheta
        # for torque) for the cost, in a separate function so that the cost of the path
        # objective never evaluates a spline
        th = ca.MX.sym("theta", 2)
        spline_A = ca.Function("A_values", [th], [ca.vec(F["A"](th))])
        spline_M = None
        if objectives.NEEDS_METRIC[obj]:
            Mth = F["metric"](th)
            m = ca.vertcat(Mth[0, 0], Mth[0, 1], Mth[1, 1])
            outs = [m] + ([ca.vec(ca.jacobian(m, th))] if self.order == 2 else [])
            spline_M = ca.Function("M_values", [th], [ca.vertcat(*outs)])
        distance = F["distance"]

        # ---- SX part: collocation, continuity, boundary conditions, targets, cost
        w = ca.SX.sym("w", self.n_variables)
        Zall = ca.reshape(w, nz, N * (d + 1))  # column (k, r) = point r of interval k
        VA = ca.SX.sym("VA", 6, N * d)  # A at the collocation points
        VM = ca.SX.sym("VM", 0 if spline_M is None else spline_M.size1_out(0), N * d)  # M_r (, dM_r)
        p = ca.SX.sym("p", 3)  # target (x, y, beta)
        Cb = ca.DM(np.kron(np.eye(N), col.C[:, 1:]))  # ((d+1)N, dN): derivative at collocation points
        Db = ca.DM(np.kron(np.eye(N), col.D[:, None]))  # ((d+1)N, N): end of each interval
        colpts = [k * (d + 1) + j for k in range(N) for j in range(1, d + 1)]
        Zc = Zall[:, colpts]  # values at the collocation points
        dZ = ca.mtimes(Zall, Cb) / h  # polynomial derivatives there
        Zend = ca.mtimes(Zall, Db)

        s_c = Zc[nq:, :]  # poses at the collocation points
        if self.order == 1:
            u = dZ[0:2, :]  # theta'
            acc = None
        else:
            u = Zc[2:4, :]  # omega = theta'
            acc = dZ[2:4, :]  # theta''
        cons, lbg, ubg = [], [], []

        def add(expr, lo, hi):
            expr = ca.vec(expr)
            cons.append(expr)
            lbg.extend(np.broadcast_to(lo, expr.shape[0]).tolist())
            ubg.extend(np.broadcast_to(hi, expr.shape[0]).tolist())

        # reconstruction s' = s xi, xi = -A(theta) theta'  (eqs. 2.9-2.11), at every collocation point
        Acols = VA
        xi = ca.vertcat(
            *[-(Acols[i, :] * u[0, :] + Acols[3 + i, :] * u[1, :]) for i in range(3)]
        )  # (3, Nd)
        cb, sb = ca.cos(s_c[2, :]), ca.sin(s_c[2, :])
        L = self.length  # x, y are scaled by the hinge distance l in the NLP
        sdot = ca.vertcat((cb * xi[0, :] - sb * xi[1, :]) / L, (sb * xi[0, :] + cb * xi[1, :]) / L, xi[2, :])
        add(dZ[nq:, :] - sdot, 0.0, 0.0)
        if self.order == 2:
            add(dZ[0:2, :] - u, 0.0, 0.0)  # theta' = omega
        # continuity between intervals, and the closing / end conditions
        nxt = [(k + 1) * (d + 1) for k in range(N - 1)]
        add(Zall[:, nxt] - Zend[:, : N - 1], 0.0, 0.0)
        zT = Zend[:, N - 1]
        if g.closed:
            add(zT[0:nq] - Zall[0:nq, 0], 0.0, 0.0)
        elif g.end is not None:
            add(zT[0:2] - ca.DM(g.end), 0.0, 0.0)
        for i in self.components:
            add(zT[nq + i] - (p[i] / L if i < 2 else p[i]), 0.0, 0.0)
        if self.pin_phase and self.order == 1:
            add(ca.mtimes(Zall[0, 0 : d + 1], ca.DM(col.C[:, 0])) / h, 0.0, 0.0)
        if g.rate_max is not None and self.order == 1:
            add(u, -g.rate_max, g.rate_max)
        # cost: sum_k sum_j B_j h L(k, j)
        vv = [u[0, :], u[1, :]]
        aa = None if acc is None else [acc[0, :], acc[1, :]]
        M = dM = None
        if objectives.NEEDS_METRIC[obj]:
            M = [[VM[0, :], VM[1, :]], [VM[1, :], VM[2, :]]]
            if self.order == 2:
                dM = [[[VM[3 + 3 * k, :], VM[4 + 3 * k, :]], [VM[4 + 3 * k, :], VM[5 + 3 * k, :]]] for k in range(2)]
        Lc = objectives.integrand(obj, vv, aa, M, dM)  # (1, Nd)
        weights = ca.DM(np.tile(col.B[1:], N) * h / self.objective_scale)
        J = ca.mtimes(Lc, weights)
        cost = ca.Function("cost", [w, VM], [J], ["w", "VM"], ["J"])
        core = ca.Function("core", [w, VA, p], [ca.vertcat(*cons)], ["w", "VA", "p"], ["g"])
        n_core = len(lbg)

        # ---- MX part: splines mapped over the points, then the SX functions
        wm = ca.MX.sym("w", self.n_variables)
        pm = ca.MX.sym("p", 3)
        theta_idx = self.index[:, :, 0:2]  # (N, d+1, 2)
        th_col = ca.reshape(wm[theta_idx[:, 1:, :].reshape(-1).tolist()], 2, N * d)
        th_all = ca.reshape(wm[theta_idx.reshape(-1).tolist()], 2, N * (d + 1))
        gm = core(wm, spline_A.map(N * d)(th_col), pm)
        Jm = cost(wm, ca.MX(0, N * d) if spline_M is None else spline_M.map(N * d)(th_col))
        Dm = distance.map(N * (d + 1))(th_all)
        lbg.extend([self.clearance] * (Dm.numel()))
        ubg.extend([math.inf] * (Dm.numel()))
        nlp = {"x": wm, "p": pm, "f": Jm, "g": ca.vertcat(gm, ca.vec(Dm))}
        self._lbg, self._ubg, self._n_core = np.array(lbg), np.array(ubg), n_core

        # ---- bounds: shape box, s(0) = e, start shape, phase pin / rate bound for order 2
        lbx = np.full(self.index.shape, -np.inf)
        ubx = np.full(self.index.shape, np.inf)
        lbx[:, :, 0:2], ubx[:, :, 0:2] = -g.theta_max, g.theta_max
        if self.order == 2 and g.rate_max is not None:
            lbx[:, :, 2:4], ubx[:, :, 2:4] = -g.rate_max, g.rate_max
        lbx[0, 0, nq:] = ubx[0, 0, nq:] = 0.0
        if g.start is not None:
            lbx[0, 0, 0:2] = ubx[0, 0, 0:2] = g.start
        if self.pin_phase and self.order == 2:
            lbx[0, 0, 2] = ubx[0, 0, 2] = 0.0
        self._lbx, self._ubx = lbx.reshape(-1), ubx.reshape(-1)

        opts = {
            "print_time": False,
            "ipopt.sb": "yes",
            "ipopt.linear_solver": "mumps",
            "ipopt.hessian_approximation": "exact",
            "ipopt.mu_strategy": "adaptive",
            "ipopt.tol": sv.tol,
            "ipopt.constr_viol_tol": sv.constr_viol_tol,
            "ipopt.max_iter": sv.max_iter,
            "ipopt.print_level": sv.print_level if print_level is None else print_level,
        }
        t1 = time.perf_counter()
        self._solver = ca.nlpsol("gait", "ipopt", nlp, opts)
        t2 = time.perf_counter()
        self.timings = {"graph_s": t1 - t0, "nlpsol_s": t2 - t1, "build_s": t2 - t0}

    # -- guesses --------------------------------------------------------------------------------
    def guess(self, initial_guess=None, target: Target | None = None) -> tuple[NDArray, dict]:
        """The NLP start vector from a guess; returns ``(w0, warm)`` with ``warm`` multipliers.

        ``initial_guess``: None (first seeded loop), a :class:`ShapeGuess`, a
        :class:`~gaitopt.io.gaitfile.Gait`, a ``(t, theta)`` pair of samples, a
        :class:`~gaitopt.optimal.solution.Solution` of this OCP (warm start with its multipliers), or a
        start vector.
        """
        from gaitopt.io.gaitfile import Gait
        from gaitopt.physics.motion import ShapePath

        target = self.problem.target if target is None else target
        warm: dict = {}
        if initial_guess is None:
            initial_guess = initial_loops(self.problem, self.surrogate, 1)[0]
        if hasattr(initial_guess, "nlp_vector") and initial_guess.nlp_vector is not None:
            w = np.asarray(initial_guess.nlp_vector, dtype=float)
            if w.size == self.n_variables:
                warm = dict(initial_guess.multipliers or {})
                return w, warm
            initial_guess = initial_guess.gait
        if isinstance(initial_guess, np.ndarray) and initial_guess.ndim == 1:
            if initial_guess.size != self.n_variables:
                raise ValueError(f"start vector has {initial_guess.size} entries, the NLP has {self.n_variables}")
            return initial_guess.astype(float), warm
        closed = self.problem.gait.closed
        if isinstance(initial_guess, Gait):
            initial_guess = (initial_guess.t, initial_guess.theta)
        if isinstance(initial_guess, tuple) and len(initial_guess) == 2 and not callable(initial_guess[0]):
            t_s, th_s = (np.asarray(v, dtype=float) for v in initial_guess)
            if closed:
                if not np.allclose(th_s[0], th_s[-1], rtol=0.0, atol=1e-9):  # close the loop
                    t_s = np.append(t_s, t_s[-1] + (t_s[-1] - t_s[-2]))
                    th_s = np.vstack([th_s, th_s[:1]])
                path = ShapePath.from_samples(t_s, th_s, periodic=True)
                t_s = np.linspace(t_s[0], t_s[-1], 513)
                th_s = path.theta(t_s)
                if self.pin_phase:  # start at the largest theta_1
                    i = int(np.argmax(th_s[:-1, 0]))
                    th_s = np.concatenate([th_s[i:-1], th_s[:i], th_s[i : i + 1]])
            t_s = (t_s - t_s[0]) * (self.T / (t_s[-1] - t_s[0]))  # rescale to this period
            path = ShapePath.from_samples(t_s, th_s, periodic=closed or None)
            initial_guess = ShapeGuess(path.theta, path.dtheta, "samples")
        if not isinstance(initial_guess, ShapeGuess):
            raise TypeError(f"cannot use {type(initial_guess).__name__} as an initial guess")
        guess = initial_guess
        if guess.scaled is not None:
            guess = self._fit_loop(guess, target)
        if self.pin_phase:
            guess = self._phase_at_max_theta1(guess)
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
        Z[:, :, self.nq :] = (s_u[pos] / self._s_scale).reshape(self.N, self.d + 1, 3)
        return Z.reshape(-1), warm

    def _fit_loop(self, guess: ShapeGuess, target: Target) -> ShapeGuess:
        """Pick the traversal direction and radius scale of a generated loop that bring its
        (cheaply reconstructed) final pose closest to the target, keeping the loop valid."""
        tt = np.linspace(0.0, self.T, 257)
        idx = list(self.components)
        want = np.array(target.vector())[idx]
        lim = self.problem.gait.theta_max
        best, best_err = guess, math.inf
        for f in (0.5, 0.7, 1.0, 1.4, 2.0, 2.8, 4.0):
            g = guess.scaled(f)
            th = g.theta(tt)
            if np.any(np.abs(th) > lim) or np.any(_margin(self.surrogate, th, self.clearance) < 0):
                continue
            for direction in (1.0, -1.0):
                if direction > 0:
                    cand = g
                else:
                    cand = ShapeGuess(lambda t, g=g: g.theta(self.T - np.asarray(t)),
                                      lambda t, g=g: -g.dtheta(self.T - np.asarray(t)), g.label)
                err = float(np.linalg.norm(reconstruct(self.surrogate, tt, cand.theta(tt), cand.dtheta(tt))[-1, idx] - want))
                if err < best_err:
                    best, best_err = cand, err
        return best

    def _phase_at_max_theta1(self, guess: ShapeGuess) -> ShapeGuess:
        ts = np.linspace(0.0, self.T, 2001)
        t0 = ts[int(np.argmax(guess.theta(ts)[:, 0]))]
        return ShapeGuess(lambda t: guess.theta(np.asarray(t) + t0), lambda t: guess.dtheta(np.asarray(t) + t0), guess.label)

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
        args = {"x0": w0, "p": p, "lbx": self._lbx, "ubx": self._ubx, "lbg": self._lbg, "ubg": self._ubg}
        if warm:
            args.update({k: v for k, v in warm.items() if k in ("lam_x0", "lam_g0")})
        buf = io.StringIO()
        t0 = time.perf_counter()
        with contextlib.redirect_stdout(buf) if capture else contextlib.nullcontext():
            res = self._solver(**args)
        t1 = time.perf_counter()
        stats = self._solver.stats()
        w = np.asarray(res["x"]).reshape(-1)
        gval = np.asarray(res["g"]).reshape(-1)
        viol = max(
            float(np.max(np.maximum(self._lbg - gval, 0.0), initial=0.0)),
            float(np.max(np.maximum(gval - self._ubg, 0.0), initial=0.0)),
            float(np.max(np.maximum(self._lbx - w, 0.0), initial=0.0)),
            float(np.max(np.maximum(w - self._ubx, 0.0), initial=0.0)),
        )
        return {
            "w": w,
            "lam_x": np.asarray(res["lam_x"]).reshape(-1),
            "lam_g": np.asarray(res["lam_g"]).reshape(-1),
            "objective": float(res["f"]) * self.objective_scale,
            "status": str(stats["return_status"]),
            "success": str(stats["return_status"]) in SUCCESS,
            "iterations": int(stats["iter_count"]),
            "constraint_violation": viol,
            "log": buf.getvalue(),
            "solve_s": t1 - t0,
            "function_s": {k[7:]: float(v) for k, v in stats.items() if k.startswith("t_wall_nlp")},
        }

    def solution(self, raw: dict, target=None, label: str = ""):
        """A :class:`~gaitopt.optimal.solution.Solution` from a :meth:`solve_raw` result."""
        from gaitopt.optimal.solution import Solution

        target = self.problem.target if target is None else (Target(**target) if isinstance(target, dict) else target)
        return Solution(
            problem=self.problem,
            surrogate=self.surrogate,
            trajectory=self.trajectory(raw["w"]),
            target=target,
            objective=raw["objective"],
            status=raw["status"],
            iterations=raw["iterations"],
            constraint_violation=raw["constraint_violation"],
            timings={"build_s": self.timings.get("build_s", 0.0), "solve_s": raw["solve_s"]},
            log=raw["log"],
            nlp_vector=raw["w"],
            multipliers={"lam_x0": raw["lam_x"], "lam_g0": raw["lam_g"]},
            label=label,
        )

    def solve(self, target=None, initial_guess=None):
        """Solve once; ``target`` (Target or dict, same components) overrides the problem's.

        ``initial_guess``: see :meth:`guess`; a previous :class:`Solution` warm-starts the solve.
        """
        if isinstance(target, dict):
            target = Target(**target)
        p = self.parameters(target)
        self.build()
        w0, warm = self.guess(initial_guess, target)
        raw = self.solve_raw(w0, p, warm)
        return self.solution(raw, target)


def _interp(tu: NDArray, v: NDArray, t) -> NDArray:
    t = np.asarray(t, dtype=float)
    return np.stack([np.interp(t, tu, v[:, i]) for i in range(v.shape[1])], axis=-1)


# ---------------------------------------------------------------------------------------------
# Multistart
# ---------------------------------------------------------------------------------------------

_WORKER: dict = {}


def _worker_init(problem: Problem, surrogate) -> None:
    from threadpoolctl import threadpool_limits

    _WORKER["limits"] = threadpool_limits(1)
    ocp = GaitOCP(problem, surrogate)
    ocp.build()
    _WORKER["ocp"] = ocp


def _worker_solve(index: int, w0: NDArray, p: NDArray) -> tuple[int, dict]:
    ocp: GaitOCP = _WORKER["ocp"]
    raw = ocp.solve_raw(w0, p)
    raw["build_s"] = ocp.timings["build_s"]
    return index, raw


def progress_line(index: int, total: int, label: str, raw: dict) -> str:
    """The concise per-start terminal line."""
    return (
        f"start {index + 1:>{len(str(total))}}/{total} ({label}): {raw['iterations']:4d} it, "
        f"J = {raw['objective']:.8g}, viol = {raw['constraint_violation']:.1e}, "
        f"{raw['status']} ({raw['solve_s']:.2f} s)"
    )


def distinct_minima(results: Sequence[tuple[int, dict]], ocp: GaitOCP, rel_tol: float = 1e-4, shape_tol: float = 1e-2):
    """Group converged starts into distinct local minima (best first).

    Two converged starts are the same minimum when their objectives agree to ``rel_tol`` and their
    shape loops (sampled at 200 points) lie within ``shape_tol`` radians of each other.
    """
    ts = np.linspace(0.0, ocp.T, 200)
    groups: list[dict] = []
    for index, raw in sorted(results, key=lambda r: r[1]["objective"]):
        if not raw["success"]:
            continue
        th = ocp.trajectory(raw["w"]).theta(ts)
        for gr in groups:
            if abs(raw["objective"] - gr["objective"]) <= rel_tol * max(1.0, abs(gr["objective"])):
                dist = np.max(np.min(np.linalg.norm(th[:, None, :] - gr["_theta"][None, :, :], axis=-1), axis=1))
                if dist <= shape_tol:
                    gr["starts"].append(index)
                    break
        else:
            pose = ocp.trajectory(raw["w"]).final_pose()
            groups.append(
                {
                    "objective": raw["objective"],
                    "starts": [index],
                    "centre": th.mean(axis=0).tolist(),
                    "final_pose_nlp": pose.tolist(),
                    "_theta": th,
                }
            )
    for gr in groups:
        gr.pop("_theta")
    return groups


def solve_problem(
    problem: Problem,
    surrogate=None,
    starts: int | None = None,
    workers: int | None = None,
    verbose: bool = False,
    log_path: str | os.PathLike | None = None,
    initial_guesses: Sequence | None = None,
    progress: Callable[[str], None] | None = print,
):
    """Multistart solve of a problem; the best converged start as a :class:`Solution`.

    Parameters
    ----------
    problem
        The problem.
    surrogate
        Default: the table of the problem's swimmer (:func:`default_surrogate`).
    starts
        Number of seeded initial loops (default ``problem.solver.starts``); they run after the
        ``initial_guesses``.  Start ``k``'s loop depends only on ``(problem.solver.seed, k)``.
    workers
        Worker processes (CasADi solvers are not thread-safe); default ``min(starts, cpus)``.
        1 solves in this process.
    verbose
        Print IPOPT's raw output of every start (also when ``problem.solver.verbose``).
    log_path
        Also write the full IPOPT log of all starts there (atomically).
    initial_guesses
        Extra initial guesses (anything :meth:`GaitOCP.guess` accepts), solved first.
    progress
        Receives one line per start and a summary (default ``print``; None for silence).

    Returns
    -------
    Solution
        The converged start with the smallest objective (or, if none converged, the start with
        the smallest constraint violation, ``success`` False), with ``local_minima`` and
        ``starts`` filled in.

    Examples
    --------
    >>> sol = solve_problem(load_problem("problems/rotate_pi4.toml"))  # doctest: +SKIP
    """
    from gaitopt.io.atomic import write_text

    t_start = time.perf_counter()
    if surrogate is None:
        surrogate = default_surrogate(problem)
    verbose = verbose or problem.solver.verbose
    say = progress or (lambda line: None)
    n_loops = problem.solver.starts if starts is None else int(starts)
    ocp = GaitOCP(problem, surrogate)
    guesses = list(initial_guesses or []) + initial_loops(problem, surrogate, n_loops)
    if not guesses:
        raise ValueError("no starts: give starts >= 1 or initial guesses")
    labels = [getattr(g, "label", "") or f"guess {i}" for i, g in enumerate(guesses)]
    labels = [f"guess {i}" if i < len(initial_guesses or []) else lab for i, lab in enumerate(labels)]
    p = ocp.parameters()
    w0s = [ocp.guess(g)[0] for g in guesses]
    total = len(w0s)
    workers = min(total, os.cpu_count() or 1) if workers is None else max(1, min(int(workers), total))
    results: list[tuple[int, dict]] = []

    def report(index: int, raw: dict) -> None:
        results.append((index, raw))
        say(progress_line(index, total, labels[index], raw))
        if verbose and raw["log"]:
            say(raw["log"].rstrip("\n"))

    if workers == 1:
        ocp.build()
        for i, w0 in enumerate(w0s):
            report(i, ocp.solve_raw(w0, p))
        build_s = ocp.timings["build_s"]
    else:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor, as_completed

        ctx = mp.get_context("fork" if os.name == "posix" else "spawn")
        with ProcessPoolExecutor(workers, mp_context=ctx, initializer=_worker_init, initargs=(problem, surrogate)) as ex:
            futures = [ex.submit(_worker_solve, i, w0, p) for i, w0 in enumerate(w0s)]
            for fut in as_completed(futures):
                report(*fut.result())
        build_s = max(raw.get("build_s", 0.0) for _, raw in results)
    results.sort(key=lambda r: r[0])
    converged = [r for r in results if r[1]["success"]]
    if converged:
        best_index, best = min(converged, key=lambda r: r[1]["objective"])
    else:
        best_index, best = min(results, key=lambda r: r[1]["constraint_violation"])
    ocp.timings = {"build_s": build_s}
    sol = ocp.solution(best, label=labels[best_index])
    sol.local_minima = distinct_minima(results, ocp)
    sol.starts = [
        {
            "index": i,
            "label": labels[i],
            "status": raw["status"],
            "iterations": raw["iterations"],
            "objective": raw["objective"],
            "constraint_violation": raw["constraint_violation"],
            "solve_s": raw["solve_s"],
        }
        for i, raw in results
    ]
    sol.best_start = best_index
    sol.log = "".join(
        f"===== start {i + 1}/{total} ({labels[i]}): {raw['status']} =====\n{raw['log']}\n" for i, raw in results
    )
    sol.timings = {
        "build_s": build_s,
        "solve_s": best["solve_s"],
        "all_starts_s": float(sum(raw["solve_s"] for _, raw in results)),
        "wall_s": time.perf_counter() - t_start,
        "workers": workers,
    }
    if log_path is not None:
        write_text(log_path, sol.log)
    n_ok = len(converged)
    say(
        f"{n_ok}/{total} starts converged, {len(sol.local_minima)} distinct local minima; "
        + (f"best J = {best['objective']:.8g} (start {best_index + 1})" if converged else "none converged: " + explain_status(best["status"]))
        + f"; NLP + solver build {build_s:.2f} s, {total} solves {sol.timings['all_starts_s']:.2f} s, "
        f"wall {sol.timings['wall_s']:.1f} s ({workers} worker{'s' if workers > 1 else ''})"
    )
    return sol
