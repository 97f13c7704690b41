"""A small spline surrogate sampled directly from a Swimmer on a grid, without a table (tests, studies, quick reports).

:func:`sample_maps` evaluates the direct model at every node of a grid ``theta1 x theta2``: the
connection ``A`` (eq. 2.9), its curvature ``gamma`` from the exact derivatives of the discrete
connection (eq. 4.2, :func:`gaitopt.physics.se2.curvature`), the reduced metric ``M_r`` and the
exact signed pair distances.  :meth:`SampledMaps.surrogate` splines them into a
:class:`~gaitopt.surrogate.splines.Surrogate`; nodes without physics (links closer than
``min_gap``, or shapes the coupled BEM cannot evaluate) take the nearest computed sample, only
so that the spline is defined there.  :func:`sampled_surrogate` does both on a regular grid.

For real work use the tables (:func:`gaitopt.surrogate.store.get_table`): refined near contact,
smoothly filled, cached.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gaitopt.physics import se2
from gaitopt.physics.swimmer import InvalidShapeError, Swimmer
from gaitopt.surrogate.splines import GridSpline, Surrogate


@dataclass
class SampledMaps:
    """Samples of a swimmer on the grid ``theta1 x theta2`` (the attributes a table has).

    Attributes
    ----------
    swimmer : Swimmer
    theta1, theta2 : ndarray
        Grid axes.
    A : ndarray (n1, n2, 3, 2)
        Connection; ``NaN`` where no physics was computed.
    gamma : ndarray (n1, n2, 3)
        Curvature (eq. 4.2); ``NaN`` likewise.
    metric : ndarray (n1, n2, 2, 2)
        Reduced metric ``M_r``; ``NaN`` likewise.
    distance : ndarray (n1, n2, npairs)
        Exact signed pair distances, pairs in ``swimmer.link_pairs()`` order.
    valid : ndarray (n1, n2) bool
        Every link pair at least ``swimmer.clearance`` apart.
    """

    swimmer: Swimmer
    theta1: NDArray
    theta2: NDArray
    A: NDArray
    gamma: NDArray
    metric: NDArray
    distance: NDArray
    valid: NDArray
    source: str = "sampled"

    def surrogate(self) -> Surrogate:
        """Bicubic :class:`~gaitopt.surrogate.splines.Surrogate` with spline pair distances (numpy and CasADi).

        Nodes without physics take the nearest computed sample.

        Examples
        --------
        >>> m = sample_maps(Swimmer(hydrodynamics="decoupled"), np.linspace(-1, 1, 5))
        >>> sorted(m.surrogate().casadi())
        ['A', 'distance', 'gamma', 'metric']
        """
        import casadi as ca
        from scipy.ndimage import distance_transform_edt

        done = np.isfinite(self.gamma[..., 0])
        if not done.any():
            raise ValueError("no computed shape on the grid")
        _, (ii, jj) = distance_transform_edt(~done, return_indices=True)
        ds = GridSpline(self.theta1, self.theta2, self.distance)
        th = ca.MX.sym("theta", 2)
        fdist = ca.Function("distance", [th], [ds.casadi("distance_spline")(th)], ["theta"], ["distance"])
        return Surrogate(
            self.theta1,
            self.theta2,
            self.A[ii, jj],
            self.gamma[ii, jj],
            self.metric[ii, jj],
            distance=ds,
            distance_casadi=fdist,
            clearance=self.swimmer.clearance,
        )


def sample_maps(
    swimmer: Swimmer,
    theta1: ArrayLike,
    theta2: ArrayLike | None = None,
    min_gap: float | None = None,
    progress: Callable[[], None] | None = None,
) -> SampledMaps:
    """Sample ``A``, ``gamma``, ``M_r`` and the pair distances of ``swimmer`` (direct model) on a grid.

    Parameters
    ----------
    swimmer
        The body.
    theta1, theta2
        Grid axes (``theta2`` defaults to ``theta1``).
    min_gap
        Compute the physics only where the smallest link gap is at least this (``None``: at every
        shape the model can evaluate; the coupled BEM cannot evaluate overlapping links).
    progress
        Called once per node.

    Returns
    -------
    SampledMaps

    Examples
    --------
    >>> m = sample_maps(Swimmer(hydrodynamics="decoupled"), np.linspace(-1, 1, 4))
    >>> m.gamma.shape, bool(m.valid.all())
    ((4, 4, 3), True)
    """
    t1 = np.asarray(theta1, dtype=float)
    t2 = t1 if theta2 is None else np.asarray(theta2, dtype=float)
    n1, n2 = t1.size, t2.size
    A = np.full((n1, n2, 3, 2), np.nan)
    G = np.full((n1, n2, 3), np.nan)
    M = np.full((n1, n2, 2, 2), np.nan)
    D = np.zeros((n1, n2, len(swimmer.link_pairs())))
    for i in range(n1):
        for j in range(n2):
            th = np.array([t1[i], t2[j]])
            D[i, j] = list(swimmer.distances(th).values())
            if min_gap is None or D[i, j].min() >= min_gap:
                try:
                    a, da1, da2 = swimmer.connection_and_derivatives(th, check=False)
                    A[i, j], G[i, j] = a, se2.curvature(a, da1, da2)  # eq. (4.2)
                    M[i, j] = swimmer.metric(th, check=False)
                except InvalidShapeError:  # overlapping links (coupled BEM): filled by the surrogate
                    A[i, j], G[i, j], M[i, j] = np.nan, np.nan, np.nan
            if progress is not None:
                progress()
    valid = D.min(axis=-1) >= swimmer.clearance
    return SampledMaps(swimmer, t1, t2, A, G, M, D, valid)


def grid(limit: float, step: float) -> NDArray:
    """The axis ``-limit, -limit + step, ..., limit`` (``limit`` included when ``2 limit / step`` is whole).

    Examples
    --------
    >>> grid(1.0, 0.5).tolist()
    [-1.0, -0.5, 0.0, 0.5, 1.0]
    """
    return np.arange(-limit, limit + 1e-9, step)


def sampled_surrogate(
    swimmer: Swimmer, limit: float = 2.9, step: float = 0.2, min_gap: float | None = None
) -> Surrogate:
    """A small :class:`~gaitopt.surrogate.splines.Surrogate` of ``swimmer`` sampled on ``grid(limit, step)``
    in both angles (:func:`sample_maps`, then :meth:`SampledMaps.surrogate`).

    About 10 s for the decoupled swimmer at the default grid; the coupled BEM takes minutes (use
    its table).

    Examples
    --------
    >>> s = sampled_surrogate(Swimmer(hydrodynamics="decoupled"), limit=1.0, step=0.5)
    >>> s.connection([0.1, -0.2]).shape, s.curvature([0.1, -0.2]).shape
    ((3, 2), (3,))
    """
    return sample_maps(swimmer, grid(limit, step), min_gap=min_gap).surrogate()
