"""A coarse spline surrogate built directly from Swimmer samples, for the optimiser's tests.

Independent of the shipped tables: the connection and the reduced metric are sampled on a
coarse grid (decoupled hydrodynamics makes this cheap), the curvature follows from the
connection spline's derivatives (eq. 4.2), and the pair distances are exact where the links are
apart (pairs with the middle link depend on one angle only).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from gaitopt.physics import se2
from gaitopt.physics.geometry import distance_lower_bound, ellipse_distance, point_ellipse_signed_distance
from gaitopt.surrogate.splines import GridSpline, Surrogate


def _pair_distance(sw, theta, i, j):
    el = sw.ellipses(theta)
    e1, e2 = el[i - 1], el[j - 1]
    if distance_lower_bound(e1, e2) > 0:
        return ellipse_distance(e1, e2)
    # overlapping or touching: minimum signed distance of sampled boundary points (both ways)
    t = np.linspace(0.0, 2.0 * np.pi, 512, endpoint=False)
    return float(min(point_ellipse_signed_distance(e2, e1.boundary(t)).min(),
                     point_ellipse_signed_distance(e1, e2.boundary(t)).min()))


@lru_cache(maxsize=4)
def coarse_surrogate(sw, lim: float = 2.8, step: float = 0.2) -> Surrogate:
    """Bicubic surrogate of ``sw`` on the grid ``-lim:step:lim`` in both angles."""
    g = np.arange(-lim, lim + 1e-9, step)
    n = g.size
    A = np.zeros((n, n, 3, 2))
    M = np.zeros((n, n, 2, 2))
    for a, t1 in enumerate(g):
        for b, t2 in enumerate(g):
            A[a, b] = sw.connection((t1, t2), check=False)
            M[a, b] = sw.metric((t1, t2), check=False)
    pairs = sw.link_pairs()
    D = np.zeros((n, n, len(pairs)))
    for k, (i, j) in enumerate(pairs):
        if (i, j) == (1, 3):
            D[:, :, k] = np.array([_pair_distance(sw, (t, 0.0), 1, 3) for t in g])[:, None]
        elif (i, j) == (2, 3):
            D[:, :, k] = np.array([_pair_distance(sw, (0.0, t), 2, 3) for t in g])[None, :]
        else:
            D[:, :, k] = [[_pair_distance(sw, (t1, t2), i, j) for t2 in g] for t1 in g]
    first = Surrogate(g, g, A, np.zeros((n, n, 3)), M)
    grid = np.stack(np.meshgrid(g, g, indexing="ij"), -1)
    A0, A1, A2 = first.connection(grid), first.connection_derivative(grid, 0), first.connection_derivative(grid, 1)
    gamma = A1[..., :, 1] - A2[..., :, 0] - se2.bracket(A0[..., :, 0], A0[..., :, 1])
    dist = GridSpline(g, g, D)
    return Surrogate(g, g, A, gamma, M, distance=dist, distance_casadi=dist.casadi("distance"), clearance=sw.clearance)
