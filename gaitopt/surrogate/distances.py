"""Smooth per-pair link distances as functions of the shape, for the optimiser's clearance constraints.

The minimum distance over all link pairs has kinks where the closest pair changes, and it falls
steeply near contact, so a spline of it on the connection grid is poor.  Instead each
constrained pair gets its own smooth spline of its exact signed distance (docs/tables-and-surrogate.md):

* three links: pair (1, 3) depends on ``theta1`` only and pair (2, 3) on ``theta2`` only (1-D
  cubic splines, because link 3 carries the body frame); pair (1, 2) depends on both (bicubic);
* two links: pair (1, 2) only (bicubic).

They are sampled much finer than the connection (the exact distance is cheap: one vectorised
Newton solve of the closest-point conditions over all shapes at once,
:func:`gaitopt.physics.distance.ellipse_distances` via
:meth:`gaitopt.physics.swimmer.Swimmer.link_distances`) and the distance is *signed*: it
continues through contact as minus the overlap depth, so a spline across contact stays smooth and an
infeasible iterate of the optimiser still sees a gradient pointing back to the valid region.
Constraints are ``distance_ij(theta) >= swimmer.clearance`` for every pair.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import make_interp_spline

from gaitopt.physics.swimmer import Swimmer


def radius_of_curvature(a: float, b: float, t: ArrayLike) -> NDArray:
    """Radius of curvature of the ellipse ``(a cos t, b sin t)`` at parameter ``t``."""
    t = np.asarray(t, dtype=float)
    return (a * a * np.sin(t) ** 2 + b * b * np.cos(t) ** 2) ** 1.5 / (a * b)


def pair_distances(swimmer: Swimmer, theta: ArrayLike, pair: tuple[int, int], return_radius: bool = False):
    """Exact signed distance of links ``pair = (i, j)`` (1-based) at many shapes.

    ``theta`` has shape (..., 2); the result has shape (...): ``swimmer.link_distances(theta,
    [pair])`` (:meth:`gaitopt.physics.swimmer.Swimmer.link_distances`).  With ``return_radius``,
    also the radii of curvature of both boundaries at the closest points (NaN where the links
    overlap), the length scales on which the gap changes shape near contact.

    Examples
    --------
    >>> from gaitopt import Swimmer
    >>> sw = Swimmer()
    >>> round(float(pair_distances(sw, [0.0, 0.0], (1, 3))), 9)
    4.0
    """
    d, t, s = swimmer.link_distances(theta, [tuple(pair)], return_params=True)
    if return_radius:
        a, b = swimmer.a, swimmer.b
        return d[..., 0], radius_of_curvature(a, b, t[..., 0]), radius_of_curvature(a, b, s[..., 0])
    return d[..., 0]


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
