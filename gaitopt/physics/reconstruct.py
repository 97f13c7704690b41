"""Lie-group quadrature of the driven reconstruction equation ``s' = s xi``, ``xi = -A(theta) theta'`` (eqs. 2.9-2.11), with error control.

The body velocity ``xi(t)`` depends on the shape path only, never on the pose, so the pose is a
product of exponentials that needs no ODE solver:

1. **The connection along the path.**  ``a(t) = A(theta(t))`` is smooth in ``t``; it is
   represented by piecewise Chebyshev interpolants (:class:`ConnectionAlongPath`) at
   Chebyshev-Lobatto points.  The last three Chebyshev coefficients, times ``|theta'|``,
   estimate the error of ``xi``; a segment above its budget doubles its degree (the points
   nest: every sample is reused), and past :data:`MAX_DEGREE` it is bisected.  Doubling is
   preferred to bisecting because a bisected segment restarts with new points: along a cubic
   spline through samples (third derivative jumping at every knot, the coefficients decaying
   only algebraically) a few segments of high degree need the fewest evaluations.  All
   connection evaluations of a refinement round are one batched ``model.connection`` call, so
   a direct-BEM integration costs a few dozen to a few hundred BEM solves.
2. **Magnus steps.**  On every step ``xi`` (from the interpolant and the exact ``theta'``) is
   evaluated at the three Gauss-Legendre points and the sixth-order Magnus integrator of
   Blanes, Casas & Ros (BIT 40, 2000; Blanes et al., Phys. Rep. 470, 2009, sec. 5.4) gives
   ``s(t + h) = s(t) exp(Omega)``.  Step doubling (one step against two half steps) estimates
   the local error; steps above their share of the tolerance are halved; the more accurate
   half-step result is kept.  Steps never cross an output time or a break of the path (e.g. a
   spline knot), so the order is not lost at kinks.

The accuracy is relative to the motion: each translation component's error is at most
``rtol * Sxy + atol`` and the heading's at most ``rtol * min(Sb, 1) + atol``, with ``Sxy`` and
``Sb`` the distance travelled and the angle turned (``int |(u, v)| dt`` and ``int |omega| dt``).
The budget is shared: :data:`CONNECTION_SHARE` (0.8) to the connection along the path (the stage
that costs connection evaluations), 0.1 to the Magnus steps, and 0.1 to the connection model's
own error (for the BEM: :func:`bem_tolerance`).  The error estimates are conservative: on the
rotate_pi4 gait at ``rtol = 1e-6`` the final pose is within 2e-7 of a DOP853 reference although
the translation budget is 2e-5 (docs/benchmarks.md, "The direct-BEM verification").
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.polynomial.chebyshev import chebval
from numpy.typing import NDArray
from scipy.fft import dct

from gaitopt.physics import se2

#: the tightest BEM tolerance :func:`bem_tolerance` asks for (the BEM's term-count rule is
#: calibrated from 1e-6 to 1e-12: docs/physics.md)
MIN_BEM_TOL = 1e-12


class IntegrationError(RuntimeError):
    """The requested accuracy was not reached within :data:`MAX_EVALUATIONS` connection evaluations
    or :data:`MAX_STEPS` Magnus steps (a path too rough for the tolerance)."""


#: Gauss-Legendre points on [0, 1] (three of them: Magnus order six)
GAUSS3 = 0.5 + np.array([-1.0, 0.0, 1.0]) * np.sqrt(15.0) / 10.0
#: Chebyshev degree a segment of the connection along the path starts with, and the most it may reach
DEGREE = 8
MAX_DEGREE = 128
#: segments the connection along the path starts with
SEGMENTS = 16
#: most connection evaluations one integration may use before it gives up
MAX_EVALUATIONS = 20000
#: a segment whose error times length is below this share of the whole budget is accepted as it is
FLOOR_SHARE = 1e-4
#: most Magnus steps
MAX_STEPS = 2_000_000
#: share of the error budget given to the connection along the path; 0.1 goes to the Magnus steps
#: (which cost no connection evaluations) and 0.1 to the model (:func:`bem_tolerance`)
CONNECTION_SHARE = 0.8
#: share of the error budget given to the Magnus steps
STEP_SHARE = 0.1


def bem_tolerance(rtol: float) -> float:
    """The BEM tolerance a reconstruction to ``rtol`` needs: ``rtol / 2``, at least :data:`MIN_BEM_TOL`.

    The BEM's relative added-mass error stays below 0.2 of its ``tol`` (docs/physics.md), and the
    pose error it causes is about that relative error of the motion: ``0.1 rtol``, the share of
    the budget left after :data:`CONNECTION_SHARE` and the Magnus steps' 0.1.

    Examples
    --------
    >>> bem_tolerance(1e-6)
    5e-07
    """
    return max(0.5 * float(rtol), MIN_BEM_TOL)


def magnus6(xi: NDArray, h: NDArray) -> NDArray:
    """Sixth-order Magnus step for ``s' = s xi`` from ``xi`` at the 3 Gauss points: ``Omega (n, 3)``.

    ``xi`` has shape (n, 3, 3) (step, Gauss point, twist), ``h`` shape (n,).  The formula is the
    one for ``Y' = B Y``, applied to ``Y = s^-1`` (``B = -xi``): ``s(t + h) = s(t) exp(Omega)``.

    Examples
    --------
    >>> xi = np.tile([1.0, 0.0, 0.5], (1, 3, 1))        # constant twist: Omega = h xi
    >>> (magnus6(xi, np.array([2.0])) + 0.0).tolist()
    [[2.0, 0.0, 1.0]]
    """
    b = -np.asarray(xi, dtype=float) * np.asarray(h, dtype=float)[:, None, None]
    a1 = b[:, 1]
    a2 = np.sqrt(15.0) / 3.0 * (b[:, 2] - b[:, 0])
    a3 = 10.0 / 3.0 * (b[:, 2] - 2.0 * b[:, 1] + b[:, 0])
    c1 = se2.bracket(a1, a2)
    c2 = -se2.bracket(a1, 2.0 * a3 + c1) / 60.0
    return -(a1 + a3 / 12.0 + se2.bracket(-20.0 * a1 - a3 + c1, a2 + c2) / 240.0)


def compose_steps(s0: NDArray, steps: NDArray) -> NDArray:
    """Poses ``s_k = s0 g_1 ... g_k`` (k = 0..n) of consecutive step poses ``g`` (n, 3), vectorised.

    Examples
    --------
    >>> compose_steps(np.zeros(3), np.array([[1.0, 0.0, np.pi / 2], [1.0, 0.0, 0.0]])).round(12).tolist()
    [[0.0, 0.0, 0.0], [1.0, 0.0, 1.570796326795], [1.0, 1.0, 1.570796326795]]
    """
    s0 = np.asarray(s0, dtype=float)
    beta = s0[2] + np.concatenate([[0.0], np.cumsum(steps[:, 2])])
    dx, dy = se2.rotate(beta[:-1], steps[:, 0], steps[:, 1])
    x = s0[0] + np.concatenate([[0.0], np.cumsum(dx)])
    y = s0[1] + np.concatenate([[0.0], np.cumsum(dy)])
    return np.stack([x, y, beta], axis=-1)


def magnus_poses(xi: Callable[[NDArray], NDArray], grid: NDArray, s0=(0.0, 0.0, 0.0)) -> NDArray:
    """Poses at the points of ``grid`` by one sixth-order Magnus step per interval (no error control).

    ``xi`` maps times (m,) to twists (m, 3).  The building block of :func:`reconstruct`; alone
    it shows the order (error ~ h^6).

    Examples
    --------
    >>> p = magnus_poses(lambda t: np.tile([1.0, 0.0, 1.0], (t.size, 1)), np.linspace(0.0, np.pi, 3))
    >>> (p[-1].round(10) + 0.0).tolist()    # a half circle of radius 1
    [0.0, 2.0, 3.1415926536]
    """
    grid = np.asarray(grid, dtype=float)
    h = np.diff(grid)
    t = grid[:-1, None] + h[:, None] * GAUSS3
    om = magnus6(xi(t.ravel()).reshape(h.size, 3, 3), h)
    return compose_steps(np.asarray(s0, dtype=float), se2.exp(om))


@dataclass
class ConnectionAlongPath:
    """``a(t) = A(theta(t))`` on ``[t0, t1]`` as piecewise Chebyshev series, refined to a budget.

    Built by :meth:`fit`; call it with times (m,) to get connections (m, 3, 2).

    Attributes
    ----------
    edges : ndarray
        Segment ends, increasing.
    coefficients : list of ndarray
        Chebyshev coefficients (degree + 1, 3, 2) of each segment.
    evaluations : int
        Connection evaluations used.
    scales : ndarray (2,)
        Distance travelled and angle turned, ``int |(u, v)| dt`` and ``int |omega| dt``.
    """

    edges: NDArray
    coefficients: list
    evaluations: int
    scales: NDArray

    @classmethod
    def fit(cls, model, path, t0: float, t1: float, rtol: float, atol: float, progress=None) -> ConnectionAlongPath:
        """Sample ``model.connection`` along ``path`` until ``xi``'s error meets half the budget.

        ``path`` offers ``theta_at(t)`` and ``dtheta_at(t)`` for times (m,)
        (:class:`gaitopt.physics.motion.ShapePath`).  A segment's error is estimated by the
        last three Chebyshev coefficients of its interpolant times ``max |theta'|``; a segment
        that misses its budget doubles its degree (the Chebyshev-Lobatto points nest, so every
        sample is reused) up to :data:`MAX_DEGREE`, then is bisected.  ``progress`` (optional) is
        called with the fraction of ``[t0, t1]`` resolved after each round.
        """
        evaluate = _Evaluations(model, path, rtol)
        pending = [(float(a), float(b), DEGREE) for a, b in _pairs(np.linspace(t0, t1, SEGMENTS + 1))]
        done: dict[float, tuple[float, NDArray]] = {}
        tol = None
        while pending:
            tt = [0.5 * (a + b) + 0.5 * (b - a) * np.cos(np.pi * np.arange(n, -1, -1) / n) for a, b, n in pending]
            for (a, b, _), x in zip(pending, tt):
                x[0], x[-1] = a, b  # exact ends, shared with the neighbours
            flat = np.concatenate(tt)
            A, dth = evaluate(flat), path.dtheta_at(flat)
            if tol is None:  # the motion's scales from the first samples (rough, for the budget only)
                xi = -np.einsum("kij,kj->ki", A, dth)
                speed = np.stack([np.linalg.norm(xi[:, :2], axis=-1), np.abs(xi[:, 2])], axis=-1)
                ends = np.cumsum([x.size for x in tt])
                scales = sum(np.trapezoid(speed[i - x.size : i], x, axis=0) for x, i in zip(tt, ends))
                tol = CONNECTION_SHARE * _tolerances(scales, rtol, atol) / (t1 - t0)
            nxt, i = [], 0
            for a, b, n in pending:
                c = _chebyshev(A[i : i + n + 1])
                tail = np.abs(c[-3:]).sum(axis=0) @ np.abs(dth[i : i + n + 1]).max(axis=0)  # bound on |xi| error
                i += n + 1
                # met, or so short that its whole contribution, error times length, is negligible
                # (a segment around a kink or jump of the model, which no degree resolves)
                small = np.all(tail * (b - a) <= FLOOR_SHARE * tol[[0, 0, 1]] * (t1 - t0))
                if (tail[:2].max() <= tol[0] and tail[2] <= tol[1]) or small:
                    done[a] = (b, c)
                elif n < MAX_DEGREE:
                    nxt.append((a, b, 2 * n))
                else:
                    m = 0.5 * (a + b)
                    nxt += [(a, m, DEGREE), (m, b, DEGREE)]
            pending = nxt
            if progress is not None:
                progress(1.0 - sum(b - a for a, b, _ in pending) / (t1 - t0))
        starts = sorted(done)
        edges = np.array(starts + [done[starts[-1]][0]])
        return cls(edges, [done[a][1] for a in starts], evaluate.count, scales)

    def __call__(self, t: NDArray) -> NDArray:
        t = np.asarray(t, dtype=float)
        k = np.clip(np.searchsorted(self.edges, t, side="right") - 1, 0, len(self.coefficients) - 1)
        out = np.empty(t.shape + self.coefficients[0].shape[1:])  # (..., 3, n_shape)
        for j in np.unique(k):
            sel = k == j
            a, b = self.edges[j], self.edges[j + 1]
            out[sel] = np.moveaxis(chebval((2.0 * t[sel] - a - b) / (b - a), self.coefficients[j]), -1, 0)
        return out


class _Evaluations:
    """``model.connection`` along the path, once per time, batched, counted and capped."""

    def __init__(self, model, path, rtol: float) -> None:
        self.model, self.path, self.rtol = model, path, rtol
        self.cache: dict[float, NDArray] = {}
        self.count = 0

    def __call__(self, ts: NDArray) -> NDArray:
        new = np.array(sorted({float(t) for t in ts} - self.cache.keys()))
        if new.size:
            self.count += new.size
            if self.count > MAX_EVALUATIONS:
                raise IntegrationError(
                    f"integration failed: rtol {self.rtol:g} not reached with {MAX_EVALUATIONS} connection evaluations"
                )
            A = np.asarray(self.model.connection(self.path.theta_at(new)), dtype=float)
            A = np.broadcast_to(A, (new.size,) + A.shape[-2:])  # a constant model may answer one matrix
            self.cache.update(zip(new.tolist(), A))
        return np.stack([self.cache[float(t)] for t in ts])


def reconstruct(
    model, path, t: NDArray, s0=(0.0, 0.0, 0.0), rtol: float = 1e-10, atol: float = 1e-12, progress=None
) -> tuple[NDArray, dict]:
    """Poses ``(x, y, beta)`` at the times ``t`` for ``s' = s xi``, ``xi = -A(theta) theta'`` (eq. 2.11).

    Parameters
    ----------
    model
        Anything with ``.connection(theta (m, 2)) -> (m, 3, 2)``.
    path
        Offers ``theta_at(t)``, ``dtheta_at(t)`` for times (m,) and ``breaks`` (times where it is
        not smooth, or None): a :class:`gaitopt.physics.motion.ShapePath`.
    t
        Output times, strictly increasing.
    s0, rtol, atol
        Initial pose and the accuracy (module docstring).
    progress
        Optional callable, given the fraction of the time span whose connection is resolved.

    Returns
    -------
    poses : ndarray (len(t), 3)
    info : dict
        ``evaluations`` (connection calls), ``segments``, ``steps``, ``scales``.

    Examples
    --------
    >>> from gaitopt import Swimmer
    >>> from gaitopt.physics.motion import loop46
    >>> poses, info = reconstruct(Swimmer(hydrodynamics="decoupled"), loop46(), np.array([0.0, 2 * np.pi]), rtol=1e-8)
    >>> round(float(poses[-1, 2]), 6), info["evaluations"] < 300
    (0.772774, True)
    """
    t = np.asarray(t, dtype=float)
    t0, t1 = float(t[0]), float(t[-1])
    conn = ConnectionAlongPath.fit(model, path, t0, t1, rtol, atol, progress)
    tol = STEP_SHARE * _tolerances(conn.scales, rtol, atol) / (t1 - t0)
    breaks = np.asarray([] if path.breaks is None else path.breaks, dtype=float)
    grid = np.unique(np.concatenate([t, breaks[(breaks > t0) & (breaks < t1)], conn.edges]))
    a, b = grid[:-1], grid[1:]
    done_a, done_g = [], []
    nsteps = 0
    while a.size:
        h = b - a
        nodes = np.concatenate([a[:, None] + h[:, None] * GAUSS3, a[:, None] + 0.5 * h[:, None] * np.r_[GAUSS3, 1.0 + GAUSS3]], axis=1)
        xi = -np.einsum("kij,kj->ki", conn(nodes.ravel()), path.dtheta_at(nodes.ravel())).reshape(h.size, 9, 3)
        one = se2.exp(magnus6(xi[:, :3], h))
        g1, g2 = se2.exp(magnus6(xi[:, 3:6], 0.5 * h)), se2.exp(magnus6(xi[:, 6:], 0.5 * h))
        two = np.stack([*(g1[:, :2].T + se2.rotate(g1[:, 2], g2[:, 0], g2[:, 1])), g1[:, 2] + g2[:, 2]], axis=-1)
        diff = np.abs(two - one)
        err = np.stack([diff[:, :2].max(axis=1), diff[:, 2]], axis=-1)
        ok = np.all(err <= tol * h[:, None], axis=1) | np.all(err <= 1e-4 * tol * (t1 - t0), axis=1)
        m = 0.5 * (a + b)
        done_a += [a[ok], m[ok]]
        done_g += [g1[ok], g2[ok]]
        nsteps += 2 * int(ok.sum())
        if nsteps > MAX_STEPS:
            raise IntegrationError(f"integration failed: rtol {rtol:g} not reached with {MAX_STEPS} Magnus steps")
        a, b = np.concatenate([a[~ok], m[~ok]]), np.concatenate([m[~ok], b[~ok]])
    starts = np.concatenate(done_a)
    order = np.argsort(starts)
    poses = compose_steps(np.asarray(s0, dtype=float), np.concatenate(done_g)[order])
    idx = np.searchsorted(np.r_[starts[order], t1], t)
    info = {"evaluations": conn.evaluations, "segments": len(conn.coefficients), "steps": nsteps, "scales": conn.scales.tolist()}
    return poses[idx], info


def _chebyshev(values: NDArray) -> NDArray:
    """Chebyshev coefficients of the interpolant through values at the Chebyshev-Lobatto points
    ``cos(pi j / n)``, given in increasing order of the point (``j = n .. 0``)."""
    n = values.shape[0] - 1
    c = dct(values[::-1], type=1, axis=0) / n
    c[0] *= 0.5
    c[-1] *= 0.5
    return c


def _pairs(edges: NDArray):
    return zip(edges[:-1], edges[1:])


def _tolerances(scales: NDArray, rtol: float, atol: float) -> NDArray:
    """Absolute error budgets (translation, heading) from the motion scales (module docstring)."""
    sxy, sb = scales
    return np.array([rtol * sxy + atol, rtol * min(sb, 1.0) + atol])
