"""Exact signed distances between ellipses, vectorised over many pairs (behind the swimmer's gaps and the distance tables).

The distance of two disjoint ellipses is found from the closest-point conditions (a grid start,
then damped Newton iterations on the two boundary parameters, all pairs at once) and certified
by the separating-line lower bound (the two agree only at the true minimum of two convex
bodies).  Overlapping ellipses get minus the largest depth of one boundary inside the other, a
continuous extension through contact, so the distance is *signed*.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gaitopt.physics.geometry import Ellipse

#: pairs per vectorised block (memory: ``CHUNK * GRID_SAMPLES**2`` complex numbers)
CHUNK = 2048
#: boundary samples per ellipse of the closest-point grid search that starts Newton's method
GRID_SAMPLES = 48
#: finer grid start for the few pairs where Newton from :data:`GRID_SAMPLES` is not certified
RETRY_SAMPLES = 192
#: Newton iterations of the closest-point conditions (quadratic convergence: a handful suffice)
NEWTON_ITERATIONS = 40


def _boundary(a: float, b: float, zc: NDArray, rot: NDArray, t: NDArray) -> NDArray:
    return zc + rot * (a * np.cos(t) + 1j * b * np.sin(t))


def _support(a: float, b: float, zc: NDArray, rot: NDArray, n: NDArray) -> NDArray:
    """Support function ``max_{p in e} Re(conj(n) p)`` of ellipses in unit directions ``n`` (broadcast)."""
    nl = n / rot
    return (np.conj(n) * zc).real + np.hypot(a * nl.real, b * nl.imag)


def _local_signed_distance(a: float, b: float, w: NDArray, iterations: int = 100) -> NDArray:
    """Signed distance of points ``w`` (complex, in the ellipse's own frame) to the ellipse.

    Eberly's method: bisection on the Lagrange multiplier, shifted (``u = t + b^2``) so that tiny
    ``y`` keeps full relative precision, degenerate points on the major axis inside the evolute
    handled apart; a fixed number of steps: 100 reach rounding for any point, 40 give ~1e-10
    (enough to rank samples).
    """
    if a < b:
        a, b, w = b, a, w * -1j
    x, y = np.abs(w.real), np.abs(w.imag)
    inside = (x / a) ** 2 + (y / b) ** 2 < 1.0
    if a == b:  # circle (the bisection would divide 0 by 0 at its centre)
        return np.hypot(x, y) - a
    c2 = a * a - b * b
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
    degenerate = ~ypos & (x < c2 / a)
    Xd = np.where(degenerate, a * a * x / c2, 0.0)
    X = np.where(degenerate, Xd, X)
    Y = np.where(degenerate, b * np.sqrt(np.clip(1.0 - (Xd / a) ** 2, 0.0, None)), Y)
    d = np.hypot(x - X, y - Y)
    return np.where(inside, -d, d)


def point_ellipse_signed_distance(e: Ellipse, z: ArrayLike) -> NDArray:
    """Exact signed distance from points ``z`` (complex, common frame) to ellipse ``e``.

    Parameters
    ----------
    e
        The ellipse.
    z
        Points as complex numbers, any shape.

    Returns
    -------
    ndarray
        Same shape as ``z``: positive outside, negative inside (Eberly's closest point, to
        machine precision).

    Examples
    --------
    >>> point_ellipse_signed_distance(Ellipse(2.0, 1.0), [3.0, 0.5j]).round(12).tolist()
    [1.0, -0.5]
    """
    w = e.to_local(np.asarray(z, dtype=complex))
    return _local_signed_distance(e.a, e.b, w)


def _closest_points(a1, b1, z1, r1, a2, b2, z2, r2, samples: int = GRID_SAMPLES) -> tuple[NDArray, NDArray]:
    """Local minimisers ``(t, s)`` of ``|P1(t) - P2(s)|^2``: grid start, then damped Newton."""
    n = samples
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
        h11 = 2.0 * (np.abs(d1) ** 2 - (np.conj(d) * (p1 - z1)).real)  # second derivatives: -(p - centre)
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


def _certified(a1, b1, z1, r1, a2, b2, z2, r2, t, s) -> tuple[NDArray, NDArray]:
    """Gap ``|P2(s) - P1(t)|`` and whether the separating-line lower bound certifies it as the distance."""
    p1 = _boundary(a1, b1, z1, r1, t)
    p2 = _boundary(a2, b2, z2, r2, s)
    ub = np.abs(p2 - p1)
    n = (p2 - p1) / np.where(ub > 0, ub, 1.0)
    lb = -_support(a2, b2, z2, r2, -n) - _support(a1, b1, z1, r1, n)
    return ub, (ub > 0) & (ub - lb <= 1e-9 * (1.0 + ub))


def _overlap_depth(a1, b1, z1, r1, a2, b2, z2, r2, samples: int = 256, iterations: int = 48) -> NDArray:
    """Minus the largest depth of either boundary inside the other ellipse (<= 0), vectorised.

    Sampled minimum of the signed distance of one boundary to the other ellipse, refined by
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
    """Exact signed distance of many ellipse pairs at once.

    Parameters
    ----------
    a1, b1, a2, b2
        Semi-axes of the first and second ellipse of every pair.
    center1, center2
        Centres as complex numbers.
    angle1, angle2
        Axis angles (radians, counterclockwise); all four arrays broadcast together.
    return_params
        Also return the boundary parameters ``t, s`` of the closest points (``P = centre +
        e^{i angle} (a cos t + i b sin t)``; NaN where the ellipses overlap).

    Returns
    -------
    ndarray
        The broadcast shape of the inputs: the distance for disjoint pairs (closest points by
        Newton's method, certified by the separating-line lower bound; pairs Newton leaves
        uncertified are retried from a finer grid start); minus the overlap depth for
        overlapping ones.

    Examples
    --------
    >>> d = ellipse_distances(2.0, 1.0, 0j, 0.0, 2.0, 1.0, np.array([5 + 0j, 3j]), 0.0)
    >>> np.round(d, 12)
    array([1., 1.])
    """
    z1, q1, z2, q2 = np.broadcast_arrays(
        np.asarray(center1, dtype=complex), np.asarray(angle1, dtype=float),
        np.asarray(center2, dtype=complex), np.asarray(angle2, dtype=float),
    )
    shape = z1.shape
    z1, z2 = z1.ravel(), z2.ravel()
    r1, r2 = np.exp(1j * q1.ravel()), np.exp(1j * q2.ravel())
    out, tt, ss = np.empty(z1.size), np.empty(z1.size), np.empty(z1.size)
    for lo in range(0, z1.size, CHUNK):
        sl = slice(lo, min(lo + CHUNK, z1.size))
        out[sl], tt[sl], ss[sl] = _distances_block(a1, b1, z1[sl], r1[sl], a2, b2, z2[sl], r2[sl])
    out, tt, ss = out.reshape(shape), tt.reshape(shape), ss.reshape(shape)
    return (out, tt, ss) if return_params else out


def _distances_block(a1, b1, z1, r1, a2, b2, z2, r2):
    t, s = _closest_points(a1, b1, z1, r1, a2, b2, z2, r2)
    ub, ok = _certified(a1, b1, z1, r1, a2, b2, z2, r2, t, s)
    out = np.where(ok, ub, np.nan)
    t, s = np.where(ok, t, np.nan), np.where(ok, s, np.nan)
    bad = np.nonzero(~ok)[0]
    if bad.size:
        depth = _overlap_depth(a1, b1, z1[bad], r1[bad], a2, b2, z2[bad], r2[bad])
        out[bad] = depth
        # not overlapping, yet not certified: Newton found a non-global point; retry from a finer grid
        k = bad[depth >= 0.0]
        step = max(1, CHUNK * GRID_SAMPLES**2 // RETRY_SAMPLES**2)
        for lo in range(0, k.size, step):
            kk = k[lo : lo + step]
            args = (a1, b1, z1[kk], r1[kk], a2, b2, z2[kk], r2[kk])
            tk, sk = _closest_points(*args, samples=RETRY_SAMPLES)
            ubk, okk = _certified(*args, tk, sk)
            out[kk] = np.where(okk, ubk, out[kk])
            t[kk], s[kk] = np.where(okk, tk, np.nan), np.where(okk, sk, np.nan)
    return out, t, s


def ellipse_distance(e1: Ellipse, e2: Ellipse) -> float:
    """Signed distance between two :class:`~gaitopt.physics.geometry.Ellipse` objects (:func:`ellipse_distances`).

    Parameters
    ----------
    e1, e2
        The ellipses.

    Returns
    -------
    float
        The minimum Euclidean distance for disjoint ellipses, minus the largest depth of one
        boundary inside the other for overlapping ones.

    Examples
    --------
    >>> round(ellipse_distance(Ellipse(2.0, 1.0), Ellipse(1.0, 1.0, (0.0, 3.0))), 12)
    1.0
    """
    return float(ellipse_distances(e1.a, e1.b, e1.zc, e1.angle, e2.a, e2.b, e2.zc, e2.angle))


def distance_lower_bound(e1: Ellipse, e2: Ellipse, samples: int = 24) -> float:
    """A cheap certified lower bound on the distance of two ellipses (0 or less when unsure).

    Parameters
    ----------
    e1, e2
        The ellipses.
    samples
        Boundary samples of ``e2``; every quarter of them (and the centre line) gives a trial
        separating direction.

    Returns
    -------
    float
        The best separating-line bound over the trial directions.

    Examples
    --------
    >>> distance_lower_bound(Ellipse(2.0, 1.0), Ellipse(2.0, 1.0, (5.0, 0.0))) <= 1.0
    True
    """
    r1, r2 = np.exp(1j * e1.angle), np.exp(1j * e2.angle)
    return float(lower_bounds(e1.a, e1.b, np.array(e1.zc), r1, e2.a, e2.b, np.array(e2.zc), r2, samples))


def lower_bounds(a1: float, b1: float, z1: NDArray, r1: NDArray, a2: float, b2: float, z2: NDArray, r2: NDArray,
                 samples: int = 24) -> NDArray:
    """:func:`distance_lower_bound` of many pairs at once: centroids ``z`` and frame rotations ``r``
    (``exp(i angle)``) as complex arrays of one shape; returns the bounds, of that shape.

    Examples
    --------
    >>> lower_bounds(2.0, 1.0, np.zeros(2, complex), np.ones(2), 2.0, 1.0, np.array([5.0, 3.0 + 0j]), np.ones(2)).round(6).tolist()
    [1.0, -1.0]
    """
    z1, r1, z2, r2 = (np.asarray(v, dtype=complex)[..., None] for v in (z1, r1, z2, r2))
    t = 2.0 * np.pi * np.arange(samples) / samples
    n = np.concatenate(np.broadcast_arrays(z2 - z1, _boundary(a2, b2, z2, r2, t[:: samples // 4]) - z1), axis=-1)
    ok = np.abs(n) > 0
    n = np.where(ok, n / np.where(ok, np.abs(n), 1.0), 1.0)
    lb = -_support(a2, b2, z2, r2, -n) - _support(a1, b1, z1, r1, n)
    return np.max(np.where(ok, lb, -np.inf), axis=-1)
