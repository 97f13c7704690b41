"""The one interface every connection model offers: the direct BEM swimmer, a spline surrogate
or a sampled model all give ``A(theta)``, ``gamma(theta)`` and ``M_r(theta)`` at shapes.

Analysis code (simulation, inspection gaits, Magnus expansion, curvature maps) is written
against :class:`ConnectionModel` and never asks which model it holds.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from numpy.typing import ArrayLike, NDArray


@runtime_checkable
class ConnectionModel(Protocol):
    """Anything that gives the local connection, its curvature and the reduced metric.

    Shapes ``theta`` are arrays ``(..., 2)``; results carry the same leading axes.

    Examples
    --------
    >>> from gaitopt import Swimmer
    >>> isinstance(Swimmer(hydrodynamics="decoupled"), ConnectionModel)
    True
    """

    def connection(self, theta: ArrayLike) -> NDArray:
        """Local connection ``A(theta)``, ``(..., 3, 2)``: ``xi = -A theta'`` (eq. 2.9)."""
        ...

    def curvature(self, theta: ArrayLike) -> NDArray:
        """Curvature ``gamma(theta)`` of eq. (4.2), ``(..., 3)`` in the order ``u, v, omega``."""
        ...

    def metric(self, theta: ArrayLike) -> NDArray:
        """Reduced shape metric ``M_r(theta)``, ``(..., 2, 2)``: ``T = 1/2 theta'^T M_r theta'``."""
        ...
