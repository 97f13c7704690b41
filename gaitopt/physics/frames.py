"""Body frames of a chain: a link, the centroid, or Hatton and Choset's minimum-perturbation frame.

A body frame F is given by its pose ``g_F(theta)`` in the reference link's frame.  Its body
velocity is ``xi_F = Ad_{g_F^-1} xi_r + g_F^-1 dg_F/dtheta theta'``, so with ``xi = -A theta'``

    A_F = Ad_{g_F^-1} A_r - g_F^-1 dg_F/dtheta          (columns per joint)

and the curvature transforms as ``gamma_F = Ad_{g_F^-1} gamma_r``; the net rotation of a closed
gait is the same in every frame.  The minimum-perturbation frame (Hatton and Choset 2011,
sysplotter's ``optimize_coordinate_choice``) minimises ``int |A_F|^2`` over the shape box: the
rotation ``beta_F`` solves the least-squares problem ``grad beta_F ~ A_omega`` (a discrete
Poisson equation), and the translation ``p_F`` minimises ``int |A_v + J p_F A_omega - grad p_F|^2``
(the translational rows of ``A_F`` up to the rotation ``R(beta_F)^T``, which leaves the norm
alone; this is exact, where sysplotter linearises).  Both are solved on a grid by sparse least
squares and interpolated by bicubic splines, whose derivatives make ``A_F`` and ``dA_F`` exact
for the interpolated frame.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.interpolate import RectBivariateSpline
from scipy.sparse.linalg import spsolve

from gaitopt.physics import se2
from gaitopt.physics.linkage import SwimmerParameterError, ad_inverse

FRAMES = ("link:K", "centroid", "min-perturbation")
#: weight of the smoothing (second differences) that fills grid nodes where the links overlap
SMOOTHING = 1e-4


def parse_frame(frame, n_links: int, n_shape: int) -> str:
    """Check a frame name: ``"link:K"`` (1 <= K <= N), ``"centroid"``, ``"min-perturbation"`` (2 joints only).

    Examples
    --------
    >>> parse_frame("link:2", 3, 2)
    'link:2'
    """
    allowed = f'"link:K" with K in 1..{n_links}, "centroid" or "min-perturbation" is allowed'
    if not isinstance(frame, str):
        raise SwimmerParameterError("frame", frame, allowed)
    if frame.startswith("link:"):
        k = frame[5:]
        if not (k.isdigit() and 1 <= int(k) <= n_links):
            raise SwimmerParameterError("frame", frame, allowed)
        return f"link:{int(k)}"
    if frame == "min-perturbation" and n_shape != 2:
        raise SwimmerParameterError("frame", frame, "the min-perturbation frame needs exactly 2 joints (3 links)")
    if frame not in ("centroid", "min-perturbation"):
        raise SwimmerParameterError("frame", frame, allowed)
    return frame


def frame_link(frame: str) -> int | None:
    """The 0-based link of a ``"link:K"`` frame, else None."""
    return int(frame[5:]) - 1 if frame.startswith("link:") else None


def compose_poses(g: NDArray, x: NDArray) -> NDArray:
    """``g x`` of poses (..., 3), broadcasting."""
    g, x = np.asarray(g, dtype=float), np.asarray(x, dtype=float)
    x0, y0 = se2.rotate(g[..., 2], x[..., 0], x[..., 1])
    return np.stack(np.broadcast_arrays(g[..., 0] + x0, g[..., 1] + y0, g[..., 2] + x[..., 2]), axis=-1)


def relative_poses(g: NDArray, x: NDArray) -> NDArray:
    """``g^-1 x_j`` of frame poses ``g`` (m, 3) and link poses ``x`` (m, N, 3)."""
    g = np.asarray(g, dtype=float)[:, None, :]
    x0, y0 = se2.rotate(-g[..., 2], x[..., 0] - g[..., 0], x[..., 1] - g[..., 1])
    return np.stack([x0, y0, x[..., 2] - g[..., 2]], axis=-1)


def frame_twists(g: NDArray, dg: NDArray) -> NDArray:
    """``eta_k = g^-1 dg/dtheta_k`` as columns (..., 3, n) from ``g`` (..., 3) and ``dg`` (..., n, 3)."""
    beta = g[..., 2][..., None]
    u, v = se2.rotate(-beta, dg[..., 0], dg[..., 1])
    return np.stack([u, v, dg[..., 2]], axis=-2)


def change_connection(A: NDArray, g: NDArray, dg: NDArray) -> NDArray:
    """``A_F = Ad_{g^-1} A - g^-1 dg`` of connections (m, 3, n) in the reference frame.

    Examples
    --------
    >>> A = np.zeros((1, 3, 2)); A[0, 2] = 1.0
    >>> change_connection(A, np.zeros((1, 3)), np.array([[[0, 0, 1.0], [0, 0, 1.0]]]))[0, 2].tolist()
    [0.0, 0.0]
    """
    return ad_inverse(g) @ A - frame_twists(g, dg)


def change_connection_derivatives(A: NDArray, dA: list, g: NDArray, dg: NDArray, d2g: NDArray):
    """:func:`change_connection` of one shape with its exact derivatives.

    ``d(Ad_{g^-1})/dtheta_m = -ad_{eta_m} Ad_{g^-1}`` and
    ``d eta_k / dtheta_m = (R^T d2p_mk - dbeta_m J R^T dp_k, d2beta_mk)``.
    """
    Ad = ad_inverse(g)
    eta = frame_twists(g, dg)  # (3, n)
    AF = Ad @ A - eta
    R = Ad[:2, :2]  # R^T
    out = []
    for m, dAm in enumerate(dA):
        rot = Ad @ A
        br = np.stack([se2.bracket(eta[:, m], rot[:, k]) for k in range(A.shape[1])], axis=-1)
        dEta = np.empty_like(eta)
        RTdp = R @ dg[:, :2].T  # (2, n)
        dEta[:2] = R @ d2g[m, :, :2].T - dg[m, 2] * (se2.J @ RTdp)
        dEta[2] = d2g[m, :, 2]
        out.append(Ad @ dAm - br - dEta)
    return AF, out


def centroid_pose(kin: dict, physical: list[int], masses: NDArray):
    """The centroid frame (centre of mass, mass-weighted mean axis angle) with derivatives.

    Returns ``g`` (m, 3), ``dg`` (m, n, 3), ``d2g`` (m, n, n, 3) from :meth:`Linkage.derivatives`.
    """
    w = np.asarray(masses, dtype=float) / np.sum(masses)
    g = np.einsum("mjc,j->mc", kin["poses"][:, physical], w)
    dg = np.einsum("mkjc,j->mkc", kin["dposes"][:, :, physical], w)
    d2 = np.einsum("mlkjc,j->mlkc", kin["d2pos"][:, :, :, physical], w)
    d2g = np.concatenate([d2, np.zeros(d2.shape[:-1] + (1,))], axis=-1)
    return g, dg, d2g


def _difference_rows(n: int, h: float, valid: NDArray):
    """Edges of an n x n grid (both axes) between valid nodes: (rows of first differences / h,
    averaging rows, axis) per edge."""
    idx = np.arange(n * n).reshape(n, n)
    out = []
    for axis in (0, 1):
        a = idx[:-1, :] if axis == 0 else idx[:, :-1]
        b = idx[1:, :] if axis == 0 else idx[:, 1:]
        a, b = a.ravel(), b.ravel()
        keep = valid.ravel()[a] & valid.ravel()[b]
        out.append((a[keep], b[keep], axis))
    return out


def _smoothing(n: int) -> sp.csr_matrix:
    """Second differences along both axes of an n x n grid (fills nodes without data)."""
    D = sp.diags([1.0, -2.0, 1.0], [0, 1, 2], shape=(n - 2, n))
    I = sp.identity(n)
    return sp.vstack([sp.kron(D, I), sp.kron(I, D)]).tocsr()


#: the min-perturbation frame is fitted on ``|theta_k| <= frame_box + FIT_MARGIN`` (rad): shapes on the box
#: itself (an optimum on its joint bound, IPOPT's bound relaxation, finite-difference steps) stay inside
FIT_MARGIN = 0.02


@dataclass(frozen=True)
class MinPerturbation:
    """A minimum-perturbation frame: spline fields ``x, y, beta`` over the shape box.

    Build it with :meth:`fit`; :meth:`pose` gives ``g_F``, ``dg_F`` and ``d2g_F``.
    """

    grid: NDArray
    splines: tuple

    @classmethod
    def fit(cls, connection: Callable, distances: Callable, box: float, n: int) -> MinPerturbation:
        """Solve for the frame on an ``n x n`` grid of ``|theta_k| <= box`` from the reference
        connection ``connection(theta, check=False)``; nodes where ``distances`` is not positive
        (links overlapping) carry no data and are filled by smoothing."""
        t = np.linspace(-box, box, n)
        h = t[1] - t[0]
        T1, T2 = np.meshgrid(t, t, indexing="ij")
        nodes = np.stack([T1.ravel(), T2.ravel()], axis=-1)
        valid = distances(nodes) > 0
        A = np.zeros((n * n, 3, 2))
        A[valid] = connection(nodes[valid], check=False)
        valid = valid.reshape(n, n)
        edges = _difference_rows(n, h, valid)
        N = n * n
        S = _smoothing(n) * SMOOTHING
        center = int(np.argmin(np.sum(nodes**2, axis=1)))
        # rotation: (beta_b - beta_a) / h = mean of A_omega,k at the edge's ends
        rows, rhs = [], []
        for a, b, k in edges:
            e = a.size
            D = sp.csr_matrix((np.r_[np.full(e, -1 / h), np.full(e, 1 / h)], (np.r_[np.arange(e), np.arange(e)],
                                                                               np.r_[a, b])), shape=(e, N))
            rows.append(D)
            rhs.append(0.5 * (A[a, 2, k] + A[b, 2, k]))
        pin = sp.csr_matrix(([1.0], ([0], [center])), shape=(1, N))
        M = sp.vstack(rows + [S, pin]).tocsr()
        beta = spsolve((M.T @ M).tocsc(), M.T @ np.concatenate(rhs + [np.zeros(S.shape[0] + 1)]))
        # translation: d_k x + y A_omega,k = A_u,k and d_k y - x A_omega,k = A_v,k (unknowns x then y)
        rows, rhs = [], []
        for a, b, k in edges:
            e = a.size
            r = np.arange(e)
            w = 0.25 * (A[a, 2, k] + A[b, 2, k])  # the midpoint value of p times the mean A_omega
            D = sp.csr_matrix((np.r_[np.full(e, -1 / h), np.full(e, 1 / h)], (np.r_[r, r], np.r_[a, b])), shape=(e, N))
            Wm = sp.csr_matrix((np.r_[w, w], (np.r_[r, r], np.r_[a, b])), shape=(e, N))
            rows.append(sp.hstack([D, Wm]))
            rows.append(sp.hstack([-Wm, D]))
            rhs += [0.5 * (A[a, 0, k] + A[b, 0, k]), 0.5 * (A[a, 1, k] + A[b, 1, k])]
        Z = sp.csr_matrix((S.shape[0], N))
        M = sp.vstack(rows + [sp.hstack([S, Z]), sp.hstack([Z, S])]).tocsr()
        xy = spsolve((M.T @ M).tocsc(), M.T @ np.concatenate(rhs + [np.zeros(2 * S.shape[0])]))
        fields = (xy[:N], xy[N:], beta - beta[center])
        return cls(t, tuple(RectBivariateSpline(t, t, f.reshape(n, n), kx=3, ky=3, s=0) for f in fields))

    def pose(self, flat: NDArray):
        """``g`` (m, 3), ``dg`` (m, 2, 3), ``d2g`` (m, 2, 2, 3) at shapes (m, 2) inside the box."""
        box = self.grid[-1] * (1 + 1e-12)
        outside = np.flatnonzero(np.any(np.abs(flat) > box, axis=-1))
        if outside.size:  # the spline's values stop at its box, its derivatives do not: refuse
            raise ValueError(f"shape {flat[outside[0]].tolist()} lies outside the min-perturbation frame's box "
                             f"|theta_k| <= {self.grid[-1]:g} (Chain.frame_box + FIT_MARGIN)")
        t1, t2 = flat[:, 0], flat[:, 1]
        g = np.stack([s.ev(t1, t2) for s in self.splines], axis=-1)
        dg = np.stack([np.stack([s.ev(t1, t2, dx=1), s.ev(t1, t2, dy=1)], axis=-1) for s in self.splines], axis=-1)
        d2 = [[(2, 0), (1, 1)], [(1, 1), (0, 2)]]
        d2g = np.stack([np.stack([np.stack([s.ev(t1, t2, dx=i, dy=j) for i, j in row], axis=-1) for row in d2], axis=-2)
                        for s in self.splines], axis=-1)
        return g, dg, d2g

