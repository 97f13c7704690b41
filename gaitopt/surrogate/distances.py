"""Smooth per-pair link distances as functions of the shape, for the optimiser's clearance constraints.

The minimum distance over all link pairs has kinks where the closest pair changes, and it falls
steeply near contact, so a spline of it on the connection grid is poor.  Instead each
constrained pair gets its own smooth spline of its exact signed distance (docs/tables-and-surrogate.md):

* three links: pair (1, 3) depends on ``theta1`` only and pair (2, 3) on ``theta2`` only (1-D
  cubic splines, because link 3 carries the body frame); pair (1, 2) depends on both (bicubic);
* two links: pair (1, 2) only (bicubic).

They are sampled much finer than the connection (the exact distance is cheap: one vectorised
Newton solve of the closest-point conditions over all shapes at once, :func:`ellipse_distances`)
and the distance is *signed*: it continues through contact as minus the overlap depth, exactly
like :func:`gaitopt.physics.geometry.ellipse_distance`, so a spline across contact stays smooth and an
infeasible iterate of the optimiser still sees a gradient pointing back to the valid region.
Constraints are ``distance_ij(theta) >= swimmer.clearance`` for every pair.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import make_interp_spline

from gaitopt.physics.geometry import Ellipse, ellipse_distance, link_poses

#: shapes per vectorised block (memory: ``CHUNK * GRID_SAMPLES**2`` complex numbers)
CHUNK = 2048
#: boundary samples per ellipse of the closest-point grid search that starts Newton's method
GRID_SAMPLES = 48
#: Newton iterations of the closest-point conditions (quadratic convergence: a handful suffice)
NEWTON_ITERATIONS = 40


# ---------------------------------------------------------------------------------------------
# exact signed distance of many ellipse pairs at once
# ---------------------------------------------------------------------------------------------


def _boundary(a: float, b: float, zc: NDArray, rot: NDArray, t: NDArray) -> NDArray:
    return zc + rot * (a * np.cos(t) + 1j * b * np.sin(t))


def _support(a: float, b: float, zc: NDArray, rot: NDArray, n: NDArray) -> NDArray:
    """Support function of ellipses in unit directions ``n`` (all arrays broadcast)."""
    nl = n / rot
    return (np.conj(n) * zc).real + np.hypot(a * nl.real, b * nl.imag)


def _closest_points(a1, b1, z1, r1, a2, b2, z2, r2) -> tuple[NDArray, NDArray]:
    """Local minimisers ``(t, s)`` of ``|P1(t) - P2(s)|^2``: grid start, then damped Newton."""
    n = GRID_SAMPLES
    tg = 2.0 * np.pi * np.arange(n) / n
    P1 = _boundary(a1, b1, z1[:, None], r1[:, None], tg[None, :])
    P2 = _boundary(a2, b2, z2[:, None], r2[:, None], tg[None, :])
    dx = P1.real[:, :, None] - P2.real[:, None, :]
    dy = P1.imag[:, :, None] - P2.imag[:, None, :]
    k = np.argmin((dx * dx + dy * dy).reshape(z1.size, -1), axis=1)
    t, s = tg[k // n], tg[k % n]
    for _ in range(NEWTON_ITERATIONS):
        c1, s1, c2, s2 = np.cos(t), np.sin(t), np.cos(s), np.sin(s)
        p1 = z1 + r1 * (a1 * c1 + 1j * b1 * s1)
        p2 = z2 + r2 * (a2 * c2 + 1j * b2 * s2)
        d1 = r1 * (-a1 * s1 + 1j * b1 * c1)
        d2 = r2 * (-a2 * s2 + 1j * b2 * c2)
        d = p1 - p2
        g1 = 2.0 * (np.conj(d) * d1).real
        g2 = -2.0 * (np.conj(d) * d2).real
        h11 = 2.0 * (np.abs(d1) ** 2 - (np.conj(d) * (p1 - z1)).real)
        h22 = 2.0 * (np.abs(d2) ** 2 + (np.conj(d) * (p2 - z2)).real)
        h12 = -2.0 * (np.conj(d1) * d2).real
        det = h11 * h22 - h12 * h12
        pd = (h11 > 0) & (det > 0)
        safe = np.where(pd, det, 1.0)
        st = np.where(pd, (h22 * g1 - h12 * g2) / safe, 1e-3 * g1)
        ss = np.where(pd, (h11 * g2 - h12 * g1) / safe, 1e-3 * g2)
        st, ss = np.clip(st, -0.5, 0.5), np.clip(ss, -0.5, 0.5)
        t, s = t - st, s - ss
        if max(np.max(np.abs(st)), np.max(np.abs(ss))) < 1e-15:
            break
    return t, s


def _local_signed_distance(a: float, b: float, w: NDArray, iterations: int = 100) -> NDArray:
    """Signed distance of points ``w`` (complex, in the ellipse's own frame) to the ellipse.

    Eberly's method as in :func:`gaitopt.physics.geometry.point_ellipse_signed_distance` (bisection on
    the shifted Lagrange multiplier, degenerate points on the major axis inside the evolute
    handled apart), with a fixed number of steps: 100 reach rounding for any point, 40 give
    ~1e-10 (enough to rank samples).
    """
    if a < b:
        a, b, w = b, a, w * -1j
    x, y = np.abs(w.real), np.abs(w.imag)
    c2 = a * a - b * b
    inside = (x / a) ** 2 + (y / b) ** 2 < 1.0
    ypos = y > 0
    ys = np.where(ypos, y, 1.0)
    lo, hi = b * y, np.sqrt(a * a * x * x + b * b * y * y)
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        f = (a * x / (mid + c2)) ** 2 + np.where(ypos, (b * ys / np.where(ypos, mid, 1.0)) ** 2, 0.0) - 1.0
        pos = f > 0
        lo, hi = np.where(pos, mid, lo), np.where(pos, hi, mid)
    u = 0.5 * (lo + hi)
    X = a * a * x / (u + c2)
    Y = np.where(ypos, b * b * ys / np.where(ypos, u, 1.0), 0.0)
    degenerate = ~ypos & (x < c2 / a) if c2 > 0 else np.zeros(x.shape, bool)
    Xd = np.where(degenerate, a * a * x / np.where(c2 > 0, c2, 1.0), 0.0)
    X = np.where(degenerate, Xd, X)
    Y = np.where(degenerate, b * np.sqrt(np.clip(1.0 - (Xd / a) ** 2, 0.0, None)), Y)
    d = np.hypot(x - X, y - Y)
    return np.where(inside, -d, d)


def _overlap_depth(a1, b1, z1, r1, a2, b2, z2, r2, samples: int = 256, iterations: int = 48) -> NDArray:
    """Minus the largest depth of either boundary inside the other ellipse (<= 0), vectorised.

    Same definition as :func:`gaitopt.physics.geometry.ellipse_distance` uses for overlapping ellipses:
    sampled minimum of the signed distance of one boundary to the other ellipse, refined by
    golden-section search in the boundary parameter (robust where the depth has kinks).
    """
    best = np.zeros(z1.shape)
    tg = np.linspace(0.0, 2.0 * np.pi, samples, endpoint=False)
    h = 2.0 * np.pi / samples
    g = 0.5 * (np.sqrt(5.0) - 1.0)
    one = ((a1, b1, z1, r1), (a2, b2, z2, r2))
    for (ap, bp, zp, rp), (aq, bq, zq, rq) in (one, one[::-1]):

        def sd(t, ap=ap, bp=bp, zp=zp, rp=rp, aq=aq, bq=bq, zq=zq, rq=rq, it=100):
            sh = (-1, 1) if np.ndim(t) == 2 else (-1,)
            pts = _boundary(ap, bp, zp.reshape(sh), rp.reshape(sh), t)
            return _local_signed_distance(aq, bq, (pts - zq.reshape(sh)) / rq.reshape(sh), it)

        d = sd(np.broadcast_to(tg, (z1.size, samples)), it=40)
        k = np.argmin(d, axis=1)
        lo, hi = tg[k] - h, tg[k] + h
        best = np.minimum(best, sd(tg[k]))
        c, e = hi - g * (hi - lo), lo + g * (hi - lo)
        fc, fe = sd(c), sd(e)
        for _ in range(iterations):
            left = fc < fe
            hi = np.where(left, e, hi)
            lo = np.where(left, lo, c)
            cn = np.where(left, hi - g * (hi - lo), e)
            en = np.where(left, c, lo + g * (hi - lo))
            fn = sd(np.where(left, cn, en))
            fc, fe = np.where(left, fn, fe), np.where(left, fc, fn)
            c, e = cn, en
        best = np.minimum(best, np.minimum(fc, fe))
    return best


def ellipse_distances(
    a1: float,
    b1: float,
    center1: ArrayLike,
    angle1: ArrayLike,
    a2: float,
    b2: float,
    center2: ArrayLike,
    angle2: ArrayLike,
    return_params: bool = False,
):
    """Exact signed distance of many ellipse pairs at once (vectorised :func:`~gaitopt.physics.geometry.ellipse_distance`).

    Parameters
    ----------
    a1, b1, a2, b2
        Semi-axes of the first and second ellipse of every pair.
    center1, center2
        Centres as complex numbers, shape (N,).
    angle1, angle2
        Axis angles, shape (N,).
    return_params
        Also return the boundary parameters ``t, s`` of the closest points (``P = centre +
        e^{i angle} (a cos t + i b sin t)``; NaN where the ellipses overlap).

    Returns
    -------
    ndarray (N,)
        The distance for disjoint pairs (closest points by Newton's method, certified by the
        separating-line lower bound); minus the overlap depth for overlapping ones.  Pairs where
        neither applies (Newton stopped at a non-global point) fall back to the scalar
        :func:`~gaitopt.physics.geometry.ellipse_distance`.

    Examples
    --------
    >>> import numpy as np
    >>> d = ellipse_distances(2.0, 1.0, np.array([0j, 0j]), np.zeros(2), 2.0, 1.0, np.array([5 + 0j, 3j]), np.zeros(2))
    >>> np.round(d, 12)
    array([1., 1.])
    """
    z1 = np.asarray(center1, dtype=complex).ravel()
    z2 = np.asarray(center2, dtype=complex).ravel()
    r1 = np.exp(1j * np.asarray(angle1, dtype=float).ravel())
    r2 = np.exp(1j * np.asarray(angle2, dtype=float).ravel())
    out = np.empty(z1.size)
    tt = np.empty(z1.size)
    ss = np.empty(z1.size)
    for lo in range(0, z1.size, CHUNK):
        sl = slice(lo, min(lo + CHUNK, z1.size))
        out[sl], tt[sl], ss[sl] = _distances_block(a1, b1, z1[sl], r1[sl], a2, b2, z2[sl], r2[sl])
    return (out, tt, ss) if return_params else out


def _distances_block(a1, b1, z1, r1, a2, b2, z2, r2):
    t, s = _closest_points(a1, b1, z1, r1, a2, b2, z2, r2)
    p1 = _boundary(a1, b1, z1, r1, t)
    p2 = _boundary(a2, b2, z2, r2, s)
    ub = np.abs(p2 - p1)
    n = (p2 - p1) / np.where(ub > 0, ub, 1.0)
    lb = -_support(a2, b2, z2, r2, -n) - _support(a1, b1, z1, r1, n)
    ok = (ub > 0) & (ub - lb <= 1e-9 * (1.0 + ub))
    out = np.where(ok, ub, np.nan)
    t, s = np.where(ok, t, np.nan), np.where(ok, s, np.nan)
    bad = np.nonzero(~ok)[0]
    if bad.size:
        depth = _overlap_depth(a1, b1, z1[bad], r1[bad], a2, b2, z2[bad], r2[bad])
        out[bad] = depth
        # not overlapping, yet not certified: Newton found a non-global point; use the scalar code
        for k in bad[depth >= 0.0]:
            e1 = Ellipse(a1, b1, (z1[k].real, z1[k].imag), np.angle(r1[k]))
            e2 = Ellipse(a2, b2, (z2[k].real, z2[k].imag), np.angle(r2[k]))
            out[k] = ellipse_distance(e1, e2)
    return out, t, s


def radius_of_curvature(a: float, b: float, t: ArrayLike) -> NDArray:
    """Radius of curvature of the ellipse ``(a cos t, b sin t)`` at parameter ``t``."""
    t = np.asarray(t, dtype=float)
    return (a * a * np.sin(t) ** 2 + b * b * np.cos(t) ** 2) ** 1.5 / (a * b)


def pair_distances(swimmer, theta: ArrayLike, pair: tuple[int, int], return_radius: bool = False):
    """Exact signed distance of links ``pair = (i, j)`` (1-based) at many shapes.

    ``theta`` has shape (..., 2); the result has shape (...).  Agrees with
    ``swimmer.distances(theta)[pair]`` (tests/surrogate/test_distances.py).  With ``return_radius``, also
    the radii of curvature of both boundaries at the closest points (NaN where the links
    overlap), the length scales on which the gap changes shape near contact.

    Examples
    --------
    >>> from gaitopt import Swimmer
    >>> sw = Swimmer()
    >>> round(float(pair_distances(sw, [0.0, 0.0], (1, 3))), 9)
    4.0
    """
    th = np.asarray(theta, dtype=float)
    if th.shape[-1:] != (2,):
        raise ValueError(f"theta must have shape (..., 2), got {th.shape}")
    i, j = pair
    if (i, j) not in swimmer.link_pairs():
        raise ValueError(f"pair {pair} is not a constrained pair of this swimmer: {swimmer.link_pairs()}")
    poses = link_poses(th.reshape(-1, 2), swimmer.l, swimmer.links)
    pi, pj = poses[:, i - 1], poses[:, j - 1]
    a, b = swimmer.a, swimmer.b
    d, t, s = ellipse_distances(
        a, b, pi[:, 0] + 1j * pi[:, 1], pi[:, 2], a, b, pj[:, 0] + 1j * pj[:, 1], pj[:, 2], return_params=True
    )
    if return_radius:
        shape = th.shape[:-1]
        return d.reshape(shape), radius_of_curvature(a, b, t).reshape(shape), radius_of_curvature(a, b, s).reshape(shape)
    return d.reshape(th.shape[:-1])


def min_distance(swimmer, theta: ArrayLike) -> NDArray:
    """Smallest exact signed pair distance at shapes ``(..., 2)``, vectorised (:func:`pair_distances`).

    Examples
    --------
    >>> from gaitopt import Swimmer
    >>> sw = Swimmer()
    >>> bool(abs(min_distance(sw, [0.3, -0.2]) - sw.min_distance([0.3, -0.2])) < 1e-9)
    True
    """
    th = np.asarray(theta, dtype=float)
    return np.min(np.stack([pair_distances(swimmer, th, p) for p in swimmer.link_pairs()]), axis=0)


# ---------------------------------------------------------------------------------------------
# smooth pair-distance functions (numpy and CasADi faces of the same splines)
# ---------------------------------------------------------------------------------------------


def pair_variables(links: int, pair: tuple[int, int]) -> tuple[int, ...]:
    """Shape variables a pair's distance depends on: (0,) for (1,3), (1,) for (2,3), else (0, 1)."""
    if links == 3 and pair == (1, 3):
        return (0,)
    if links == 3 and pair == (2, 3):
        return (1,)
    return (0, 1)


@dataclass
class Spline1D:
    """Cubic interpolating spline of samples ``y`` at increasing ``x`` (not-a-knot ends)."""

    x: NDArray
    y: NDArray

    def __post_init__(self) -> None:
        self.x = np.asarray(self.x, dtype=float)
        self.y = np.asarray(self.y, dtype=float)
        self._sp = make_interp_spline(self.x, self.y, k=3)

    def __call__(self, x: ArrayLike, nu: int = 0) -> NDArray:
        return self._sp(np.asarray(x, dtype=float), nu=nu)

    def casadi(self, name: str):
        """A CasADi Function ``x (1x1) -> 1x1`` evaluating the same B-spline."""
        import casadi as ca

        return ca.Function.bspline(name, [self._sp.t.tolist()], np.asarray(self._sp.c).tolist(), [3], 1, {})


class PairDistances:
    """The smooth signed distances of all constrained link pairs of a swimmer.

    Parameters
    ----------
    pairs
        The pairs, in the order of the output (``Swimmer.link_pairs()``).
    splines
        One per pair: a :class:`Spline1D` of ``theta1`` or ``theta2`` (``variables`` ``(0,)`` or
        ``(1,)``) or a :class:`gaitopt.surrogate.splines.GridSpline` of both (``(0, 1)``).
    variables
        The shape variables each pair depends on (:func:`pair_variables`).

    Calling the object with ``theta`` of shape (..., 2) returns shape (..., npairs);
    :meth:`casadi` gives the CasADi Function ``theta (2x1) -> (npairs x 1)``.
    """

    def __init__(self, pairs, splines, variables) -> None:
        self.pairs = [tuple(p) for p in pairs]
        self.splines = list(splines)
        self.variables = [tuple(v) for v in variables]
        self._casadi = None

    def __call__(self, theta: ArrayLike) -> NDArray:
        th = np.asarray(theta, dtype=float)
        cols = []
        for sp, var in zip(self.splines, self.variables):
            cols.append(sp(th[..., var[0]]) if len(var) == 1 else sp(th)[..., 0])
        return np.stack(cols, axis=-1)

    def gradient(self, theta: ArrayLike) -> NDArray:
        """``d distance / d theta``, shape (..., npairs, 2)."""
        th = np.asarray(theta, dtype=float)
        out = np.zeros(th.shape[:-1] + (len(self.pairs), 2))
        for k, (sp, var) in enumerate(zip(self.splines, self.variables)):
            if len(var) == 1:
                out[..., k, var[0]] = sp(th[..., var[0]], nu=1)
            else:
                out[..., k, 0] = sp(th, dx=1)[..., 0]
                out[..., k, 1] = sp(th, dy=1)[..., 0]
        return out

    def casadi(self):
        """CasADi Function ``distance``: ``theta (2x1) -> (npairs x 1)`` signed pair distances."""
        if self._casadi is None:
            import casadi as ca

            th = ca.MX.sym("theta", 2)
            rows = []
            for (i, j), sp, var in zip(self.pairs, self.splines, self.variables):
                f = sp.casadi(f"d{i}{j}_spline")
                rows.append(f(th[var[0]]) if len(var) == 1 else f(th))
            self._casadi = ca.Function("distance", [th], [ca.vertcat(*rows)], ["theta"], ["distance"])
        return self._casadi
