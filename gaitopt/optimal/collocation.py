"""The direct-collocation core that the gait NLP and the tracker share: basis, dynamics, constraints, bounds, IPOPT.

A transcription (as CasADi's ``direct_collocation.py`` example) cuts ``[0, T]`` into ``n``
intervals of length ``h``; on interval ``k`` the state is the Lagrange polynomial through its
values ``X[k, r]`` at ``tau_0 = 0`` and the ``d`` collocation points ``tau_1..tau_d``
(:class:`Collocation`).  Its dynamics and running cost are one CasADi function
``f(x, u, ...) -> (xdot, L)`` (:func:`reconstruction_rhs` writes the pose part ``s' = s xi``,
``xi = -A(theta) theta'`` once, from :mod:`gaitopt.physics.se2`); the transcription only calls it:

    sum_r C[r, j] X[k, r] = h f(X[k, j], u[k, j])          (collocation, j = 1..d)
    X[k+1, 0] = sum_r D[r] X[k, r]                          (continuity)
    J = sum_k sum_j B[j] h L(k, j)                           (quadrature)

:class:`DirectCollocation` is the base of both transcriptions
(:class:`gaitopt.optimal.nlp.GaitOCP`, :class:`gaitopt.tracking.tracker.CollocationTracker`):
the polynomial slopes and interval ends of a point-major state matrix, continuity, quadrature
weights, the IPOPT solver (:data:`gaitopt.optimal.ipopt.IPOPT_DEFAULTS` + the transcription's options + the
``[solver.ipopt]`` pass-through) and one solve with its statistics.  :class:`Constraints`
accumulates constraint blocks with their bounds.
"""

from __future__ import annotations

import contextlib
import io
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from gaitopt.optimal.ipopt import IPOPT_DEFAULTS, SUCCESS
from gaitopt.physics import se2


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


def reconstruction_rhs(A_vec, dtheta, beta, scale: Sequence[float] = (1.0, 1.0, 1.0)):
    """Pose rate ``s' = s xi``, ``xi = -A(theta) theta'`` (eqs. 2.9-2.11) as one CasADi column.

    Parameters
    ----------
    A_vec
        The connection ``A`` (3 x n) at the shape, column-major as a 3n-vector (``ca.vec(A)``).
    dtheta
        ``theta'`` (n-vector).
    beta
        The heading.
    scale
        Divisors of the three rates (the gait NLP measures x and y in hinge distances ``l``).

    Examples
    --------
    >>> th = ca.SX.sym("A", 6); v = ca.SX.sym("v", 2); b = ca.SX.sym("b")
    >>> ca.Function("f", [th, v, b], [reconstruction_rhs(th, v, b)])([0, 0, 1, 0, 0, 0], [2, 0], 0).full().ravel() + 0.0
    array([ 0.,  0., -2.])
    """
    n = dtheta.shape[0] if hasattr(dtheta, "shape") else len(dtheta)  # n joint angles (3 x n connection)
    A = [[A_vec[3 * j + i] for j in range(n)] for i in range(3)]
    rate = se2.reconstruction(beta, se2.body_velocity(A, [dtheta[j] for j in range(n)]))
    return ca.vertcat(*[r / c if c != 1.0 else r for r, c in zip(rate, scale)])


class Constraints:
    """Constraint blocks ``lo <= g <= hi`` accumulated in order (``vec`` of each expression).

    Examples
    --------
    >>> x = ca.SX.sym("x", 2); g = Constraints(); g.add(x, 0.0, 1.0); g.add(x[0] - x[1], 0.0, 0.0)
    >>> len(g), g.bounds()[1].tolist()
    (3, [1.0, 1.0, 0.0])
    """

    def __init__(self) -> None:
        self.blocks: list = []
        self.lower: list[float] = []
        self.upper: list[float] = []

    def add(self, expr, lo, hi) -> None:
        """Append ``lo <= vec(expr) <= hi`` (bounds broadcast to its length)."""
        expr = ca.vec(expr)
        self.blocks.append(expr)
        self.lower.extend(np.broadcast_to(lo, expr.shape[0]).tolist())
        self.upper.extend(np.broadcast_to(hi, expr.shape[0]).tolist())

    def __len__(self) -> int:
        return len(self.lower)

    def expr(self):
        """All blocks stacked."""
        return ca.vertcat(*self.blocks)

    def bounds(self) -> tuple[NDArray, NDArray]:
        """``(lbg, ubg)`` arrays."""
        return np.array(self.lower), np.array(self.upper)


class DirectCollocation:
    """Base of a direct-collocation transcription: the grid, the polynomial algebra, the solver.

    Parameters
    ----------
    intervals, degree, scheme
        ``n`` intervals; collocation polynomials of degree ``d`` on ``scheme`` points.
    h
        Interval length.

    Examples
    --------
    >>> dc = DirectCollocation(4, 3, "legendre", 0.5)
    >>> dc.times().shape, round(float(dc.quadrature_weights().sum()), 12)
    ((4, 4), 2.0)
    """

    def __init__(self, intervals: int, degree: int, scheme: str, h: float) -> None:
        self.colloc = Collocation(int(degree), scheme)
        self.n, self.d, self.h = int(intervals), int(degree), float(h)
        self.solver = None
        self.timings: dict[str, float] = {}

    # -- grid -----------------------------------------------------------------------------------
    def times(self) -> NDArray:
        """Times of all points (interval starts and collocation points), shape (n, d+1)."""
        return (np.arange(self.n)[:, None] + self.colloc.tau[None, :]) * self.h

    def collocation_columns(self) -> list[int]:
        """Columns of the collocation points (k, j >= 1) in a point-major matrix (nx, n (d+1))."""
        return [k * (self.d + 1) + j for k in range(self.n) for j in range(1, self.d + 1)]

    def quadrature_weights(self) -> NDArray:
        """``B[j] h`` for every collocation point (k, j), shape (n d,)."""
        return np.tile(self.colloc.B[1:], self.n) * self.h

    @staticmethod
    def state_bounds(lower, upper, points: int) -> tuple[NDArray, NDArray]:
        """Per-state bounds repeated at ``points`` points, point-major: ``(lbx, ubx)`` of length ``points * nx``.

        Examples
        --------
        >>> DirectCollocation.state_bounds([-1.0, -np.inf], [1.0, np.inf], 2)[1].tolist()
        [1.0, inf, 1.0, inf]
        """
        lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
        return np.tile(lo, points), np.tile(hi, points)

    # -- polynomial algebra ---------------------------------------------------------------------
    def slopes(self, X):
        """``h`` times the polynomial derivatives at the collocation points: ``sum_r C[r, j] X[k, r]``, (nx, n d).

        ``X`` is point-major: column ``k (d+1) + r`` holds the value at point ``r`` of interval ``k``.
        """
        return ca.mtimes(X, ca.sparsify(ca.DM(np.kron(np.eye(self.n), self.colloc.C[:, 1:]))))

    def ends(self, X):
        """Values at the interval ends, ``sum_r D[r] X[k, r]``: (nx, n)."""
        return ca.mtimes(X, ca.sparsify(ca.DM(np.kron(np.eye(self.n), self.colloc.D[:, None]))))

    def continuity(self, X, ends):
        """``X[k+1, 0] - end of interval k`` for ``k < n - 1``: (nx, n - 1)."""
        return X[:, [(k + 1) * (self.d + 1) for k in range(self.n - 1)]] - ends[:, : self.n - 1]

    # -- solver ---------------------------------------------------------------------------------
    def build_solver(self, name: str, nlp: dict, ipopt: Mapping, passthrough: Mapping | None = None,
                     options: Mapping | None = None) -> None:
        """``nlpsol`` with :data:`IPOPT_DEFAULTS`, then ``ipopt``, then the ``passthrough`` options.

        ``options``: further ``nlpsol`` options (e.g. the derivative functions ``grad_f``, ``jac_g``,
        ``hess_lag``).

        Sets :attr:`solver` and ``timings["nlpsol_s"]``.  Check pass-through options from a file
        with :func:`gaitopt.optimal.ipopt.check_ipopt_options` first (CasADi's own errors do not name the file's key).
        """
        t0 = time.perf_counter()
        opts = {**IPOPT_DEFAULTS, **ipopt, **(passthrough or {})}
        self.solver = ca.nlpsol(name, "ipopt", nlp, {"print_time": False, **(options or {}), "ipopt": opts})
        self.timings["nlpsol_s"] = time.perf_counter() - t0

    def solve_nlp(self, args: dict, capture: bool = True) -> dict:
        """One solve; IPOPT's printout is captured into ``log`` when ``capture``.

        Returns ``x``, ``f``, ``g``, ``lam_x``, ``lam_g`` (flat arrays / float), ``status``,
        ``success`` (a converged local minimum), ``iterations``, ``log``, ``solve_s`` and the
        function evaluation times ``function_s``.
        """
        buf = io.StringIO()
        t0 = time.perf_counter()
        with contextlib.redirect_stdout(buf) if capture else contextlib.nullcontext():
            res = self.solver(**args)
        t1 = time.perf_counter()
        stats = self.solver.stats()
        status = str(stats["return_status"])
        out = {k: np.asarray(res[k]).reshape(-1) for k in ("x", "g", "lam_x", "lam_g")}
        out.update({
            "f": float(res["f"]),
            "status": status,
            "success": status in SUCCESS,
            "stats_success": bool(stats["success"]),
            "iterations": int(stats["iter_count"]),
            "log": buf.getvalue(),
            "solve_s": t1 - t0,
            "function_s": {k[7:]: float(v) for k, v in stats.items() if k.startswith("t_wall_nlp")},
        })
        return out


def bound_violation(value: NDArray, lower: NDArray, upper: NDArray) -> float:
    """Largest violation of ``lower <= value <= upper`` (0 when all hold).

    Examples
    --------
    >>> bound_violation(np.array([0.5, 2.0]), np.zeros(2), np.ones(2))
    1.0
    """
    return max(float(np.max(np.maximum(lower - value, 0.0), initial=0.0)),
               float(np.max(np.maximum(value - upper, 0.0), initial=0.0)))
