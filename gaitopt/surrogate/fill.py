"""Smooth fill of grid nodes without data: a minimum-energy extension of the known samples (table nodes without physics).

Unknown nodes within ``band`` cells of a known one minimise a discrete third-order energy (a
quadratic continuation, so that a spline across the edge of the known region stays smooth); the
rest minimise the Dirichlet energy (a discrete harmonic fill, bounded by its boundary values).
"""

from __future__ import annotations

from math import comb

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import distance_transform_edt
from scipy.sparse.linalg import splu

from gaitopt.surrogate.table import FILL_BAND


def _diff(n: int, k: int):
    """Sparse k-th forward difference matrix of a length-n axis."""
    D = sp.identity(n, format="csr")
    for _ in range(k):
        m = D.shape[0]
        D = (sp.eye(m - 1, m, 1) - sp.eye(m - 1, m, 0)) @ D
    return D


def _energy_rows(shape: tuple[int, int], spacing: tuple[float, float], order: int):
    """Sparse rows whose squares sum to the discrete energy sum_{|a| = order} C(order, a) |d^a u|^2."""
    n1, n2 = shape
    h1, h2 = spacing
    hmin = min(h1, h2)
    r1, r2 = h1 / hmin, h2 / hmin
    rows = []
    for a in range(order + 1):
        b = order - a
        if a > n1 - 1 or b > n2 - 1:
            continue
        D = sp.kron(_diff(n1, a), _diff(n2, b)) * (np.sqrt(comb(order, a)) / (r1**a * r2**b))
        rows.append(D)
    return sp.vstack(rows).tocsr()


def _solve_fill(values: NDArray, fixed: NDArray, free: NDArray, rows) -> NDArray:
    """Values at the ``free`` nodes minimising ``|rows @ u|^2`` with the ``fixed`` ones held (tiny ridge)."""
    m = values.shape[-1]
    flat = values.reshape(-1, m)
    fi = np.nonzero(free.ravel())[0]
    ki = np.nonzero(fixed.ravel())[0]
    R = rows.tocsc()
    Rf, Rk = R[:, fi], R[:, ki]
    N = (Rf.T @ Rf).tocsc()
    ridge = 1e-12 * max(float(N.diagonal().max()), 1.0)
    N = N + ridge * sp.identity(N.shape[0], format="csc")
    rhs = -(Rf.T @ (Rk @ flat[ki]))
    out = flat.copy()
    out[fi] = splu(N).solve(np.asarray(rhs))
    return out.reshape(values.shape)


def smooth_fill(values: ArrayLike, known: ArrayLike, spacing: tuple[float, float] = (1.0, 1.0), band: int = FILL_BAND) -> NDArray:
    """Fill the unknown nodes of a grid with a smooth extension of the known ones.

    Unknown nodes within ``band`` cells of a known one minimise the discrete third-order energy
    ``sum |u_xxx|^2 + 3 |u_xxy|^2 + 3 |u_xyy|^2 + |u_yyy|^2`` (natural ends; a quadratic
    continuation, so the spline across the edge of the computed region stays smooth); the rest
    minimise the Dirichlet energy ``sum |grad u|^2`` (a discrete harmonic fill, bounded by its
    boundary values).  Known values are unchanged.

    Parameters
    ----------
    values
        Shape (n1, n2, ...); the unknown entries are ignored.
    known
        Shape (n1, n2) bool.
    spacing
        Grid spacings, so that the energies are isotropic in physical units.

    Examples
    --------
    >>> x = np.linspace(0, 1, 9)
    >>> v = np.add.outer(x, 2 * x)[..., None] ** 2
    >>> known = np.ones((9, 9), bool); known[3:6, 3:6] = False
    >>> float(np.abs(smooth_fill(v, known) - v).max()) < 1e-8   # quadratics are reproduced
    True
    """
    v = np.asarray(values, dtype=float)
    known = np.asarray(known, dtype=bool)
    shape = known.shape
    extra = v.shape[2:]
    v = v.reshape(shape + (-1,)).copy()
    unknown = ~known
    if not unknown.any():
        return v.reshape(shape + extra)
    if not known.any():
        raise ValueError("smooth_fill needs at least one known node")
    v[unknown] = 0.0
    r = distance_transform_edt(unknown)
    near = unknown & (r <= band)
    far = unknown & ~near
    if near.any():
        rows = _energy_rows(shape, spacing, 3)
        touches_far = np.asarray(abs(rows) @ far.ravel().astype(float)).ravel() > 0
        v = _solve_fill(v, known, near, rows[~touches_far])
    if far.any():
        v = _solve_fill(v, known | near, far, _energy_rows(shape, spacing, 1))
    return v.reshape(shape + extra)

