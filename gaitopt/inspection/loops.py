"""Closed shape loops for curvature-inspection gaits: the :class:`LoopGait` and the circle and "from straight" families.

A :class:`LoopGait` is a closed curve ``theta(phase)`` in shape space, traversed once per
period at uniform phase speed.  :func:`circle_loop` is the paper's family (4.6) of circles about
a centre; :func:`straight_loop` is the family of ellipses with one end at the straight shape
(paper Fig. 7).  :func:`loop_samples` gives the phase samples every loop integral uses.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline

from gaitopt.errors import UserError
from gaitopt.physics.motion import ShapePath

#: number of phase samples used for loop integrals (periodic trapezoid rule)
LOOP_SAMPLES = 256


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
            raise UserError(f"period: {period!r}: a positive, finite duration is required")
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

    def path(self) -> ShapePath:
        """A :class:`gaitopt.physics.motion.ShapePath` of the analytic loop (for :func:`gaitopt.physics.motion.simulate`)."""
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


def loop_samples(loop: LoopGait | ArrayLike, n: int = LOOP_SAMPLES) -> tuple[NDArray, NDArray]:
    """Shapes and d(shape)/d(phase) at ``n`` uniform phases in [0, 1) of a loop.

    ``loop`` is a :class:`LoopGait` or an (m, 2) array of points along a closed curve (the
    closing point may be repeated), interpolated by a periodic cubic spline in uniform phase.

    Examples
    --------
    >>> pts, dpts = loop_samples(circle_loop((0.0, 0.0), 1.0), 4)
    >>> np.round(pts, 12).tolist()
    [[1.0, 0.0], [0.0, -1.0], [-1.0, -0.0], [-0.0, 1.0]]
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
