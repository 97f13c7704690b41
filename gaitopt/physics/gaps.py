"""Gaps between the links of a chain: exact signed distances of every pair, the clearance check.

A mixin of :class:`gaitopt.physics.chain.Chain` (it needs ``physical``, ``a``, ``b``, ``clearance``,
``linkage``, ``n_shape`` and ``_flat``): every pair of physical links, not only neighbours, by the
exact distances of :func:`gaitopt.physics.distance.ellipse_distances`, vectorised over shapes, with
the cheap certified lower bound screening first.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gaitopt.physics.distance import ellipse_distances, lower_bounds
from gaitopt.physics.linkage import InvalidShapeError


class LinkGaps:
    """Distances and the clearance check of a chain's physical links (see the module docstring)."""

    # -- distances --------------------------------------------------------------------------
    def link_pairs(self) -> list[tuple[int, int]]:
        """All pairs ``(i, j)``, ``i < j``, of physical links (1-based)."""
        p = self.physical
        return [(p[u], p[v]) for u in range(len(p)) for v in range(u + 1, len(p))]

    def link_distances(self, theta: ArrayLike, pairs=None, return_params: bool = False):
        """Exact signed gaps (..., npairs) of link pairs (default :meth:`link_pairs`), vectorised over shapes.

        Examples
        --------
        >>> from gaitopt.physics.chain import Chain
        >>> Chain.equal(3, hydrodynamics="decoupled").link_distances([0.0, 0.0]).round(9).tolist()
        [4.0, 48.0, 4.0]
        """
        flat, lead = self._flat(theta)
        pairs = self.link_pairs() if pairs is None else [tuple(p) for p in pairs]
        allowed = set(self.link_pairs())
        for p in pairs:
            if tuple(sorted(p)) not in allowed:
                raise ValueError(f"pair {p} is not a pair of physical links of this chain: {self.link_pairs()}")
        P = self.linkage.poses(flat)
        z, q = P[..., 0] + 1j * P[..., 1], P[..., 2]
        out = [ellipse_distances(self.a[i - 1], self.b[i - 1], z[:, i - 1], q[:, i - 1], self.a[j - 1], self.b[j - 1],
                                 z[:, j - 1], q[:, j - 1], return_params=True) for i, j in pairs]
        d, t, s = (np.stack([o[n] for o in out], axis=-1).reshape(lead + (len(pairs),)) for n in range(3))
        return (d, t, s) if return_params else d

    def min_distances(self, theta: ArrayLike) -> NDArray:
        """Smallest gap over all pairs at each shape, shape (...)."""
        return np.min(self.link_distances(theta), axis=-1)

    def min_distance(self, theta: ArrayLike) -> float:
        """:meth:`min_distances` at one shape, as a float."""
        return float(self.min_distances(np.asarray(theta, dtype=float).reshape(self.n_shape)))

    @property
    def max_clearance(self) -> float:
        """The smallest gap at the straight shape (each hinged pair is farthest apart straight).

        Examples
        --------
        >>> from gaitopt.physics.chain import Chain
        >>> Chain.equal(4, hydrodynamics="decoupled").max_clearance  # twice the hinge gap
        4.0
        """
        return self.min_distance(np.zeros(self.n_shape))

    def first_violation(self, theta: ArrayLike, pairs=None):
        """The first shape (index into (m, n)) and pair closer than the clearance, with the gap, or None.

        The cheap certified lower bound screens every pair first; exact distances decide.
        """
        flat, _ = self._flat(theta)
        pairs = self.link_pairs() if pairs is None else [tuple(p) for p in pairs]
        P = self.linkage.poses(flat)
        z, r = P[..., 0] + 1j * P[..., 1], np.exp(1j * P[..., 2])
        near = np.zeros((flat.shape[0], len(pairs)), dtype=bool)
        for c, (i, j) in enumerate(pairs):
            near[:, c] = lower_bounds(self.a[i - 1], self.b[i - 1], z[:, i - 1], r[:, i - 1], self.a[j - 1],
                                      self.b[j - 1], z[:, j - 1], r[:, j - 1]) < self.clearance
        for k in np.flatnonzero(near.any(axis=1)):
            close = [p for c, p in enumerate(pairs) if near[k, c]]
            for p, d in zip(close, self.link_distances(flat[k], close)):
                if d < self.clearance:
                    return int(k), p, float(d)
        return None

    def check_shapes(self, theta: ArrayLike) -> None:
        """Raise :class:`InvalidShapeError` naming the first shape and links closer than the clearance.

        Examples
        --------
        >>> from gaitopt.physics.chain import Chain
        >>> ch = Chain.equal(3, hydrodynamics="decoupled")
        >>> try:
        ...     ch.check_shapes([[0.0, 0.0], [3.0, 3.0]])
        ... except InvalidShapeError as err:
        ...     print(err)
        invalid shape theta=(3, 3): links 1 and 2 overlap
        """
        flat, _ = self._flat(theta)
        bad = np.flatnonzero(~np.all(np.isfinite(flat), axis=1))
        if bad.size:
            raise InvalidShapeError(f"shape must be {self.n_shape} finite angles, got {flat[bad[0]].tolist()!r}")
        v = self.first_violation(flat)
        if v is not None:
            k, (i, j), d = v
            what = "overlap" if d < 0 else f"are {d:.4g} apart, closer than the clearance {self.clearance:.4g}"
            raise InvalidShapeError(f"invalid shape theta=({', '.join(f'{t:.6g}' for t in flat[k])}): links {i} and {j} {what}")

