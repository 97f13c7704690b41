"""Kinematics of an N-link chain: link poses, hinge positions and their shape derivatives.

Conventions (docs/physics.md, "N-link chains"): links ``1..N`` from the head (+x at the
straight shape) to the tail; hinge ``k`` joins links ``k`` and ``k+1`` and lies ``a_k + g_k``
behind link k's centroid and ``a_{k+1} + g_k`` ahead of link k+1's centroid, on their major
axes.  Joint angle ``theta_k`` is the clockwise angle of link k relative to link k+1:
``phi_k = phi_{k+1} - theta_k``.  Everything is expressed in the frame of a reference link ``r``
(0-based here), built outward from it.

Derivatives are exact: a joint ``k`` turns everything beyond it (seen from the reference link)
about the hinge ``h_k`` with rate ``sign_k`` (``-1`` on the head side, ``+1`` on the tail side),
so ``d p_j / d theta_k = sign_k J (p_j - h_k)``, ``d phi_j / d theta_k = sign_k`` and, as a
twist in the reference frame (eq. 2.6 generalised), ``w_jk = sign_k (h_k,y, -h_k,x, 1)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


class InvalidShapeError(ValueError):
    """A shape at which two links overlap or come closer than the clearance."""


class SwimmerParameterError(ValueError):
    """A body parameter outside its allowed range: ``name``, ``value`` and what is allowed.

    Examples
    --------
    >>> err = SwimmerParameterError("semi_major[2]", 1e-300, "a finite number in [0.001, 1000] is allowed")
    >>> print(err.name, "|", err)
    semi_major[2] | semi_major[2] = 1e-300: a finite number in [0.001, 1000] is allowed
    """

    def __init__(self, name: str, value, allowed: str) -> None:
        super().__init__(f"{name} = {value!r}: {allowed}")
        self.name, self.value, self.allowed = name, value, allowed


#: allowed numbers of links
LINKS = (2, 6)
#: default minimum allowed gap between any two links, in units of the smallest semi-minor axis
DEFAULT_CLEARANCE_FACTOR = 0.5
#: allowed ranges (``aspect_ratio`` above 100 is beyond the BEM's terms)
RANGES = {"semi_major": (1e-3, 1e3), "aspect_ratio": (1.0, 100.0), "hinge_gap": (0.0, 1e4), "rho": (1e-6, 1e6)}
#: largest hinge gap, in semi-major axes of the larger neighbour
MAX_HINGE_GAP = 10.0


def is_number(v) -> bool:
    return isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool) and bool(np.isfinite(v))


@dataclass(frozen=True)
class Link:
    """One link: semi-axes ``semi_major`` (along the chain) and ``semi_minor``; ``hinge_gap``
    is the gap ``g_k`` between its tail tip and hinge k (none on the last link: stored as 0); ``virtual``
    links are massless and fluid-free."""

    semi_major: float = 20.0
    semi_minor: float = 2.0
    hinge_gap: float = 2.0
    virtual: bool = False


def validate_links(links: tuple) -> None:
    """Check the links' sizes, gaps and kinds; raises :class:`SwimmerParameterError` naming ``key[k]`` (1-based)."""
    n = len(links)
    for k, lk in enumerate(links, start=1):
        for name, v in (("semi_major", lk.semi_major), ("hinge_gap", lk.hinge_gap)):
            lo, hi = RANGES[name]
            if name == "hinge_gap" and k == n:
                continue
            if not (is_number(v) and lo <= v <= hi):
                raise SwimmerParameterError(f"{name}[{k}]", v, f"a finite number in [{lo:g}, {hi:g}] is allowed")
        lo, hi = RANGES["aspect_ratio"]
        ratio = lk.semi_major / lk.semi_minor if is_number(lk.semi_minor) and lk.semi_minor > 0 else None
        if not lk.virtual and not (ratio is not None and lo <= ratio <= hi):
            raise SwimmerParameterError(f"semi_minor[{k}]", lk.semi_minor,
                                        f"a number giving semi_major / semi_minor in [{lo:g}, {hi:g}] is allowed")
        if not isinstance(lk.virtual, (bool, np.bool_)):
            raise SwimmerParameterError(f"virtual[{k}]", lk.virtual, "true or false is allowed")
        if k < n and lk.hinge_gap > MAX_HINGE_GAP * max(lk.semi_major, links[k].semi_major):
            raise SwimmerParameterError(f"hinge_gap[{k}]", lk.hinge_gap,
                                        f"at most {MAX_HINGE_GAP:g} semi_major of the larger neighbour is allowed")
    if sum(not lk.virtual for lk in links) < 2:
        raise SwimmerParameterError("virtual", [lk.virtual for lk in links], "at least two physical links are required")



def _J(v: NDArray) -> NDArray:
    """``J v`` (a quarter turn) of vectors (..., 2)."""
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


@dataclass(frozen=True)
class Linkage:
    """The geometry of a chain: semi-major axes ``a`` (N,), hinge gaps ``g`` (N-1,), reference link ``r``.

    Examples
    --------
    >>> k = Linkage((20.0, 20.0, 20.0), (2.0, 2.0), 1)
    >>> k.poses(np.zeros((1, 2))).round(12).tolist()[0]
    [[44.0, 0.0, 0.0], [0.0, 0.0, 0.0], [-44.0, 0.0, 0.0]]
    """

    a: tuple
    g: tuple
    r: int

    @property
    def n(self) -> int:
        return len(self.a)

    def sign(self, k: int) -> float:
        """Rate at which joint ``k`` turns the links beyond it (seen from the reference link)."""
        return -1.0 if k < self.r else 1.0

    def moves(self, j: int, k: int) -> bool:
        """Whether joint ``k`` lies between the reference link and link ``j``."""
        return j <= k < self.r if k < self.r else self.r <= k < j

    def hinge_moves(self, k: int, m: int) -> bool:
        """Whether joint ``m`` lies strictly between the reference link and hinge ``k``."""
        return k < m < self.r if k < self.r else self.r <= m < k

    def frames(self, theta: NDArray) -> tuple[NDArray, NDArray]:
        """Link poses (m, N, 3) and hinge positions (m, N-1, 2) at shapes ``theta`` (m, N-1)."""
        th = np.asarray(theta, dtype=float)
        m, n, r = th.shape[0], self.n, self.r
        pos, phi = np.zeros((m, n, 2)), np.zeros((m, n))
        hinge = np.zeros((m, n - 1, 2))

        def axis(p):
            return np.stack([np.cos(p), np.sin(p)], axis=-1)

        for k in range(r - 1, -1, -1):  # head side: link k from link k+1 (0-based) through hinge k
            hinge[:, k] = pos[:, k + 1] + (self.a[k + 1] + self.g[k]) * axis(phi[:, k + 1])
            phi[:, k] = phi[:, k + 1] - th[:, k]
            pos[:, k] = hinge[:, k] + (self.a[k] + self.g[k]) * axis(phi[:, k])
        for k in range(r, n - 1):  # tail side: link k+1 from link k through hinge k
            hinge[:, k] = pos[:, k] - (self.a[k] + self.g[k]) * axis(phi[:, k])
            phi[:, k + 1] = phi[:, k] + th[:, k]
            pos[:, k + 1] = hinge[:, k] - (self.a[k + 1] + self.g[k]) * axis(phi[:, k + 1])
        return np.concatenate([pos, phi[..., None]], axis=-1), hinge

    def poses(self, theta: NDArray) -> NDArray:
        """Link poses ``(x, y, phi)`` (m, N, 3) in the reference link's frame."""
        return self.frames(theta)[0]

    def derivatives(self, theta: NDArray, second: bool = False) -> dict:
        """Poses and exact shape derivatives at shapes ``theta`` (m, N-1).

        Returns a dict: ``poses`` (m, N, 3), ``hinges`` (m, N-1, 2), ``dposes`` (m, n, N, 3)
        (``d x_j / d theta_k`` at ``[:, k, j]``), ``W`` (m, N, 3, n) (twist of link j per unit
        ``theta_k'`` in the reference frame), ``dW`` (m, n, N, 3, n) (its derivative by
        ``theta_m`` at ``[:, m]``) and, with ``second``, ``d2pos`` (m, n, n, N, 2).
        """
        poses, hinge = self.frames(theta)
        m, n, ns = poses.shape[0], self.n, self.n - 1
        dposes = np.zeros((m, ns, n, 3))
        W = np.zeros((m, n, 3, ns))
        dhinge = np.zeros((m, ns, ns, 2))  # d h_k / d theta_m at [:, m, k]
        for k in range(ns):
            s = self.sign(k)
            for j in range(n):
                if self.moves(j, k):
                    dposes[:, k, j, :2] = s * _J(poses[:, j, :2] - hinge[:, k])
                    dposes[:, k, j, 2] = s
                    W[:, j, :, k] = s * np.stack([hinge[:, k, 1], -hinge[:, k, 0], np.ones(m)], axis=-1)
            for mm in range(ns):
                if self.hinge_moves(k, mm):
                    dhinge[:, mm, k] = self.sign(mm) * _J(hinge[:, k] - hinge[:, mm])
        dW = np.zeros((m, ns, n, 3, ns))
        for k in range(ns):
            s = self.sign(k)
            for j in range(n):
                if self.moves(j, k):
                    dW[:, :, j, 0, k] = s * dhinge[:, :, k, 1]
                    dW[:, :, j, 1, k] = -s * dhinge[:, :, k, 0]
        out = {"poses": poses, "hinges": hinge, "dposes": dposes, "W": W, "dW": dW}
        if second:
            d2 = np.zeros((m, ns, ns, n, 2))  # d^2 p_j / d theta_m d theta_k at [:, m, k, j]
            for k in range(ns):
                for j in range(n):
                    if self.moves(j, k):
                        d2[:, :, k, j] = self.sign(k) * _J(dposes[:, :, j, :2] - dhinge[:, :, k])
            out["d2pos"] = d2
        return out


def ad_inverse(poses: NDArray) -> NDArray:
    """``Ad_{x^-1}`` (..., 3, 3) of poses (..., 3): ``[[c, s, s x - c y], [-s, c, c x + s y], [0, 0, 1]]``."""
    x, y, beta = poses[..., 0], poses[..., 1], poses[..., 2]
    c, s = np.cos(beta), np.sin(beta)
    B = np.zeros(poses.shape[:-1] + (3, 3))
    B[..., 0, 0], B[..., 0, 1], B[..., 0, 2] = c, s, s * x - c * y
    B[..., 1, 0], B[..., 1, 1], B[..., 1, 2] = -s, c, c * x + s * y
    B[..., 2, 2] = 1.0
    return B


def ad_inverse_derivative(poses: NDArray, dposes: NDArray) -> NDArray:
    """Derivative of :func:`ad_inverse` along pose velocities ``dposes`` (same shape as ``poses``)."""
    x, y, beta = poses[..., 0], poses[..., 1], poses[..., 2]
    dx, dy, db = dposes[..., 0], dposes[..., 1], dposes[..., 2]
    c, s = np.cos(beta), np.sin(beta)
    out = np.zeros(poses.shape[:-1] + (3, 3))
    out[..., 0, 0], out[..., 0, 1] = -s * db, c * db
    out[..., 0, 2] = db * (c * x + s * y) + s * dx - c * dy
    out[..., 1, 0], out[..., 1, 1] = -c * db, -s * db
    out[..., 1, 2] = db * (-s * x + c * y) + c * dx + s * dy
    return out
