"""The paper's adiabatic gait family (eqs. 5.1-5.5): the family, its fit kappa(B), and the plan for a path.

The family ``theta = A e^{i phi} + B (1 - i)`` (5.1) is swept in ``phi`` over one period for
several offsets ``B`` by simulating the reconstruction equation with a *surrogate* model (the
table's spline of the BEM connection; the fit's simulations are the only place the surrogate
stands in for the BEM).  Each gives the displacement ``delta(B)`` of the cycle-mean centroid, the
net rotation ``beta(B)`` and the chord direction in the start frame (:func:`period_motion`).
Polynomials are fitted to ``delta(B)`` and ``beta(B)``, ``kappa(B) = 2 sin(beta/2) / delta`` (5.2)
follows, and its inverse ``B = P(kappa)`` is taken on the monotone range (:class:`FamilyFit`).
For a desired path with speed ``v(t)`` and curvature ``kappa(t)`` (5.3): ``B(t) = P(kappa(t))``,
``omega(t) = 2 pi v / delta(B)`` (5.4) and the shape path (5.5) (:func:`plan_adiabatic`).  Sign
conventions are measured, not assumed: the *forward direction* is the centroid's chord direction
at ``B = 0``.

**The tracked point** is the body's centroid (:meth:`~gaitopt.physics.swimmer.Swimmer.centroid`:
the mean of the physical links' centroids; the links have equal mass), not the middle link's
centroid, which sways sideways by several length units per cycle even in straight swimming.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.polynomial import Polynomial
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import PchipInterpolator

from gaitopt.errors import UserError
from gaitopt.physics.motion import ShapePath, simulate
from gaitopt.physics.swimmer import Swimmer
from gaitopt.tracking.paths import DesiredPath

#: shape box of the family's loops and of the optimal tracker (inside the tables' grid |theta| <= 2.9)
DEFAULT_BOX = 2.6


@dataclass(frozen=True)
class GaitFamily:
    """``theta(t) = A e^{i phi} + B (1 - i)``, ``theta = theta1 + i theta2`` (eq. 5.1).

    Examples
    --------
    >>> GaitFamily(0.5).theta(0.0, 0.2).tolist()
    [0.7, -0.2]
    """

    amplitude: float

    def theta(self, phase: ArrayLike, offset: ArrayLike) -> NDArray:
        ph, B = np.asarray(phase, dtype=float), np.asarray(offset, dtype=float)
        return np.stack(np.broadcast_arrays(self.amplitude * np.cos(ph) + B, self.amplitude * np.sin(ph) - B), axis=-1)

    def dtheta(self, phase: ArrayLike, offset: ArrayLike, dphase: ArrayLike = 1.0, doffset: ArrayLike = 0.0) -> NDArray:
        """Time derivative for phase rate ``dphase`` and offset rate ``doffset``."""
        ph, w, dB = (np.asarray(v, dtype=float) for v in (phase, dphase, doffset))
        A = self.amplitude
        return np.stack(np.broadcast_arrays(-A * w * np.sin(ph) + dB, A * w * np.cos(ph) - dB), axis=-1)

    def loop_is_valid(self, swimmer: Swimmer, offset: float, box: float = DEFAULT_BOX, samples: int = 72) -> bool:
        """True if every shape of the loop at ``offset`` keeps the clearance and lies in the box."""
        th = self.theta(np.linspace(0.0, 2.0 * np.pi, samples, endpoint=False), offset)
        if np.any(np.abs(th) > box):
            return False
        return all(swimmer.is_valid(x) for x in th)

    def max_offset(self, swimmer: Swimmer, box: float = DEFAULT_BOX, tol: float = 1e-3) -> float:
        """Largest ``B >= 0`` such that the loops at ``+-B`` are valid (scan, then bisection)."""
        if not self.loop_is_valid(swimmer, 0.0, box):
            raise UserError(f"the gait family's loop of amplitude {self.amplitude!r} around the straight shape is not valid for this swimmer (links collide or leave |theta| <= {box})")
        lo, hi = 0.0, None
        for B in np.arange(0.05, 3.0, 0.05):
            if self.loop_is_valid(swimmer, B, box) and self.loop_is_valid(swimmer, -B, box):
                lo = float(B)
            else:
                hi = float(B)
                break
        if hi is None:
            return lo
        while hi - lo > tol:
            mid = 0.5 * (lo + hi)
            if self.loop_is_valid(swimmer, mid, box) and self.loop_is_valid(swimmer, -mid, box):
                lo = mid
            else:
                hi = mid
        return lo


@dataclass
class FamilyFit:
    """Per-period motion of the gait family as a function of the offset ``B`` (eq. 5.2).

    Attributes
    ----------
    amplitude : float
    offsets, delta, beta, direction, mean, kappa : ndarray
        Samples (:func:`period_motion`): offset ``B``, displacement per period ``delta`` of the
        cycle-mean centroid, net rotation ``beta``, chord direction and cycle-mean centroid
        ``mean`` (n, 2) in the start frame, and ``kappa = 2 sin(beta/2) / delta``.
    degree : int
        Degree of the polynomial fits of ``delta(B)``, ``beta(B)``, the chord direction and the
        cycle-mean centroid; ``kappa(B)`` is (5.2) of the fitted ``beta`` and ``delta``.
    min_delta_ratio : float
        Samples with ``delta < min_delta_ratio delta(0)`` are not used: there the centroid
        nearly turns in place, ``omega = 2 pi v / delta`` blows up and the fit degrades.
    B_range : (float, float)
        Monotone range of the fitted ``kappa(B)`` within the usable samples, where the inverse
        ``B = P(kappa)`` is used.
    """

    amplitude: float
    offsets: NDArray
    delta: NDArray
    beta: NDArray
    direction: NDArray
    mean: NDArray
    kappa: NDArray
    degree: int
    model: str = "surrogate"
    min_delta_ratio: float = 0.5
    delta_poly: Polynomial = field(init=False)
    direction_poly: Polynomial = field(init=False)
    mean_poly: list = field(init=False)
    beta_poly: Polynomial = field(init=False)
    usable: NDArray = field(init=False)
    forward: float = field(init=False)
    inverse: PchipInterpolator = field(init=False)
    B_range: tuple[float, float] = field(init=False)

    def __post_init__(self) -> None:
        B = self.offsets
        if B.size < 3 or not np.any(B == 0.0):
            raise ValueError("the fit needs at least 3 offsets including B = 0")
        i0 = int(np.nonzero(B == 0.0)[0][0])
        # usable samples: the contiguous run around B = 0 where the centroid still moves
        # (delta >= min_delta_ratio delta(0); omega = 2 pi v / delta stays moderate) and
        # kappa is monotone
        ok = self.delta >= self.min_delta_ratio * self.delta[i0]
        lo = hi = i0
        sign = 0.0
        while lo > 0 and ok[lo - 1]:
            sgn = np.sign(self.kappa[lo] - self.kappa[lo - 1])
            if sign and sgn != sign:
                break
            sign = sign or sgn
            lo -= 1
        while hi < B.size - 1 and ok[hi + 1]:
            sgn = np.sign(self.kappa[hi + 1] - self.kappa[hi])
            if sign and sgn != sign:
                break
            sign = sign or sgn
            hi += 1
        use = np.zeros(B.size, bool)
        use[lo : hi + 1] = True
        self.usable = use
        deg = int(min(self.degree, use.sum() - 1))
        if deg < 1 or sign == 0:
            raise UserError("the gait family's curvature does not change with the offset B over its usable range; it cannot steer")
        Bu = B[use]
        # polynomials of the smooth per-period quantities delta(B) (even) and beta(B) (odd);
        # kappa follows from them by (5.2): a polynomial in kappa itself fits poorly where
        # kappa steepens as delta falls
        self.delta_poly = Polynomial.fit(Bu, self.delta[use], deg)
        self.direction_poly = Polynomial.fit(Bu, np.unwrap(self.direction[use]), deg)
        self.mean_poly = [Polynomial.fit(Bu, self.mean[use, k], deg) for k in range(2)]
        self.beta_poly = Polynomial.fit(Bu, self.beta[use], deg)
        # the fitted kappa(B) must be monotone too: shrink the range to where it is
        fine = np.linspace(Bu.min(), Bu.max(), 2001)
        good = np.sign(np.gradient(self.kappa_fit(fine), fine)) == sign
        j0 = int(np.argmin(np.abs(fine)))
        a = b = j0
        while a > 0 and good[a - 1]:
            a -= 1
        while b < fine.size - 1 and good[b + 1]:
            b += 1
        self.B_range = (float(fine[a]), float(fine[b]))
        # the inverse B = P(kappa) of the fitted polynomial on its monotone range, as a monotone
        # (PCHIP) interpolant: a polynomial fitted to (kappa, B) directly, as in the paper, misses
        # the samples by ~0.1 in B where kappa(B) steepens (delta -> 0)
        Bd = np.linspace(*self.B_range, 2001)
        kd = self.kappa_fit(Bd)
        order = np.argsort(kd)
        self.inverse = PchipInterpolator(kd[order], Bd[order], extrapolate=False)
        self.forward = float(self.direction[i0])

    @property
    def family(self) -> GaitFamily:
        """The loops ``theta(phase, B)`` (eq. 5.1); the optimal family's are its blended members."""
        return GaitFamily(self.amplitude)

    @property
    def label(self) -> str:
        """A few words naming the family (figure titles, log lines)."""
        return f"A = {self.amplitude:g}"

    def loop_effort(self, B: ArrayLike) -> NDArray:
        """``int_0^{2 pi} |d theta / d phi|^2 d phi`` of the loop at ``B``: ``2 pi A^2`` for every ``B`` (5.1)."""
        return np.full(np.shape(B), 2.0 * np.pi * self.amplitude**2)

    def effort_per_length(self, B: ArrayLike) -> NDArray:
        """Effort ``int |theta'|^2 dt`` per unit path length at unit speed of the loop at ``B``.

        At speed ``v`` the phase rate is ``omega = 2 pi v / delta`` (5.4), so one cycle costs
        ``omega E`` with ``E`` :meth:`loop_effort` and covers ``delta``: ``2 pi v E / delta^2``.
        """
        return 2.0 * np.pi * self.loop_effort(B) / self.delta_poly(np.asarray(B, dtype=float)) ** 2

    def kappa_fit(self, B: ArrayLike) -> NDArray:
        """Fitted curvature per period ``2 sin(beta(B) / 2) / delta(B)`` (eq. 5.2 of the fitted polynomials)."""
        return 2.0 * np.sin(0.5 * self.beta_poly(B)) / self.delta_poly(B)

    @property
    def forward_direction(self) -> float:
        """Direction (in the body frame at phase 0) of the centroid's motion at ``B = 0``
        (the simulated sample, not the fit)."""
        return self.forward

    @property
    def kappa_range(self) -> tuple[float, float]:
        k = sorted(float(self.kappa_fit(b)) for b in self.B_range)
        return k[0], k[1]

    def offset_for(self, kappa: ArrayLike) -> tuple[NDArray, NDArray]:
        """``B = P(kappa)`` (eq. 5.4), clipped to the monotone range; also the mask of saturated values."""
        k = np.asarray(kappa, dtype=float)
        lo, hi = self.kappa_range
        sat = (k < lo) | (k > hi)
        B = self.inverse(np.clip(k, lo, hi))
        return np.clip(B, *self.B_range), sat

    def inverse_error(self, n: int = 401) -> tuple[float, float]:
        """Consistency of the fit and its inverse on the monotone range:
        ``max |P(kappa(B)) - B|`` and ``max |kappa(P(kappa)) - kappa|``."""
        B = np.linspace(*self.B_range, n)
        k = self.kappa_fit(B)
        kk = np.linspace(*self.kappa_range, n)
        return float(np.max(np.abs(self.inverse(k) - B))), float(np.max(np.abs(self.kappa_fit(self.inverse(kk)) - kk)))

    def residuals(self) -> dict:
        """Largest absolute residual of each polynomial fit at the usable samples."""
        B, u = self.offsets, self.usable
        return {
            "kappa": float(np.max(np.abs(self.kappa_fit(B[u]) - self.kappa[u]))),
            "beta": float(np.max(np.abs(self.beta_poly(B[u]) - self.beta[u]))),
            "delta": float(np.max(np.abs(self.delta_poly(B[u]) - self.delta[u]))),
            "inverse_B": float(np.max(np.abs(self.inverse(np.clip(self.kappa[u], *self.kappa_range)) - B[u]))),
        }

    def as_dict(self) -> dict:
        ie = self.inverse_error()
        return {
            "kind": "circle",
            "amplitude": self.amplitude,
            "model": self.model,
            "degree": self.degree,
            "samples": {
                "B": self.offsets, "delta": self.delta, "beta": self.beta, "direction": self.direction,
                "mean": self.mean, "kappa": self.kappa, "usable": self.usable,
            },
            "min_delta_ratio": self.min_delta_ratio,
            "forward_direction": self.forward_direction,
            "B_range": list(self.B_range),
            "kappa_range": list(self.kappa_range),
            "min_radius": 1.0 / max(abs(k) for k in self.kappa_range),
            "fit_residuals": self.residuals(),
            "inverse_error": {"B": ie[0], "kappa": ie[1]},
            "beta_coefficients": self.beta_poly.convert().coef,
            "delta_coefficients": self.delta_poly.convert().coef,
            "inverse": "monotone (PCHIP) interpolation of the inverse of the fitted kappa(B) on B_range",
        }


def period_motion(model, swimmer: Swimmer, family: GaitFamily, offset: float, samples: int = 129, rtol: float = 1e-9) -> dict:
    """One period (phase 0 to 2 pi, unit rate) of the family at ``offset``, from the identity pose.

    The swimmer's track is that of its *cycle-mean centroid* ``m`` (the centroid averaged over
    a period): the instantaneous centroid sways within a cycle, and where in the cycle one
    samples it changes the per-period displacement once the body turns.  With ``g`` the pose
    after one period, the next cycle's mean is ``g m``; so ``delta = |g m - m|``, the chord
    direction is that of ``g m - m`` in the start frame, ``beta`` is the rotation of ``g`` and
    ``kappa = 2 sin(beta / 2) / delta`` (eq. 5.2) is the curvature of the circle through the
    cycle means.
    """
    phase = np.linspace(0.0, 2.0 * np.pi, samples)
    path = ShapePath(lambda p: family.theta(p, offset), lambda p: family.dtheta(p, offset))
    poses = simulate(model, phase, path, rtol=rtol)
    c = swimmer.centroid(family.theta(phase, offset), poses)
    m = np.trapezoid(c, phase, axis=0) / (2.0 * np.pi)
    x, y, beta = poses[-1]
    m_next = np.array([x, y]) + np.array([[math.cos(beta), -math.sin(beta)], [math.sin(beta), math.cos(beta)]]) @ m
    disp = m_next - m
    delta = float(np.hypot(*disp))
    return {
        "delta": delta,
        "beta": float(beta),
        "direction": float(np.arctan2(disp[1], disp[0])),
        "mean": m,
        "kappa": 2.0 * math.sin(beta / 2.0) / delta,  # (5.2)
    }


def fit_family(
    model, swimmer: Swimmer, amplitude: float, offsets: ArrayLike | None = None, n_offsets: int = 15,
    degree: int = 7, box: float = DEFAULT_BOX, model_name: str = "surrogate", min_delta_ratio: float = 0.5,
) -> FamilyFit:
    """Simulate one period per offset and fit ``kappa(B)``, ``delta(B)`` and ``B = P(kappa)`` (eq. 5.2).

    ``offsets`` default: ``n_offsets`` values evenly spread over ``[-B_max, B_max]``, the largest
    range whose loops keep the clearance (:meth:`GaitFamily.max_offset`).  ``model`` is what
    the simulations use (normally the surrogate).

    Examples
    --------
    >>> sw = Swimmer(hydrodynamics="decoupled")
    >>> fit = fit_family(sw, sw, 0.5, offsets=np.linspace(-0.6, 0.6, 5), degree=3)
    >>> bool(abs(fit.offset_for(fit.kappa_fit(0.3))[0] - 0.3) < 1e-6)
    True
    """
    family = GaitFamily(float(amplitude))
    if offsets is None:
        bmax = family.max_offset(swimmer, box)
        if bmax <= 0:
            raise UserError(f"the gait family of amplitude {amplitude!r} has no valid offsets B != 0 for this swimmer")
        offsets = np.linspace(-bmax, bmax, int(n_offsets) | 1)  # odd: B = 0 is a sample
        offsets[offsets.size // 2] = 0.0
    B = np.asarray(offsets, dtype=float)
    if not np.any(B == 0.0):
        B = np.sort(np.append(B, 0.0))
    rows = [period_motion(model, swimmer, family, b) for b in B]
    return FamilyFit(
        float(amplitude), B, *(np.array([r[k] for r in rows]) for k in ("delta", "beta", "direction", "mean", "kappa")),
        degree=int(degree), model=model_name, min_delta_ratio=float(min_delta_ratio),
    )


@dataclass
class AdiabaticPlan:
    """The shape path (5.5) for a desired path: offset ``B(t)``, rate ``omega(t)``, phase.

    ``start`` is the middle link's initial pose: the first chord of cycle-mean centroids lies
    along the desired chord between the times the phase reaches pi and 3 pi (heading and lateral
    position), and the centroid itself starts level with ``r(0)`` along that chord.
    """

    family: GaitFamily  # or the optimal family's loops (gaitopt.tracking.optimal_family.FourierLoops)
    fit: FamilyFit
    t: NDArray
    offset: PchipInterpolator
    omega: PchipInterpolator
    phase: Callable
    saturated: NDArray
    start: NDArray
    duration: float

    def theta(self, t: ArrayLike) -> NDArray:
        return self.family.theta(self.phase(t), self.offset(t))

    def dtheta(self, t: ArrayLike) -> NDArray:
        return self.family.dtheta(self.phase(t), self.offset(t), self.omega(t), self.offset.derivative()(t))

    def shape_path(self) -> ShapePath:
        """The path (5.5) for the integrators: vectorised, not smooth at the interpolation knots."""
        return ShapePath(self.theta, self.dtheta, vectorized=True, breaks=np.asarray(self.offset.x, dtype=float))

    def cycles(self) -> float:
        """Number of gait periods over the path, ``Phi(T) / 2 pi``."""
        return float(self.phase(self.duration) / (2.0 * np.pi))


def plan_adiabatic(
    path: DesiredPath, fit: FamilyFit, swimmer: Swimmer, samples: int = 4001, extra_time: float = 0.0,
    nodes_per_cycle: int = 16,
) -> AdiabaticPlan:
    """``B(t) = P(kappa(t))``, ``omega(t) = 2 pi v(t) / delta(B(t))`` (eq. 5.4) and the shape path (5.5).

    ``B`` and ``omega`` are sampled at ``nodes_per_cycle`` times per gait cycle and interpolated
    monotonically (PCHIP: no overshoot past the valid offsets); the phase is the exact
    integral of that ``omega``.  ``plan.t`` are the nodes (the path's kinks in ``theta''``).
    ``extra_time`` extends the plan past the path's end at the end's curvature and speed.
    """
    T = path.duration
    # a fine pass counts the cycles; B and omega then get `nodes_per_cycle` PCHIP nodes per cycle
    tf = np.linspace(0.0, T + extra_time, samples)
    Bf, _ = fit.offset_for(path.curvature(tf))
    cycles = np.trapezoid(path.speed(tf) / fit.delta_poly(Bf), tf)
    t = np.linspace(0.0, T + extra_time, max(33, int(math.ceil(nodes_per_cycle * cycles)) + 1))
    kappa = path.curvature(t)
    v = path.speed(t)
    B, sat = fit.offset_for(kappa)
    omega = 2.0 * np.pi * v / fit.delta_poly(B)  # (5.4)
    Bi = PchipInterpolator(t, B, extrapolate=True)
    wi = PchipInterpolator(t, omega, extrapolate=True)
    phase = wi.antiderivative()
    # initial pose: the first two cycle means on the path at the times the phase reaches pi and 3 pi
    B0 = float(B[0])
    t_half = np.interp([np.pi, 3.0 * np.pi], phase(t), t)
    r1, r2 = path.position(t_half[0]), path.position(t_half[1])
    heading = math.atan2(*(r2 - r1)[::-1]) - float(fit.direction_poly(B0))
    R = np.array([[math.cos(heading), -math.sin(heading)], [math.sin(heading), math.cos(heading)]])
    m0 = np.array([p(B0) for p in fit.mean_poly])
    p0 = r1 - R @ m0
    # slide along the chord so that the centroid itself starts level with r(0)
    u = (r2 - r1) / np.linalg.norm(r2 - r1)
    c0 = p0 + R @ swimmer.centroid(fit.family.theta(0.0, B0))
    p0 = p0 - float(np.dot(c0 - path.position(0.0), u)) * u
    start = np.array([*p0, heading])
    _, sat_f = fit.offset_for(path.curvature(tf[tf <= T]))
    return AdiabaticPlan(fit.family, fit, t, Bi, wi, phase, sat_f, start, T)
