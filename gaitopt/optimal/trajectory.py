"""The collocation solution as piecewise polynomials on ``[0, T]``: a sampler that needs no transcription.

A :class:`Trajectory` holds the values ``Z[k, r]`` of the state at the points of each interval
and the Lagrange basis they were collocated with (a :class:`gaitopt.optimal.collocation.Collocation`);
it evaluates the shape, its rates and accelerations and the pose at any times.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass
class Trajectory:
    """The collocation solution as piecewise polynomials on ``[0, T]``.

    Attributes
    ----------
    T : float
        Period (or duration).
    Z : ndarray (N, d+1, nz)
        Values at the points of each interval; ``nz = 5`` (theta, s) or 7 (theta, omega, s).
    colloc : Collocation
        The basis: ``colloc.basis(s, deriv)`` and the end weights ``colloc.D``.
    order : int
        1: ``theta'`` is the derivative of the theta polynomial; 2: ``omega`` is collocated.

    Examples
    --------
    >>> from gaitopt.optimal.collocation import Collocation
    >>> c = Collocation(3, "legendre"); Z = np.zeros((2, 4, 5)); Z[..., 4] = 1.0
    >>> Trajectory(1.0, Z, c, 1).pose(0.3).round(12).tolist()
    [0.0, 0.0, 1.0]
    """

    T: float
    Z: NDArray
    colloc: object
    order: int

    @property
    def N(self) -> int:
        """Number of intervals."""
        return int(self.Z.shape[0])

    def _eval(self, t: NDArray, deriv: int, rows: slice) -> NDArray:
        t = np.asarray(t, dtype=float)
        if t.ndim == 0:
            return self._eval(t[None], deriv, rows)[0]
        h = self.T / self.N
        k = np.clip(np.floor(t / h).astype(int), 0, self.N - 1)
        s = t / h - k
        basis = self.colloc.basis(s, deriv) / h**deriv  # (n, d+1)
        return np.einsum("nr,nri->ni", basis, self.Z[k][:, :, rows])

    def theta(self, t: NDArray) -> NDArray:
        """Shapes at ``t``: (..., 2)."""
        return self._eval(t, 0, slice(0, 2))

    def dtheta(self, t: NDArray) -> NDArray:
        """Shape rates ``theta'`` at ``t``."""
        return self._eval(t, 1, slice(0, 2)) if self.order == 1 else self._eval(t, 0, slice(2, 4))

    def ddtheta(self, t: NDArray) -> NDArray:
        """Shape accelerations ``theta''`` at ``t``."""
        return self._eval(t, 2, slice(0, 2)) if self.order == 1 else self._eval(t, 1, slice(2, 4))

    def pose(self, t: NDArray) -> NDArray:
        """Poses ``(x, y, beta)`` at ``t``."""
        return self._eval(t, 0, slice(-3, None))

    def final_pose(self) -> NDArray:
        """``s(T)`` of the NLP (end of the last interval's polynomial)."""
        return self.colloc.D @ self.Z[-1, :, -3:]
