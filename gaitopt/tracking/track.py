"""Trajectory tracking in the plane: the paper's adiabatic gait family (section 5) and an optimal-control tracker.

**The tracked point** is the body's centroid (mean of the physical links' centroids; the links
have equal mass), not the middle link's centroid, which sways sideways by several length units
per cycle even in straight swimming.

**Adiabatic method** (paper eqs. 5.1-5.5).  The family ``theta = A e^{i phi} + B (1 - i)``
(5.1) is swept in ``phi`` over one period for several offsets ``B`` by simulating the
reconstruction equation with a *surrogate* model (the table's spline of the BEM connection; the
fit's simulations are the only place the surrogate stands in for the BEM).  Each gives the
displacement ``delta(B)`` of the cycle-mean centroid, the net rotation ``beta(B)`` and the chord
direction in the start frame (:func:`period_motion`).  Polynomials are fitted to ``delta(B)`` and
``beta(B)``, ``kappa(B) = 2 sin(beta/2) / delta`` (5.2) follows, and its inverse ``B = P(kappa)``
is taken on the monotone range.  For a desired path with speed ``v(t)`` and curvature
``kappa(t)`` (5.3): ``B(t) = P(kappa(t))``, ``omega(t) = 2 pi v / delta(B)`` (5.4) and the
shape path (5.5).  Its motion is simulated with the direct BEM (:func:`gaitopt.physics.motion.simulate`
with the :class:`~gaitopt.Swimmer`).  Sign conventions are measured, not assumed: the *forward
direction* is the centroid's chord direction at ``B = 0``.

**Optimal tracker** (:class:`CollocationTracker`, :func:`track_optimal`).  Direct collocation of
``(theta, theta', x, y, beta)`` with control ``theta''``, minimising effort plus the squared
distance to the desired point at the same time, with clearance and box constraints, over
receding-horizon windows of a few gait cycles (or the whole path), open loop on the surrogate or
closed loop on the BEM (``feedback``).

Command: ``gaitopt track PROBLEM.toml [--out DIR]`` (:func:`register_cli`).
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.polynomial import Polynomial
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import PchipInterpolator

from gaitopt.errors import UserError, config_error
from gaitopt.io.gaitfile import Gait, write_gait
from gaitopt.physics import se2
from gaitopt.physics.motion import ShapePath, simulate
from gaitopt.physics.swimmer import InvalidShapeError, Swimmer
from gaitopt.tracking.paths import DesiredPath, path_from_config

#: shape box of the optimal tracker (inside the tables' grid |theta| <= 2.9)
DEFAULT_BOX = 2.6
METHODS = ("adiabatic", "optimal")


# =============================================================================================
# the tracked point
# =============================================================================================
def body_centroid(swimmer: Swimmer, theta: ArrayLike, poses: ArrayLike | None = None) -> NDArray:
    """Centroid of the physical links (equal masses), in the body frame or, with ``poses``
    (middle-link poses ``(x, y, beta)``), in the plane.  Shapes (..., 2) -> (..., 2).

    Examples
    --------
    >>> sw = Swimmer(hydrodynamics="decoupled")
    >>> body_centroid(sw, [0.0, 0.0]).round(12).tolist()
    [0.0, 0.0]
    """
    th = np.asarray(theta, dtype=float)
    l = swimmer.l
    t1, t2 = th[..., 0], th[..., 1]
    # link centroids (geometry.link_poses): l (1 + cos t1, -sin t1), -l (1 + cos t2, -sin t2), (0, 0)
    sx = l * (np.cos(t1) - np.cos(t2))
    sy = l * (np.sin(t2) - np.sin(t1))
    cb = np.stack([sx, sy], axis=-1) / swimmer.links
    if poses is None:
        return cb
    p = np.asarray(poses, dtype=float)
    c, s = np.cos(p[..., 2]), np.sin(p[..., 2])
    return p[..., :2] + np.stack([c * cb[..., 0] - s * cb[..., 1], s * cb[..., 0] + c * cb[..., 1]], axis=-1)


# =============================================================================================
# the adiabatic gait family (5.1) and its fit (5.2)
# =============================================================================================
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
    c = body_centroid(swimmer, family.theta(phase, offset), poses)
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


# =============================================================================================
# the adiabatic plan (5.3)-(5.5)
# =============================================================================================
@dataclass
class AdiabaticPlan:
    """The shape path (5.5) for a desired path: offset ``B(t)``, rate ``omega(t)``, phase.

    ``start`` is the middle link's initial pose: the first chord of cycle-mean centroids lies
    along the desired chord between the times the phase reaches pi and 3 pi (heading and lateral
    position), and the centroid itself starts level with ``r(0)`` along that chord.
    """

    family: GaitFamily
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
        return ShapePath(self.theta, self.dtheta)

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
    c0 = p0 + R @ body_centroid(swimmer, GaitFamily(fit.amplitude).theta(0.0, B0))
    p0 = p0 - float(np.dot(c0 - path.position(0.0), u)) * u
    start = np.array([*p0, heading])
    _, sat_f = fit.offset_for(path.curvature(tf[tf <= T]))
    return AdiabaticPlan(GaitFamily(fit.amplitude), fit, t, Bi, wi, phase, sat_f, start, T)


# =============================================================================================
# tracking metrics
# =============================================================================================
def tracking_metrics(
    path: DesiredPath, swimmer: Swimmer, t: NDArray, theta: NDArray, dtheta: NDArray, poses: NDArray, window: float,
) -> dict:
    """Errors and effort of a simulated tracking run.

    * ``max_error`` / ``rms_error``: distance of the centroid to the desired curve (nearest
      point), max and time-RMS, in the geometry's length units;
    * ``max_time_error`` / ``rms_time_error``: distance to the desired point at the same time;
    * ``final_error``: centroid-to-path-end distance at the end;
    * ``max_heading_error`` / ``rms_heading_error``: angle between the centroid's and the
      desired displacement over a centred window of one gait period (``window``), radians;
    * ``effort``: ``int |theta'|^2 dt`` (trapezoid on the output grid).
    """
    c = body_centroid(swimmer, theta, poses)
    T = t[-1] - t[0]
    d = path.distance(c)
    ds = np.linalg.norm(c - path.position(t), axis=1)
    out = {
        "max_error": float(np.max(d)),
        "rms_error": float(np.sqrt(np.trapezoid(d**2, t) / T)),
        "max_time_error": float(np.max(ds)),
        "rms_time_error": float(np.sqrt(np.trapezoid(ds**2, t) / T)),
        "final_error": float(ds[-1]),
        "effort": float(np.trapezoid(np.sum(dtheta**2, axis=1), t)),
    }
    half = 0.5 * window
    m = (t >= t[0] + half) & (t <= t[-1] - half)
    if np.count_nonzero(m) >= 2:
        tm = t[m]
        ca = np.column_stack([np.interp(tm + half, t, c[:, k]) - np.interp(tm - half, t, c[:, k]) for k in range(2)])
        cd = path.position(tm + half) - path.position(tm - half)
        err = np.angle((ca[:, 0] + 1j * ca[:, 1]) * np.conj(cd[:, 0] + 1j * cd[:, 1]))
        out["max_heading_error"] = float(np.max(np.abs(err)))
        out["rms_heading_error"] = float(np.sqrt(np.trapezoid(err**2, tm) / (tm[-1] - tm[0]))) if tm.size > 1 else float(abs(err[0]))
    else:
        out["max_heading_error"] = out["rms_heading_error"] = float("nan")
    return out


def simulate_piecewise(model, t: ArrayLike, shape: ShapePath, breaks: ArrayLike, s0: ArrayLike, rtol: float = 1e-8) -> NDArray:
    """:func:`gaitopt.physics.motion.simulate` restarted at every break point of a piecewise shape path.

    The shape paths here are smooth between their knots only (``theta''`` jumps there); one
    integration per piece avoids the step rejections at every kink (5x fewer connection
    evaluations for the tracker's path).  Returns the poses at ``t`` (increasing).

    Examples
    --------
    >>> sw = Swimmer(hydrodynamics="decoupled")
    >>> sp = ShapePath(lambda t: np.array([0.3 * np.sin(t), 0.3 * np.cos(t)]), lambda t: np.array([0.3 * np.cos(t), -0.3 * np.sin(t)]))
    >>> a = simulate_piecewise(sw, [0.0, 1.0, 2.0], sp, [0.5, 1.5], (0, 0, 0))
    >>> b = simulate(sw, [0.0, 1.0, 2.0], sp, rtol=1e-8)
    >>> bool(np.allclose(a, b, atol=1e-6))
    True
    """
    t = np.asarray(t, dtype=float)
    br = np.asarray(breaks, dtype=float)
    br = np.unique(np.concatenate([[t[0]], br[(br > t[0]) & (br < t[-1])], [t[-1]]]))
    out = np.empty((t.size, 3))
    s = np.asarray(s0, dtype=float)
    out[0] = s
    for a, b in zip(br[:-1], br[1:]):
        sel = np.nonzero((t > a) & (t <= b))[0]
        tt = np.unique(np.concatenate([[a], t[sel], [b]]))
        p = simulate(model, tt, shape, s0=s, rtol=rtol)
        out[sel] = p[np.searchsorted(tt, t[sel])]
        s = p[-1]
    return out


def min_clearance(swimmer: Swimmer, theta: NDArray) -> float:
    """Smallest exact link gap along the sampled shapes, minus the required clearance."""
    return float(min(swimmer.min_distance(x) for x in theta) - swimmer.clearance)


# =============================================================================================
# the optimal-control tracker (direct collocation, CasADi + IPOPT)
# =============================================================================================
@dataclass
class TrackerOptions:
    """Options of the optimal tracker (problem file ``[track.optimal]``)."""

    horizon_cycles: float = 3.0
    step_cycles: float = 1.0
    intervals_per_cycle: int = 12
    degree: int = 3
    weight: float = 0.3
    smooth: float = 0.0
    box: float = DEFAULT_BOX
    feedback: bool = False
    max_iter: int = 1000
    tol: float = 1e-6
    margin: float = 0.1
    mu_strategy: str = "monotone"
    check_points: int = 8


class CollocationTracker:
    """One window of the receding-horizon tracker: a built IPOPT solver, reused for every window.

    Direct collocation as in CasADi's direct_collocation.py (collocation polynomials from
    :class:`gaitopt.optimal.ocp.Collocation`): on each of ``n`` intervals of length ``h`` the state
    ``x = (theta1, theta2, theta1', theta2', x, y, beta)`` is the Lagrange polynomial through
    its values at ``tau_0 = 0`` and ``degree`` Legendre points, with one control ``u =
    theta''`` per interval, so the shape path is C1 and piecewise quadratic (a rate-controlled,
    C0 transcription let the shape polynomials swing into colliding shapes between the
    collocation points).  Dynamics ``theta'' = u`` and ``s' = s xi``, ``xi = -A(theta)
    theta'`` (eq. 2.11, se2 conventions).  Cost (Gauss quadrature)

        J = int |theta'|^2 dt + weight int |c(t) - r(t)|^2 dt + smooth int |theta''|^2 dt

    with ``c`` the centroid and ``r`` the desired path; constraints: the box at every
    collocation point and interval end, and clearance + margin for every link pair there and at
    ``check_points`` more shapes inside each interval (the exact quadratic).  Parameters: the
    initial state (with ``free_rate`` its shape and pose only) and the desired positions at the
    collocation points.
    """

    def __init__(self, surrogate, swimmer: Swimmer, n: int, h: float, opts: TrackerOptions, log_file: str | None = None,
                 free_rate: bool = False):
        import casadi as ca

        from gaitopt.optimal.ocp import Collocation

        self.n, self.h, self.opts = int(n), float(h), opts
        d = self.d = int(opts.degree)
        col = self.col = Collocation(d, "legendre")
        fns = surrogate.casadi()
        if "distance" not in fns:
            raise RuntimeError("the optimal tracker needs a surrogate with distance functions (from a table)")
        fA, fdist = fns["A"], fns["distance"]
        l, links = swimmer.l, swimmer.links

        x = ca.MX.sym("x", 7)
        u = ca.MX.sym("u", 2)
        ref = ca.MX.sym("ref", 2)
        th, dth, beta = x[0:2], x[2:4], x[6]
        xi = -ca.mtimes(fA(th), dth)
        cb, sb = ca.cos(beta), ca.sin(beta)
        sdot = ca.vertcat(cb * xi[0] - sb * xi[1], sb * xi[0] + cb * xi[1], xi[2])
        bx = l * (ca.cos(th[0]) - ca.cos(th[1])) / links  # centroid in the body frame (body_centroid)
        by = l * (ca.sin(th[1]) - ca.sin(th[0])) / links
        err = ca.vertcat(x[4] + cb * bx - sb * by, x[5] + sb * bx + cb * by) - ref
        F = ca.Function("F", [x, u, ref], [ca.vertcat(dth, u, sdot), ca.sumsqr(dth), ca.sumsqr(err)])

        Xs = ca.MX.sym("Xs", 7, n + 1)  # interval starts
        Xc = ca.MX.sym("Xc", 7, n * d)  # collocation points
        U = ca.MX.sym("U", 2, n)
        x0 = ca.MX.sym("x0", 7)
        R = ca.MX.sym("R", 2, n * d)
        Urep = ca.horzcat(*[ca.repmat(U[:, k], 1, d) for k in range(n)])  # the control holds over its interval
        fx, Le, Lt = F.map(n * d)(Xc, Urep, R)
        fixed = [0, 1, 4, 5, 6] if free_rate else list(range(7))
        g = [Xs[fixed, 0] - x0[fixed]]
        Cj, Dm = ca.DM(col.C[:, 1:]), ca.DM(col.D)
        for k in range(n):
            Xk = ca.horzcat(Xs[:, k], Xc[:, k * d : (k + 1) * d])
            g.append(ca.reshape(ca.mtimes(Xk, Cj) - h * fx[:, k * d : (k + 1) * d], -1, 1))
            g.append(Xs[:, k + 1] - ca.mtimes(Xk, Dm))
        wq = ca.DM(np.tile(col.B[1:], n)).T
        J = h * (ca.dot(wq, Le) + opts.weight * ca.dot(wq, Lt)) + opts.smooth * h * ca.sumsqr(U)
        self.n_eq = int(sum(gi.shape[0] for gi in g))
        # clearance on a sub-grid of each interval too: theta is exactly quadratic there
        sub = (np.arange(opts.check_points) + 0.5) / opts.check_points * h
        extra = [Xs[0:2, k] + Xs[2:4, k] * si + 0.5 * U[:, k] * si**2 for k in range(n) for si in sub]
        shapes = ca.horzcat(Xs[0:2, 1:], Xc[0:2, :], *extra)
        nd = fdist.size1_out(0)
        gd = ca.reshape(fdist.map(shapes.shape[1])(shapes), -1, 1)
        w = ca.vertcat(ca.reshape(Xs, -1, 1), ca.reshape(Xc, -1, 1), ca.reshape(U, -1, 1))
        p = ca.vertcat(x0, ca.reshape(R, -1, 1))
        ipopt = {"print_level": 0, "max_iter": int(opts.max_iter), "tol": float(opts.tol),
                 "hessian_approximation": "exact", "linear_solver": "mumps", "mu_strategy": opts.mu_strategy,
                 "acceptable_tol": 1e-4, "acceptable_iter": 15}
        if log_file:
            ipopt.update({"output_file": log_file, "file_print_level": 5})
        self.solver = ca.nlpsol("tracker", "ipopt", {"x": w, "p": p, "f": J, "g": ca.vertcat(*g, gd)},
                                {"ipopt": ipopt, "print_time": False})
        m = nd * shapes.shape[1]
        self.lbg = np.concatenate([np.zeros(self.n_eq), np.full(m, swimmer.clearance + opts.margin)])
        self.ubg = np.concatenate([np.zeros(self.n_eq), np.full(m, np.inf)])
        box = np.array([opts.box, opts.box, *[np.inf] * 5])[:, None]
        self.ubx = np.concatenate([np.tile(box, (1, n + 1)).ravel(order="F"), np.tile(box, (1, n * d)).ravel(order="F"),
                                   np.full(2 * n, np.inf)])
        self.lbx = -self.ubx

    def pack(self, Xs: NDArray, Xc: NDArray, U: NDArray) -> NDArray:
        return np.concatenate([Xs.ravel(order="F"), Xc.ravel(order="F"), U.ravel(order="F")])

    def unpack(self, w: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        a = 7 * (self.n + 1)
        b = a + 7 * self.n * self.d
        return (w[:a].reshape((7, self.n + 1), order="F"), w[a:b].reshape((7, self.n * self.d), order="F"),
                w[b:].reshape((2, self.n), order="F"))

    def solve(self, x0: NDArray, ref: NDArray, guess: tuple[NDArray, NDArray, NDArray]) -> dict:
        """Solve one window from state ``x0`` with desired centroid ``ref`` (2, n d)."""
        p = np.concatenate([x0, ref.ravel(order="F")])
        t0 = time.perf_counter()
        sol = self.solver(x0=self.pack(*guess), p=p, lbx=self.lbx, ubx=self.ubx, lbg=self.lbg, ubg=self.ubg)
        stats = self.solver.stats()
        Xs, Xc, U = self.unpack(np.asarray(sol["x"]).ravel())
        g = np.asarray(sol["g"]).ravel()
        viol = float(max(np.max(np.abs(g[: self.n_eq])), np.max(np.maximum(self.lbg[self.n_eq :] - g[self.n_eq :], 0.0), initial=0.0)))
        return {"Xs": Xs, "Xc": Xc, "U": U, "f": float(sol["f"]), "status": stats["return_status"],
                "success": bool(stats["success"]), "iterations": int(stats["iter_count"]), "violation": viol,
                "seconds": time.perf_counter() - t0}


@dataclass
class PiecewiseQuadraticShape:
    """The tracker's shape path: ``theta = th_k + th'_k s + u_k s^2 / 2`` on interval k (C1)."""

    t0: NDArray  # interval start times (n,)
    h: float
    th: NDArray  # (n, 2)
    dth: NDArray  # (n, 2)
    u: NDArray  # (n, 2)

    def _k(self, t):
        t = np.asarray(t, dtype=float)
        k = np.clip(np.floor((t - self.t0[0]) / self.h + 1e-12).astype(int), 0, self.t0.size - 1)
        return k, (t - self.t0[k])[..., None]

    def theta(self, t: ArrayLike) -> NDArray:
        k, s = self._k(t)
        return self.th[k] + self.dth[k] * s + 0.5 * self.u[k] * s**2

    def dtheta(self, t: ArrayLike) -> NDArray:
        k, s = self._k(t)
        return self.dth[k] + self.u[k] * s

    def shape_path(self) -> ShapePath:
        return ShapePath(self.theta, self.dtheta)


def _extended_position(path: DesiredPath, t: NDArray) -> NDArray:
    """``r(t)``, continued past the end along the final tangent at the final speed."""
    t = np.asarray(t, dtype=float)
    T = path.duration
    out = path.position(np.minimum(t, T))
    late = t > T
    if np.any(late):
        out[late] = path.position(T) + (t[late] - T)[:, None] * path.velocity(T)
    return out


def track_optimal(
    path: DesiredPath, surrogate, swimmer: Swimmer, plan: AdiabaticPlan, opts: TrackerOptions, bem=None,
    rtol: float = 1e-8, log: Callable[[str], None] | None = None, ipopt_log: bool = False,
) -> dict:
    """Receding-horizon collocation tracker (:class:`CollocationTracker`), warm-started from the
    adiabatic plan.

    The grid has ``intervals_per_cycle`` intervals per (mean) gait period of the plan.  Windows
    of ``horizon_cycles`` periods (0: the whole path in one problem) start every
    ``step_cycles`` periods and commit that much; the last commits the rest (the desired path
    is continued along its final tangent past the end).  The first window starts from the
    adiabatic method's pose and shape (``plan.start``, ``theta(0)``; the rate is free); each
    next one from the committed state (shape and rate continuous): its pose predicted by the
    surrogate, or with ``opts.feedback`` simulated with ``bem`` (closed loop).  Each window's guess is the stored shape path (the plan, then the
    previous windows' solutions) simulated with the surrogate from the window's start; a window
    that fails is retried with IPOPT's other barrier strategy.  Returns the committed shape
    path and the per-window solver reports.
    """
    import tempfile

    T = path.duration
    period = T / max(plan.cycles(), 1e-9)
    h0 = period / opts.intervals_per_cycle
    N = max(1, int(round(T / h0)))
    h = T / N
    nw = N if opts.horizon_cycles <= 0 else max(1, min(N, int(round(opts.horizon_cycles * opts.intervals_per_cycle))))
    nc = max(1, min(nw, int(round(opts.step_cycles * opts.intervals_per_cycle))))
    starts = [0]
    while starts[-1] + nw < N:
        starts.append(starts[-1] + nc)
    n_pad = starts[-1] + nw
    tmpdir = tempfile.mkdtemp(prefix="gaitopt-track-") if ipopt_log else None
    tmp = Path(tmpdir) / "ipopt.log" if tmpdir else None
    solvers: dict[tuple[bool, str], CollocationTracker] = {}
    log_pos = 0

    def solver(free_rate: bool, mu: str) -> CollocationTracker:
        """Built on first use: the first window leaves the initial rate free; a retry switches mu."""
        nonlocal log_pos
        if (free_rate, mu) not in solvers:
            o = TrackerOptions(**{**opts.__dict__, "mu_strategy": mu})
            solvers[(free_rate, mu)] = CollocationTracker(surrogate, swimmer, nw, h, o, log_file=None if tmp is None else str(tmp),
                                                          free_rate=free_rate)
            log_pos = 0
        return solvers[(free_rate, mu)]

    d = int(opts.degree)
    tau = solver(True, opts.mu_strategy).col.tau
    tk = h * np.arange(n_pad + 1)
    tc = (tk[:-1, None] + h * tau[None, 1:]).ravel()
    ref_all = _extended_position(path, tc).T
    # stored shape, rate and theta'' per interval: the plan's (its rate's differences), replaced
    # window by window by the solutions; each window's guess is that shape path simulated with
    # the surrogate from the window's start state, so the guess follows the dynamics (moving the
    # adiabatic poses onto the desired path instead converged to far worse local minima)
    Gth, Gdth = plan.theta(tk), plan.dtheta(tk)
    GU = np.diff(Gdth, axis=0) / h

    def window_guess(x0: NDArray, k0: int) -> tuple[NDArray, NDArray, NDArray]:
        th, dth, U = Gth[k0 : k0 + nw].copy(), Gdth[k0 : k0 + nw].copy(), GU[k0 : k0 + nw].copy()
        th[0], dth[0] = x0[0:2], x0[2:4]
        seg = PiecewiseQuadraticShape(tk[k0 : k0 + nw], h, th, dth, U)
        tw, tcw = tk[k0 : k0 + nw + 1], tc[k0 * d : (k0 + nw) * d]
        tt = np.unique(np.concatenate([tw, tcw]))
        poses = simulate_piecewise(surrogate, tt, seg.shape_path(), tw[1:-1], x0[4:7], rtol=1e-8)
        at = poses[np.searchsorted(tt, tw)], poses[np.searchsorted(tt, tcw)]
        Xs = np.vstack([seg.theta(tw).T, seg.dtheta(tw).T, at[0].T])
        Xc = np.vstack([seg.theta(tcw).T, seg.dtheta(tcw).T, at[1].T])
        return Xs, Xc, U.T

    x0 = np.concatenate([Gth[0], Gdth[0], plan.start])
    windows, log_text = [], []
    s_actual = np.asarray(plan.start, dtype=float)
    done = 0
    for w_i, k0 in enumerate(starts):
        last = w_i == len(starts) - 1
        guess = window_guess(x0, k0)
        tries = []
        for mu in dict.fromkeys([opts.mu_strategy, "adaptive", "monotone"]):  # a failed window is retried
            res = solver(w_i == 0, mu).solve(x0, ref_all[:, k0 * d : (k0 + nw) * d], guess)
            res["mu_strategy"] = mu
            tries.append(res)
            if tmp is not None and tmp.exists():  # IPOPT appends to (or rewrites) its file on each solve
                text = tmp.read_text()
                new = text[log_pos:] if len(text) >= log_pos else text
                log_pos = len(text)
                log_text.append(f"===== window {w_i + 1}/{len(starts)} (intervals {k0}..{k0 + nw}), mu_strategy {mu} =====\n" + new)
            if res["success"]:
                break
        ok = [r for r in tries if r["success"]]
        res = min(ok, key=lambda r: r["f"]) if ok else min(tries, key=lambda r: (r["violation"], r["f"]))
        Xs = res["Xs"]
        Gth[k0 : k0 + nw + 1], Gdth[k0 : k0 + nw + 1], GU[k0 : k0 + nw] = Xs[0:2].T, Xs[2:4].T, res["U"].T
        commit = (N - k0) if last else nc
        windows.append({k: res[k] for k in ("status", "success", "iterations", "f", "violation", "seconds", "mu_strategy")}
                       | {"start": k0, "committed": commit, "tries": len(tries),
                          "iterations_all_tries": sum(r["iterations"] for r in tries)})
        if log:
            log(f"  optimal window {w_i + 1}/{len(starts)}: {res['status']}, {res['iterations']} it, "
                f"f = {res['f']:.6g}, violation {res['violation']:.1e}, {sum(r['seconds'] for r in tries):.2f} s"
                + (f" ({len(tries)} tries, kept mu_strategy {res['mu_strategy']})" if len(tries) > 1 else ""))
        k1 = k0 + commit
        x0 = Xs[:, commit].copy()
        if opts.feedback and not last and bem is not None:
            seg = PiecewiseQuadraticShape(tk[k0:k1], h, Gth[k0:k1], Gdth[k0:k1], GU[k0:k1])
            tt = np.linspace(tk[k0], tk[k1], 8 * commit + 1)
            s_actual = simulate_piecewise(bem, tt, seg.shape_path(), tk[k0 + 1 : k1], s_actual, rtol=rtol)[-1]
            x0[4:7] = s_actual
        done = k1
        if last:
            break
    assert done == N
    if tmpdir:
        import shutil

        shutil.rmtree(tmpdir, ignore_errors=True)
    shape = PiecewiseQuadraticShape(tk[:N], h, Gth[:N].copy(), Gdth[:N].copy(), GU[:N].copy())
    return {"shape": shape, "windows": windows, "intervals": N, "h": h, "window_intervals": nw, "step_intervals": nc,
            "ipopt_log": "".join(log_text)}


# =============================================================================================
# surrogates
# =============================================================================================
def sampled_surrogate(swimmer: Swimmer, step: float = 0.2, limit: float = 2.9):
    """A small surrogate built directly from Swimmer samples on a regular grid (for tests and
    for swimmers without a table): connection and metric at every node (unchecked), curvature by
    second-order differences of the connection samples, exact pair distances per link pair.
    Decoupled hydrodynamics only (about 10 s at the default step): the coupled BEM cannot
    evaluate overlapping shapes, so use the tables there (:func:`gaitopt.surrogate.tables.get_table`).
    """
    from gaitopt.surrogate.splines import GridSpline, Surrogate

    if swimmer.hydrodynamics != "decoupled":
        raise UserError('track.surrogate = "sampled" needs swimmer.hydrodynamics = "decoupled"; use "table" for the coupled body')

    n = int(round(2 * limit / step)) + 1
    g = np.linspace(-limit, limit, n)
    A = np.empty((n, n, 3, 2))
    M = np.empty((n, n, 2, 2))
    pairs = swimmer.link_pairs()
    dist = np.empty((n, n, len(pairs)))
    for i, a in enumerate(g):
        for j, b in enumerate(g):
            A[i, j] = swimmer.connection([a, b], check=False)
            M[i, j] = swimmer.metric([a, b], check=False)
            dd = swimmer.distances([a, b])
            dist[i, j] = [dd[p] for p in pairs]
    dA1 = np.gradient(A, g, axis=0)
    dA2 = np.gradient(A, g, axis=1)
    gamma = dA1[..., 1] - dA2[..., 0] - se2.bracket(A[..., 0], A[..., 1])
    ds = GridSpline(g, g, dist)
    fd = ds.casadi("distance_spline")
    import casadi as ca

    th = ca.MX.sym("theta", 2)
    fdist = ca.Function("distance", [th], [fd(th)], ["theta"], ["distance"])
    return Surrogate(g, g, A, gamma, M, distance=ds, distance_casadi=fdist, clearance=swimmer.clearance)


def default_surrogate(swimmer: Swimmer):
    """The swimmer's table surrogate (:func:`gaitopt.surrogate.tables.get_table`), or a sampled one when
    the tables module is not available."""
    try:
        from gaitopt.surrogate.tables import get_table
    except ImportError:
        return sampled_surrogate(swimmer), "sampled grid (tables module unavailable)"
    return get_table(swimmer).surrogate(), "table"


# =============================================================================================
# running both methods
# =============================================================================================
@dataclass
class MethodResult:
    """One method's tracking run on the output grid: shapes, rates, BEM poses, metrics."""

    name: str
    t: NDArray
    theta: NDArray
    dtheta: NDArray
    poses: NDArray
    metrics: dict
    info: dict

    @property
    def centroid(self) -> NDArray:
        return self.info["_centroid"]


def run_method(
    name: str, path: DesiredPath, swimmer: Swimmer, shape, start: NDArray, t: NDArray, window: float,
    model=None, rtol: float = 1e-8, predicted_model=None, breaks: ArrayLike = (),
) -> MethodResult:
    """Simulate ``shape`` from ``start`` with ``model`` (default: the swimmer, direct BEM),
    restarting at ``breaks`` (:func:`simulate_piecewise`), and measure it; ``predicted_model``
    (e.g. the surrogate) adds the predicted metrics."""
    model = swimmer if model is None else model
    theta = shape.theta(t)
    dtheta = shape.dtheta(t)
    t0 = time.perf_counter()
    poses = simulate_piecewise(model, t, shape, breaks, start, rtol=rtol)
    sim_s = time.perf_counter() - t0
    metrics = tracking_metrics(path, swimmer, t, theta, dtheta, poses, window)
    metrics["min_clearance"] = min_clearance(swimmer, theta[:: max(1, t.size // 2000)])
    info = {"simulation_seconds": sim_s, "_centroid": body_centroid(swimmer, theta, poses)}
    if predicted_model is not None:
        pp = simulate_piecewise(predicted_model, t, shape, breaks, start, rtol=rtol)
        pm = tracking_metrics(path, swimmer, t, theta, dtheta, pp, window)
        info["predicted"] = {k: pm[k] for k in ("max_error", "rms_error", "final_error")}
    return MethodResult(name, t, theta, dtheta, poses, metrics, info)


# =============================================================================================
# problem files
# =============================================================================================
@dataclass
class TrackProblem:
    """A parsed ``problems/track_*.toml``: swimmer, desired path and method options."""

    name: str
    file: str
    swimmer: Swimmer
    path: DesiredPath
    methods: tuple[str, ...] = METHODS
    samples_per_cycle: int = 48
    rtol: float = 1e-8
    animate: bool = True
    gif_frames: int = 120
    gif_dpi: int = 90
    surrogate: str = "table"
    amplitude: float = 0.5
    fit_points: int = 15
    fit_degree: int = 7
    max_offset: float | None = None
    min_delta_ratio: float = 0.5
    optimal: TrackerOptions = field(default_factory=TrackerOptions)
    description: str = ""


def load_track_problem(file: str | Path) -> TrackProblem:
    """Read and validate a tracking problem file (format: README, "Trajectory tracking").

    Every key is checked (:class:`gaitopt.optimal.problem.SectionReader`): an unknown key, a wrong
    type or an out-of-range value is a one-line :class:`UserError` naming the file and key.

    Examples
    --------
    >>> p = load_track_problem("problems/track_circle.toml")  # doctest: +SKIP
    """
    from gaitopt.optimal.problem import SectionReader, parse_swimmer, read_toml

    fname = str(file)
    doc = read_toml(file)
    top = SectionReader(doc, fname)
    name = top.string("name", Path(file).stem, re.compile(r"^[A-Za-z0-9_.-]+$"), "a name of letters, digits, _ . - is allowed")
    desc = top.string("description", "")
    sw_reader = top.section("swimmer")
    swimmer = parse_swimmer(sw_reader.table, fname)
    path = path_from_config(top.section("path", required=True), fname, Path(file).parent)
    tr = top.section("track")
    top.done()
    prob = TrackProblem(name=name, file=fname, swimmer=swimmer, path=path, description=desc)
    methods = tr.raw("methods", list(METHODS))
    if not (isinstance(methods, list) and methods and all(m in METHODS for m in methods) and len(set(methods)) == len(methods)):
        raise tr.error("methods", methods, f"a non-empty list of distinct methods from {list(METHODS)} is allowed")
    prob.methods = tuple(methods)
    prob.samples_per_cycle = tr.integer("samples_per_cycle", prob.samples_per_cycle, 8, 1000)
    prob.rtol = tr.number("rtol", prob.rtol, 1e-13, 1e-3)
    prob.animate = tr.boolean("animate", prob.animate)
    prob.gif_frames = tr.integer("gif_frames", prob.gif_frames, 2, 2000)
    prob.gif_dpi = tr.integer("gif_dpi", prob.gif_dpi, 20, 300)
    prob.surrogate = tr.choice("surrogate", prob.surrogate, ("table", "sampled"))
    ad = tr.section("adiabatic")
    op = tr.section("optimal")
    tr.done()
    prob.amplitude = ad.number("amplitude", prob.amplitude, 0.0, 1.5, lo_open=True)
    prob.fit_points = ad.integer("fit_points", prob.fit_points, 5, 201)
    prob.fit_degree = ad.integer("fit_degree", prob.fit_degree, 1, 11)
    if prob.fit_degree >= prob.fit_points:
        raise ad.error("fit_degree", prob.fit_degree, f"less than fit_points ({prob.fit_points}) is allowed")
    prob.max_offset = ad.number("max_offset", None, 0.0, 2.9, lo_open=True)
    prob.min_delta_ratio = ad.number("min_delta_ratio", prob.min_delta_ratio, 0.0, 1.0, hi_open=True)
    ad.done()
    o = TrackerOptions()
    o.horizon_cycles = op.number("horizon_cycles", o.horizon_cycles, lo=0.0)
    o.step_cycles = op.number("step_cycles", o.step_cycles, lo=0.0, lo_open=True)
    o.intervals_per_cycle = op.integer("intervals_per_cycle", o.intervals_per_cycle, 4, 200)
    o.degree = op.integer("degree", o.degree, 1, 9)
    o.weight = op.number("weight", o.weight, lo=0.0)
    o.smooth = op.number("smooth", o.smooth, lo=0.0)
    o.box = op.number("box", o.box, 0.0, 2.8, lo_open=True)
    o.margin = op.number("margin", o.margin, lo=0.0)
    o.feedback = op.boolean("feedback", o.feedback)
    o.max_iter = op.integer("max_iter", o.max_iter, 1, 100000)
    o.tol = op.number("tol", o.tol, 0.0, 1.0, lo_open=True, hi_open=True)
    o.mu_strategy = op.choice("mu_strategy", o.mu_strategy, ("monotone", "adaptive"))
    o.check_points = op.integer("check_points", o.check_points, 0, 50)
    op.done()
    if o.horizon_cycles > 0 and o.step_cycles > o.horizon_cycles:
        raise op.error("step_cycles", o.step_cycles, f"at most horizon_cycles ({o.horizon_cycles:g}) is allowed")
    prob.optimal = o
    return prob


# =============================================================================================
# the command
# =============================================================================================
def problem_surrogate(problem: TrackProblem):
    """The surrogate a problem asks for (``track.surrogate``) and a word on where it came from."""
    if problem.surrogate == "sampled":
        return sampled_surrogate(problem.swimmer), "sampled grid"
    return default_surrogate(problem.swimmer)


def problem_fit(problem: TrackProblem, surrogate, source: str = "given") -> FamilyFit:
    """The gait family's fit (eq. 5.2) with the problem's settings, simulated with ``surrogate``."""
    sw = problem.swimmer
    offsets = None
    if problem.max_offset is not None:
        offsets = np.linspace(-problem.max_offset, problem.max_offset, problem.fit_points | 1)
        offsets[offsets.size // 2] = 0.0
        fam = GaitFamily(problem.amplitude)
        for b in (offsets[0], offsets[-1]):
            if not fam.loop_is_valid(sw, b):
                raise config_error(problem.file, "track.adiabatic.max_offset", problem.max_offset,
                                   f"the loop at B = {b:.4g} is not valid for this swimmer; use a smaller offset or leave it out (automatic)")
    return fit_family(surrogate, sw, problem.amplitude, offsets, problem.fit_points, problem.fit_degree,
                      model_name=f"surrogate ({source})", min_delta_ratio=problem.min_delta_ratio)


def sweep_limits(problem: TrackProblem, scales: ArrayLike, surrogate, model=None, log: Callable[[str], None] | None = None) -> list[dict]:
    """The adiabatic method's error on copies of the problem's path scaled by ``scales``.

    Scaling the path by ``f`` divides its curvature by ``f`` at the same speed, so the ratio
    ``delta / R_min`` of the mean displacement per period to the smallest radius of curvature
    sweeps while the gait family stays the same.  ``model`` simulates the motion (default: the
    surrogate, which the fit also uses, so the error is the method's own, not the surrogate's).
    """
    sw = problem.swimmer
    fit = problem_fit(problem, surrogate)
    model = surrogate if model is None else model
    rows = []
    for f in np.asarray(scales, dtype=float):
        path = problem.path.scaled(f)
        plan = plan_adiabatic(path, fit, sw)
        period = path.duration / plan.cycles()
        t = np.linspace(0.0, path.duration, int(math.ceil(plan.cycles() * problem.samples_per_cycle)) + 1)
        r = run_method("adiabatic", path, sw, plan.shape_path(), plan.start, t, period, model=model, rtol=problem.rtol, breaks=plan.t)
        kmax = float(np.max(np.abs(path.curvature(np.linspace(0.0, path.duration, 4001)))))
        row = {"scale": float(f), "min_radius": 1.0 / kmax, "length": path.length(), "cycles": plan.cycles(),
               "delta_mean": path.length() / plan.cycles(), "saturated_fraction": float(np.mean(plan.saturated)),
               **r.metrics}
        row["delta_over_radius"] = row["delta_mean"] / row["min_radius"]
        rows.append(row)
        if log:
            log(f"  scale {f:g}: R_min {row['min_radius']:.4g}, delta/R_min {row['delta_over_radius']:.3g}, "
                f"max error {row['max_error']:.4g}, rms {row['rms_error']:.4g}, heading rms {row['rms_heading_error']:.3g} rad")
    return rows


def solve_track(problem: TrackProblem, surrogate=None, log: Callable[[str], None] | None = None,
                ipopt_log: bool = False, bem=None) -> dict:
    """Run the problem's methods; returns the fit, the plan and a :class:`MethodResult` per method.

    ``surrogate`` (default: the table's, or a sampled one with ``track.surrogate = "sampled"``)
    drives the fit's simulations, the optimal tracker's model and the predicted metrics;
    ``bem`` (default: the problem's swimmer, direct BEM) simulates the reported motion.
    """
    say = log or (lambda s: None)
    sw = problem.swimmer
    bem = sw if bem is None else bem
    timings = {}
    t0 = time.perf_counter()
    if surrogate is None:
        surrogate, src = problem_surrogate(problem)
    else:
        src = "given"
    timings["surrogate"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    fit = problem_fit(problem, surrogate, src)
    timings["fit"] = time.perf_counter() - t0
    kr = fit.kappa_range
    say(f"fit: A = {fit.amplitude:g}, B in [{fit.B_range[0]:.3f}, {fit.B_range[1]:.3f}], kappa in [{kr[0]:.4g}, {kr[1]:.4g}] "
        f"(min radius {1 / max(abs(k) for k in kr):.4g}), delta(0) = {fit.delta_poly(0.0):.4g}, "
        f"forward direction {fit.forward_direction:.4f} rad in the body frame")
    path = problem.path
    T = path.duration
    extra = 0.0
    plan = plan_adiabatic(path, fit, sw)
    period = T / plan.cycles()
    if "optimal" in problem.methods and problem.optimal.horizon_cycles > 0:
        extra = (problem.optimal.horizon_cycles + 1.0) * period
        plan = plan_adiabatic(path, fit, sw, extra_time=extra)
    n_out = int(math.ceil(plan.cycles() * problem.samples_per_cycle)) + 1
    t = np.linspace(0.0, T, max(n_out, 65))
    kap = path.curvature(t)
    sat_frac = float(np.mean(plan.saturated)) if plan.saturated.size else 0.0
    say(f"path: duration {T:.4g}, length {path.length():.4g}, max |kappa| {np.max(np.abs(kap)):.4g}, "
        f"{plan.cycles():.2f} gait cycles, mean displacement per cycle {path.length() / plan.cycles():.4g}"
        + (f"; curvature beyond the family's range {100 * sat_frac:.1f}% of the time" if sat_frac > 0 else ""))
    results: dict[str, MethodResult] = {}
    # the adiabatic plan is the optimal tracker's warm start and start state either way
    if "adiabatic" in problem.methods:
        t0 = time.perf_counter()
        res = run_method("adiabatic", path, sw, plan.shape_path(), plan.start, t, period, model=bem, rtol=problem.rtol,
                         predicted_model=surrogate, breaks=plan.t)
        res.info.update({"cycles": plan.cycles(), "saturated_fraction": sat_frac, "offset": plan.offset(t),
                         "omega": plan.omega(t)})
        timings["adiabatic"] = time.perf_counter() - t0
        results["adiabatic"] = res
        m = res.metrics
        say(f"adiabatic: max error {m['max_error']:.4g}, rms {m['rms_error']:.4g}, effort {m['effort']:.4g} "
            f"(BEM simulation {res.info['simulation_seconds']:.1f} s)")
    if "optimal" in problem.methods:
        t0 = time.perf_counter()
        opt = track_optimal(path, surrogate, sw, plan, problem.optimal, bem=bem, rtol=problem.rtol, log=say, ipopt_log=ipopt_log)
        timings["optimal_solve"] = time.perf_counter() - t0
        shape = opt["shape"]
        fine = np.linspace(0.0, T, max(2001, 64 * opt["intervals"] + 1))
        gap = min_clearance(sw, shape.theta(fine))
        if gap < 0:
            raise UserError(
                f"{problem.file}: the optimal tracker's shapes come {-gap:.3g} closer than the clearance between its "
                "collocation points; raise track.optimal.check_points or intervals_per_cycle, or the margin"
            )
        t0 = time.perf_counter()
        r = run_method("optimal", path, sw, shape.shape_path(), plan.start, t, period, model=bem, rtol=problem.rtol,
                       predicted_model=surrogate, breaks=shape.t0)
        timings["optimal_simulation"] = time.perf_counter() - t0
        r.info.update({k: opt[k] for k in ("windows", "intervals", "h", "window_intervals", "step_intervals")})
        r.info["all_windows_succeeded"] = all(w["success"] for w in opt["windows"])
        r.info["_ipopt_log"] = opt["ipopt_log"]
        results["optimal"] = r
        m = r.metrics
        say(f"optimal: max error {m['max_error']:.4g}, rms {m['rms_error']:.4g}, effort {m['effort']:.4g} "
            f"({len(opt['windows'])} windows, {timings['optimal_solve']:.1f} s)")
    return {"fit": fit, "plan": plan, "results": results, "t": t, "period": period, "timings": timings,
            "surrogate_source": src, "surrogate": surrogate}


def write_outputs(problem: TrackProblem, out: dict, out_dir: str | Path, log: Callable[[str], None] | None = None,
                  summary_only: bool = False) -> dict:
    """Write tracking.json, the per-method gait files, body paths, desired_path.csv, fit.json,
    figures and GIFs into ``out_dir`` (each file atomically); with ``summary_only`` only
    tracking.json (its ``shape_csv`` entries are then null)."""
    import io

    from gaitopt.io.atomic import write_json, write_text

    say = log or (lambda s: None)
    od = Path(out_dir)
    od.mkdir(parents=True, exist_ok=True)
    sw, path, fit = problem.swimmer, problem.path, out["fit"]
    dense = np.linspace(0.0, path.duration, max(out["t"].size, 1001))

    def csv(file: Path, header: str, cols) -> None:
        buf = io.StringIO()
        np.savetxt(buf, np.column_stack(cols), delimiter=",", header=header, comments="", fmt="%.12g")
        write_text(file, buf.getvalue())

    methods = {}
    for name, r in out["results"].items():
        m = methods[name] = {**r.metrics, "shape_csv": None}
        if "predicted" in r.info:
            m["predicted_by_surrogate"] = r.info["predicted"]
        if name == "adiabatic":
            m.update({"cycles": r.info["cycles"], "saturated_fraction": r.info["saturated_fraction"]})
        if name == "optimal":
            m.update({"all_windows_succeeded": r.info["all_windows_succeeded"], "windows": len(r.info["windows"]),
                      "feedback": problem.optimal.feedback})
        if summary_only:
            continue
        info = {"problem": problem.name, "method": name, "swimmer": _swimmer_dict(sw), "metrics": r.metrics,
                "start_pose": out["plan"].start, "poses_from": "direct BEM simulation (gaitopt.physics.motion with the Swimmer)",
                **{k: v for k, v in r.info.items() if not k.startswith("_") and k not in ("offset", "omega")}}
        m["shape_csv"] = write_gait(od, Gait(r.t, r.theta, r.dtheta, r.poses), info, stem=name)["csv"].name
        csv(od / f"{name}_body_path.csv", "t,x,y,x_desired,y_desired", [r.t, r.centroid, path.position(r.t)])
        m["body_path_csv"] = f"{name}_body_path.csv"
    if not summary_only:
        csv(od / "desired_path.csv", "t,x,y,v,kappa,heading",
            [dense, path.position(dense), path.speed(dense), path.curvature(dense), path.tangent_angle(dense)])
        write_json(od / "fit.json", fit.as_dict())
        opt = out["results"].get("optimal")
        if opt is not None and opt.info.get("_ipopt_log"):
            write_text(od / "ipopt.log", opt.info["_ipopt_log"])
            methods["optimal"]["ipopt_log"] = "ipopt.log"
        from gaitopt.plotting.animate import (  # local: matplotlib is slow to import
            animate_tracking,
            figure_fit,
            figure_tracking,
        )

        figure_tracking(od / "tracking.png", problem, out)
        figure_fit(od / "fit.png", fit)
        if problem.animate:
            for name, r in out["results"].items():
                gif = od / f"{name}.gif"
                animate_tracking(gif, sw, path, r.t, r.theta, r.poses, frames=problem.gif_frames, dpi=problem.gif_dpi,
                                 title=f"{problem.name}: {name}")
                methods[name]["gif"] = gif.name
                say(f"wrote {gif} ({gif.stat().st_size / 1e6:.2f} MB)")
    summary = {
        "problem": problem.name, "file": problem.file, "swimmer": _swimmer_dict(sw),
        "length_unit": f"the swimmer's geometry units (semi-major axis a = {sw.a:g})",
        "tracked_point": "centroid of the links",
        "path": {"duration": path.duration, "length": path.length(),
                 "max_abs_curvature": float(np.max(np.abs(path.curvature(dense))))},
        "options": {"amplitude": problem.amplitude, "fit_points": problem.fit_points, "fit_degree": problem.fit_degree,
                    "optimal": dict(problem.optimal.__dict__), "rtol": problem.rtol},
        "fit": {k: v for k, v in fit.as_dict().items() if k != "samples"},
        "period": out["period"], "surrogate": out["surrogate_source"], "timings": out["timings"],
        "methods": methods,
    }
    write_json(od / "tracking.json", summary)
    return summary


def _swimmer_dict(sw: Swimmer) -> dict:
    return {"links": sw.links, "semi_major": sw.a, "aspect_ratio": sw.aspect_ratio, "hinge_gap": sw.hinge_gap,
            "hydrodynamics": sw.hydrodynamics, "clearance": sw.clearance}


def _parse_scales(text: str) -> list[float]:
    try:
        vals = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        vals = []
    if not vals or not all(math.isfinite(v) and v > 0 for v in vals):
        raise UserError(f"--sweep {text!r}: a comma-separated list of positive scale factors (e.g. 0.25,0.5,1,2) is allowed")
    return vals


def _cmd_sweep(args, problem: TrackProblem, out_dir: Path, say) -> int:
    import csv
    import io

    from gaitopt.io.atomic import write_json, write_text
    from gaitopt.plotting.animate import figure_limits

    scales = _parse_scales(args.sweep)
    surrogate, src = problem_surrogate(problem)
    model = problem.swimmer if args.sweep_model == "bem" else surrogate
    say(f"sweep of the path's scale {scales} (adiabatic method, simulated with the {args.sweep_model})")
    rows = sweep_limits(problem, scales, surrogate, model=model, log=say)
    keys = ["scale", "min_radius", "length", "cycles", "delta_mean", "delta_over_radius", "saturated_fraction",
            "max_error", "rms_error", "max_time_error", "rms_time_error", "final_error", "max_heading_error",
            "rms_heading_error", "effort", "min_clearance"]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(keys)
    for r in rows:
        w.writerow([f"{r[k]:.6g}" for k in keys])
    write_text(out_dir / "limits.csv", buf.getvalue())
    write_json(out_dir / "limits.json", {"problem": problem.name, "model": args.sweep_model, "surrogate": src, "rows": rows})
    figure_limits(out_dir / "limits.png", rows, title=f"{problem.name}: adiabatic tracking error vs displacement per period / radius of curvature")
    say(f"wrote {out_dir / 'limits.csv'}, limits.json, limits.png")
    return 0


def _cmd_track(args: argparse.Namespace) -> int:
    problem = load_track_problem(args.problem)
    out_dir = Path(args.out) if args.out else Path("results") / problem.name
    if args.no_animation:
        problem.animate = False
    if args.weight is not None:
        if not (math.isfinite(args.weight) and args.weight >= 0):
            raise UserError(f"--weight {args.weight!r}: a number >= 0 is allowed")
        problem.optimal.weight = float(args.weight)

    def say(s: str) -> None:
        if not args.quiet:
            print(s, flush=True)

    if args.sweep:
        return _cmd_sweep(args, problem, out_dir, say)

    say(f"gaitopt track {problem.file}: {problem.name} ({', '.join(problem.methods)}), output {out_dir}")
    try:
        out = solve_track(problem, log=say, ipopt_log=True)
    except InvalidShapeError as err:
        raise UserError(f"{problem.file}: the planned shapes leave the valid region ({err})") from None
    summary = write_outputs(problem, out, out_dir, log=say, summary_only=args.summary_only)
    for name, m in summary["methods"].items():
        print(f"{name:10s} max error {m['max_error']:9.4g}  rms {m['rms_error']:9.4g}  heading rms {m['rms_heading_error']:.3g} rad  "
              f"effort {m['effort']:9.4g}")
    say(f"wrote {out_dir / 'tracking.json'}")
    return 0


def register_cli(subparsers) -> None:
    """Add ``gaitopt track PROBLEM.toml [--out DIR]``."""
    p = subparsers.add_parser("track", help="follow a planar path: the paper's adiabatic gaits and an optimal tracker")
    p.add_argument("problem", help="tracking problem file (problems/track_*.toml)")
    p.add_argument("--out", help="output folder (default results/<problem name>/)")
    p.add_argument("--no-animation", action="store_true", help="skip the GIFs")
    p.add_argument("--weight", type=float, help="override track.optimal.weight (the tracking term's weight)")
    p.add_argument("--summary-only", action="store_true", help="write tracking.json only")
    p.add_argument("--quiet", action="store_true", help="only the summary lines")
    p.add_argument("--sweep", metavar="SCALES", help="instead: the adiabatic method's error on the path scaled by "
                   "each factor (comma-separated), written to limits.csv/json/png")
    p.add_argument("--sweep-model", choices=("surrogate", "bem"), default="surrogate",
                   help="what simulates the sweep's runs (default: the surrogate the fit uses)")
    p.set_defaults(func=_cmd_track)


if __name__ == "__main__":  # pragma: no cover
    from gaitopt.cli import main

    sys.exit(main(["track", *sys.argv[1:]]))
