"""Baseline optimiser: Fourier-series gait optimised by SQP (scipy SLSQP) with forward simulation.

**A benchmark baseline, not used by the package.**  It is the established gait-optimisation
approach (sysplotter's optimiser and most of the literature since Kanso et al. 2005): each joint
angle is a truncated Fourier series of the period ``T``,

    theta_j(t) = c_j0 + sum_{k=1}^{H} a_jk cos(k w t) + b_jk sin(k w t),     w = 2 pi / T,

with ``H = 4`` harmonics per joint (18 parameters for two joints); the net motion of one period
is computed by forward simulation of the reconstruction equation ``s' = s xi``,
``xi = -A(theta) theta'`` (paper eq. 2.11) on the **same surrogate** the collocation uses, and
SLSQP minimises the effort with the target imposed as an equality constraint.  Derivatives of
the simulated motion come from finite differences (scipy's default for SLSQP), as in that
approach.

Choices made so that the baseline is a fair, not a straw-man, implementation:

* the simulation uses fixed-step classical RK4 (``steps`` steps), so the simulated motion is a
  smooth function of the parameters and finite-difference gradients are clean (an adaptive
  integrator makes them noisy);
* the shape path is prescribed, so ``A(theta(t)) theta'(t)`` is evaluated at all RK4 stage times
  in one vectorised surrogate call before the (cheap, scalar) time stepping;
* the path effort ``int |theta'|^2 dt = T/2 sum_k (k w)^2 (a_k^2 + b_k^2)`` and its gradient are
  analytic, and so are the linear shape-bound and start-shape constraints and the Jacobian of the
  smooth pair-distance (clearance) constraints at ``checks`` sample times;
* one simulation serves the target constraint and (energy objective) the cost at the same
  parameters (cache).

Examples
--------
>>> import numpy as np
>>> t = np.linspace(0.0, 1.0, 50, endpoint=False)
>>> g = FourierGait.fit(t, np.c_[np.cos(2 * np.pi * t), np.zeros(50)], period=1.0)
>>> round(float(g.coeffs[0, 1]), 12), round(g.path_effort() / (2 * np.pi**2), 12)
(1.0, 1.0)
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize

#: harmonics per joint (the issue's baseline)
DEFAULT_HARMONICS = 4


def fourier_basis(t: ArrayLike, period: float, harmonics: int) -> tuple[NDArray, NDArray]:
    """Basis ``[1, cos(k w t), sin(k w t)]`` and its time derivative at ``t``, shapes (len(t), 2H+1)."""
    t = np.asarray(t, dtype=float)
    w = 2.0 * np.pi / period
    k = np.arange(1, harmonics + 1)
    ph = np.outer(t, k) * w
    c, s = np.cos(ph), np.sin(ph)
    B = np.hstack([np.ones((t.size, 1)), c, s])
    dB = np.hstack([np.zeros((t.size, 1)), -s * (k * w), c * (k * w)])
    return B, dB


@dataclass(frozen=True)
class FourierGait:
    """A periodic two-joint gait given by Fourier coefficients ``coeffs`` (2, 2H+1).

    Row j holds ``[c_j0, a_j1..a_jH, b_j1..b_jH]``.
    """

    period: float
    coeffs: NDArray

    @property
    def harmonics(self) -> int:
        return (self.coeffs.shape[1] - 1) // 2

    def theta(self, t: ArrayLike) -> NDArray:
        """Shape at times ``t``: (2,) for a scalar, else (len(t), 2)."""
        B, _ = fourier_basis(np.atleast_1d(t), self.period, self.harmonics)
        out = B @ self.coeffs.T
        return out[0] if np.ndim(t) == 0 else out

    def dtheta(self, t: ArrayLike) -> NDArray:
        """Shape rate at times ``t``."""
        _, dB = fourier_basis(np.atleast_1d(t), self.period, self.harmonics)
        out = dB @ self.coeffs.T
        return out[0] if np.ndim(t) == 0 else out

    def path_effort(self) -> float:
        """``int_0^T |theta'|^2 dt`` (exact)."""
        return float(np.sum(_effort_weights(self.period, self.harmonics) * self.coeffs**2))

    @classmethod
    def fit(cls, t: ArrayLike, theta: ArrayLike, period: float, harmonics: int = DEFAULT_HARMONICS) -> FourierGait:
        """Least-squares fit of samples ``theta`` (len(t), 2) at times ``t`` (the starting guess)."""
        B, _ = fourier_basis(t, period, harmonics)
        c, *_ = np.linalg.lstsq(B, np.asarray(theta, dtype=float), rcond=None)
        return cls(float(period), c.T.copy())


def _effort_weights(period: float, harmonics: int) -> NDArray:
    w = 2.0 * np.pi / period
    k = np.arange(1, harmonics + 1)
    kw2 = 0.5 * period * (k * w) ** 2
    return np.concatenate([[0.0], kw2, kw2])[None, :] * np.ones((2, 1))


def rk4_motion(xi: NDArray, h: float, s0=(0.0, 0.0, 0.0)) -> NDArray:
    """Fixed-step RK4 for ``s' = s xi(t)`` on SE(2) from body velocities at the stage times.

    ``xi`` has shape (2 n + 1, 3): the twist at ``t_0, t_0 + h/2, t_0 + h, ...``.  Returns the
    final pose (x, y, beta).
    """
    x, y, b = (float(v) for v in s0)
    X = xi.tolist()
    cos, sin = math.cos, math.sin

    def f(beta, u, v, w):
        c, s = cos(beta), sin(beta)
        return c * u - s * v, s * u + c * v, w

    for i in range(0, len(X) - 1, 2):
        u0, v0, w0 = X[i]
        u1, v1, w1 = X[i + 1]
        u2, v2, w2 = X[i + 2]
        k1 = f(b, u0, v0, w0)
        k2 = f(b + 0.5 * h * k1[2], u1, v1, w1)
        k3 = f(b + 0.5 * h * k2[2], u1, v1, w1)
        k4 = f(b + h * k3[2], u2, v2, w2)
        x += h / 6.0 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        y += h / 6.0 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        b += h / 6.0 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
    return np.array([x, y, b])


@dataclass
class FourierSQPResult:
    """Outcome of :meth:`FourierSQP.solve`."""

    gait: FourierGait
    cost: float
    motion: NDArray  # net motion on the surrogate (RK4)
    success: bool
    status: str
    iterations: int
    simulations: int
    connection_evaluations: int
    wall_s: float
    cpu_s: float
    min_clearance: float


@dataclass
class FourierSQP:
    """Fourier-series gait optimisation by SLSQP on a surrogate (the established baseline).

    Parameters
    ----------
    model
        Anything with a vectorised ``.connection(theta (..., 2)) -> (..., 3, 2)`` (the surrogate);
        ``.metric`` too for ``objective="energy"``.
    period
        Gait period ``T``.
    target
        ``{component: value}`` for the net motion of one period, components 0 = x, 1 = y,
        2 = beta (the middle link's pose after one period, starting from the identity).
    objective
        ``"path"`` (``int |theta'|^2``) or ``"energy"`` (``int theta'^T M_r theta'``).
    start_shape
        Optional shape imposed at ``t = 0`` (and so at ``T``): e.g. straight, ``(0, 0)``.
    bounds
        Optional ``(lo, hi)`` shape bounds, each (2,), imposed at the check times.
    rate_max
        Optional joint-rate bound ``|theta_i'| <= rate_max`` at the check times.
    distance, distance_gradient, clearance
        Optional smooth pair distances ``theta (..., 2) -> (..., npairs)`` and their gradient
        (..., npairs, 2); constraint ``distance >= clearance`` at the check times.
    harmonics, steps, checks
        Harmonics per joint, RK4 steps per period, sample times for the path constraints.
    """

    model: object
    period: float
    target: dict[int, float]
    objective: str = "path"
    start_shape: ArrayLike | None = None
    bounds: tuple[ArrayLike, ArrayLike] | None = None
    rate_max: float | None = None
    distance: Callable | None = None
    distance_gradient: Callable | None = None
    clearance: float = 0.0
    harmonics: int = DEFAULT_HARMONICS
    steps: int = 256
    checks: int = 256
    simulations: int = field(default=0, init=False)
    connection_evaluations: int = field(default=0, init=False)

    def __post_init__(self) -> None:
        if self.objective not in ("path", "energy"):
            raise ValueError(f"objective must be 'path' or 'energy', got {self.objective!r}")
        H = self.harmonics
        self._h = self.period / self.steps
        t_nodes = np.arange(2 * self.steps + 1) * (0.5 * self._h)
        self._B, self._dB = fourier_basis(t_nodes, self.period, H)
        t_chk = np.arange(self.checks) * (self.period / self.checks)
        self._Bc, self._dBc = fourier_basis(t_chk, self.period, H)
        self._W = _effort_weights(self.period, H)
        # Simpson weights on the stage grid (exact for the RK4 nodes' cubic interpolant)
        w = np.zeros(2 * self.steps + 1)
        w[0:-1:2] += 1.0
        w[1::2] += 4.0
        w[2::2] += 1.0
        self._simpson = w * self._h / 6.0
        self._cache: tuple[bytes, NDArray, float | None] | None = None
        self._idx = sorted(int(k) for k in self.target)
        self._tgt = np.array([float(self.target[k]) for k in self._idx])

    # -- parameters <-> gait ------------------------------------------------------------------
    def _coeffs(self, x: NDArray) -> NDArray:
        return np.asarray(x, dtype=float).reshape(2, 2 * self.harmonics + 1)

    def gait(self, x: NDArray) -> FourierGait:
        return FourierGait(self.period, self._coeffs(x).copy())

    # -- forward simulation -------------------------------------------------------------------
    def _simulate(self, x: NDArray) -> tuple[NDArray, float | None]:
        key = np.asarray(x, dtype=float).tobytes()
        if self._cache is not None and self._cache[0] == key:
            return self._cache[1], self._cache[2]
        C = self._coeffs(x)
        th = self._B @ C.T
        dth = self._dB @ C.T
        A = self.model.connection(th)
        xi = -np.einsum("nij,nj->ni", A, dth)
        motion = rk4_motion(xi, self._h)
        energy = None
        if self.objective == "energy":
            M = self.model.metric(th)
            energy = float(self._simpson @ np.einsum("ni,nij,nj->n", dth, M, dth))
        self.simulations += 1
        self.connection_evaluations += th.shape[0]
        self._cache = (key, motion, energy)
        return motion, energy

    def motion(self, x: NDArray) -> NDArray:
        """Net motion (x, y, beta) of one period on the model (RK4)."""
        return self._simulate(x)[0].copy()

    def cost(self, x: NDArray) -> float:
        if self.objective == "path":
            return float(np.sum(self._W * self._coeffs(x) ** 2))
        return self._simulate(x)[1]

    def _cost_grad(self, x: NDArray) -> NDArray:
        return (2.0 * self._W * self._coeffs(x)).ravel()

    # -- constraints --------------------------------------------------------------------------
    def _constraints(self) -> list[dict]:
        n = 2 * (2 * self.harmonics + 1)
        cons = [{"type": "eq", "fun": lambda x: self.motion(x)[self._idx] - self._tgt}]
        Bc = self._Bc
        if self.start_shape is not None:
            s0 = np.asarray(self.start_shape, dtype=float)
            J0 = np.zeros((2, n))
            J0[0, : n // 2] = Bc[0]
            J0[1, n // 2 :] = Bc[0]
            cons.append({"type": "eq", "fun": lambda x: J0 @ x - s0, "jac": lambda x: J0})
        if self.bounds is not None:
            lo, hi = (np.asarray(v, dtype=float) for v in self.bounds)
            Jb = np.zeros((2 * Bc.shape[0], n))
            Jb[: Bc.shape[0], : n // 2] = Bc
            Jb[Bc.shape[0] :, n // 2 :] = Bc
            off_lo = np.repeat(lo, Bc.shape[0])
            off_hi = np.repeat(hi, Bc.shape[0])
            cons.append({"type": "ineq", "fun": lambda x: Jb @ x - off_lo, "jac": lambda x: Jb})
            cons.append({"type": "ineq", "fun": lambda x: off_hi - Jb @ x, "jac": lambda x: -Jb})
        if self.rate_max is not None:
            dBc = self._dBc
            Jr = np.zeros((2 * dBc.shape[0], n))
            Jr[: dBc.shape[0], : n // 2] = dBc
            Jr[dBc.shape[0] :, n // 2 :] = dBc
            r = float(self.rate_max)
            cons.append({"type": "ineq", "fun": lambda x: r - Jr @ x, "jac": lambda x: -Jr})
            cons.append({"type": "ineq", "fun": lambda x: r + Jr @ x, "jac": lambda x: Jr})
        if self.distance is not None:
            def dist(x):
                th = Bc @ self._coeffs(x).T
                return (self.distance(th) - self.clearance).ravel()

            con = {"type": "ineq", "fun": dist}
            if self.distance_gradient is not None:
                def djac(x):
                    th = Bc @ self._coeffs(x).T
                    G = self.distance_gradient(th)  # (m, npairs, 2)
                    J = np.concatenate([G[:, :, 0, None] * Bc[:, None, :], G[:, :, 1, None] * Bc[:, None, :]], axis=2)
                    return J.reshape(-1, n)

                con["jac"] = djac
            cons.append(con)
        return cons

    def min_clearance(self, x: NDArray, samples: int = 2001) -> float:
        """Smallest ``distance - clearance`` on a fine grid (positive: valid everywhere)."""
        if self.distance is None:
            return float("nan")
        th = self.gait(x).theta(np.linspace(0.0, self.period, samples))
        return float(np.min(self.distance(th)) - self.clearance)

    # -- solve --------------------------------------------------------------------------------
    def solve(self, x0: FourierGait | NDArray, maxiter: int = 200, ftol: float = 1e-10) -> FourierSQPResult:
        """Run SLSQP from ``x0`` (a gait or its flat coefficients); counters restart at zero."""
        x0 = np.asarray(x0.coeffs if isinstance(x0, FourierGait) else x0, dtype=float).ravel()
        self.simulations = 0
        self.connection_evaluations = 0
        self._cache = None
        c0 = time.process_time()
        t0 = time.perf_counter()
        res = minimize(
            self.cost,
            x0,
            jac=self._cost_grad if self.objective == "path" else None,
            method="SLSQP",
            constraints=self._constraints(),
            options={"maxiter": int(maxiter), "ftol": float(ftol)},
        )
        wall = time.perf_counter() - t0
        cpu = time.process_time() - c0
        sims, evals = self.simulations, self.connection_evaluations
        return FourierSQPResult(
            gait=self.gait(res.x),
            cost=self.cost(res.x),
            motion=self.motion(res.x),
            success=bool(res.success),
            status=str(res.message),
            iterations=int(res.nit),
            simulations=sims,
            connection_evaluations=evals,
            wall_s=wall,
            cpu_s=cpu,
            min_clearance=self.min_clearance(res.x),
        )
