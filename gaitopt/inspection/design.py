"""Curvature-inspection gait design: pick one loop of a family so that its enclosed curvature gives the wanted motion.

The paper's design by eye (secs. 3, 4.1, 4.5), automated: each designer picks one member of a
one-parameter loop family (:mod:`gaitopt.inspection.loops`) by 1-D root finding
(:func:`scipy.optimize.brentq`) on the curvature it encloses (Theorem 3.1, eq. 3.5,
:mod:`gaitopt.inspection.stokes`):

* :func:`circle_rotation_gait` -- circles about a centre, the paper's family (4.6);
* :func:`rotation_gait_from_straight` -- ellipses with one end of the major axis at the straight
  shape ``theta = 0``, reaching along a ray into a "C" region (paper Fig. 7);
* :func:`sideways_gait` -- a small circle about a point where ``gamma_omega = gamma_u = 0``
  (:func:`zero_curvature_points`; paper sec. 4.5, Fig. 15), sized by the first Magnus term (4.7):
  ``(x, y, beta) ~ -area * gamma`` for a counter-clockwise loop.

Errors (:class:`~gaitopt.errors.UserError`) name the designer's parameter (``beta``, ``centre``,
``distance``, ...), first in the message.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from contourpy import contour_generator
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq, root

from gaitopt.errors import UserError
from gaitopt.inspection.loops import LoopGait, circle_loop, straight_loop
from gaitopt.inspection.stokes import enclosed_curvature, grid_box, loop_clearance, predicted_motion
from gaitopt.physics.motion import simulate
from gaitopt.physics.swimmer import Swimmer


def finite(name: str, value) -> float:
    """``value`` as a finite float, else a :class:`UserError` naming the parameter ``name``.

    Examples
    --------
    >>> finite("beta", "0.5")
    0.5
    """
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise UserError(f"{name}: {value!r}: a finite number is required") from None
    if not np.isfinite(x):
        raise UserError(f"{name}: {value!r}: a finite number is required")
    return x


def check_exact(swimmer: Swimmer | None, g: LoopGait, n: int = 200) -> None:
    """Verify the loop with exact ellipse distances (raise if the surrogate let it through invalid).

    Records the closest approach in ``g.design["min_distance_exact"]``; does nothing without a
    ``swimmer``.

    Examples
    --------
    >>> from gaitopt import Swimmer
    >>> g = circle_loop((-1.5, 1.5), 0.3)
    >>> check_exact(Swimmer(hydrodynamics="decoupled"), g)
    >>> g.design["min_distance_exact"] > 1.0
    True
    """
    if swimmer is None:
        return
    _, th, _ = g.samples(n + 1)
    d, where = swimmer.min_gap(th[:-1])
    g.design["min_distance_exact"] = d
    if d < swimmer.clearance:
        raise UserError(
            f"designed loop is invalid: links come {d:.4g} apart at theta = ({where[0]:.4g}, {where[1]:.4g}), closer "
            f"than the clearance {swimmer.clearance:.4g} (the surrogate's distance is inexact there); use a margin"
        )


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
        raise UserError("beta: 0: a non-zero net rotation is required")
    if best is None:
        most = float(np.max(np.abs(b)))
        raise UserError(
            f"beta {target:.6g}: unreachable with {what}: the valid loops (size up to {s_max:.4g}) turn the body "
            f"by at most {most:.4g} rad; allowed: |beta| < {most:.4g}"
        )
    i, cw, sgn = best
    lo, hi = float(sizes[i]), float(sizes[i + 1])
    x = brentq(lambda x: sgn * beta(x) - target, lo, hi, xtol=1e-12, rtol=1e-12)
    return float(x), cw, {"bracket": [lo, hi], "size_max_valid": float(s_max)}


def _designed(g: LoopGait, method: str, beta: float, info: dict, surrogate, swimmer) -> LoopGait:
    """``g`` with its design record (method, target, predicted motion, root finding) after the exact clearance check."""
    g.design = {"method": method, "target": {"beta": beta}, "predicted": predicted_motion(surrogate, g), **info}
    check_exact(swimmer, g)
    return g


def circle_rotation_gait(
    surrogate,
    beta: float,
    centre: ArrayLike = (-1.5, 1.5),
    period: float = 2.0 * math.pi,
    margin: float = 0.0,
    swimmer: Swimmer | None = None,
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
    beta = finite("beta", beta)
    c = np.asarray(centre, dtype=float)
    if c.shape != (2,) or not np.all(np.isfinite(c)):
        raise UserError(f"centre: {centre!r}: two finite shape angles are required")
    box = grid_box(surrogate, theta_max)
    lo1, hi1, lo2, hi2 = box
    if not (lo1 < c[0] < hi1 and lo2 < c[1] < hi2):
        raise UserError(f"centre: {c.tolist()}: must lie inside the shape box [{lo1:g}, {hi1:g}] x [{lo2:g}, {hi2:g}]")
    if surrogate.clearance(c) < margin:
        raise UserError(f"centre: {c.tolist()}: this shape is invalid (links closer than the clearance)")
    r_hi = float(min(c[0] - lo1, hi1 - c[0], c[1] - lo2, hi2 - c[1]))
    r_max = _largest_valid_size(surrogate, lambda r: circle_loop(c, r), r_hi, margin, box)
    r, cw, info = _solve_size(surrogate, lambda r, cw: circle_loop(c, r, cw), beta, r_max, f"circles about {c.tolist()}")
    g = circle_loop(c, r, cw).with_period(period)
    return _designed(g, "circle about a centre, radius by brentq on the enclosed omega-curvature (eq. 3.5)",
                     beta, info, surrogate, swimmer)


def rotation_gait_from_straight(
    surrogate,
    beta: float,
    direction: float | None = None,
    width: float = 0.6,
    period: float = 2.0 * math.pi,
    margin: float = 0.0,
    swimmer: Swimmer | None = None,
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
    beta = finite("beta", beta)
    width = finite("width", width)
    if not (0.05 <= width <= 2.0):
        raise UserError(f"width: {width!r}: a minor/major axis ratio in [0.05, 2] is allowed")
    box = grid_box(surrogate, theta_max)
    lo1, hi1, lo2, hi2 = box
    if direction is None:
        # the "C" ray whose curvature has the sign of beta (clockwise loops)
        probe = [surrogate.curvature(0.6 * np.array([math.cos(d), math.sin(d)]) * min(hi1, hi2))[2]
                 for d in (0.75 * math.pi, -0.25 * math.pi)]
        direction = 0.75 * math.pi if probe[0] * beta >= probe[1] * beta else -0.25 * math.pi
    direction = finite("direction", direction)
    e = np.array([math.cos(direction), math.sin(direction)])
    # upper bound on the reach: the ellipse stays in the grid box
    ends = ((e[0], hi1 if e[0] > 0 else -lo1), (e[1], hi2 if e[1] > 0 else -lo2))
    reach_hi = 0.98 * min(abs(b / x) if abs(x) > 1e-12 else np.inf for x, b in ends)
    reach_hi = min(reach_hi, 0.98 * min(hi1 - lo1, hi2 - lo2))
    L_max = _largest_valid_size(surrogate, lambda L: straight_loop(L, direction, width), reach_hi, margin, box)
    L, cw, info = _solve_size(
        surrogate, lambda L, cw: straight_loop(L, direction, width, cw), beta, L_max,
        f"loops from the straight shape along direction {direction:.4g} rad",
    )
    g = straight_loop(L, direction, width, cw).with_period(period)
    return _designed(g, "ellipse from the straight shape along a ray, reach by brentq on the enclosed omega-curvature "
                     "(eq. 3.5)", beta, info, surrogate, swimmer)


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
    lo1, hi1, lo2, hi2 = grid_box(surrogate)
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


def _fmt_points(pts) -> str:
    return "; ".join(f"{k}: ({p['theta'][0]:.4f}, {p['theta'][1]:.4f})" for k, p in enumerate(pts))


def _candidates(pts: list[dict], point) -> list[dict]:
    """The crossings ``sideways_gait`` may use: the one named by ``point`` (index or nearby shape), or all."""
    if point is not None and np.ndim(point) == 1:
        guess = np.asarray(point, dtype=float)
        chosen = min(pts, key=lambda p: np.linalg.norm(np.asarray(p["theta"]) - guess))
        if np.linalg.norm(np.asarray(chosen["theta"]) - guess) > 0.3:
            raise UserError(f"point: {guess.tolist()}: no zero-curvature crossing near it; crossings: " + _fmt_points(pts))
        return [chosen]
    if point is not None:
        k = int(point)
        if not 0 <= k < len(pts):
            raise UserError(f"point: {k}: an index 0..{len(pts) - 1} is allowed; crossings: " + _fmt_points(pts))
        return [pts[k]]
    return pts


def _sideways_circle(p: dict, index: int, distance: float, period: float, radius: float | None = None) -> LoopGait:
    """The circle about crossing ``p`` (number ``index``) moving the body ``distance`` sideways to first order.

    First Magnus term (4.7): a counter-clockwise loop of area ``a`` gives ``y ~ -a gamma_v``; the
    radius is ``sqrt(a / pi)`` unless given.
    """
    gv = p["gamma"][1]
    area = abs(distance) / abs(gv)
    r = math.sqrt(area / math.pi) if radius is None else radius
    ccw = (-gv * distance) > 0  # ccw: y ~ -area * gamma_v
    g = circle_loop(p["theta"], r, clockwise=not ccw).with_period(period)
    g.kind = "sideways"
    g.params["point_index"] = index
    return g


def _surrogate_motion(surrogate, g: LoopGait) -> NDArray:
    """Net motion ``(x, y, beta)`` of one cycle of ``g`` simulated on the surrogate."""
    return simulate(surrogate, np.array([0.0, g.period]), g.path(), rtol=1e-10)[-1]


def _purest_fit(surrogate, pts, order, distance, period, margin, box) -> tuple[dict, LoopGait]:
    """Among the crossings ``order``, the first-order circle that stays valid and has the least ``|x / y|``."""
    fits, radii = [], []
    for p in order:
        g = _sideways_circle(p, pts.index(p), distance, period)
        radii.append(g.params["radius"])
        if loop_clearance(surrogate, g, box=box) >= margin:
            fits.append((p, g))
    if not fits:
        raise UserError(
            f"distance: {distance!r}: needs a circle of radius >= {min(radii):.3g} about the zero-curvature "
            "crossing(s), which leaves the valid shapes; use a smaller distance"
        )
    if len(fits) > 1:  # the crossing whose cycle is purest: least forward motion per lateral motion
        purity = [abs(m[0] / m[1]) for m in (_surrogate_motion(surrogate, g) for _, g in fits)]
        return fits[int(np.argmin(purity))]
    return fits[0]


def _refined_circle(surrogate, p, index, distance, period, radius, margin, box) -> LoopGait:
    """The circle about ``p`` whose radius (brentq near ``radius``) makes the surrogate simulation meet ``distance``."""

    def lateral(rr):
        return _surrogate_motion(surrogate, _sideways_circle(p, index, distance, period, rr))[1] - distance

    lo, hi = 0.5 * radius, 1.5 * radius
    if lateral(lo) * lateral(hi) > 0:
        raise UserError(f"refine: the surrogate's lateral motion does not reach {distance!r} for radii in [{lo:.4g}, {hi:.4g}]")
    g = _sideways_circle(p, index, distance, period, float(brentq(lateral, lo, hi, xtol=1e-12)))
    if loop_clearance(surrogate, g, box=box) < margin:
        raise UserError(f"distance: {distance!r}: the refined circle (r = {g.params['radius']:.4g}) leaves the valid region")
    return g


def sideways_gait(
    surrogate,
    distance: float,
    point: int | ArrayLike | None = None,
    period: float = 2.0 * math.pi,
    refine: bool = False,
    margin: float = 0.0,
    swimmer: Swimmer | None = None,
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
    distance = finite("distance", distance)
    if distance == 0:
        raise UserError("distance: 0: a non-zero lateral displacement is required")
    pts = zero_curvature_points(surrogate, margin=margin)
    if not pts:
        raise UserError("no valid shape where the zero contours of gamma_omega and gamma_u cross on this table")
    order = _candidates(pts, point)
    box = grid_box(surrogate, theta_max)
    p, g = _purest_fit(surrogate, pts, order, distance, period, margin, box)
    area = abs(distance) / abs(p["gamma"][1])
    signed_area = -area if g.params["clockwise"] else area  # first Magnus term (4.7): (x, y, beta) ~ -signed area * gamma
    design = {
        "method": "circle about a zero of (gamma_omega, gamma_u), radius from y ~ -area gamma_v (eq. 4.7, first term)",
        "target": {"y": distance},
        "point": p,
        "crossings": pts,
        "first_order": dict(zip(("x", "y", "beta"), (-signed_area * np.asarray(p["gamma"])).tolist())),
        "radius_first_order": g.params["radius"],
    }
    if refine:
        g = _refined_circle(surrogate, p, pts.index(p), distance, period, g.params["radius"], margin, box)
        design["method"] += "; radius refined by brentq on the surrogate simulation"
    design["predicted"] = predicted_motion(surrogate, g)
    g.design = design
    check_exact(swimmer, g)
    return g
