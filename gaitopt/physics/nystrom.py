"""Independent check of :mod:`gaitopt.physics.bem`: direct boundary integral equation solved by Nyström.

This module shares nothing with :mod:`gaitopt.physics.bem` except :class:`~gaitopt.physics.geometry.Ellipse`.
It is a second, unrelated discretisation of the same exterior Neumann problem, used by the
tests and benchmarks to verify the spectral method; it is slower and is not used by the physics.

Formulation.  Let ``phi`` be harmonic in the fluid (the exterior of all ellipses), ``O(1/r)`` at
infinity, with Neumann data ``q = d phi / dn`` on the boundary ``Gamma`` (``n`` out of the bodies,
into the fluid).  With ``G(x, y) = -log|x - y| / (2 pi)``, Green's representation formula on the
fluid domain (its outward normal is ``-n``; the circle at infinity contributes nothing because
``phi = O(1/r)`` and the total flux vanishes) gives for ``x`` on ``Gamma``

    1/2 phi(x) + D[phi](x) = S[q](x),
    D[phi](x) = 1/(2 pi) \\oint phi(y) (y - x).n_y / |y - x|^2 ds_y,
    S[q](x)   = 1/(2 pi) \\oint log|x - y| q(y) ds_y.

``1/2 + D`` is injective (a null vector would give a double-layer potential vanishing inside
every body, hence outside, hence with zero jump), so the equation has a unique solution.

Discretisation (Kress, *Linear Integral Equations*, sec. 12.3).  Each boundary is parametrised
by the ellipse parameter ``t`` with ``n_k`` equispaced nodes (``n_k`` even) and the periodic
trapezoidal rule.  The double-layer kernel is smooth on a smooth closed curve, with the limit
``kappa / (4 pi)`` on the diagonal (``kappa`` the curvature).  The single-layer self term is split
as ``log|x(t) - x(s)| = 1/2 log(4 sin^2((t - s)/2)) + L(t, s)`` with ``L`` smooth (diagonal
``log|x'(t)|``); the logarithmic part is integrated exactly against the trigonometric interpolant
of the density by Kress's weights

    R_j(t_i) = -(4 pi / n) sum_{m=1}^{n/2-1} cos(m (t_i - t_j)) / m - (4 pi / n^2) cos(n/2 (t_i - t_j)).

Interactions between different bodies use the plain trapezoidal rule.  For an ellipse the smooth
remainders are analytic in a strip of half-width ``log((a + b)/(a - b))``, so the self error
decays like ``((a - b)/(a + b))^n``; interactions decay like ``exp(-2 pi d / h)`` with ``d`` the gap
and ``h`` the node spacing on the other body: near contact needs many nodes.

Added mass (Kirchhoff): with ``phi_j`` the potential of unit rigid mode ``j`` (Neumann data the
generalised normal ``n_j`` on its body, zero on the others), ``M_ij = -rho \\oint phi_j n_i ds``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from gaitopt.physics.geometry import Ellipse

__all__ = ["added_mass_nystrom", "kress_log_weights"]


def kress_log_weights(n: int) -> NDArray:
    """Kress's weights for ``int_0^{2 pi} log(4 sin^2((t_i - s)/2)) f(s) ds ~ sum_j R[i, j] f(t_j)``.

    Exact for trigonometric polynomials ``f`` of degree below ``n / 2``; ``n`` even.

    Examples
    --------
    >>> R = kress_log_weights(8)
    >>> bool(abs(R.sum(axis=1)).max() < 1e-13)  # the integral of log(4 sin^2(s/2)) is 0
    True
    """
    if n < 4 or n % 2:
        raise ValueError(f"kress_log_weights needs an even number of nodes >= 4, got {n}")
    k = np.arange(n)
    m = np.arange(1, n // 2)
    tk = 2.0 * np.pi * k / n
    row = -(4.0 * np.pi / n) * (np.cos(np.outer(tk, m)) / m).sum(axis=1) - (4.0 * np.pi / n**2) * np.cos(n // 2 * tk)
    return row[(k[:, None] - k[None, :]) % n]


class _Curve:
    """Nodes, tangents, normals, curvature and rigid-mode normals of one discretised ellipse."""

    def __init__(self, e: Ellipse, n: int) -> None:
        self.n = n
        self.t = 2.0 * np.pi * np.arange(n) / n
        rot = np.exp(1j * e.angle)
        c, s = np.cos(self.t), np.sin(self.t)
        self.z = e.zc + rot * (e.a * c + 1j * e.b * s)  # nodes (complex, common frame)
        self.dz = rot * (-e.a * s + 1j * e.b * c)  # dz/dt
        self.speed = np.abs(self.dz)
        self.normal = -1j * self.dz / self.speed  # outward: tangent turned clockwise (ccw curve)
        self.kappa = e.a * e.b / self.speed**3
        self.weight = 2.0 * np.pi / n * self.speed  # ds of the trapezoidal rule
        r = self.z - e.zc
        # generalised normals of the three rigid modes in the ellipse's own frame:
        # u along e^{i angle}, v along i e^{i angle}, omega about the centroid (r x n)
        self.modes = np.stack(
            [
                (self.normal * np.conj(rot)).real,
                (self.normal * np.conj(1j * rot)).real,
                (np.conj(r) * self.normal).imag,
            ],
            axis=1,
        )


def _double_layer(target: _Curve, source: _Curve, same: bool) -> NDArray:
    """Matrix of ``D`` (target nodes x source nodes), trapezoidal weights included."""
    d = source.z[None, :] - target.z[:, None]
    if same:
        np.fill_diagonal(d, 1.0)
    K = (np.conj(d) * source.normal[None, :]).real / np.abs(d) ** 2 / (2.0 * np.pi)
    if same:
        np.fill_diagonal(K, source.kappa / (4.0 * np.pi))
    return K * source.weight[None, :]


def _single_layer(target: _Curve, source: _Curve, same: bool) -> NDArray:
    """Matrix of ``S`` (target nodes x source nodes), with Kress's product rule on the diagonal block."""
    d = np.abs(source.z[None, :] - target.z[:, None])
    if not same:
        return np.log(d) / (2.0 * np.pi) * source.weight[None, :]
    n = source.n
    diff = source.t[:, None] - source.t[None, :]
    sin2 = 4.0 * np.sin(0.5 * diff) ** 2
    np.fill_diagonal(sin2, 1.0)
    np.fill_diagonal(d, 1.0)
    L = np.log(d) - 0.5 * np.log(sin2)  # smooth remainder
    np.fill_diagonal(L, np.log(source.speed))
    R = kress_log_weights(n)
    # int log|x - y| q ds = int [1/2 log(4 sin^2) + L] q |x'| dt
    return (0.5 * R + (2.0 * np.pi / n) * L) * source.speed[None, :] / (2.0 * np.pi)


def added_mass_nystrom(ellipses: Sequence[Ellipse], rho: float = 1.0, n: int | Sequence[int] = 256) -> NDArray:
    """Added-mass matrix of disjoint ellipses by a Nyström discretisation of the direct BIE.

    Parameters
    ----------
    ellipses
        The bodies, positions in a common frame (circles allowed).
    rho
        Fluid density.
    n
        Nodes per body (even), an int for all or one per body.  A thin ellipse needs
        ``n >~ log(1/tol) / log((a + b)/(a - b))``; two bodies a gap ``d`` apart need a node
        spacing well below ``d`` where they are close.

    Returns
    -------
    ndarray, shape (3N, 3N)
        Blocks in each ellipse's own frame, order (u, v, omega) per body, rotation about the
        centroid (same conventions as :func:`gaitopt.physics.bem.added_mass`).  Not symmetrised.

    Examples
    --------
    >>> import numpy as np
    >>> M = added_mass_nystrom([Ellipse(2.0, 1.0)], n=64)
    >>> bool(np.allclose(np.diag(M), np.pi * np.array([1.0, 4.0, 9.0 / 8.0]), rtol=1e-10))
    True
    """
    ellipses = list(ellipses)
    if not ellipses:
        raise ValueError("added_mass_nystrom needs at least one ellipse")
    nk = [int(n)] * len(ellipses) if np.isscalar(n) else [int(v) for v in n]
    if len(nk) != len(ellipses) or any(v < 4 or v % 2 for v in nk):
        raise ValueError(f"n must give an even number >= 4 of nodes per body, got {nk}")
    curves = [_Curve(e, v) for e, v in zip(ellipses, nk)]
    off = np.concatenate([[0], np.cumsum(nk)])
    ntot = int(off[-1])
    K = len(curves)
    lhs = 0.5 * np.eye(ntot)
    Smat = np.empty((ntot, ntot))
    for i, ci in enumerate(curves):
        ri = slice(off[i], off[i + 1])
        for j, cj in enumerate(curves):
            rj = slice(off[j], off[j + 1])
            lhs[ri, rj] += _double_layer(ci, cj, i == j)
            Smat[ri, rj] = _single_layer(ci, cj, i == j)
    # Neumann data of the 3K unit rigid modes, and the generalised normals times ds
    Q = np.zeros((ntot, 3 * K))
    W = np.zeros((3 * K, ntot))
    for k, ck in enumerate(curves):
        rk = slice(off[k], off[k + 1])
        Q[rk, 3 * k : 3 * k + 3] = ck.modes
        W[3 * k : 3 * k + 3, rk] = (ck.modes * ck.weight[:, None]).T
    phi = np.linalg.solve(lhs, Smat @ Q)
    return -rho * W @ phi
