"""Body geometry: rigid elliptical links and the swimmer's link poses as functions of the shape.

Conventions (docs/theory.md, "The body"): link 3 is the middle link and carries the body frame
(origin at its centroid, x along its major axis).  Link 1 hinges at ``H1 = (+l, 0)``, link 2
at ``H2 = (-l, 0)``, with ``l = a + hinge_gap``.  Shape angles are measured clockwise:

* link 1: centroid ``H1 + l (cos th1, -sin th1)``, axis angle ``-th1``;
* link 2: centroid ``H2 - l (cos th2, -sin th2)``, axis angle ``-th2``.

So ``th1 = -th2`` is a "C" shape and ``th1 = th2`` an "S" shape (paper section 4).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray


@dataclass(frozen=True)
class Ellipse:
    """A rigid ellipse: semi-axis ``a`` along its own x axis, ``b`` along its y axis.

    Parameters
    ----------
    a, b
        Semi-axes (``a >= b > 0`` is not required; a circle has ``a == b``).
    center
        Centroid in the common frame.
    angle
        Angle of the ellipse's own x axis in the common frame (radians, counterclockwise).

    Examples
    --------
    >>> e = Ellipse(2.0, 1.0)
    >>> round(e.area, 6)
    6.283185
    """

    a: float
    b: float
    center: tuple[float, float] = (0.0, 0.0)
    angle: float = 0.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.a) and np.isfinite(self.b) and self.a > 0 and self.b > 0):
            raise ValueError(f"Ellipse semi-axes must be positive and finite, got a={self.a}, b={self.b}")
        object.__setattr__(self, "center", (float(self.center[0]), float(self.center[1])))
        object.__setattr__(self, "angle", float(self.angle))

    @property
    def area(self) -> float:
        return float(np.pi * self.a * self.b)

    @property
    def zc(self) -> complex:
        """Centroid as a complex number."""
        return complex(self.center[0], self.center[1])

    def mass(self, rho: float = 1.0) -> float:
        """Mass of the solid ellipse of density ``rho``."""
        return rho * self.area

    def moment_of_inertia(self, rho: float = 1.0) -> float:
        """Moment of inertia about the centroid, ``m (a^2 + b^2) / 4``."""
        return self.mass(rho) * (self.a**2 + self.b**2) / 4.0

    def boundary(self, t: ArrayLike) -> NDArray:
        """Boundary points (complex, common frame) at ellipse parameter ``t``."""
        t = np.asarray(t, dtype=float)
        local = self.a * np.cos(t) + 1j * self.b * np.sin(t)
        return self.zc + np.exp(1j * self.angle) * local

    def to_local(self, z: ArrayLike) -> NDArray:
        """Complex points of the common frame expressed in this ellipse's frame."""
        return np.exp(-1j * self.angle) * (np.asarray(z) - self.zc)


def rigid_inertia(e: Ellipse, rho: float = 1.0) -> NDArray:
    """Body inertia ``diag(m, m, J)`` of a solid ellipse in its own frame, (u, v, omega) order."""
    m = e.mass(rho)
    return np.diag([m, m, e.moment_of_inertia(rho)])


# ---------------------------------------------------------------------------------------------
# Swimmer kinematics
# ---------------------------------------------------------------------------------------------


def link_poses(theta: ArrayLike, l: float, links: int = 3) -> NDArray:
    """Poses ``x_j = (x, y, angle)`` of links (1, 2[, 3]) in the body (middle link) frame.

    ``theta`` has shape (..., 2); the result has shape (..., n_links, 3) with rows in the
    order link 1, link 2, link 3 (link 3 only for ``links == 3``, pose zero).
    """
    th = np.asarray(theta, dtype=float)
    t1, t2 = th[..., 0], th[..., 1]
    x1 = np.stack([l + l * np.cos(t1), -l * np.sin(t1), -t1], axis=-1)
    x2 = np.stack([-l - l * np.cos(t2), l * np.sin(t2), -t2], axis=-1)
    rows = [x1, x2]
    if links == 3:
        rows.append(np.zeros_like(x1))
    return np.stack(rows, axis=-2)


def link_velocity_jacobian(l: float, links: int = 3) -> NDArray:
    """``Z`` with ``zeta = Z theta'``: each link's velocity relative to the middle link, own frame.

    Shape (3 n_links, 2).  ``zeta_1 = (0, -l, -1) th1'`` and ``zeta_2 = (0, +l, -1) th2'``
    (rotation about the hinge at ``(-l, 0)`` resp. ``(+l, 0)`` of the link's own frame); the
    middle link has ``zeta_3 = 0``.  It does not depend on the shape.
    """
    Z = np.zeros((3 * links, 2))
    Z[0:3, 0] = [0.0, -l, -1.0]
    Z[3:6, 1] = [0.0, l, -1.0]
    return Z
