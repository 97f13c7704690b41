"""Curvature enclosed by a closed shape loop (Stokes' theorem, Theorem 3.1), the motion it predicts, and loop clearance.

The net rotation of a closed shape loop is the curvature it encloses (Theorem 3.1, eq. 3.5):
with ``s' = s xi`` and ``xi = -A(theta) theta'`` (eq. 2.9-2.11),

    beta = -oint A_omega . dtheta = -iint_C gamma_omega dtheta1 dtheta2        (3.2, 3.5)

for a counter-clockwise loop bounding C, so a *clockwise* loop turns the body by
``+iint gamma_omega``.  :func:`enclosed_curvature` evaluates the signed (counter-clockwise
positive, winding-number weighted) integral of any component of the curvature (eq. 4.2) on a
surrogate; :func:`predicted_motion` adds the first Magnus term (4.7); :func:`loop_clearance`
says whether a loop stays among the valid shapes of the table.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gaitopt.inspection.loops import LOOP_SAMPLES, LoopGait, loop_samples
from gaitopt.physics.model import ConnectionModel

#: index of each curvature / twist component in (u, v, omega) order
COMPONENTS = {"u": 0, "v": 1, "omega": 2}
#: Gauss-Legendre points per table cell for the theta1-antiderivative of gamma (exact for cubics)
_GAUSS = np.polynomial.legendre.leggauss(3)


def _grid_nodes(surrogate) -> NDArray:
    g = getattr(surrogate, "theta1", None)
    return np.asarray(g, dtype=float) if g is not None else np.linspace(-math.pi, math.pi, 61)


def _gauss(lo: NDArray, length: NDArray, theta2: NDArray, surrogate) -> NDArray:
    """``int_lo^{lo+length} gamma(s, theta2) ds`` (all components) by 3-point Gauss-Legendre."""
    xg, wg = _GAUSS
    s = lo[..., None] + 0.5 * length[..., None] * (xg + 1.0)
    q = np.stack([s, np.broadcast_to(theta2[..., None], s.shape)], axis=-1)
    vals = surrogate.curvature(q.reshape(-1, 2)).reshape(s.shape + (3,))
    return np.einsum("...g,...gc->...c", 0.5 * length[..., None] * wg, vals)


def _patch_cells(surrogate, lo: NDArray, hi: NDArray, theta2: NDArray) -> tuple[NDArray, int]:
    """Cells ``[lo, hi]`` (at ``theta2``) that meet a refinement patch, and the split they need.

    A patch's weight vanishes outside ``p0 < p < p3``, ``q0 < q < q3`` with ``p = theta2 -
    theta1``, ``q = theta1 + theta2`` (:class:`gaitopt.surrogate.splines.PatchedSpline`), i.e. outside
    ``theta1`` in ``[theta2 - p3, theta2 - p0]`` and ``[q0 - theta2, q3 - theta2]``.
    """
    flag = np.zeros(lo.shape, dtype=bool)
    fine = []
    for pt in getattr(surrogate, "patches", None) or []:
        p0, p3 = pt.p_ramp[0], pt.p_ramp[-1]
        q0, q3 = pt.q_ramp[0], pt.q_ramp[-1]
        a = np.maximum.reduce([lo, theta2 - p3, q0 - theta2])
        b = np.minimum.reduce([hi, theta2 - p0, q3 - theta2])
        flag |= a < b
        fine += [float(np.min(np.diff(pt.p))), float(np.min(np.diff(pt.q)))]
    if not fine:
        return flag, 1
    return flag, max(1, math.ceil(float(np.max(hi - lo, initial=0.0)) / min(fine)))


def _gamma_antiderivative(surrogate, pts: NDArray) -> NDArray:
    """``G(theta1, theta2) = int_{x0}^{theta1} gamma(s, theta2) ds`` at points (n, 2) -> (n, 3).

    Three Gauss points on each table cell: exact on the base grid, where the spline is a cubic
    in each cell; cells that a refinement patch reaches (finer, rotated grids) are split to about
    the patch spacing.  ``x0`` is the last grid node at or left of all the points (another start
    adds a function of theta2 alone, which a closed loop's ``oint G dtheta2`` does not see).
    """
    xb = _grid_nodes(surrogate)
    xb = xb[max(int(np.searchsorted(xb, np.min(pts[:, 0]), side="right")) - 1, 0) :]
    x0 = xb[0]
    lo = np.broadcast_to(xb[:-1][None, :], (pts.shape[0], xb.size - 1))
    hi = np.minimum(xb[1:][None, :], pts[:, :1])  # (n, ncell): cells clipped at theta1
    length = np.clip(hi - lo, 0.0, None)
    th2 = np.broadcast_to(pts[:, 1:], lo.shape)
    cells = _gauss(lo, length, th2, surrogate)  # (n, ncell, 3)
    flag, sub = _patch_cells(surrogate, lo, lo + length, th2)
    flag &= length > 0
    if sub > 1 and flag.any():
        lo_f, len_f, t2_f = lo[flag], length[flag] / sub, th2[flag]
        parts = [_gauss(lo_f + k * len_f, len_f, t2_f, surrogate) for k in range(sub)]
        cells[flag] = np.sum(parts, axis=0)
    out = np.sum(cells, axis=1)
    below = pts[:, 0] < x0  # left of the table: integrate backwards from x0 (extrapolation)
    if np.any(below):
        b = pts[below]
        out[below] = _gauss(np.full(b.shape[0], x0), b[:, 0] - x0, b[:, 1], surrogate)
    return out


def enclosed_curvature(
    surrogate: ConnectionModel,
    loop: LoopGait | ArrayLike,
    component: str = "omega",
    method: str = "curvature",
    n: int = LOOP_SAMPLES,
) -> float:
    """Signed integral of a curvature component over the region a closed loop bounds.

    ``iint w(theta) gamma_k dtheta1 dtheta2`` with ``w`` the loop's winding number, i.e. positive
    for a counter-clockwise loop around positive curvature.  By Theorem 3.1 (eq. 3.5) the net
    rotation of the loop is ``beta = -enclosed_curvature(..., "omega")``: a clockwise loop turns
    the body by ``+iint gamma_omega``.

    Parameters
    ----------
    surrogate
        Anything with ``.curvature(theta (..., 2)) -> (..., 3)`` (and ``.connection`` for
        ``method="connection"``); a table grid ``.theta1`` makes the quadrature exact.
    loop
        A :class:`LoopGait`, or an (m, 2) array of shapes along a closed curve.
    component
        ``"omega"``, ``"u"`` or ``"v"``.
    method
        ``"curvature"``: Green's theorem with ``P = 0``, ``Q = int gamma_k dtheta1`` (the
        theta1-antiderivative of the curvature spline), ``oint Q dtheta2`` -- any component;
        ``"connection"``: ``oint A_omega . dtheta`` (eq. 3.2; only ``omega``, whose bracket term
        vanishes).
    n
        Phase samples of the (periodic) trapezoid rule.

    Examples
    --------
    A constant ``gamma_omega = 1`` makes the enclosed curvature the signed area:

    >>> from gaitopt.inspection.loops import circle_loop
    >>> class Flat:
    ...     def curvature(self, th):
    ...         return np.broadcast_to([0.0, 0.0, 1.0], np.shape(th)[:-1] + (3,))
    >>> round(enclosed_curvature(Flat(), circle_loop((0.0, 0.0), 1.0)), 6)  # clockwise unit circle
    -3.141593
    """
    if component not in COMPONENTS:
        raise ValueError(f"component must be one of {sorted(COMPONENTS)}, got {component!r}")
    pts, dpts = loop_samples(loop, n)
    if method == "connection":
        if component != "omega":
            raise ValueError("method='connection' gives only the omega component (the bracket term of u, v is not a curl)")
        A = surrogate.connection(pts)  # (n, 3, 2)
        return float(np.mean(np.einsum("nj,nj->n", A[:, 2, :], dpts)))
    if method != "curvature":
        raise ValueError(f"method must be 'curvature' or 'connection', got {method!r}")
    G = _gamma_antiderivative(surrogate, pts)[:, COMPONENTS[component]]
    return float(np.mean(G * dpts[:, 1]))


def enclosed_curvatures(surrogate: ConnectionModel, loop: LoopGait | ArrayLike, n: int = LOOP_SAMPLES) -> dict[str, float]:
    """:func:`enclosed_curvature` of all three components at once (one quadrature pass).

    Examples
    --------
    >>> from gaitopt.inspection.loops import circle_loop
    >>> class Flat:
    ...     def curvature(self, th):
    ...         return np.broadcast_to([0.0, 2.0, 1.0], np.shape(th)[:-1] + (3,))
    >>> {k: round(v, 6) for k, v in enclosed_curvatures(Flat(), circle_loop((0.0, 0.0), 1.0, clockwise=False)).items()}
    {'u': 0.0, 'v': 6.283185, 'omega': 3.141593}
    """
    pts, dpts = loop_samples(loop, n)
    vals = np.mean(_gamma_antiderivative(surrogate, pts) * dpts[:, 1:2], axis=0)
    return {k: float(vals[i]) for k, i in COMPONENTS.items()}


def predicted_motion(surrogate: ConnectionModel, loop: LoopGait | ArrayLike, n: int = LOOP_SAMPLES) -> dict:
    """The net rotation of Theorem 3.1 and the first Magnus term (4.7) for a loop.

    Returns ``{"beta": -iint gamma_omega, "beta_connection": -oint A_omega . dtheta,
    "enclosed": {"u", "v", "omega"}}`` where ``enclosed`` is the signed enclosed curvature of each
    component (``-enclosed`` is the first-order net motion ``(x, y, beta)``) and the two values
    of ``beta`` differ only by the splines' interpolation (curvature spline vs connection spline).
    """
    enc = enclosed_curvatures(surrogate, loop, n)
    beta_connection = -enclosed_curvature(surrogate, loop, "omega", method="connection", n=n)
    return {"beta": -enc["omega"], "beta_connection": beta_connection, "enclosed": enc}


def grid_box(surrogate: ConnectionModel, theta_max: float | None = None) -> tuple[float, float, float, float]:
    """The table's grid box ``(lo1, hi1, lo2, hi2)``, intersected with ``|theta_i| <= theta_max`` when given.

    A model without a grid (``.theta1``, ``.theta2``) gives the unbounded box.

    Examples
    --------
    >>> class Grid:
    ...     theta1 = theta2 = np.linspace(-3.0, 3.0, 61)
    >>> grid_box(Grid(), theta_max=2.5)
    (-2.5, 2.5, -2.5, 2.5)
    """
    t1 = np.asarray(getattr(surrogate, "theta1", [-np.inf, np.inf]), dtype=float)
    t2 = np.asarray(getattr(surrogate, "theta2", [-np.inf, np.inf]), dtype=float)
    m = np.inf if theta_max is None else float(theta_max)
    return max(float(t1[0]), -m), min(float(t1[-1]), m), max(float(t2[0]), -m), min(float(t2[-1]), m)


def loop_clearance(surrogate, loop: LoopGait, n: int = 400, box: tuple | None = None) -> float:
    """Smallest ``surrogate.clearance`` along the loop (>= 0: valid); negative outside ``box``
    (default: the table's grid, :func:`grid_box`).

    Examples
    --------
    >>> from gaitopt.inspection.loops import circle_loop
    >>> class Roomy:
    ...     def clearance(self, th):
    ...         return 1.0 - np.abs(np.asarray(th)).max(axis=-1)
    >>> round(loop_clearance(Roomy(), circle_loop((0.0, 0.0), 0.5)), 6)
    0.5
    >>> loop_clearance(Roomy(), circle_loop((0.0, 0.0), 0.5), box=(-0.4, 0.4, -1.0, 1.0)) < 0
    True
    """
    ph = np.arange(n) / n
    pts = loop.shape(ph)
    lo1, hi1, lo2, hi2 = box if box is not None else grid_box(surrogate)
    outside = np.maximum.reduce([lo1 - pts[:, 0], pts[:, 0] - hi1, lo2 - pts[:, 1], pts[:, 1] - hi2])
    if np.any(outside > 0):
        return -float(np.max(outside)) - 1.0  # negative, growing with how far out
    return float(np.min(surrogate.clearance(pts)))
