"""Added mass of N rigid ellipses in an unbounded planar ideal fluid (spectral boundary method).

Method (docs/physics.md, "The solver").  The complex potential ``w = phi + i psi`` of the flow due to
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
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import lapack

from gaitopt.physics.geometry import Ellipse

#: default target relative error of the added mass (sets the per-body number of terms)
DEFAULT_TOL = 1e-10
#: assumed convergence exponent: error ~ rho^(-RATE N) (calibrated conservatively)
RATE = 2.0
#: smallest and largest number of Laurent terms per body
MIN_TERMS = 4
MAX_TERMS = 600
#: version of the BEM's numerical results: bump it whenever a change alters computed values, so
#: that cached connection tables (gaitopt.surrogate.table, whose key includes it) are rebuilt
BEM_VERSION = 1


_getrf, _getrs = lapack.dgetrf, lapack.dgetrs


class OverlapError(ValueError):
    """Raised when two bodies overlap or touch."""


def isolated_added_mass(e: Ellipse, rho: float = 1.0) -> NDArray:
    """Analytic added mass of an isolated ellipse in its own frame, (u, v, omega) order.

    ``diag(pi rho b^2, pi rho a^2, pi rho (a^2 - b^2)^2 / 8)`` (Lamb, Hydrodynamics, sec. 72).
    """
    a, b = e.a, e.b
    return rho * np.pi * np.diag([b * b, a * a, (a * a - b * b) ** 2 / 8.0])


def exterior_zeta(zl: NDArray, a: float, b: float) -> NDArray:
    """The exterior inverse Joukowski map of the ellipse ``a >= b`` (own frame): ``|zeta| > 1`` outside.

    ``zeta = (z + sqrt(z^2 - c^2)) / (a + b)``, ``c^2 = a^2 - b^2``, with the root's sign chosen so
    that ``|zeta| >= 1`` (the exterior branch).  The product ``sqrt(z - c) sqrt(z + c)`` alone takes
    the wrong branch on the negative real axis when ``Im z = -0.0`` (``-0 - 0 = -0`` but
    ``-0 + 0 = +0``, so the two roots see opposite sides of their cuts), e.g. for a point straight
    behind a link turned by pi.

    Examples
    --------
    >>> z = np.array([complex(-18.5, -0.0), complex(-18.5, 0.0)])
    >>> np.round(np.abs(exterior_zeta(z, 14.5, 1.45)), 12).tolist()
    [1.885909929915, 1.885909929915]
    """
    return (zl + exterior_root(zl, float(np.sqrt(max(a * a - b * b, 0.0))))) / (a + b)


def exterior_root(zl: NDArray, c: float) -> NDArray:
    """``sqrt(z^2 - c^2)`` on the branch of :func:`exterior_zeta` (``|z + root| >= |z - root|``); then
    ``d zeta / dz = zeta / root``."""
    root = np.sqrt(zl - c) * np.sqrt(zl + c)
    return np.where(np.abs(zl + root) >= np.abs(zl - root), root, -root)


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
        return exterior_zeta((z - self.zc) / self.rot, self.a, self.b)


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


def auto_terms(
    ellipses: Sequence[Ellipse], tol: float = DEFAULT_TOL, samples: int = 96, rate: float | None = None
) -> list[int]:
    """Number of Laurent terms per body for a relative added-mass error below ``tol``.

    ``N_k = ceil(log(1/tol) / (rate log(rho_k)))`` with ``rho_k`` the smallest ``|zeta_k|`` over
    sampled boundary points of the other bodies and ``rate`` the calibrated :data:`RATE` unless
    given (the convergence benchmark compares rates).  Raises :class:`OverlapError` if a sampled
    point of one body lies inside another.
    """
    return _auto_terms([_Body.from_ellipse(e) for e in ellipses], tol, samples, RATE if rate is None else rate)


def _auto_terms(bodies: list[_Body], tol: float, samples: int = 96, rate: float = RATE) -> list[int]:
    if len(bodies) == 1:
        return [MIN_TERMS]
    a, b = np.array([bk.a for bk in bodies]), np.array([bk.b for bk in bodies])
    zc, rot = np.array([[bk.zc for bk in bodies]]), np.array([[bk.rot for bk in bodies]])
    return _terms(a, b, zc, rot, tol, samples, rate)[0].tolist()


def _terms(a: NDArray, b: NDArray, zc: NDArray, rot: NDArray, tol: float, samples: int = 96,
           rate: float = RATE) -> NDArray:
    """:func:`auto_terms` of ``m`` configurations of the same ``K`` normalised bodies at once.

    ``a, b`` (K,) with ``a >= b``; centroids ``zc`` and frame rotations ``rot`` (m, K) complex.
    Returns the terms (m, K); raises :class:`OverlapError` (with ``index``, the configuration)
    for the first configuration where a sampled point of one body lies inside another.
    """
    m, K = zc.shape
    t = 2.0 * np.pi * np.arange(samples) / samples
    # the boundary points, as _Body.boundary
    pts = zc[..., None] + rot[..., None] * (a[:, None] * np.cos(t) + 1j * b[:, None] * np.sin(t))
    out = np.empty((m, K), dtype=int)
    for k in range(K):
        others = [j for j in range(K) if j != k]
        zl = (pts[:, others].reshape(m, -1) - zc[:, k, None]) / rot[:, k, None]
        za = np.abs(exterior_zeta(zl, a[k], b[k]))  # as _Body.zeta
        rho = np.min(za, axis=1)
        bad = np.flatnonzero(rho <= 1.0 + 1e-12)
        if bad.size:
            j = others[int(np.argmin(za[bad[0]])) // samples]
            err = OverlapError(f"bodies {min(j, k)} and {max(j, k)} overlap or touch")
            err.index, err.bodies = int(bad[0]), (min(j, k), max(j, k))
            raise err
        # The true singularities of the other bodies' fields lie inside them, beyond the
        # sampled boundary, and the added mass (an energy) converges faster than the field:
        # Calibrated against the independent Nystrom solution (results/bem_convergence.md, made
        # by benchmarks/bem_convergence.py): RATE = 2.5 gave errors up to 3.1x tol at the default
        # tol and 7.3x at 1e-12 (two links far apart: few terms, error prefactor > 1); RATE = 2.0
        # stays below 0.2x tol for tol 1e-6..1e-12 (also tests/physics/test_bem.py).
        n = np.ceil(np.log(1.0 / tol) / (rate * np.log(rho)))
        out[:, k] = np.clip(n, MIN_TERMS, MAX_TERMS).astype(int)
    return out


def added_masses(a: float | ArrayLike, b: float | ArrayLike, centers: NDArray, angles: NDArray, rho: float = 1.0,
                 tol: float = DEFAULT_TOL) -> NDArray:
    """:func:`added_mass` (terms by :func:`auto_terms`) of ``m`` configurations of ``K`` ellipses.

    The term counts of all configurations are found at once (vectorised), then each system is
    solved; the result equals ``added_mass`` of each configuration's ellipses.

    Parameters
    ----------
    a, b
        Semi-axes: one number for every ellipse, or one per ellipse (K,).
    centers, angles
        Centroids (complex) and axis angles, shape (m, K).
    rho, tol
        As for :func:`added_mass`.

    Returns
    -------
    ndarray (m, 3K, 3K)
        Raises :class:`OverlapError` with ``index`` (the configuration) where bodies overlap.

    Examples
    --------
    >>> M = added_masses(2.0, 1.0, np.array([[0.0, 10.0]]), np.zeros((1, 2)))
    >>> M.shape
    (1, 6, 6)
    >>> added_masses([2.0, 1.0], [1.0, 2.0], np.array([[0.0, 10.0]]), np.zeros((1, 2))).shape
    (1, 6, 6)
    """
    centers = np.asarray(centers, dtype=complex)
    angles = np.asarray(angles, dtype=float)
    m, K = centers.shape
    a, b = (np.broadcast_to(np.asarray(v, dtype=float), (K,)) for v in (a, b))
    turned = a < b  # as _Body.from_ellipse
    aa, bb = np.where(turned, b, a), np.where(turned, a, b)
    rot = np.exp(1j * (angles + np.where(turned, np.pi / 2, 0.0)))
    nk = _terms(aa, bb, centers, rot, tol) if K > 1 else np.full((m, 1), MIN_TERMS)
    out = np.empty((m, 3 * K, 3 * K))
    for i in range(m):
        bodies = [_Body(float(aa[k]), float(bb[k]), complex(centers[i, k]), complex(rot[i, k]), bool(turned[k]))
                  for k in range(K)]
        try:
            out[i] = _added_mass(bodies, nk[i].tolist(), rho, True, None)
        except OverlapError as err:
            err.index = i
            raise
    return out


#: a rigid motion of one body: (velocity of the centroid as a complex number, angular velocity)
Motion = tuple[complex, float]


def added_mass(
    ellipses: Sequence[Ellipse],
    rho: float = 1.0,
    terms: int | Sequence[int] | None = None,
    tol: float = DEFAULT_TOL,
    symmetrize: bool = True,
    motions: Sequence[Sequence[Motion]] | None = None,
):
    """Fluid added-mass matrix of a set of disjoint rigid ellipses (and its shape derivatives).

    Parameters
    ----------
    ellipses
        The bodies (any number, circles allowed), positions in a common frame.
    rho
        Fluid density.
    terms
        Laurent terms per body (an int for all, or one per body).  Default: chosen per body by
        :func:`auto_terms` for the relative error ``tol``.
    tol
        Target relative error when ``terms`` is None.
    symmetrize
        Return ``(M + M.T) / 2`` (the raw matrix is symmetric to discretisation accuracy).
    motions
        Optional list of configuration velocities, each a list with one ``(dc, dphi)`` per body
        (centroid velocity as a complex number in the common frame, angular velocity).  For
        each, the exact derivative of the discrete added-mass matrix along that motion is
        returned too (differentiating the collocation system: one extra back-substitution).

    Returns
    -------
    ndarray, shape (3N, 3N), or (M, [dM, ...]) when ``motions`` is given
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
    bodies = [_Body.from_ellipse(e) for e in ellipses]
    if terms is None:
        nk = _auto_terms(bodies, tol)
    elif np.isscalar(terms):
        nk = [int(terms)] * len(ellipses)
    else:
        nk = [int(n) for n in terms]
    if len(nk) != len(ellipses) or min(nk) < 2:
        raise ValueError(f"terms must give at least 2 terms per body, got {nk}")
    return _added_mass(bodies, nk, rho, symmetrize, motions)


def _added_mass(bodies: list[_Body], nk: list[int], rho: float, symmetrize: bool, motions):
    """:func:`added_mass` of normalised bodies with given terms."""
    sys = _System(bodies, nk, rho)
    M = sys.added_mass()
    dMs = sys.derivatives(motions) if motions is not None else []
    T = sys.frame_fix()
    if T is not None:
        M = T.T @ M @ T
        dMs = [T.T @ d @ T for d in dMs]
    if symmetrize:
        M = 0.5 * (M + M.T)
        dMs = [0.5 * (d + d.T) for d in dMs]
    return (M, dMs) if motions is not None else M


class _System:
    """The collocation system of one configuration: assembly, solve, shape derivatives."""

    def __init__(self, bodies: list[_Body], nk: list[int], rho: float) -> None:
        self.bodies, self.nk, self.rho = bodies, nk, rho
        K = len(bodies)
        sizes = [2 * n + 1 for n in nk]
        off = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
        ntot = int(off[-1])
        self.off = off
        S = np.zeros((ntot, ntot), order="F")  # LAPACK's layout: getrf factors it in place
        P = np.zeros((ntot, ntot))
        R = np.zeros((ntot, 3 * K), order="F")
        G = np.zeros((3 * K, ntot))
        self.nodes = []
        for l, bl in enumerate(bodies):
            Sl, Pl, t = _self_block(nk[l])
            self.nodes.append(bl.boundary(t))
            rl = slice(off[l], off[l + 1])
            S[rl, rl] = Sl
            P[rl, rl] = Pl
            a, b = bl.a, bl.b
            c, s = np.cos(t), np.sin(t)
            # stream function of each unit rigid mode of body l on its own boundary (own frame)
            R[rl, 3 * l + 0] = b * s
            R[rl, 3 * l + 1] = -a * c
            R[rl, 3 * l + 2] = -0.5 * (a * a * c * c + b * b * s * s)
            # generalised normals n_j ds/dt, weighted for the trapezoidal rule, times -rho
            w = -rho * 2.0 * np.pi / sizes[l]
            G[3 * l + 0, rl] = w * b * c
            G[3 * l + 1, rl] = w * a * s
            G[3 * l + 2, rl] = w * 0.5 * (a * a - b * b) * np.sin(2.0 * t)
        # cross blocks: body k's basis at the nodes of all other bodies, one map per body
        self.cross = {}
        for k, bk in enumerate(bodies):
            others = [l for l in range(K) if l != k]
            if not others:
                continue
            z = np.concatenate([self.nodes[l] for l in others])
            zl = (z - bk.zc) / bk.rot
            root = exterior_root(zl, bk.c)
            zeta = (zl + root) / (bk.a + bk.b)
            if np.min(np.abs(zeta)) <= 1.0:
                ends = np.cumsum([off[l + 1] - off[l] for l in others])
                j = others[int(np.searchsorted(ends, int(np.argmin(np.abs(zeta))), side="right"))]
                err = OverlapError(f"bodies {min(j, k)} and {max(j, k)} overlap or touch")
                err.bodies = (min(j, k), max(j, k))
                raise err
            n = nk[k]
            pw = np.cumprod(np.broadcast_to((1.0 / zeta)[:, None], (zeta.size, n)), axis=1)
            c0 = off[k]
            start = 0
            for l in others:
                m = off[l + 1] - off[l]
                rows = slice(off[l], off[l + 1])
                blk = pw[start : start + m]
                S[rows, c0 : c0 + n] = blk.imag
                S[rows, c0 + n : c0 + 2 * n] = blk.real
                P[rows, c0 : c0 + n] = blk.real
                P[rows, c0 + n : c0 + 2 * n] = -blk.imag
                self.cross[(l, k)] = (blk, zl[start : start + m], root[start : start + m])
                start += m
        self.P, self.G = P, G
        # LAPACK directly: the scipy wrappers' overhead is comparable to the solve at this size
        lu, piv, info = _getrf(S, overwrite_a=True)
        if info != 0:
            raise np.linalg.LinAlgError(f"singular collocation matrix (getrf info {info})")
        self.lu = (lu, piv)
        self.X = _getrs(lu, piv, R)[0]

    def added_mass(self) -> NDArray:
        return self.G @ (self.P @ self.X)

    def derivative(self, motion: Sequence[Motion]) -> NDArray:
        """Derivative of the (unsymmetrised) added mass along a rigid motion of each body."""
        return self.derivatives([motion])[0]

    def derivatives(self, motions: Sequence[Sequence[Motion]]) -> list[NDArray]:
        """:meth:`derivative` along each of several motions, with one back-substitution for all.

        ``dS @ X`` and ``dP @ X`` are accumulated block by block (only the cross blocks move),
        without forming the dense derivative matrices.
        """
        off, nk, X = self.off, self.nk, self.X
        m = len(motions)
        dSX = np.zeros((m,) + X.shape)
        dPX = np.zeros((m,) + X.shape)
        for (l, k), (blk, zl, root) in self.cross.items():
            bk = self.bodies[k]
            z = self.nodes[l]
            n = nk[k]
            rows = slice(off[l], off[l + 1])
            Xa, Xb = X[off[k] : off[k] + n], X[off[k] + n : off[k] + 2 * n]
            for e, motion in enumerate(motions):
                dcl, wl = motion[l]
                dck, wk = motion[k]
                if dcl == 0 and wl == 0 and dck == 0 and wk == 0:
                    continue
                dz = dcl + 1j * wl * (z - self.bodies[l].zc)
                dzl = (dz - dck) / bk.rot - 1j * wk * zl
                # d zeta^-n = -n zeta^-n dzeta/zeta, and dzeta/dz' = zeta / root
                d = -(np.arange(1, n + 1)[None, :]) * blk * (dzl / root)[:, None]
                dSX[e, rows] += d.imag @ Xa + d.real @ Xb
                dPX[e, rows] += d.real @ Xa - d.imag @ Xb
        rhs = np.concatenate(list(dSX), axis=1)
        dX = -_getrs(*self.lu, rhs)[0]
        w = X.shape[1]
        return [self.G @ (dPX[e] + self.P @ dX[:, e * w : (e + 1) * w]) for e in range(m)]

    def frame_fix(self) -> NDArray | None:
        """Map from input frames to the internal (a >= b) frames, or None if all agree."""
        K = len(self.bodies)
        if not any(b.turned for b in self.bodies):
            return None
        T = np.eye(3 * K)
        for l, bl in enumerate(self.bodies):
            if bl.turned:  # internal frame turned by +90 degrees: u_int = v, v_int = -u
                T[3 * l : 3 * l + 3, 3 * l : 3 * l + 3] = [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
        return T
