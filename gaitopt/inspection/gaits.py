"""Curvature-inspection gait design: the paper's procedure (sec. 3, 4.1, 4.5), automated.

The net rotation of a closed shape loop is the curvature it encloses (Theorem 3.1, eq. 3.5):
with ``s' = s xi`` and ``xi = -A(theta) theta'`` (eq. 2.9-2.11),

    beta = -oint A_omega . dtheta = -iint_C gamma_omega dtheta1 dtheta2        (3.2, 3.5)

for a counter-clockwise loop bounding C, so a *clockwise* loop turns the body by
``+iint gamma_omega``.  :func:`enclosed_curvature` evaluates the signed (counter-clockwise
positive, winding-number weighted) integral on a surrogate; the designers below pick one
member of a one-parameter loop family by 1-D root finding (:func:`scipy.optimize.brentq`) so
that the enclosed curvature gives the wanted rotation:

* :func:`circle_rotation_gait` -- circles about a centre, the paper's family (4.6);
* :func:`rotation_gait_from_straight` -- ellipses with one end of the major axis at the straight
  shape ``theta = 0``, reaching along a ray into a "C" region (paper Fig. 7);
* :func:`sideways_gait` -- a small circle about a point where ``gamma_omega = gamma_u = 0``
  (paper sec. 4.5, Fig. 15), sized by the first Magnus term (4.7):
  ``(x, y, beta) ~ -area * gamma`` for a counter-clockwise loop.

Each design is a :class:`LoopGait`; :func:`simulate_gait` re-simulates it with the direct BEM
and returns an :class:`gaitopt.io.gaitfile.Gait`, written like an optimal gait by ``gaitopt inspect``.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline
from scipy.optimize import brentq, root

from gaitopt.errors import UserError

#: index of each curvature / twist component in (u, v, omega) order
COMPONENTS = {"u": 0, "v": 1, "omega": 2}
#: number of phase samples used for loop integrals (periodic trapezoid rule)
LOOP_SAMPLES = 256
#: Gauss-Legendre points per table cell for the theta1-antiderivative of gamma (exact for cubics)
_GAUSS = np.polynomial.legendre.leggauss(3)


# ----------------------------------------------------------------------------------------------
# loops
# ----------------------------------------------------------------------------------------------
@dataclass
class LoopGait:
    """A closed shape loop ``theta(phase)``, phase in [0, 1), traversed once in ``period``.

    Attributes
    ----------
    kind
        ``"circle"``, ``"from_straight"`` or ``"sideways"``.
    shape, dshape, ddshape
        Vectorised callables: phase array (n,) -> shapes (n, 2), d(shape)/d(phase) (n, 2) and
        (optionally) the second derivative.
    period
        Duration ``T`` of one cycle; ``theta(t) = shape(t / T)`` (uniform speed in phase).
    params
        The family's parameters (centre, radius, reach, orientation, ...), JSON-serialisable.
    design
        What the design predicted (target, enclosed curvature, root-finding bracket, ...).

    Examples
    --------
    >>> g = circle_loop((-1.5, 1.5), 0.46)
    >>> np.round(g.theta(0.0), 2).tolist()
    [-1.04, 1.5]
    """

    kind: str
    shape: Callable[[NDArray], NDArray]
    dshape: Callable[[NDArray], NDArray]
    period: float = 2.0 * math.pi
    params: dict = field(default_factory=dict)
    design: dict = field(default_factory=dict)
    ddshape: Callable[[NDArray], NDArray] | None = None

    def theta(self, t: ArrayLike) -> NDArray:
        """Shape at time(s) ``t`` (periodic)."""
        t = np.asarray(t, dtype=float)
        return self.shape(np.atleast_1d(t / self.period) % 1.0).reshape(t.shape + (2,))

    def dtheta(self, t: ArrayLike) -> NDArray:
        """Shape rate ``theta'(t)``."""
        t = np.asarray(t, dtype=float)
        return (self.dshape(np.atleast_1d(t / self.period) % 1.0) / self.period).reshape(t.shape + (2,))

    def with_period(self, period: float) -> LoopGait:
        """The same loop traversed in another period (net motion is unchanged: no drift)."""
        if not (np.isfinite(period) and period > 0):
            raise UserError(f"--period: {period!r}: a positive, finite duration is required")
        return LoopGait(self.kind, self.shape, self.dshape, float(period), dict(self.params), dict(self.design), self.ddshape)

    def samples(self, n: int = 401) -> tuple[NDArray, NDArray, NDArray]:
        """``t, theta, dtheta`` on a uniform grid of ``n`` times from 0 to ``period`` inclusive."""
        t = np.linspace(0.0, self.period, int(n))
        ph = np.linspace(0.0, 1.0, int(n))
        ph[-1] = 0.0  # the closing sample equals the first one exactly
        return t, self.shape(ph), self.dshape(ph) / self.period

    def accelerations(self, n: int = 401) -> NDArray | None:
        """``theta''`` on the grid of :meth:`samples` (None when the family gives no second derivative)."""
        if self.ddshape is None:
            return None
        ph = np.linspace(0.0, 1.0, int(n))
        ph[-1] = 0.0
        return self.ddshape(ph) / self.period**2

    def path(self):
        """A :class:`gaitopt.physics.motion.ShapePath` of the analytic loop (for :func:`gaitopt.physics.motion`)."""
        from gaitopt.physics.motion import ShapePath

        return ShapePath(lambda t: self.theta(float(t)), lambda t: self.dtheta(float(t)))


def circle_loop(centre: ArrayLike, radius: float, clockwise: bool = True, phase0: float = 0.0) -> LoopGait:
    """Circle about ``centre``: ``theta = c + r (cos(2 pi p + d), -/+ sin(2 pi p + d))``.

    With ``clockwise=True`` and ``d = 0`` this is the paper's loop (4.6),
    ``theta1 = c1 + r cos t``, ``theta2 = c2 - r sin t``.

    Examples
    --------
    >>> g = circle_loop((-1.5, 1.5), 0.46)
    >>> g.params["radius"]
    0.46
    """
    c = np.asarray(centre, dtype=float)
    r = float(radius)
    sgn = -1.0 if clockwise else 1.0
    d = 2.0 * math.pi * float(phase0)

    def shape(p):
        a = 2.0 * math.pi * np.asarray(p, dtype=float) + d
        return np.stack([c[0] + r * np.cos(a), c[1] + sgn * r * np.sin(a)], axis=-1)

    def dshape(p):
        a = 2.0 * math.pi * np.asarray(p, dtype=float) + d
        return 2.0 * math.pi * r * np.stack([-np.sin(a), sgn * np.cos(a)], axis=-1)

    def ddshape(p):
        a = 2.0 * math.pi * np.asarray(p, dtype=float) + d
        return -((2.0 * math.pi) ** 2) * r * np.stack([np.cos(a), sgn * np.sin(a)], axis=-1)

    params = {"centre": c.tolist(), "radius": r, "clockwise": bool(clockwise), "phase0": float(phase0)}
    return LoopGait("circle", shape, dshape, params=params, ddshape=ddshape)


def straight_loop(reach: float, direction: float = 0.75 * math.pi, width: float = 1.0, clockwise: bool = True) -> LoopGait:
    """The "from straight" family: an ellipse with one end of its major axis at ``theta = 0``.

    The major axis, of length ``reach``, points from the straight shape along the unit vector
    ``e = (cos(direction), sin(direction))`` (default 3 pi / 4: the "C" ray ``theta1 = -theta2``,
    ``theta1 < 0``); the semi-minor axis is ``width * reach / 2`` (``width = 1``: a circle through
    the origin).  Phase 0 is the straight shape::

        theta(p) = (reach / 2) (1 - cos 2 pi p) e -/+ (width reach / 2) sin(2 pi p) n,

    with ``n`` = ``e`` turned by +90 degrees and the sign giving the requested orientation.

    Examples
    --------
    >>> g = straight_loop(2.0)
    >>> np.abs(g.theta(0.0)).tolist(), np.round(g.theta(0.5 * g.period), 6).tolist()  # straight, far tip
    ([0.0, 0.0], [-1.414214, 1.414214])
    """
    L = float(reach)
    e = np.array([math.cos(direction), math.sin(direction)])
    nrm = np.array([-e[1], e[0]])
    # counter-clockwise about the centre (L/2) e: at p = 0 the point is at -e from the centre, so
    # its ccw velocity is along -n; clockwise along +n
    sgn = 1.0 if clockwise else -1.0
    w = float(width) * L / 2.0

    def shape(p):
        a = 2.0 * math.pi * np.asarray(p, dtype=float)
        return (L / 2.0) * (1.0 - np.cos(a))[..., None] * e + sgn * w * np.sin(a)[..., None] * nrm

    def dshape(p):
        a = 2.0 * math.pi * np.asarray(p, dtype=float)
        return 2.0 * math.pi * ((L / 2.0) * np.sin(a)[..., None] * e + sgn * w * np.cos(a)[..., None] * nrm)

    def ddshape(p):
        a = 2.0 * math.pi * np.asarray(p, dtype=float)
        return (2.0 * math.pi) ** 2 * ((L / 2.0) * np.cos(a)[..., None] * e - sgn * w * np.sin(a)[..., None] * nrm)

    params = {"reach": L, "direction": float(direction), "width": float(width), "clockwise": bool(clockwise)}
    return LoopGait("from_straight", shape, dshape, params=params, ddshape=ddshape)


def _loop_samples(loop, n: int = LOOP_SAMPLES) -> tuple[NDArray, NDArray]:
    """Shapes and d(shape)/d(phase) at ``n`` uniform phases in [0, 1) of a loop.

    ``loop`` is a :class:`LoopGait` or an (m, 2) array of points along a closed curve (the
    closing point may be repeated), interpolated by a periodic cubic spline in uniform phase.
    """
    ph = np.arange(n) / n
    if isinstance(loop, LoopGait):
        return loop.shape(ph), loop.dshape(ph)
    pts = np.asarray(loop, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 4 or not np.all(np.isfinite(pts)):
        raise ValueError(f"a loop must be a LoopGait or an (m >= 4, 2) array of finite shapes, got shape {pts.shape}")
    if not np.allclose(pts[0], pts[-1], rtol=0.0, atol=1e-12):
        pts = np.vstack([pts, pts[:1]])
    sp = CubicSpline(np.linspace(0.0, 1.0, pts.shape[0]), pts, axis=0, bc_type="periodic")
    return sp(ph), sp(ph, 1)


# ----------------------------------------------------------------------------------------------
# enclosed curvature (Theorem 3.1)
# ----------------------------------------------------------------------------------------------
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


def enclosed_curvature(surrogate, loop, component: str = "omega", method: str = "curvature", n: int = LOOP_SAMPLES) -> float:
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

    >>> class Flat:
    ...     def curvature(self, th):
    ...         return np.broadcast_to([0.0, 0.0, 1.0], np.shape(th)[:-1] + (3,))
    >>> round(enclosed_curvature(Flat(), circle_loop((0.0, 0.0), 1.0)), 6)  # clockwise unit circle
    -3.141593
    """
    if component not in COMPONENTS:
        raise ValueError(f"component must be one of {sorted(COMPONENTS)}, got {component!r}")
    pts, dpts = _loop_samples(loop, n)
    if method == "connection":
        if component != "omega":
            raise ValueError("method='connection' gives only the omega component (the bracket term of u, v is not a curl)")
        A = surrogate.connection(pts)  # (n, 3, 2)
        return float(np.mean(np.einsum("nj,nj->n", A[:, 2, :], dpts)))
    if method != "curvature":
        raise ValueError(f"method must be 'curvature' or 'connection', got {method!r}")
    G = _gamma_antiderivative(surrogate, pts)[:, COMPONENTS[component]]
    return float(np.mean(G * dpts[:, 1]))


def enclosed_curvatures(surrogate, loop, n: int = LOOP_SAMPLES) -> dict[str, float]:
    """:func:`enclosed_curvature` of all three components at once (one quadrature pass).

    Examples
    --------
    >>> class Flat:
    ...     def curvature(self, th):
    ...         return np.broadcast_to([0.0, 2.0, 1.0], np.shape(th)[:-1] + (3,))
    >>> {k: round(v, 6) for k, v in enclosed_curvatures(Flat(), circle_loop((0.0, 0.0), 1.0, clockwise=False)).items()}
    {'u': 0.0, 'v': 6.283185, 'omega': 3.141593}
    """
    pts, dpts = _loop_samples(loop, n)
    vals = np.mean(_gamma_antiderivative(surrogate, pts) * dpts[:, 1:2], axis=0)
    return {k: float(vals[i]) for k, i in COMPONENTS.items()}


def predicted_motion(surrogate, loop, n: int = LOOP_SAMPLES) -> dict:
    """The net rotation of Theorem 3.1 and the first Magnus term (4.7) for a loop.

    Returns ``{"beta": -iint gamma_omega, "beta_connection": -oint A_omega . dtheta,
    "enclosed": {"u", "v", "omega"}}`` where ``enclosed`` is the signed enclosed curvature of each
    component (``-enclosed`` is the first-order net motion ``(x, y, beta)``) and the two values
    of ``beta`` differ only by the splines' interpolation (curvature spline vs connection spline).
    """
    enc = enclosed_curvatures(surrogate, loop, n)
    beta_connection = -enclosed_curvature(surrogate, loop, "omega", method="connection", n=n)
    return {"beta": -enc["omega"], "beta_connection": beta_connection, "enclosed": enc}


# ----------------------------------------------------------------------------------------------
# validity along a family
# ----------------------------------------------------------------------------------------------
def _grid_box(surrogate, theta_max: float | None = None) -> tuple[float, float, float, float]:
    """The table's grid box, intersected with ``|theta_i| <= theta_max`` when given."""
    t1 = np.asarray(getattr(surrogate, "theta1", [-np.inf, np.inf]), dtype=float)
    t2 = np.asarray(getattr(surrogate, "theta2", [-np.inf, np.inf]), dtype=float)
    m = np.inf if theta_max is None else float(theta_max)
    return max(float(t1[0]), -m), min(float(t1[-1]), m), max(float(t2[0]), -m), min(float(t2[-1]), m)


def loop_clearance(surrogate, loop: LoopGait, n: int = 400, box: tuple | None = None) -> float:
    """Smallest ``surrogate.clearance`` along the loop (>= 0: valid); negative outside ``box``
    (default: the table's grid)."""
    ph = np.arange(n) / n
    pts = loop.shape(ph)
    lo1, hi1, lo2, hi2 = box if box is not None else _grid_box(surrogate)
    outside = np.maximum.reduce([lo1 - pts[:, 0], pts[:, 0] - hi1, lo2 - pts[:, 1], pts[:, 1] - hi2])
    if np.any(outside > 0):
        return -float(np.max(outside)) - 1.0  # negative, growing with how far out
    return float(np.min(surrogate.clearance(pts)))


def exact_min_distance(swimmer, theta: NDArray) -> tuple[float, NDArray]:
    """Closest approach between links (exact ellipse distances) over shapes (n, 2), and where."""
    d = np.array([swimmer.min_distance(th) for th in np.asarray(theta, dtype=float)])
    k = int(np.argmin(d))
    return float(d[k]), np.asarray(theta[k], dtype=float)


def _largest_valid_size(
    surrogate, make: Callable[[float], LoopGait], s_hi: float, margin: float, box: tuple, n_scan: int = 60
) -> float:
    """Largest size ``s`` in (0, s_hi] such that every loop ``make(s')``, s' <= s, is valid in ``box``."""
    sizes = np.linspace(s_hi / n_scan, s_hi, n_scan)
    ok = np.array([loop_clearance(surrogate, make(s), box=box) - margin for s in sizes])
    if ok[0] < 0:
        raise UserError(
            f"even the smallest loop of this family ({make(sizes[0]).params}) violates the clearance; "
            "choose another centre or direction"
        )
    bad = np.nonzero(ok < 0)[0]
    if bad.size == 0:
        return float(s_hi)
    i = int(bad[0])
    return float(brentq(lambda s: loop_clearance(surrogate, make(s), box=box) - margin, sizes[i - 1], sizes[i], xtol=1e-10))


def _solve_size(
    surrogate, make: Callable[[float, bool], LoopGait], target: float, s_max: float, what: str, n_scan: int = 20
) -> tuple[float, bool, dict]:
    """Smallest size in (0, s_max], and the orientation, whose loop's predicted rotation is ``target``.

    ``make(s, clockwise)`` builds the family's loop.  The clockwise rotation ``beta(s)`` is
    scanned on ``n_scan`` sizes (the counter-clockwise one is ``-beta(s)``); the first crossing
    of ``target`` over both orientations is refined by :func:`scipy.optimize.brentq`.  ``beta(s)``
    is Green's theorem on the surrogate connection, ``-oint A_omega . dtheta`` (eq. 3.2): equal to
    ``iint gamma_omega`` up to interpolation, exactly the rotation the surrogate simulates (and
    the optimiser sees), and cheap.
    """

    def beta(x):
        return -enclosed_curvature(surrogate, make(x, True), "omega", method="connection")

    sizes = np.linspace(0.0, s_max, n_scan + 1)
    b = np.array([0.0] + [beta(x) for x in sizes[1:]])  # a loop of size 0 encloses nothing
    best = None
    for cw, sgn in ((True, 1.0), (False, -1.0)):
        f = sgn * b - target
        cross = np.nonzero(np.sign(f[1:]) != np.sign(f[0]))[0]
        if cross.size and (best is None or cross[0] < best[0]):
            best = (int(cross[0]), cw, sgn)
    if target == 0:
        raise UserError("--beta: 0: a non-zero net rotation is required")
    if best is None:
        most = float(np.max(np.abs(b)))
        raise UserError(
            f"--beta {target:.6g}: unreachable with {what}: the valid loops (size up to {s_max:.4g}) turn the body "
            f"by at most {most:.4g} rad; allowed: |beta| < {most:.4g}"
        )
    i, cw, sgn = best
    lo, hi = float(sizes[i]), float(sizes[i + 1])
    x = brentq(lambda x: sgn * beta(x) - target, lo, hi, xtol=1e-12, rtol=1e-12)
    return float(x), cw, {"bracket": [lo, hi], "size_max_valid": float(s_max)}


# ----------------------------------------------------------------------------------------------
# rotation gaits (sec. 4.1)
# ----------------------------------------------------------------------------------------------
def circle_rotation_gait(
    surrogate,
    beta: float,
    centre: ArrayLike = (-1.5, 1.5),
    period: float = 2.0 * math.pi,
    margin: float = 0.0,
    swimmer=None,
    theta_max: float | None = None,
) -> LoopGait:
    """A circle about ``centre`` whose enclosed curvature gives the net rotation ``beta``.

    The paper's family (4.6), ``theta1 = c1 + r cos(2 pi t/T)``, ``theta2 = c2 - r sin(2 pi t/T)``
    (clockwise: ``beta = +iint gamma_omega``, eq. 3.5), or the same circles counter-clockwise when
    those reach ``beta`` with a smaller radius.  The radius ``r`` is the smallest
    root of ``beta(r) = beta`` found by :func:`scipy.optimize.brentq` among circles that keep the
    surrogate clearance ``>= margin`` inside the table (and the box ``|theta_i| <= theta_max``
    when given); with ``swimmer`` the result is checked with exact ellipse distances.

    Examples
    --------
    >>> g = circle_rotation_gait(sur, math.pi / 4)  # doctest: +SKIP
    >>> round(g.params["radius"], 2)  # doctest: +SKIP
    0.42
    """
    beta = _finite("--beta", beta)
    c = np.asarray(centre, dtype=float)
    if c.shape != (2,) or not np.all(np.isfinite(c)):
        raise UserError(f"--centre: {centre!r}: two finite shape angles are required")
    box = _grid_box(surrogate, theta_max)
    lo1, hi1, lo2, hi2 = box
    if not (lo1 < c[0] < hi1 and lo2 < c[1] < hi2):
        raise UserError(f"--centre: {c.tolist()}: must lie inside the shape box [{lo1:g}, {hi1:g}] x [{lo2:g}, {hi2:g}]")
    if surrogate.clearance(c) < margin:
        raise UserError(f"--centre: {c.tolist()}: this shape is invalid (links closer than the clearance)")
    r_hi = float(min(c[0] - lo1, hi1 - c[0], c[1] - lo2, hi2 - c[1]))
    r_max = _largest_valid_size(surrogate, lambda r: circle_loop(c, r), r_hi, margin, box)
    r, cw, info = _solve_size(surrogate, lambda r, cw: circle_loop(c, r, cw), beta, r_max, f"circles about {c.tolist()}")
    g = circle_loop(c, r, cw).with_period(period)
    g.design = {
        "method": "circle about a centre, radius by brentq on the enclosed omega-curvature (eq. 3.5)",
        "target": {"beta": beta},
        "predicted": predicted_motion(surrogate, g),
        **info,
    }
    _check_exact(swimmer, g)
    return g


def rotation_gait_from_straight(
    surrogate,
    beta: float,
    direction: float | None = None,
    width: float = 0.6,
    period: float = 2.0 * math.pi,
    margin: float = 0.0,
    swimmer=None,
    theta_max: float | None = None,
) -> LoopGait:
    """A loop that starts and ends at the straight shape and turns the body by ``beta`` (Fig. 7).

    The family is :func:`straight_loop`: an ellipse of fixed ``width`` (minor/major axis ratio;
    1 = a circle through the origin; the default 0.6 is a slender loop that reaches deep into the
    corner where the curvature peaks, and encloses more curvature at full valid reach than
    wider or narrower ones on both bodies) whose major axis runs from ``theta = 0`` a distance
    ``reach`` along the ray at angle ``direction`` into the high-curvature "C" region; ``reach``
    is found by :func:`scipy.optimize.brentq` on the enclosed curvature (eq. 3.5).  By default the
    ray is ``theta1 = -theta2`` on the side whose curvature has the sign of ``beta``; the loop is
    traversed clockwise (``beta = +iint gamma_omega``) or counter-clockwise, whichever reaches
    ``beta`` with the smaller reach.

    Examples
    --------
    >>> g = rotation_gait_from_straight(sur, math.pi / 2)  # doctest: +SKIP
    >>> g.theta(0.0).tolist()  # doctest: +SKIP
    [0.0, 0.0]
    """
    beta = _finite("--beta", beta)
    width = _finite("--width", width)
    if not (0.05 <= width <= 2.0):
        raise UserError(f"--width: {width!r}: a minor/major axis ratio in [0.05, 2] is allowed")
    box = _grid_box(surrogate, theta_max)
    lo1, hi1, lo2, hi2 = box
    if direction is None:
        # the "C" ray whose curvature has the sign of beta (clockwise loops)
        probe = [surrogate.curvature(0.6 * np.array([math.cos(d), math.sin(d)]) * min(hi1, hi2))[2] for d in (0.75 * math.pi, -0.25 * math.pi)]
        direction = 0.75 * math.pi if probe[0] * beta >= probe[1] * beta else -0.25 * math.pi
    direction = _finite("--direction", direction)
    e = np.array([math.cos(direction), math.sin(direction)])
    # upper bound on the reach: the ellipse stays in the grid box
    reach_hi = 0.98 * min(abs(b / x) if abs(x) > 1e-12 else np.inf for x, b in ((e[0], hi1 if e[0] > 0 else -lo1), (e[1], hi2 if e[1] > 0 else -lo2)))
    reach_hi = min(reach_hi, 0.98 * min(hi1 - lo1, hi2 - lo2))
    L_max = _largest_valid_size(surrogate, lambda L: straight_loop(L, direction, width), reach_hi, margin, box)
    L, cw, info = _solve_size(
        surrogate, lambda L, cw: straight_loop(L, direction, width, cw), beta, L_max,
        f"loops from the straight shape along direction {direction:.4g} rad",
    )
    g = straight_loop(L, direction, width, cw).with_period(period)
    g.design = {
        "method": "ellipse from the straight shape along a ray, reach by brentq on the enclosed omega-curvature (eq. 3.5)",
        "target": {"beta": beta},
        "predicted": predicted_motion(surrogate, g),
        **info,
    }
    _check_exact(swimmer, g)
    return g


# ----------------------------------------------------------------------------------------------
# sideways gaits (sec. 4.5)
# ----------------------------------------------------------------------------------------------
def zero_curvature_points(surrogate, resolution: int = 241, margin: float = 0.0) -> list[dict]:
    """Valid shapes where the zero contours of ``gamma_omega`` and ``gamma_u`` cross (Fig. 15).

    The ``gamma_omega = 0`` contour is traced on a fine grid over the table (matplotlib's
    contour generator, invalid shapes masked); sign changes of ``gamma_u`` along it bracket the
    crossings, which :func:`scipy.optimize.root` refines on the surrogate (2-D Newton with the
    spline's exact Jacobian).

    Returns
    -------
    list of dict
        ``{"theta": [th1, th2], "gamma": [gu, gv, gw], "clearance": c}``, sorted by decreasing
        ``|gamma_v|``.
    """
    from contourpy import contour_generator

    lo1, hi1, lo2, hi2 = _grid_box(surrogate)
    g1 = np.linspace(lo1, hi1, resolution)
    g2 = np.linspace(lo2, hi2, resolution)
    T1, T2 = np.meshgrid(g1, g2, indexing="ij")
    P = np.stack([T1, T2], -1)
    valid = surrogate.clearance(P) >= margin
    gw = np.where(valid, surrogate.curvature(P)[..., 2], np.nan)
    lines = contour_generator(g2, g1, gw).lines(0.0)  # contourpy: x = columns (theta2), y = rows (theta1)
    cands = []
    for ln in lines:
        pts = np.asarray(ln)[:, ::-1]  # back to (theta1, theta2)
        if pts.shape[0] < 2:
            continue
        gu = surrogate.curvature(pts)[:, 0]
        for i in np.nonzero(np.sign(gu[:-1]) * np.sign(gu[1:]) <= 0)[0]:
            w = gu[i] / (gu[i] - gu[i + 1]) if gu[i] != gu[i + 1] else 0.5
            cands.append(pts[i] + w * (pts[i + 1] - pts[i]))

    def F(th):
        g = surrogate.curvature(th)
        return [g[2], g[0]]

    def J(th):
        d1 = surrogate.curvature_derivative(th, 0)
        d2 = surrogate.curvature_derivative(th, 1)
        return [[d1[2], d2[2]], [d1[0], d2[0]]]

    out: list[dict] = []
    for x0 in cands:
        sol = root(F, x0, jac=J if hasattr(surrogate, "curvature_derivative") else None, tol=1e-13)
        th = sol.x
        if not sol.success or np.max(np.abs(F(th))) > 1e-8 or np.linalg.norm(th - x0) > 0.2:
            continue
        if not (lo1 < th[0] < hi1 and lo2 < th[1] < hi2):
            continue
        c = float(surrogate.clearance(th))
        if c < margin or any(np.linalg.norm(th - np.asarray(p["theta"])) < 1e-6 for p in out):
            continue
        out.append({"theta": th.tolist(), "gamma": surrogate.curvature(th).tolist(), "clearance": c})
    out.sort(key=lambda p: -abs(p["gamma"][1]))
    return out


def sideways_gait(
    surrogate,
    distance: float,
    point: int | ArrayLike | None = None,
    period: float = 2.0 * math.pi,
    refine: bool = False,
    margin: float = 0.0,
    swimmer=None,
    theta_max: float | None = None,
) -> LoopGait:
    """A small circle about a zero of ``(gamma_omega, gamma_u)`` giving a lateral move ``distance``.

    At such a point only ``gamma_v`` is non-zero, so by the first Magnus term (4.7) a
    counter-clockwise loop of area ``a`` moves the body by ``(x, y, beta) ~ -a gamma`` =
    ``(0, -a gamma_v, 0)``.  The radius is ``sqrt(|distance| / (pi |gamma_v|))`` and the
    orientation the one giving the sign of ``distance`` (body-frame y, per cycle); the loop
    starts at its rightmost point (largest theta1).  The parasitic rotation and forward motion
    are higher order in the radius.  With ``refine=True`` the radius is then corrected by
    :func:`scipy.optimize.brentq` so that the *surrogate* simulation moves the body exactly
    ``distance`` sideways (the parasitic parts stay).

    Parameters
    ----------
    point
        Index into :func:`zero_curvature_points`, or a shape ``(th1, th2)`` near a crossing.
        Default: among the crossings about which the circle stays valid, the one whose
        surrogate-simulated cycle has the least forward motion per lateral motion ``|x / y|``
        (the rotation is higher order still).

    Examples
    --------
    >>> g = sideways_gait(sur, 0.5)  # doctest: +SKIP
    >>> g.design["first_order"]["y"]  # doctest: +SKIP
    0.5
    """
    distance = _finite("--distance", distance)
    if distance == 0:
        raise UserError("--distance: 0: a non-zero lateral displacement is required")
    pts = zero_curvature_points(surrogate, margin=margin)
    if not pts:
        raise UserError("no valid shape where the zero contours of gamma_omega and gamma_u cross on this table")
    if point is not None and np.ndim(point) == 1:
        guess = np.asarray(point, dtype=float)
        chosen = min(pts, key=lambda p: np.linalg.norm(np.asarray(p["theta"]) - guess))
        if np.linalg.norm(np.asarray(chosen["theta"]) - guess) > 0.3:
            raise UserError(f"--point: {guess.tolist()}: no zero-curvature crossing near it; crossings: " + _fmt_points(pts))
        order = [chosen]
    elif point is not None:
        k = int(point)
        if not 0 <= k < len(pts):
            raise UserError(f"--point: {k}: an index 0..{len(pts) - 1} is allowed; crossings: " + _fmt_points(pts))
        order = [pts[k]]
    else:
        order = pts
    from gaitopt.physics.motion import simulate

    def design_about(p, rr=None):
        gv = p["gamma"][1]
        area = abs(distance) / abs(gv)
        r = math.sqrt(area / math.pi) if rr is None else rr
        ccw = (-gv * distance) > 0  # ccw: y ~ -area * gamma_v
        gg = circle_loop(p["theta"], r, clockwise=not ccw).with_period(period)
        gg.kind = "sideways"
        gg.params["point_index"] = pts.index(p)
        return gg, area, ccw

    def surrogate_motion(gg):
        return simulate(surrogate, np.array([0.0, gg.period]), gg.path(), rtol=1e-10)[-1]

    box = _grid_box(surrogate, theta_max)
    fits, radii = [], []
    for p in order:
        gg, _, _ = design_about(p)
        radii.append(gg.params["radius"])
        if loop_clearance(surrogate, gg, box=box) >= margin:
            fits.append((p, gg))
    if not fits:
        raise UserError(
            f"--distance: {distance!r}: needs a circle of radius >= {min(radii):.3g} about the zero-curvature "
            "crossing(s), which leaves the valid shapes; use a smaller distance"
        )
    if len(fits) > 1:  # the crossing whose cycle is purest: least forward motion per lateral motion
        purity = [abs(m[0] / m[1]) for m in (surrogate_motion(gg) for _, gg in fits)]
        p, g = fits[int(np.argmin(purity))]
    else:
        p, g = fits[0]
    g, area, ccw = design_about(p)
    signed_area = area if ccw else -area  # first Magnus term (4.7): (x, y, beta) ~ -signed area * gamma
    first = dict(zip(("x", "y", "beta"), (-signed_area * np.asarray(p["gamma"])).tolist()))
    design = {
        "method": "circle about a zero of (gamma_omega, gamma_u), radius from y ~ -area gamma_v (eq. 4.7, first term)",
        "target": {"y": distance},
        "point": p,
        "crossings": pts,
        "first_order": first,
        "radius_first_order": g.params["radius"],
    }
    if refine:

        def lateral(rr):
            return surrogate_motion(design_about(p, rr)[0])[1] - distance

        lo, hi = 0.5 * g.params["radius"], 1.5 * g.params["radius"]
        if lateral(lo) * lateral(hi) > 0:
            raise UserError(f"--refine: the surrogate's lateral motion does not reach {distance!r} for radii in [{lo:.4g}, {hi:.4g}]")
        g = design_about(p, float(brentq(lateral, lo, hi, xtol=1e-12)))[0]
        if loop_clearance(surrogate, g, box=box) < margin:
            raise UserError(f"--distance: {distance!r}: the refined circle (r = {g.params['radius']:.4g}) leaves the valid region")
        design["method"] += "; radius refined by brentq on the surrogate simulation"
    design["predicted"] = predicted_motion(surrogate, g)
    g.design = design
    _check_exact(swimmer, g)
    return g


def _fmt_points(pts) -> str:
    return "; ".join(f"{k}: ({p['theta'][0]:.4f}, {p['theta'][1]:.4f})" for k, p in enumerate(pts))


# ----------------------------------------------------------------------------------------------
# simulation and export
# ----------------------------------------------------------------------------------------------
def _finite(name: str, v) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise UserError(f"{name}: {v!r}: a finite number is required") from None
    if not np.isfinite(x):
        raise UserError(f"{name}: {v!r}: a finite number is required")
    return x


def _check_exact(swimmer, g: LoopGait, n: int = 200) -> None:
    """Verify the loop with exact ellipse distances (raise if the surrogate let it through invalid)."""
    if swimmer is None:
        return
    _, th, _ = g.samples(n + 1)
    d, where = exact_min_distance(swimmer, th[:-1])
    g.design["min_distance_exact"] = d
    if d < swimmer.clearance:
        raise UserError(
            f"designed loop is invalid: links come {d:.4g} apart at theta = ({where[0]:.4g}, {where[1]:.4g}), closer "
            f"than the clearance {swimmer.clearance:.4g} (the surrogate's distance is inexact there); use a margin"
        )


def simulate_gait(swimmer, g: LoopGait, samples: int = 401, rtol: float = 1e-10):
    """Simulate one cycle of a designed loop with ``swimmer`` (direct BEM) on a uniform grid.

    Returns an :class:`gaitopt.io.gaitfile.Gait` whose poses come from the direct BEM connection.
    """
    from gaitopt.io.gaitfile import Gait
    from gaitopt.physics.motion import simulate

    t, th, dth = g.samples(samples)
    poses = simulate(swimmer, t, g.path(), rtol=rtol)
    return Gait(t, th, dth, poses)


def gait_report(swimmer, g: LoopGait, gait, surrogate=None) -> dict:
    """Numbers describing a simulated design: achieved motion, costs, extremes, clearance.

    ``min_clearance`` is the closest approach between two links (exact ellipse distance) over
    the samples, as in ``gaitopt solve``'s gait.json.
    """
    d, where = exact_min_distance(swimmer, gait.theta[:-1])
    out = {
        "kind": g.kind,
        "period": g.period,
        "params": g.params,
        "achieved_bem": gait.poses[-1].tolist(),
        "max_abs_theta": float(np.max(np.abs(gait.theta))),
        "min_clearance": d,
        "min_clearance_theta": where.tolist(),
        "clearance_required": float(swimmer.clearance),
    }
    if surrogate is not None:
        from gaitopt.optimal.objectives import gait_costs
        from gaitopt.physics.motion import simulate

        out["achieved_surrogate"] = simulate(surrogate, np.array([0.0, g.period]), g.path())[-1].tolist()
        dd = g.accelerations(gait.t.size)
        out["cost"] = {k: float(v) for k, v in gait_costs(gait.t, gait.theta, gait.dtheta, surrogate, dd).items()}
    return out


def swimmer_info(swimmer) -> dict:
    """The swimmer's parameters (JSON-serialisable)."""
    return {
        "links": swimmer.links,
        "semi_major": swimmer.semi_major,
        "aspect_ratio": swimmer.aspect_ratio,
        "hinge_gap": swimmer.hinge_gap,
        "hydrodynamics": swimmer.hydrodynamics,
        "clearance": swimmer.clearance,
    }


def export_gait(out_dir: str | Path, swimmer, g: LoopGait, gait, surrogate, extra: dict | None = None) -> dict:
    """Write ``gait.csv/json/npz/mat/png`` into ``out_dir`` like ``gaitopt solve``; return the report.

    Everything (report, figure) is computed before the first file is written, each atomically.
    """
    from gaitopt.io.atomic import write_with
    from gaitopt.io.gaitfile import write_gait
    from gaitopt.plotting.plots import figure_png, gait_figure

    report = gait_report(swimmer, g, gait, surrogate)
    info = {"source": "inspection", "swimmer": swimmer_info(swimmer), "design": g.design, **report, **(extra or {})}
    comp = "v" if g.kind == "sideways" else "omega"
    x, y, b = report["achieved_bem"]
    title = f"inspection gait ({g.kind}): final pose (BEM) {x:.4g}, {y:.4g}, {b:.4g}"
    png = figure_png(gait_figure(gait, swimmer, surrogate, title=title, component=comp))
    paths = write_gait(out_dir, gait, info)
    paths["png"] = Path(out_dir) / "gait.png"
    write_with(paths["png"], lambda tmp: tmp.write_bytes(png))
    return {"paths": {k: str(v) for k, v in paths.items()}, **report}


# ----------------------------------------------------------------------------------------------
# surrogates
# ----------------------------------------------------------------------------------------------
def get_surrogate(swimmer):
    """The table surrogate of ``swimmer`` (:func:`gaitopt.surrogate.tables.get_table`)."""
    from gaitopt.surrogate.tables import get_table

    return get_table(swimmer).surrogate()


def sampled_surrogate(swimmer, limit: float = 2.9, step: float = 0.2):
    """A small :class:`gaitopt.surrogate.splines.Surrogate` sampled directly from ``swimmer`` (tests, development).

    Shapes where the BEM fails (overlapping links, coupled only) take the nearest valid sample;
    pair distances are splined from exact ellipse distances.  Use the shipped tables for real work.
    """
    from scipy.ndimage import distance_transform_edt

    from gaitopt.surrogate.splines import GridSpline, Surrogate

    g = np.arange(-limit, limit + 1e-9, step)
    n = g.size
    A = np.full((n, n, 3, 2), np.nan)
    G = np.full((n, n, 3), np.nan)
    M = np.full((n, n, 2, 2), np.nan)
    D = np.zeros((n, n, len(swimmer.link_pairs())))
    for i, a in enumerate(g):
        for j, b in enumerate(g):
            th = np.array([a, b])
            D[i, j] = list(swimmer.distances(th).values())
            try:
                A0, dA1, dA2 = swimmer.connection_and_derivatives(th, check=False)
            except Exception:  # noqa: BLE001 - overlapping links: filled below
                continue
            from gaitopt.physics.se2 import bracket

            A[i, j] = A0
            G[i, j] = dA1[:, 1] - dA2[:, 0] - bracket(A0[:, 0], A0[:, 1])
            M[i, j] = swimmer.metric(th, check=False)
    bad = np.isnan(G[..., 0])
    if bad.any():
        _, (ii, jj) = distance_transform_edt(bad, return_indices=True)
        A, G, M = A[ii, jj], G[ii, jj], M[ii, jj]
    ds = GridSpline(g, g, D)
    return Surrogate(g, g, A, G, M, distance=ds, distance_casadi=ds.casadi("distance"), clearance=swimmer.clearance)


# ----------------------------------------------------------------------------------------------
# CLI
# ----------------------------------------------------------------------------------------------
_SWIMMER_DESTS = ("links", "decoupled", "semi_major", "aspect_ratio", "hinge_gap")


def _add_swimmer_args_late(p: argparse.ArgumentParser) -> None:
    """Swimmer options after the sub-subcommand too (they override those given before it)."""
    from gaitopt.cli.common import add_swimmer_args

    add_swimmer_args(p)
    for action in p._actions:  # no defaults here: absent options keep the values given before
        if action.dest in _SWIMMER_DESTS:
            action.default = argparse.SUPPRESS


def register_cli(subparsers) -> None:
    """``gaitopt inspect {rotate,sideways,points} ...``."""
    from gaitopt.cli.common import add_swimmer_args

    p = subparsers.add_parser(
        "inspect",
        help="curvature-inspection gaits (the paper's design by eye, automated), simulated with the direct BEM",
        description="Design a gait from the curvature of the table surrogate, simulate it with the direct BEM and "
        "export it like `gaitopt solve` (gait.csv/json/npz/mat/png).",
    )
    add_swimmer_args(p)
    sub = p.add_subparsers(dest="inspect_command", metavar="{rotate,sideways,points}")
    sub.required = True

    r = sub.add_parser("rotate", help="net rotation BETA per cycle: circle about a centre, or a loop from straight")
    _add_swimmer_args_late(r)
    r.add_argument("--beta", type=float, required=True, help="net rotation per cycle (rad)")
    r.add_argument("--centre", "--center", nargs=2, type=float, default=None, metavar=("TH1", "TH2"),
                   help="circle centre (default -1.5 1.5, the paper's (4.6))")
    r.add_argument("--from-straight", action="store_true", help="loop starting and ending at theta = 0 (Fig. 7)")
    r.add_argument("--width", type=float, default=0.6, help="--from-straight: minor/major axis ratio (default 0.6)")
    r.add_argument("--direction", type=float, default=None,
                   help="--from-straight: angle (rad) of the ray into the C region (default: along theta1 = -theta2)")
    _add_common(r)
    r.set_defaults(func=_cmd_rotate)

    s = sub.add_parser("sideways", help="lateral displacement DISTANCE per cycle (circle about a zero of gamma_omega, gamma_u)")
    _add_swimmer_args_late(s)
    s.add_argument("--distance", type=float, required=True, help="body-frame lateral displacement per cycle")
    s.add_argument("--point", type=int, default=None, help="index of the crossing (see `gaitopt inspect points`)")
    s.add_argument("--refine", action="store_true", help="correct the radius so the surrogate simulation meets DISTANCE")
    s.add_argument("--scaling", nargs="+", type=float, default=None, metavar="D",
                   help="also simulate these distances and tabulate how the parasitic motion shrinks (scaling.md/json)")
    s.add_argument("--all-points", action="store_true",
                   help="also simulate the circle about every crossing and tabulate them (points.md/json)")
    _add_common(s)
    s.set_defaults(func=_cmd_sideways)

    q = sub.add_parser("points", help="list the valid shapes where gamma_omega = gamma_u = 0")
    _add_swimmer_args_late(q)
    q.add_argument("--json", action="store_true", help="print JSON")
    q.set_defaults(func=_cmd_points)


def _add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--period", type=float, default=2.0 * math.pi, help="duration of one cycle (default 2 pi)")
    p.add_argument("--samples", type=int, default=401, help="output samples per cycle (default 401)")
    p.add_argument("--margin", type=float, default=0.0, help="extra clearance kept by the design (default 0)")
    p.add_argument("--out", default=None, help="output folder (default results/inspect_<kind>_<links>link)")


def _setup(args):
    from gaitopt.cli.common import swimmer_from_args

    sw = swimmer_from_args(args)
    if getattr(args, "samples", 401) < 8:
        raise UserError(f"--samples: {args.samples}: at least 8 samples are required")
    margin = getattr(args, "margin", 0.0)
    if not (np.isfinite(margin) and margin >= 0):
        raise UserError(f"--margin: {margin!r}: a finite clearance margin >= 0 is required")
    return sw, get_surrogate(sw)


def _finish(args, sw, sur, g: LoopGait, default_name: str, tables: Callable[[Path], list[str]] | None = None) -> int:
    """Simulate, export, report; ``tables`` (computed before anything is written) adds files."""
    out = Path(args.out) if args.out else Path("results") / f"{default_name}_{sw.links}link"
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: not a folder")
    gait = simulate_gait(sw, g, args.samples)
    writers = tables(out) if tables is not None else []
    rep = export_gait(out, sw, g, gait, sur, extra={"command": _command_line()})
    names = [w() for w in writers]
    x, y, b = rep["achieved_bem"]
    print(f"{g.kind} gait {g.params}")
    print(f"direct BEM: x = {x:.6g}, y = {y:.6g}, beta = {b:.6g} rad; max |theta| = {rep['max_abs_theta']:.4g}; "
          f"closest links {rep['min_clearance']:.4g} (clearance {sw.clearance:.4g})")
    print(f"wrote {out}/gait.{{csv,json,npz,mat,png}}" + "".join(f", {n}" for n in names))
    return 0


def _command_line() -> str:
    import sys

    return "gaitopt " + " ".join(sys.argv[1:])


def _cmd_rotate(args) -> int:
    sw, sur = _setup(args)
    if args.from_straight:
        if args.centre is not None:
            raise UserError("--centre: not used with --from-straight (the loop passes through theta = 0)")
        g = rotation_gait_from_straight(sur, args.beta, args.direction, args.width, args.period, args.margin, sw)
        name = "inspect_rotate_from_straight"
    else:
        g = circle_rotation_gait(sur, args.beta, args.centre or (-1.5, 1.5), args.period, args.margin, sw)
        name = "inspect_rotate"
    return _finish(args, sw, sur, g, name)


def _cmd_sideways(args) -> int:
    sw, sur = _setup(args)
    g = sideways_gait(sur, args.distance, args.point, args.period, args.refine, args.margin, sw)

    def tables(out: Path):
        writers = []
        if args.scaling:
            rows = sideways_scaling(sw, sur, args.scaling, point=g.params["point_index"])
            writers.append(lambda: write_scaling(out, rows, sw) or "scaling.{md,json}")
        if args.all_points:
            pts = sideways_points(sw, sur, args.distance, args.period)
            writers.append(lambda: write_points(out, pts, sw, args.distance) or "points.{md,json}")
        return writers

    return _finish(args, sw, sur, g, "inspect_sideways", tables)


def _cmd_points(args) -> int:
    import json

    sw, sur = _setup(args)
    pts = zero_curvature_points(sur)
    if args.json:
        print(json.dumps(pts))
        return 0
    print("crossings of gamma_omega = 0 and gamma_u = 0 (valid shapes), by decreasing |gamma_v|:")
    for k, p in enumerate(pts):
        print(f"  {k}: theta = ({p['theta'][0]:.5f}, {p['theta'][1]:.5f}), gamma_v = {p['gamma'][1]:.5g}, "
              f"clearance margin {p['clearance']:.4g}")
    return 0


def sideways_scaling(swimmer, surrogate, distances, point: int | None = None) -> list[dict]:
    """Simulate sideways gaits of several sizes with ``swimmer``: parasitic motion versus radius.

    Returns one row per distance: radius, area, achieved (x, y, beta) and the ratios
    ``|x / y|`` and ``|beta| / |y|``.
    """
    rows = []
    for D in distances:
        g = sideways_gait(surrogate, D, point=point, swimmer=swimmer)
        x, y, b = simulate_gait(swimmer, g, 65).poses[-1]
        r = g.params["radius"]
        rows.append({"distance": float(D), "radius": r, "area": math.pi * r * r, "x": x, "y": y, "beta": b,
                     "x_over_y": abs(x / y), "beta_over_y": abs(b / y), "first_order_y": g.design["first_order"]["y"]})
    return rows


def write_scaling(out_dir, rows, swimmer) -> None:
    from gaitopt.io.atomic import write_json, write_text

    out = Path(out_dir)
    lines = [
        f"Sideways gaits of the {swimmer.links}-link body ({swimmer.hydrodynamics}), direct BEM, one cycle:",
        "",
        "| target y | radius | area | x (BEM) | y (BEM) | beta (BEM) | abs(x/y) | abs(beta)/abs(y) |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(f"| {r['distance']:.4g} | {r['radius']:.4g} | {r['area']:.4g} | {r['x']:.3e} | {r['y']:.5g} | "
                     f"{r['beta']:.3e} | {r['x_over_y']:.3e} | {r['beta_over_y']:.3e} |")
    write_text(out / "scaling.md", "\n".join(lines) + "\n")
    write_json(out / "scaling.json", {"swimmer": swimmer_info(swimmer), "rows": rows})


def sideways_points(swimmer, surrogate, distance: float, period: float = 2.0 * math.pi, samples: int = 65) -> list[dict]:
    """The sideways circle about every zero-curvature crossing, simulated with ``swimmer``.

    One row per crossing of :func:`zero_curvature_points` (first-order radius for ``distance``;
    rows whose circle leaves the valid shapes are marked ``fits: False`` and not simulated), with
    the BEM motion and the path cost ``int abs(theta')^2 dt`` at ``period``.
    """
    from gaitopt.optimal.objectives import gait_costs

    rows = []
    for k, p in enumerate(zero_curvature_points(surrogate)):
        row = {"point": k, "theta": p["theta"], "gamma_v": p["gamma"][1]}
        try:
            g = sideways_gait(surrogate, distance, point=k, period=period, swimmer=swimmer)
        except UserError as err:
            rows.append({**row, "fits": False, "why": str(err)})
            continue
        gait = simulate_gait(swimmer, g, samples)
        x, y, b = gait.poses[-1]
        path = gait_costs(gait.t, gait.theta, gait.dtheta, surrogate, g.accelerations(samples))["path"]
        rows.append({**row, "fits": True, "radius": g.params["radius"], "clockwise": g.params["clockwise"],
                     "x": x, "y": y, "beta": b, "x_over_y": abs(x / y), "beta_over_y": abs(b / y), "path_cost": path})
    return rows


def write_points(out_dir, rows, swimmer, distance: float) -> None:
    """``points.md`` and ``points.json``: the table of :func:`sideways_points`."""
    from gaitopt.io.atomic import write_json, write_text

    out = Path(out_dir)
    lines = [
        f"Sideways circles about each zero-curvature crossing, {swimmer.links}-link body ({swimmer.hydrodynamics}), "
        f"first-order radius for y = {distance:g}, direct BEM, one cycle of period 2 pi:",
        "",
        "| crossing | theta | gamma_v | radius | x (BEM) | y (BEM) | beta (BEM) | abs(x/y) | path cost |",
        "|---:|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        th = f"({r['theta'][0]:.4f}, {r['theta'][1]:.4f})"
        if not r["fits"]:
            lines.append(f"| {r['point']} | {th} | {r['gamma_v']:.4g} | (circle leaves the valid shapes) | | | | | |")
            continue
        lines.append(f"| {r['point']} | {th} | {r['gamma_v']:.4g} | {r['radius']:.4g} | {r['x']:.4g} | {r['y']:.5g} | "
                     f"{r['beta']:.3e} | {r['x_over_y']:.3g} | {r['path_cost']:.4g} |")
    write_text(out / "points.md", "\n".join(lines) + "\n")
    write_json(out / "points.json", {"swimmer": swimmer_info(swimmer), "distance": distance, "rows": rows})

