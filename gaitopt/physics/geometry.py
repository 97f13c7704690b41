"""Body geometry: rigid elliptical links, the swimmer's link poses as functions of shape, distances.

Conventions (docs/theory.md, "The body"): link 3 is the middle link and carries the body frame
(origin at its centroid, x along its major axis).  Link 1 hinges at ``H1 = (+l, 0)``, link 2
at ``H2 = (-l, 0)``, with ``l = a + hinge_gap``.  Shape angles are measured clockwise:

* link 1: centroid ``H1 + l (cos th1, -sin th1)``, axis angle ``-th1``;
* link 2: centroid ``H2 - l (cos th2, -sin th2)``, axis angle ``-th2``.

So ``th1 = -th2`` is a "C" shape and ``th1 = th2`` an "S" shape (paper section 4).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray


@dataclass(frozen=True)
class Ellipse:
    """A rigid ellipse: semi-axis ``a`` along its own x axis, ``b`` along its y axis.

    Parameters
    ----------
    a, b
        Semi-axes (``a >= b > 0`` is not required; a circle has ``a == b``).
    center
        Centroid in the common frame.
    angle
        Angle of the ellipse's own x axis in the common frame (radians, counterclockwise).

    Examples
    --------
    >>> e = Ellipse(2.0, 1.0)
    >>> round(e.area, 6)
    6.283185
    """

    a: float
    b: float
    center: tuple[float, float] = (0.0, 0.0)
    angle: float = 0.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.a) and np.isfinite(self.b) and self.a > 0 and self.b > 0):
            raise ValueError(f"Ellipse semi-axes must be positive and finite, got a={self.a}, b={self.b}")
        object.__setattr__(self, "center", (float(self.center[0]), float(self.center[1])))
        object.__setattr__(self, "angle", float(self.angle))

    @property
    def area(self) -> float:
        return float(np.pi * self.a * self.b)

    @property
    def zc(self) -> complex:
        """Centroid as a complex number."""
        return complex(self.center[0], self.center[1])

    def mass(self, rho: float = 1.0) -> float:
        """Mass of the solid ellipse of density ``rho``."""
        return rho * self.area

    def moment_of_inertia(self, rho: float = 1.0) -> float:
        """Moment of inertia about the centroid, ``m (a^2 + b^2) / 4``."""
        return self.mass(rho) * (self.a**2 + self.b**2) / 4.0

    def boundary(self, t: ArrayLike) -> NDArray:
        """Boundary points (complex, common frame) at ellipse parameter ``t``."""
        t = np.asarray(t, dtype=float)
        local = self.a * np.cos(t) + 1j * self.b * np.sin(t)
        return self.zc + np.exp(1j * self.angle) * local

    def to_local(self, z: ArrayLike) -> NDArray:
        """Complex points of the common frame expressed in this ellipse's frame."""
        return np.exp(-1j * self.angle) * (np.asarray(z) - self.zc)


def rigid_inertia(e: Ellipse, rho: float = 1.0) -> NDArray:
    """Body inertia ``diag(m, m, J)`` of a solid ellipse in its own frame, (u, v, omega) order."""
    m = e.mass(rho)
    return np.diag([m, m, e.moment_of_inertia(rho)])


# ---------------------------------------------------------------------------------------------
# Swimmer kinematics
# ---------------------------------------------------------------------------------------------


def link_poses(theta: ArrayLike, l: float, links: int = 3) -> NDArray:
    """Poses ``x_j = (x, y, angle)`` of links (1, 2[, 3]) in the body (middle link) frame.

    ``theta`` has shape (..., 2); the result has shape (..., n_links, 3) with rows in the
    order link 1, link 2, link 3 (link 3 only for ``links == 3``, pose zero).
    """
    th = np.asarray(theta, dtype=float)
    t1, t2 = th[..., 0], th[..., 1]
    x1 = np.stack([l + l * np.cos(t1), -l * np.sin(t1), -t1], axis=-1)
    x2 = np.stack([-l - l * np.cos(t2), l * np.sin(t2), -t2], axis=-1)
    rows = [x1, x2]
    if links == 3:
        rows.append(np.zeros_like(x1))
    return np.stack(rows, axis=-2)


def link_velocity_jacobian(l: float, links: int = 3) -> NDArray:
    """``Z`` with ``zeta = Z theta'``: each link's velocity relative to the middle link, own frame.

    Shape (3 n_links, 2).  ``zeta_1 = (0, -l, -1) th1'`` and ``zeta_2 = (0, +l, -1) th2'``
    (rotation about the hinge at ``(-l, 0)`` resp. ``(+l, 0)`` of the link's own frame); the
    middle link has ``zeta_3 = 0``.  It does not depend on the shape.
    """
    Z = np.zeros((3 * links, 2))
    Z[0:3, 0] = [0.0, -l, -1.0]
    Z[3:6, 1] = [0.0, l, -1.0]
    return Z


# ---------------------------------------------------------------------------------------------
# Distances between ellipses
# ---------------------------------------------------------------------------------------------


def point_ellipse_signed_distance(e: Ellipse, z: ArrayLike) -> NDArray:
    """Exact signed distance from points ``z`` (complex, common frame) to ellipse ``e``.

    Positive outside, negative inside.  Closest point by Eberly's method: bisection on the
    Lagrange multiplier, to machine precision, vectorised.
    """
    w = e.to_local(np.asarray(z, dtype=complex))
    a, b = e.a, e.b
    swap = a < b
    x = np.abs(w.imag if swap else w.real)
    y = np.abs(w.real if swap else w.imag)
    if swap:
        a, b = b, a
    inside = (x / a) ** 2 + (y / b) ** 2 < 1.0
    if a == b:  # circle (the bisection below would divide 0 by 0 at its centre)
        return np.hypot(x, y) - a
    # bracket for F(u) = (a x/(u+a^2-b^2))^2 + (b y/u)^2 - 1, decreasing for u > 0, in the
    # shifted multiplier u = t + b^2 so that tiny y (u ~ b y) keeps full relative precision
    c2 = a * a - b * b
    lo = b * y
    hi = np.sqrt(a * a * x * x + b * b * y * y)
    ypos = y > 0
    for _ in range(300):
        mid = 0.5 * (lo + hi)
        f = (a * x / (mid + c2)) ** 2 + np.where(ypos, (b * y / np.where(ypos, mid, 1.0)) ** 2, 0.0) - 1.0
        lo = np.where(f > 0, mid, lo)
        hi = np.where(f > 0, hi, mid)
        if np.all(hi - lo <= 4e-16 * hi):
            break
    u = 0.5 * (lo + hi)
    X = a * a * x / (u + c2)
    Y = np.where(ypos, b * b * y / np.where(ypos, u, 1.0), 0.0)
    # degenerate y = 0 inside the evolute: closest point off the axis
    degenerate = (~ypos) & (x < (a * a - b * b) / a)
    Xd = a * a * x / (a * a - b * b) if a != b else np.zeros_like(x)
    Xd = np.where(degenerate, Xd, 0.0)
    Yd = b * np.sqrt(np.clip(1.0 - (Xd / a) ** 2, 0.0, None))
    X = np.where(degenerate, Xd, X)
    Y = np.where(degenerate, Yd, Y)
    d = np.hypot(x - X, y - Y)
    return np.where(inside, -d, d)


def support(e: Ellipse, n: complex) -> float:
    """Support function ``max_{p in e} Re(conj(n) p)`` for a unit direction ``n`` (complex)."""
    nl = n * np.exp(-1j * e.angle)
    return float((np.conj(n) * e.zc).real + np.hypot(e.a * nl.real, e.b * nl.imag))


def separation_lower_bound(e1: Ellipse, e2: Ellipse, n: complex) -> float:
    """Lower bound on the distance of two convex bodies from the separating direction ``n``."""
    return -support(e2, -n) - support(e1, n)


def _closest_points(e1: Ellipse, e2: Ellipse, samples: int) -> tuple[complex, complex]:
    """Local minimiser of ``|P1(t) - P2(s)|`` from a grid start, by Newton's method."""
    t = 2.0 * np.pi * np.arange(samples) / samples
    P1, P2 = e1.boundary(t), e2.boundary(t)
    D = np.abs(P1[:, None] - P2[None, :])
    i, j = np.unravel_index(int(np.argmin(D)), D.shape)
    x = np.array([t[i], t[j]])
    r1, r2 = np.exp(1j * e1.angle), np.exp(1j * e2.angle)
    for _ in range(50):
        c1, s1, c2, s2 = np.cos(x[0]), np.sin(x[0]), np.cos(x[1]), np.sin(x[1])
        p1 = e1.zc + r1 * (e1.a * c1 + 1j * e1.b * s1)
        p2 = e2.zc + r2 * (e2.a * c2 + 1j * e2.b * s2)
        d1 = r1 * (-e1.a * s1 + 1j * e1.b * c1)
        d2 = r2 * (-e2.a * s2 + 1j * e2.b * c2)
        dd1, dd2 = p1 - e1.zc, p2 - e2.zc  # second derivatives are -(p - centre)
        d = p1 - p2
        g = np.array([2 * (np.conj(d) * d1).real, -2 * (np.conj(d) * d2).real])
        H = np.array(
            [
                [2 * (abs(d1) ** 2 - (np.conj(d) * dd1).real), -2 * (np.conj(d1) * d2).real],
                [-2 * (np.conj(d1) * d2).real, 2 * (abs(d2) ** 2 + (np.conj(d) * dd2).real)],
            ]
        )
        try:
            step = np.linalg.solve(H, g)
            if H[0, 0] <= 0 or np.linalg.det(H) <= 0:
                raise np.linalg.LinAlgError
        except np.linalg.LinAlgError:
            step = 1e-3 * g
        x = x - np.clip(step, -0.5, 0.5)
        if np.max(np.abs(step)) < 1e-15:
            break
    return e1.boundary(x[0]), e2.boundary(x[1])


def ellipse_distance(e1: Ellipse, e2: Ellipse, samples: int = 64) -> float:
    """Signed distance between two ellipses (to machine precision).

    For disjoint ellipses, the minimum Euclidean distance between them: closest points by
    Newton's method from a grid start, certified by the separating-line lower bound (the two
    agree only at the true minimum of two convex bodies).  For overlapping ones (no
    certificate), minus the largest depth of one boundary inside the other, a continuous
    extension through contact.
    """
    p1, p2 = _closest_points(e1, e2, samples)
    ub = abs(p2 - p1)
    if ub > 0:
        lb = separation_lower_bound(e1, e2, (p2 - p1) / ub)
        if ub - lb <= 1e-9 * (1.0 + ub):
            return float(ub)
    return _overlap_depth(e1, e2)


def distance_lower_bound(e1: Ellipse, e2: Ellipse, samples: int = 24) -> float:
    """A cheap certified lower bound on the distance (0 or less when unsure)."""
    t = 2.0 * np.pi * np.arange(samples) / samples
    n = e2.zc - e1.zc
    best = -np.inf
    for direction in (n, *(e2.boundary(t[:: samples // 4]) - e1.zc)):
        if abs(direction) > 0:
            best = max(best, separation_lower_bound(e1, e2, direction / abs(direction)))
    return best


def _overlap_depth(e1: Ellipse, e2: Ellipse, samples: int = 256) -> float:
    """Minus the largest depth of either boundary inside the other ellipse (<= 0)."""
    from scipy.optimize import minimize_scalar

    best = np.inf
    for p, q in ((e1, e2), (e2, e1)):
        t = np.linspace(0.0, 2.0 * np.pi, samples, endpoint=False)
        d = point_ellipse_signed_distance(q, p.boundary(t))
        k = int(np.argmin(d))
        h = 2.0 * np.pi / samples
        res = minimize_scalar(
            lambda s, p=p, q=q: float(point_ellipse_signed_distance(q, p.boundary(np.array([s])))[0]),
            bounds=(t[k] - h, t[k] + h),
            method="bounded",
            options={"xatol": 1e-13},
        )
        best = min(best, float(res.fun), float(d[k]))
    return min(best, 0.0)
