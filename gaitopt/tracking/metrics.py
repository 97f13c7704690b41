"""Measuring a tracking run: simulation of piecewise shape paths and the tracking errors and effort."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gaitopt.physics.motion import ShapePath, simulate
from gaitopt.physics.swimmer import Swimmer
from gaitopt.tracking.paths import DesiredPath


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
    c = swimmer.centroid(theta, poses)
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


def simulate_piecewise(
    model, t: ArrayLike, shape: ShapePath, breaks: ArrayLike, s0: ArrayLike, rtol: float = 1e-8, method: str = "magnus"
) -> NDArray:
    """:func:`gaitopt.physics.motion.simulate` restarted at every break point of a piecewise shape path.

    The shape paths here are smooth between their knots only (``theta''`` jumps there); one
    integration per piece avoids the step rejections at every kink (5x fewer connection
    evaluations for the tracker's path).  ``method`` as in :func:`~gaitopt.physics.motion.simulate`.
    Returns the poses at ``t`` (increasing).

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
        p = simulate(model, tt, shape, s0=s, rtol=rtol, method=method)
        out[sel] = p[np.searchsorted(tt, t[sel])]
        s = p[-1]
    return out
