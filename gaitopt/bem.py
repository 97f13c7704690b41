"""Added mass of N rigid ellipses in an unbounded planar ideal fluid (spectral boundary method).

Method (README, "The solver").  The complex potential ``w = phi + i psi`` of the flow due to
any rigid motion of the bodies is written as a sum of one Laurent series per body in that
body's Joukowski variable ``zeta_k`` (the exterior of ellipse k is the conformal image of
``|zeta_k| > 1``):

    w(z) = sum_k sum_{n=1}^{N_k} c_{k,n} zeta_k(z)^(-n),
    z'_k = e^{-i phi_k} (z - z_k) = (a_k + b_k)/2 zeta_k + (a_k - b_k)/2 zeta_k^(-1).

There is no log term: the bodies carry no circulation (Kelvin) and no net source.  The Neumann
condition ``d phi/dn = (U + Omega x r) . n`` is equivalent on each boundary to the Dirichlet
condition for the stream function ``psi = U_x y - U_y x - Omega |r|^2 / 2 + C_k`` with one
unknown constant ``C_k`` per body.  It is imposed by collocation at ``2 N_k + 1`` equispaced
points of the ellipse parameter ``t`` (``zeta_k = e^{it}`` on the boundary), which makes the
self block an exact discrete Fourier basis: an isolated ellipse is solved exactly with two
terms, and interactions converge geometrically, like ``rho^-N`` with ``rho`` the modulus in
body k's Joukowski plane of the nearest point of the other bodies.  ``N_k`` is chosen per body
from that modulus for a requested tolerance.

The added mass ``M_ij = -rho_f \\oint phi_i n_j ds`` (n out of the body) is evaluated with the
periodic trapezoidal rule, exact for the self part and spectrally accurate for the rest.  All
``3N`` rigid modes are solved with one LU factorisation.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.linalg as sla
from numpy.typing import NDArray

from .geometry import Ellipse

#: default target relative error of the added mass (sets the per-body number of terms)
DEFAULT_TOL = 1e-10
#: assumed convergence exponent: error ~ rho^(-RATE N) (calibrated conservatively)
RATE = 2.5
#: smallest and largest number of Laurent terms per body
MIN_TERMS = 4
MAX_TERMS = 600


class OverlapError(ValueError):
    """Raised when two bodies overlap or touch."""


def isolated_added_mass(e: Ellipse, rho: float = 1.0) -> NDArray:
    """Analytic added mass of an isolated ellipse in its own frame, (u, v, omega) order.

    ``diag(pi rho b^2, pi rho a^2, pi rho (a^2 - b^2)^2 / 8)`` (Lamb, Hydrodynamics, sec. 72).
    """
    a, b = e.a, e.b
    return rho * np.pi * np.diag([b * b, a * a, (a * a - b * b) ** 2 / 8.0])


@dataclass(frozen=True)
class _Body:
    """Ellipse normalised to a >= b (a 90-degree turn of the frame otherwise)."""

    a: float
    b: float
    zc: complex
    rot: complex  # e^{i angle} of the (possibly turned) frame
    turned: bool

    @classmethod
    def from_ellipse(cls, e: Ellipse) -> _Body:
        if e.a >= e.b:
            return cls(e.a, e.b, e.zc, np.exp(1j * e.angle), False)
        return cls(e.b, e.a, e.zc, np.exp(1j * (e.angle + np.pi / 2)), True)

    @property
    def c(self) -> float:
        return float(np.sqrt(max(self.a * self.a - self.b * self.b, 0.0)))

    def boundary(self, t: NDArray) -> NDArray:
        return self.zc + self.rot * (self.a * np.cos(t) + 1j * self.b * np.sin(t))

    def zeta(self, z: NDArray) -> NDArray:
        """Exterior inverse Joukowski map: |zeta| > 1 outside the ellipse."""
        zl = (z - self.zc) / self.rot
        c = self.c
        return (zl + np.sqrt(zl - c) * np.sqrt(zl + c)) / (self.a + self.b)


@lru_cache(maxsize=256)
def _self_block(n_terms: int) -> tuple[NDArray, NDArray, NDArray]:
    """Shape-independent self blocks (stream function and potential rows) and nodes."""
    m = 2 * n_terms + 1
    t = 2.0 * np.pi * np.arange(m) / m
    n = np.arange(1, n_terms + 1)
    cos, sin = np.cos(np.outer(t, n)), np.sin(np.outer(t, n))
    # zeta^-n = cos(nt) - i sin(nt); Im(c zeta^-n) = Re c Im(zeta^-n) + Im c Re(zeta^-n)
    S = np.hstack([-sin, cos, -np.ones((m, 1))])
    P = np.hstack([cos, sin, np.zeros((m, 1))])
    S.flags.writeable = False
    P.flags.writeable = False
    t.flags.writeable = False
    return S, P, t


def auto_terms(ellipses: Sequence[Ellipse], tol: float = DEFAULT_TOL, samples: int = 128) -> list[int]:
    """Number of Laurent terms per body for a tail below ``tol``.

    ``N_k = ceil(log(1/tol) / (RATE log(rho_k)))`` with ``rho_k`` the smallest ``|zeta_k|`` over
    sampled boundary points of the other bodies.  Raises :class:`OverlapError` if a sampled
    point of one body lies inside another.
    """
    bodies = [_Body.from_ellipse(e) for e in ellipses]
    t = 2.0 * np.pi * np.arange(samples) / samples
    pts = [b.boundary(t) for b in bodies]
    out = []
    for k, bk in enumerate(bodies):
        rho = np.inf
        for j, zj in enumerate(pts):
            if j != k:
                rho = min(rho, float(np.min(np.abs(bk.zeta(zj)))))
        if len(bodies) == 1:
            out.append(MIN_TERMS)
            continue
        if rho <= 1.0 + 1e-12:
            j = int(np.argmin([np.inf if j == k else np.min(np.abs(bk.zeta(z))) for j, z in enumerate(pts)]))
            raise OverlapError(f"bodies {j} and {k} overlap or touch")
        # The true singularities of the other bodies' fields lie inside them, beyond the
        # sampled boundary, and the added mass (an energy) converges faster than the field:
        # measured decay ~rho^(-2.8 N); 2.5 keeps a margin (benchmarks, tests/test_bem.py).
        n = int(np.ceil(np.log(1.0 / tol) / (RATE * np.log(rho))))
        out.append(int(np.clip(n, MIN_TERMS, MAX_TERMS)))
    return out


def added_mass(
    ellipses: Sequence[Ellipse],
    rho: float = 1.0,
    terms: int | Sequence[int] | None = None,
    tol: float = DEFAULT_TOL,
    symmetrize: bool = True,
) -> NDArray:
    """Fluid added-mass matrix of a set of disjoint rigid ellipses.

    Parameters
    ----------
    ellipses
        The bodies (any number, circles allowed), positions in a common frame.
    rho
        Fluid density.
    terms
        Laurent terms per body (an int for all, or one per body).  Default: chosen per body by
        :func:`auto_terms` for the tolerance ``tol``.
    tol
        Target size of the neglected tail when ``terms`` is None.
    symmetrize
        Return ``(M + M.T) / 2`` (the raw matrix is symmetric to discretisation accuracy).

    Returns
    -------
    ndarray, shape (3N, 3N)
        Blocks in each ellipse's own frame, order (u, v, omega) per body, rotation about the
        centroid.

    Examples
    --------
    >>> import numpy as np
    >>> M = added_mass([Ellipse(2.0, 1.0)])
    >>> np.allclose(np.diag(M), np.pi * np.array([1.0, 4.0, 9.0 / 8.0]))
    True
    """
    ellipses = list(ellipses)
    if not ellipses:
        raise ValueError("added_mass needs at least one ellipse")
    if terms is None:
        nk = auto_terms(ellipses, tol)
    elif np.isscalar(terms):
        nk = [int(terms)] * len(ellipses)
    else:
        nk = [int(n) for n in terms]
    if len(nk) != len(ellipses) or min(nk) < 2:
        raise ValueError(f"terms must give at least 2 terms per body, got {nk}")
    M = _added_mass(ellipses, rho, nk)
    return 0.5 * (M + M.T) if symmetrize else M


def _added_mass(ellipses: list[Ellipse], rho: float, nk: list[int]) -> NDArray:
    bodies = [_Body.from_ellipse(e) for e in ellipses]
    K = len(bodies)
    sizes = [2 * n + 1 for n in nk]
    off = np.concatenate([[0], np.cumsum(sizes)])
    ntot = int(off[-1])
    S = np.empty((ntot, ntot))
    P = np.empty((ntot, ntot))
    R = np.zeros((ntot, 3 * K))
    G = np.zeros((3 * K, ntot))
    nodes = []
    for l, bl in enumerate(bodies):
        Sl, Pl, t = _self_block(nk[l])
        nodes.append(bl.boundary(t))
        rl = slice(off[l], off[l + 1])
        S[rl, rl] = Sl
        P[rl, rl] = Pl
        a, b = bl.a, bl.b
        c, s = np.cos(t), np.sin(t)
        # stream function of each unit rigid mode of body l on its own boundary (own frame)
        R[rl, 3 * l + 0] = b * s
        R[rl, 3 * l + 1] = -a * c
        R[rl, 3 * l + 2] = -0.5 * (a * a * c * c + b * b * s * s)
        # generalised normals n_j ds / dt for the trapezoidal rule
        w = -rho * 2.0 * np.pi / sizes[l]
        G[3 * l + 0, rl] = w * b * c
        G[3 * l + 1, rl] = w * a * s
        G[3 * l + 2, rl] = w * 0.5 * (a * a - b * b) * np.sin(2.0 * t)
    for l in range(K):
        rl = slice(off[l], off[l + 1])
        for k, bk in enumerate(bodies):
            if k == l:
                continue
            zeta = bk.zeta(nodes[l])
            if np.min(np.abs(zeta)) <= 1.0:
                raise OverlapError(f"bodies {k} and {l} overlap or touch")
            inv = 1.0 / zeta
            pw = np.cumprod(np.broadcast_to(inv[:, None], (inv.size, nk[k])), axis=1)
            n = nk[k]
            c0 = off[k]
            S[rl, c0 : c0 + n] = pw.imag
            S[rl, c0 + n : c0 + 2 * n] = pw.real
            S[rl, c0 + 2 * n] = 0.0
            P[rl, c0 : c0 + n] = pw.real
            P[rl, c0 + n : c0 + 2 * n] = -pw.imag
            P[rl, c0 + 2 * n] = 0.0
    X = sla.lu_solve(sla.lu_factor(S, overwrite_a=True, check_finite=False), R, check_finite=False)
    M = G @ (P @ X)
    # bring turned bodies (a < b on input) back to their own frame: u_int = v, v_int = -u
    for l, bl in enumerate(bodies):
        if bl.turned:
            T = np.zeros((3 * K, 3 * K))
            T[np.arange(3 * K), np.arange(3 * K)] = 1.0
            blk = slice(3 * l, 3 * l + 3)
            T[blk, blk] = [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
            M = T.T @ M @ T
    return M
