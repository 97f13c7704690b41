"""The shape paths the report simulates besides loop (4.6), the rotation a loop encloses (Theorem 3.1)
and the direct-BEM simulation at the report's tolerances.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gaitopt.errors import UserError
from gaitopt.inspection.design import rotation_gait_from_straight
from gaitopt.physics.motion import ShapePath, simulate
from gaitopt.physics.swimmer import Swimmer

#: the designer of the gait from straight, as the report names it
DESIGNER = f"{rotation_gait_from_straight.__module__}.{rotation_gait_from_straight.__qualname__}"


def reparametrised(path: ShapePath, amp: float = 0.6) -> ShapePath:
    """The same loop traversed at a non-uniform speed: ``tau(t) = t + amp sin t`` (monotone for amp < 1).

    Examples
    --------
    >>> from gaitopt.physics.motion import loop46
    >>> bool(np.allclose(reparametrised(loop46()).theta(np.pi), loop46().theta(np.pi)))
    True
    """

    def th(t):
        return path.theta(np.asarray(t) + amp * np.sin(t))

    def dth(t):
        return path.dtheta(np.asarray(t) + amp * np.sin(t)) * (1.0 + amp * np.cos(t))

    return ShapePath(th, dth)


def detour_paths(start: ArrayLike) -> tuple[ShapePath, ShapePath]:
    """Paths on ``u`` in [0, 1] from the straight shape out to ``start`` and back (smoothstep, rest at both ends; Fig. 3).

    Examples
    --------
    >>> out, back = detour_paths([1.0, -1.0])
    >>> out.theta(1.0).tolist(), np.abs(back.theta(1.0)).tolist(), out.dtheta(0.0).tolist()
    ([1.0, -1.0], [0.0, 0.0], [0.0, -0.0])
    """
    start = np.asarray(start)
    out = ShapePath(lambda u: np.outer(3 * np.asarray(u) ** 2 - 2 * np.asarray(u) ** 3, start).reshape(np.shape(u) + (2,)),
                    lambda u: np.outer(6 * np.asarray(u) - 6 * np.asarray(u) ** 2, start).reshape(np.shape(u) + (2,)))
    back = ShapePath(lambda u: out.theta(1.0 - np.asarray(u)), lambda u: -out.dtheta(1.0 - np.asarray(u)))
    return out, back


def enclosed_rotation(model, points: ArrayLike) -> float:
    """Net rotation of Theorem 3.1 (eq. 3.2/3.5) from the connection: ``beta = -oint A_omega . dtheta``
    (trapezoid rule over the closed polyline ``points``).

    Examples
    --------
    >>> from gaitopt.physics.motion import loop46
    >>> round(enclosed_rotation(Swimmer(hydrodynamics="decoupled"), loop46().theta(np.linspace(0, 2 * np.pi, 361))), 3)
    0.773
    """
    p = np.asarray(points, dtype=float)
    if not np.allclose(p[0], p[-1]):
        p = np.vstack([p, p[:1]])
    A = np.asarray(model.connection(p))[..., 2, :]
    d = np.diff(p, axis=0)
    return float(-np.sum(0.5 * (A[1:] + A[:-1]) * d))


def simulate_bem(sw: Swimmer, t: NDArray, path: ShapePath, rtol: float, s0: ArrayLike = (0.0, 0.0, 0.0)) -> NDArray:
    """:func:`gaitopt.physics.motion.simulate` with the report's absolute tolerance 1e-10."""
    return simulate(sw, t, path, s0=s0, rtol=rtol, atol=1e-10)


def gait_from_straight(surrogate, swimmer: Swimmer, beta: float) -> tuple[ShapePath, float, dict]:
    """The gait from the straight shape turning the body by ``beta`` (Fig. 7), designed on ``surrogate``
    by :func:`gaitopt.inspection.design.rotation_gait_from_straight` with the clearance margin 0, then
    0.1 and 0.25 times the swimmer's clearance until one succeeds.

    Returns the path, its period and what the designer reports (``params``, ``margin``, ``predicted_beta``).
    """
    last = None
    for margin_factor in (0.0, 0.1, 0.25):
        try:
            g = rotation_gait_from_straight(surrogate, beta, swimmer=swimmer, margin=margin_factor * swimmer.clearance)
            info = {"designer": DESIGNER, "params": g.params, "margin": margin_factor * swimmer.clearance}
            info["predicted_beta"] = g.design.get("predicted", {}).get("beta")
            return ShapePath(g.theta, g.dtheta), float(g.period), info
        except UserError as err:
            last = err
    raise last
