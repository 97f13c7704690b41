"""Baseline: constant-strength source-panel added mass (Kanso et al. 2005; sysplotter's coupled mode).

**A benchmark baseline, not used by the package** (gaitopt uses the spectral method of
:mod:`gaitopt.physics.bem`).  It reimplements the boundary-element approach the paper cites for its
added inertia (Kanso, Marsden, Rowley & Melli-Huber 2005, "Locomotion of articulated bodies in
a perfect fluid", J. Nonlinear Sci. 15) and that the coupled mode of the Geometric System
Plotter (sysplotter) follows: each ellipse is replaced by an inscribed polygon of ``n`` straight
panels (vertices equispaced in the ellipse parameter, the usual choice: it clusters panels at
the tips of slender links), each carrying a constant source density ``sigma_j``
(Hess & Smith 1967).

For every rigid mode ``i`` of every body (unit velocity along the body's own x or y axis, or
unit rotation about its centroid) the Neumann condition at the panel midpoints

    sigma_p / 2 + sum_q sigma_q  d/dn_p  int_q  (1/2 pi) ln |x_p - y| ds_y  =  n_i(x_p)

(``n`` out of the body, ``n_i`` the generalised normal of mode ``i``: ``n_x``, ``n_y`` in the
body frame, ``(x - c) x n``) gives a dense linear system; all ``3 K`` modes share one LU
factorisation.  The panel potentials ``phi_i(x_p) = sum_q sigma_q int_q (1/2 pi) ln|x_p - y|``
give the added mass by the midpoint rule on the polygon,

    M_ij = -rho sum_p phi_i(x_p) n_j(x_p) L_p,

the same definition as :func:`gaitopt.physics.bem.added_mass` (``T = 1/2 U^T M U``, blocks in each
ellipse's own frame, order (u, v, omega)).  Both the polygonal geometry and the midpoint rule
are second order, so the error falls like ``n^-2``.  The influence integrals are the closed
forms for a straight panel in its own frame (panel along ``xi`` from 0 to ``L``, field point at
``(xi, eta)``, ``r_1``/``r_2`` the distances to the panel ends, ``t`` the angle the panel
subtends):

    2 pi phi   = xi ln r_1 - (xi - L) ln r_2 - L + eta t
    2 pi u_xi  = ln(r_1 / r_2),      2 pi u_eta = t      (t -> -pi on the panel, fluid side).

Examples
--------
>>> import numpy as np
>>> from gaitopt import Ellipse, isolated_added_mass
>>> e = Ellipse(2.0, 1.0)
>>> M = panel_added_mass([e], panels=400)
>>> bool(np.allclose(M, isolated_added_mass(e), rtol=1e-3))
True
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray

from gaitopt.physics.geometry import Ellipse
from gaitopt.physics.swimmer import Swimmer

#: panels per ellipse used by default (Kanso et al. 2005 / sysplotter's coupled mode)
DEFAULT_PANELS = 10


def panel_geometry(ellipses: Sequence[Ellipse], panels: int) -> dict[str, NDArray]:
    """Panel end points, midpoints, lengths, unit tangents and outward normals (complex numbers).

    Vertices at ``t_k = 2 pi k / n`` on each ellipse, traversed counter-clockwise, so the outward
    normal is the tangent turned by -90 degrees.
    """
    t = 2.0 * np.pi * np.arange(panels + 1) / panels
    start, end, body = [], [], []
    for k, e in enumerate(ellipses):
        v = e.boundary(t)
        start.append(v[:-1])
        end.append(v[1:])
        body.append(np.full(panels, k))
    p1, p2 = np.concatenate(start), np.concatenate(end)
    d = p2 - p1
    length = np.abs(d)
    tangent = d / length
    return {
        "p1": p1,
        "p2": p2,
        "mid": 0.5 * (p1 + p2),
        "length": length,
        "tangent": tangent,
        "normal": -1j * tangent,
        "body": np.concatenate(body),
    }


def influence(geo: dict[str, NDArray]) -> tuple[NDArray, NDArray]:
    """Potential and normal-velocity influence matrices ``Phi[p, q]``, ``Vn[p, q]``.

    Entry ``[p, q]``: potential (resp. normal velocity along ``n_p``) at midpoint ``p`` due to a
    unit source density on panel ``q``.  The self terms of ``Vn`` are the limit from the fluid
    side, 1/2.
    """
    z = geo["mid"][:, None] - geo["p1"][None, :]
    tq = geo["tangent"][None, :]
    L = geo["length"][None, :]
    loc = z / tq  # field point in panel q's frame: xi + i eta
    xi, eta = loc.real, loc.imag
    n = xi.shape[0]
    diag = np.arange(n)
    eta[diag, diag] = 0.0
    r1 = np.abs(loc)
    r2 = np.abs(loc - L)
    subtended = np.arctan2(eta, xi - L) - np.arctan2(eta, xi)
    # the fluid is on the normal's side, eta < 0 (the normal is -i times the tangent): t -> -pi
    subtended[diag, diag] = -np.pi
    ln1, ln2 = np.log(r1), np.log(r2)
    two_pi = 2.0 * np.pi
    Phi = (xi * ln1 - (xi - L) * ln2 - L + eta * subtended) / two_pi
    # velocity in panel q's frame -> global complex velocity -> component along n_p
    vel = ((ln1 - ln2) + 1j * subtended) / two_pi * tq
    Vn = (vel * np.conj(geo["normal"][:, None])).real
    return Phi, Vn


def rigid_normals(ellipses: Sequence[Ellipse], geo: dict[str, NDArray]) -> NDArray:
    """Generalised normals of the ``3 K`` rigid modes at the panel midpoints, shape (n, 3 K).

    Mode ``3 k + (0, 1, 2)``: body k moving with unit speed along its own x axis, its own y axis,
    and rotating with unit rate about its centroid; zero on the other bodies' panels.
    """
    K = len(ellipses)
    N = np.zeros((geo["mid"].size, 3 * K))
    nrm = geo["normal"]
    for k, e in enumerate(ellipses):
        on = geo["body"] == k
        ex = np.exp(1j * e.angle)
        r = geo["mid"][on] - e.zc
        N[on, 3 * k + 0] = (nrm[on] * np.conj(ex)).real
        N[on, 3 * k + 1] = (nrm[on] * np.conj(1j * ex)).real
        N[on, 3 * k + 2] = (np.conj(r) * nrm[on]).imag  # (x - cx) n_y - (y - cy) n_x
    return N


def panel_added_mass(ellipses: Sequence[Ellipse], panels: int = DEFAULT_PANELS, rho: float = 1.0) -> NDArray:
    """Added-mass matrix of disjoint ellipses by constant-strength source panels.

    Parameters
    ----------
    ellipses
        The bodies in a common frame.
    panels
        Panels per ellipse (default 10, as in Kanso et al. 2005).
    rho
        Fluid density.

    Returns
    -------
    ndarray, shape (3K, 3K)
        Symmetrised added mass, blocks in each ellipse's own frame, order (u, v, omega): the
        same convention as :func:`gaitopt.physics.bem.added_mass`.

    Examples
    --------
    >>> from gaitopt import Ellipse
    >>> panel_added_mass([Ellipse(20.0, 2.0), Ellipse(20.0, 2.0, (0.0, 10.0))]).shape
    (6, 6)
    """
    if int(panels) < 3:
        raise ValueError(f"need at least 3 panels per ellipse, got {panels}")
    ellipses = list(ellipses)
    geo = panel_geometry(ellipses, int(panels))
    Phi, Vn = influence(geo)
    Nn = rigid_normals(ellipses, geo)
    sigma = sla.lu_solve(sla.lu_factor(Vn, overwrite_a=True, check_finite=False), Nn, check_finite=False)
    phi = Phi @ sigma
    M = -rho * (Nn * geo["length"][:, None]).T @ phi
    return 0.5 * (M + M.T)


@dataclass(frozen=True)
class PanelSwimmer:
    """The connection of a :class:`~gaitopt.Swimmer` with source-panel added masses.

    The same rigid-body inertia and reduction (eqs. 2.5-2.9: ``A = I_loc^-1 B^T I Z``) as the
    package, only the fluid part of ``I`` comes from :func:`panel_added_mass`.

    Examples
    --------
    >>> PanelSwimmer(Swimmer(), panels=10).connection([0.0, 0.0]).shape
    (3, 2)
    """

    swimmer: Swimmer
    panels: int = DEFAULT_PANELS

    def total_inertia(self, theta: ArrayLike) -> NDArray:
        """Body plus source-panel fluid inertia (eq. 2.5)."""
        sw = self.swimmer
        return sw.body_inertia() + panel_added_mass(sw.ellipses(theta), self.panels, sw.rho)

    def connection(self, theta: ArrayLike) -> NDArray:
        """Local connection ``A(theta)`` (3, 2), rows (u, v, omega), columns (th1, th2) (eq. 2.9)."""
        th = np.asarray(theta, dtype=float)
        return self.swimmer.connection_from_inertia(th, self.total_inertia(th))
