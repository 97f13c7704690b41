"""Desired planar paths ``r(t) = (x(t), y(t))`` for trajectory tracking (paper section 5).

A :class:`DesiredPath` is a C2 spline of time built from one of three sources:

* a parametric curve given by two expressions in ``t`` (the bounded evaluator
  :func:`gaitopt.io.expressions.parse_expression`), sampled densely and interpolated by a quintic spline;
* a list of points (a CSV file with columns ``x,y`` and optionally ``t``, or points inline in
  the problem file), interpolated (or smoothed) by a cubic spline in chord length or in ``t``;
* any pair of numpy callables (:meth:`DesiredPath.from_functions`).

A constant ``speed`` re-parametrises any of them by arc length.  The path gives the speed and
curvature of eq. (5.3), its tangent angle and the distance of points to the curve.  Input
problems (non-finite values, too few points, repeated points, time not increasing, a zero
speed) raise :class:`~gaitopt.errors.UserError` naming the file, key and value; a
self-intersecting path is allowed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import cumulative_simpson
from scipy.interpolate import BSpline, CubicSpline, make_interp_spline, make_smoothing_spline
from scipy.spatial import cKDTree

from gaitopt.errors import UserError
from gaitopt.io.expressions import parse_expression
from gaitopt.io.toml import SectionReader, parse_number

#: fewest points a point-list path may have (a cubic spline needs 4)
MIN_POINTS = 4
#: samples per parametric curve (quintic spline through them)
PARAMETRIC_SAMPLES = 2001
#: longest path duration (time units): the runs sample the path per gait cycle, so this bounds their memory
MAX_DURATION = 1e4
#: longest path (length units; the paper's body is about 130 long) and largest coordinate magnitude
MAX_LENGTH = 1e5
MAX_COORDINATE = 1e6


def check_extent(name: str, span: float, coordinates: ArrayLike | None = None, length: float | None = None,
                 keys: str = "") -> None:
    """Raise a one-line :class:`UserError` when a path asks for more than the bounds allow.

    ``span`` is its duration, ``coordinates`` its points, ``length`` its arc length; ``keys``
    names the problem-file keys that set them (for the message).  The bounds
    (:data:`MAX_DURATION`, :data:`MAX_LENGTH`, :data:`MAX_COORDINATE`) keep what a tracking run
    samples along the path (gait cycles times samples per cycle) to a few million points.

    Examples
    --------
    >>> check_extent("p.toml: path", 1e12, keys="path.t_range")
    Traceback (most recent call last):
    ...
    gaitopt.errors.UserError: p.toml: path: the path lasts 1e+12 time units (path.t_range); at most 1e+04 are allowed
    """
    where = f" ({keys})" if keys else ""
    if not span <= MAX_DURATION:
        raise UserError(f"{name}: the path lasts {span:.4g} time units{where}; at most {MAX_DURATION:.4g} are allowed")
    if coordinates is not None:
        big = float(np.max(np.abs(coordinates), initial=0.0))
        if not big <= MAX_COORDINATE:
            raise UserError(f"{name}: the path reaches |x| or |y| = {big:.4g}{where}; at most {MAX_COORDINATE:.4g} is allowed")
    if length is not None and not length <= MAX_LENGTH:
        raise UserError(f"{name}: the path is {length:.4g} long{where}; at most {MAX_LENGTH:.4g} length units are allowed")


@dataclass
class DesiredPath:
    """A desired planar trajectory ``r(t)``, ``t`` in ``[0, duration]``, as a C2 vector spline.

    Parameters
    ----------
    spline
        A scipy :class:`~scipy.interpolate.BSpline` of time with values of shape (2,), of
        degree at least 3.
    name
        Where the path came from (used in messages).

    Examples
    --------
    >>> p = DesiredPath.from_functions(lambda t: 50 * np.sin(t / 50), lambda t: 50 - 50 * np.cos(t / 50), 0, 100)
    >>> round(float(p.curvature(50.0)), 6)  # a circle of radius 50, counterclockwise
    0.02
    """

    spline: BSpline
    name: str = "path"
    _dense: NDArray | None = field(default=None, init=False, repr=False)
    _tree: cKDTree | None = field(default=None, init=False, repr=False)

    # -- construction -------------------------------------------------------------------------
    @classmethod
    def from_functions(
        cls, fx: Callable, fy: Callable, t0: float, t1: float, speed: float | None = None, name: str = "path",
        samples: int = PARAMETRIC_SAMPLES,
    ) -> DesiredPath:
        """A parametric curve ``(fx(t), fy(t))``, ``t`` in ``[t0, t1]`` (shifted to start at 0).

        Sampled at ``samples`` points and interpolated by a quintic spline.  With ``speed`` the
        curve is re-parametrised by arc length and followed at that constant speed.
        """
        check_extent(name, float(t1) - float(t0), [t0, t1], keys="t range")
        t = np.linspace(float(t0), float(t1), int(samples))
        pts = np.column_stack([np.asarray(fx(t), dtype=float) * np.ones_like(t), np.asarray(fy(t), dtype=float) * np.ones_like(t)])
        bad = np.nonzero(~np.all(np.isfinite(pts), axis=1))[0]
        if bad.size:
            k = int(bad[0])
            raise UserError(f"{name}: the curve is not finite at t = {float(t[k])!r} (x = {float(pts[k, 0])!r}, y = {float(pts[k, 1])!r}); finite values on the whole range are required")
        check_extent(name, float(t1) - float(t0), pts, float(np.sum(np.hypot(*np.diff(pts, axis=0).T))), keys="x, y")
        path = cls(make_interp_spline(t - t[0], pts, k=5), name)
        path._check_speed()
        return path.reparametrised(speed) if speed is not None else path

    @classmethod
    def from_points(
        cls, points: ArrayLike, t: ArrayLike | None = None, speed: float | None = None, smoothing: float = 0.0,
        name: str = "points",
    ) -> DesiredPath:
        """A path through (or near) the points, shape (n, 2), with ``n >= 4``.

        Without ``t`` the points are parametrised by chord length and followed at ``speed``;
        with ``t`` (strictly increasing) they are reached at those times, and ``speed``
        (optional) re-parametrises by arc length.  ``smoothing`` > 0 uses a cubic smoothing
        spline (:func:`scipy.interpolate.make_smoothing_spline`, ``lam = smoothing``) instead
        of interpolation.  Self-intersecting point lists are allowed.
        """
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise UserError(f"{name}: points must be pairs (x, y); got an array of shape {pts.shape}")
        if pts.shape[0] < MIN_POINTS:
            raise UserError(f"{name}: {pts.shape[0]} point(s) given; at least {MIN_POINTS} are required")
        bad = np.nonzero(~np.all(np.isfinite(pts), axis=1))[0]
        if bad.size:
            k = int(bad[0])
            raise UserError(f"{name}: point {k + 1} = ({float(pts[k, 0])!r}, {float(pts[k, 1])!r}) is not finite; finite x and y are required")
        check_extent(name, 0.0, pts, keys="points")
        step = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        check_extent(name, 0.0, length=float(np.sum(step)), keys="points")
        if t is None:
            rep = np.nonzero(step == 0.0)[0]
            if rep.size:
                k = int(rep[0])
                raise UserError(f"{name}: points {k + 1} and {k + 2} coincide at ({float(pts[k, 0])!r}, {float(pts[k, 1])!r}); consecutive points must differ")
            if speed is None:
                raise UserError(f"{name}: points without times need a speed (path.speed > 0)")
            u = np.concatenate([[0.0], np.cumsum(step)]) / float(speed)  # chord length, then arc length below
            check_extent(name, float(u[-1]), keys="chord length / speed")
        else:
            u = np.asarray(t, dtype=float)
            if u.shape != (pts.shape[0],):
                raise UserError(f"{name}: {u.size} times for {pts.shape[0]} points")
            bad = np.nonzero(~np.isfinite(u))[0]
            if bad.size:
                raise UserError(f"{name}: time t = {float(u[bad[0]])!r} at point {int(bad[0]) + 1} is not finite")
            dec = np.nonzero(np.diff(u) <= 0)[0]
            if dec.size:
                k = int(dec[0])
                raise UserError(f"{name}: t is not strictly increasing at point {k + 2} (t = {float(u[k + 1])!r} after {float(u[k])!r})")
            u = u - u[0]
            check_extent(name, float(u[-1]), keys="t")
        if smoothing and smoothing > 0:
            sx = make_smoothing_spline(u, pts[:, 0], lam=float(smoothing))
            sy = make_smoothing_spline(u, pts[:, 1], lam=float(smoothing))
            spline = BSpline(sx.t, np.column_stack([sx.c, sy.c]), sx.k)
        else:
            spline = make_interp_spline(u, pts, k=3)
        path = cls(spline, name)
        path._check_speed()
        return path.reparametrised(speed) if speed is not None else path

    def reparametrised(self, speed: float, samples: int | None = None) -> DesiredPath:
        """The same curve followed at constant ``speed`` (arc-length re-parametrisation).

        Arc length ``s(t)`` by Simpson's rule on a dense grid, inverted by interpolation; the
        curve is resampled uniformly in ``s`` and interpolated by a quintic spline of time.
        """
        if not (np.isfinite(speed) and speed > 0):
            raise UserError(f"{self.name}: speed = {speed!r}: a positive finite number is required")
        length = self.length()
        check_extent(self.name, length / float(speed), length=length, keys=f"length {length:.4g} / speed {float(speed):.4g}")
        n = samples or max(PARAMETRIC_SAMPLES, 8 * self.spline.t.size)
        t = np.linspace(0.0, self.duration, n)
        s = cumulative_simpson(self.speed(t), x=t, initial=0.0)
        m = max(PARAMETRIC_SAMPLES, n)
        s_new = np.linspace(0.0, s[-1], m)
        t_of_s = CubicSpline(s, t)(s_new)  # s(t) is strictly increasing (the speed was checked)
        pts = self.position(t_of_s)
        return DesiredPath(make_interp_spline(s_new / float(speed), pts, k=5), self.name)

    def scaled(self, factor: float) -> DesiredPath:
        """The path scaled by ``factor`` in space and time (same speed, curvature / factor).

        Examples
        --------
        >>> p = DesiredPath.from_functions(lambda t: 50 * np.sin(t / 50), lambda t: 50 - 50 * np.cos(t / 50), 0, 100)
        >>> round(float(p.scaled(2.0).curvature(100.0)), 6)
        0.01
        """
        f = float(factor)
        if not (np.isfinite(f) and f > 0):
            raise ValueError(f"scale factor must be positive, got {factor!r}")
        sp = self.spline
        return DesiredPath(BSpline(sp.t * f, sp.c * f, sp.k), f"{self.name} (scaled by {f:g})")

    def _check_speed(self) -> None:
        t = np.linspace(0.0, self.duration, max(2001, 10 * self.spline.t.size))
        d = self.velocity(t)
        v = np.hypot(d[:, 0], d[:, 1])
        scale = float(np.max(v)) if v.size else 0.0
        k = int(np.argmin(v))
        # a stop, or a reversal between two samples (a cusp: the direction flips)
        flips = np.nonzero(np.einsum("ij,ij->i", d[:-1], d[1:]) <= 0.0)[0]
        if flips.size and v[k] > 1e-6 * scale:
            k = int(flips[0])
        if not (scale > 0 and v[k] > 1e-6 * scale) or flips.size:
            x, y = self.position(t[k])
            raise UserError(
                f"{self.name}: the path stops or turns back (speed {v[k]:.3g}) at t = {t[k]:.6g}, (x, y) = ({x:.6g}, {y:.6g}); "
                "its curvature is undefined there (a path must keep moving: drop repeated points or cusps)"
            )

    # -- evaluation ---------------------------------------------------------------------------
    @property
    def duration(self) -> float:
        """Time to follow the path, ``t`` runs over ``[0, duration]``."""
        return float(self.spline.t[-1] - self.spline.t[0])

    def position(self, t: ArrayLike) -> NDArray:
        """``r(t)``, shape (..., 2)."""
        return self.spline(np.clip(t, 0.0, self.duration))

    def velocity(self, t: ArrayLike) -> NDArray:
        return self.spline(np.clip(t, 0.0, self.duration), nu=1)

    def acceleration(self, t: ArrayLike) -> NDArray:
        return self.spline(np.clip(t, 0.0, self.duration), nu=2)

    def speed(self, t: ArrayLike) -> NDArray:
        """``v(t) = sqrt(x'^2 + y'^2)`` (eq. 5.3)."""
        d = self.velocity(t)
        return np.hypot(d[..., 0], d[..., 1])

    def curvature(self, t: ArrayLike) -> NDArray:
        """Signed curvature ``kappa = (x' y'' - y' x'') / v^3`` (eq. 5.3), counterclockwise positive."""
        d, dd = self.velocity(t), self.acceleration(t)
        v = np.hypot(d[..., 0], d[..., 1])
        return (d[..., 0] * dd[..., 1] - d[..., 1] * dd[..., 0]) / v**3

    def tangent_angle(self, t: ArrayLike) -> NDArray:
        """Direction of motion ``atan2(y', x')`` (unwrapped along an increasing ``t``)."""
        d = self.velocity(t)
        a = np.arctan2(d[..., 1], d[..., 0])
        return np.unwrap(a) if a.ndim == 1 else a

    def length(self) -> float:
        t = np.linspace(0.0, self.duration, 4001)
        return float(cumulative_simpson(self.speed(t), x=t, initial=0.0)[-1])

    def dense(self, spacing: float | None = None) -> NDArray:
        """A dense polyline of the curve, evenly spaced in arc length (default spacing:
        length / 20000, at most 0.05)."""
        if self._dense is None:
            L = self.length()
            h = spacing or min(0.05, L / 20000.0)
            n = int(min(200000, max(2001, np.ceil(L / h) + 1)))
            t = np.linspace(0.0, self.duration, 4001)
            s = cumulative_simpson(self.speed(t), x=t, initial=0.0)
            self._dense = self.position(np.interp(np.linspace(0.0, s[-1], n), s, t))
            self._tree = cKDTree(self._dense)
        return self._dense

    def distance(self, points: ArrayLike, extend: bool = True) -> NDArray:
        """Euclidean distance of each point (..., 2) to the curve (nearest point on it).

        The curve is a dense polyline; each point is projected on the two segments beside its
        nearest vertex, so the result is exact for that polyline.  With ``extend`` the curve is
        continued by rays along its end tangents, so a swimmer that is early or late at an end
        is measured by its sideways deviation only (timing has its own metric).

        Examples
        --------
        >>> p = DesiredPath.from_functions(lambda t: t, lambda t: 0 * t, 0, 10)
        >>> p.distance([[5.0, 2.0], [12.0, 1.0]]).round(6).tolist()
        [2.0, 1.0]
        """
        poly = self.dense()
        p = np.asarray(points, dtype=float)
        flat = p.reshape(-1, 2)
        _, i = self._tree.query(flat)
        best = np.linalg.norm(flat - poly[i], axis=1)
        for j0 in (i - 1, i):
            j0 = np.clip(j0, 0, poly.shape[0] - 2)
            a, b = poly[j0], poly[j0 + 1]
            ab = b - a
            lam = np.clip(np.einsum("ij,ij->i", flat - a, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
            best = np.minimum(best, np.linalg.norm(flat - (a + lam[:, None] * ab), axis=1))
        if extend:
            for t_end, sign in ((0.0, -1.0), (self.duration, 1.0)):
                tan = self.velocity(t_end)
                tan = sign * tan / np.linalg.norm(tan)
                q = flat - self.position(t_end)
                along = q @ tan
                ray = np.abs(q[:, 0] * tan[1] - q[:, 1] * tan[0])
                best = np.where(along > 0, np.minimum(best, ray), best)
        return best.reshape(p.shape[:-1])


# -- files ----------------------------------------------------------------------------------
def read_points_csv(path: str | Path) -> tuple[NDArray, NDArray | None]:
    """Read ``x, y`` (and optionally ``t``) columns from a CSV file with a header line
    (leading ``#`` comment lines and blank lines are skipped).

    Returns the points (n, 2) and the times (n,) or None.  Errors name the file, row and value.
    """
    p = Path(path)
    if not p.is_file():
        raise UserError(f"{path}: no such file (a CSV with a header naming columns x,y and optionally t is required)")
    raw = p.read_text().splitlines()
    first = next((k for k, line in enumerate(raw) if line.strip() and not line.lstrip().startswith("#")), len(raw))
    lines = raw[first:]  # leading comment lines (#) are skipped
    if not lines:
        raise UserError(f"{path}: empty file; a header naming columns x,y (and optionally t) is required")
    names = [h.strip() for h in lines[0].split(",")]
    missing = [c for c in ("x", "y") if c not in names]
    if missing:
        raise UserError(f"{path}: header {lines[0]!r} lacks column(s) {', '.join(missing)}; required: x,y (optional: t)")
    rows = []
    for k, line in enumerate(lines[1:], start=first + 2):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        cells = [c.strip() for c in line.split(",")]
        if len(cells) != len(names):
            raise UserError(f"{path}: line {k} has {len(cells)} values but the header names {len(names)} columns")
        vals = []
        for name, c in zip(names, cells):
            try:
                v = float(c)
            except ValueError:
                raise UserError(f"{path}: line {k}: {name} = {c!r} is not a number") from None
            if not math.isfinite(v):
                raise UserError(f"{path}: line {k}: {name} = {c!r} is not finite; finite numbers are required")
            vals.append(v)
        rows.append(vals)
    data = np.array(rows, dtype=float).reshape(-1, len(names))
    pts = data[:, [names.index("x"), names.index("y")]]
    t = data[:, names.index("t")] if "t" in names else None
    return pts, t


KINDS = ("parametric", "points", "csv")


def path_from_config(section, file: str = "<problem>", base_dir: str | Path = ".") -> DesiredPath:
    """Build a :class:`DesiredPath` from a problem file's ``[path]`` table (strictly validated).

    Kinds::

        kind = "parametric"; x = "<expr in t>"; y = "<expr in t>"; t_range = [t0, t1]; speed = v (optional)
        kind = "points";     points = [[x, y], ...]; t = [...] (optional); speed = v; smoothing = lam (optional)
        kind = "csv";        file = "points.csv" (relative to the problem file); speed = v; smoothing = lam

    Numbers may be ``pi`` strings (``"2*pi"``) as in the other problem files.

    Examples
    --------
    >>> p = path_from_config({"kind": "parametric", "x": "t", "y": "0*t", "t_range": [0, 10]})
    >>> round(p.duration, 6), round(float(p.speed(5.0)), 6)
    (10.0, 1.0)
    """
    r = section if isinstance(section, SectionReader) else SectionReader(section, file, "path")
    if not r.has("kind"):
        raise r.error("kind", None, "this key is required; one of " + ", ".join(f'"{k}"' for k in KINDS) + " is allowed")
    kind = r.choice("kind", "", KINDS)
    speed = r.number("speed", None, lo=0.0, lo_open=True)
    where = f"{r.file}: {r.key('')}".rstrip(".")
    if kind == "parametric":
        for key in ("x", "y", "t_range"):
            if not r.has(key):
                raise r.error(key, None, "this key is required for kind \"parametric\"")
        fx = parse_expression(r.raw("x"), f"{r.file}: {r.key('x')}")
        fy = parse_expression(r.raw("y"), f"{r.file}: {r.key('y')}")
        tr = r.raw("t_range")
        vals = [parse_number(v) for v in tr] if isinstance(tr, list) and len(tr) == 2 else [None, None]
        ok = all(v is not None and abs(v) <= MAX_COORDINATE for v in vals) and 0 < vals[1] - vals[0] <= MAX_DURATION
        if not ok:
            raise r.error("t_range", tr, f"two numbers [t0, t1] with t0 < t1 <= t0 + {MAX_DURATION:g} and |t| <= {MAX_COORDINATE:g} are allowed")
        r.done()
        return DesiredPath.from_functions(fx, fy, vals[0], vals[1], speed=speed, name=where)
    smoothing = r.number("smoothing", 0.0, lo=0.0)
    if kind == "points":
        pts = r.raw("points")
        if not isinstance(pts, list) or not all(isinstance(q, list) and len(q) == 2 for q in pts):
            raise r.error("points", pts, "a list of [x, y] pairs is allowed")
        xy = []
        for k, q in enumerate(pts):
            v = [parse_number(c) for c in q]
            if any(c is None or not math.isfinite(c) for c in v):
                raise r.error(f"points[{k}]", q, "a pair of finite numbers [x, y] is allowed")
            xy.append(v)
        t = r.raw("t")
        if t is not None:
            if not isinstance(t, list):
                raise r.error("t", t, "a list of times, one per point, is allowed")
            tv = [parse_number(c) for c in t]
            bad = [k for k, c in enumerate(tv) if c is None or not math.isfinite(c)]
            if bad:
                raise r.error(f"t[{bad[0]}]", t[bad[0]], "a finite number is allowed")
            t = tv
        r.done()
        return DesiredPath.from_points(xy, t=t, speed=speed, smoothing=smoothing, name=f"{r.file}: {r.key('points')}")
    fname = r.raw("file")
    if not isinstance(fname, str) or not fname:
        raise r.error("file", fname, "a CSV file name (relative to the problem file) is required")
    r.done()
    csv = Path(fname) if Path(fname).is_absolute() else Path(base_dir) / fname
    pts, t = read_points_csv(csv)
    return DesiredPath.from_points(pts, t=t, speed=speed, smoothing=smoothing, name=str(csv))
