"""The general body: a chain of N = 2..6 rigid elliptical links in an ideal fluid.

Paper section 2, generalised.  With ``x_j`` the pose of link j in the reference link's frame,
the body velocity of link j is ``xi_j = Ad_{x_j^-1} (xi_r + W_j theta')`` (eq. 2.6), where
``W_j`` holds the reference-frame twists of link j per unit joint rate
(:mod:`~gaitopt.physics.linkage`).  Stacking the physical links, ``Xi = B xi_r + Z theta'``
with ``B = [Ad_{x_j^-1}]`` and ``Z = [Ad_{x_j^-1} W_j]``; the zero impulse ``B^T I Xi = 0``
(eqs. 2.4, 2.7) gives

    xi_r = -A theta',   A = I_loc^-1 B^T I Z,   I_loc = B^T I B       (eqs. 2.8, 2.9)

in the reference link's frame; other body frames follow from :mod:`~gaitopt.physics.frames`.
Virtual links are massless and fluid-free: they carry hinges (and possibly the frame) only.

Examples
--------
>>> ch = Chain.equal(4, hydrodynamics="decoupled")
>>> ch.n_shape, ch.connection(np.zeros(3)).shape
(3, (3, 3))
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gaitopt.physics import frames as fr
from gaitopt.physics import se2
from gaitopt.physics.bem import DEFAULT_TOL, OverlapError, added_mass, added_masses, auto_terms, isolated_added_mass
from gaitopt.physics.gaps import LinkGaps
from gaitopt.physics.geometry import Ellipse, rigid_inertia
from gaitopt.physics.linkage import (
    DEFAULT_CLEARANCE_FACTOR,
    LINKS,
    RANGES,
    InvalidShapeError,
    Link,
    Linkage,
    SwimmerParameterError,
    ad_inverse,
    ad_inverse_derivative,
    is_number,
    validate_links,
)

__all__ = ["ANGLE_CONVENTION", "DEFAULT_CLEARANCE_FACTOR", "HYDRODYNAMICS", "Chain", "InvalidShapeError", "Link",
           "SwimmerParameterError"]

#: how the joint angles are measured (also written to exported gaits)
ANGLE_CONVENTION = (
    "theta_k is the clockwise angle of link k relative to link k+1 (phi_k = phi_{k+1} - theta_k); "
    "links 1..N from head (+x) to tail; the paper's 3-link body has (theta1, theta2)_paper = (theta_1, -theta_2)"
)
HYDRODYNAMICS = ("coupled", "decoupled")
@dataclass(frozen=True)
class Chain(LinkGaps):
    """A chain of elliptical links in an ideal fluid (see the module docstring).

    Parameters
    ----------
    links
        The links, head first.
    hydrodynamics
        ``"coupled"`` (all physical links in one BEM solve) or ``"decoupled"`` (isolated added masses).
    clearance
        Smallest allowed gap between two physical links; default ``0.5`` times the smallest ``b``.
    rho
        Fluid (and body) density.
    tol
        BEM tolerance.
    frame
        ``"link:K"``, ``"centroid"`` or ``"min-perturbation"`` (default: the middle link for odd N,
        the centroid for even N).
    frame_box, frame_grid
        Shape box ``|theta_k| <= frame_box`` (the problem files' default gait box) and grid points per
        axis of the min-perturbation solve; that frame is defined inside its box only.

    Examples
    --------
    >>> Chain.paper(2, hydrodynamics="decoupled").frame
    'link:2'
    """

    links: tuple = field(default_factory=lambda: (Link(),) * 3)
    hydrodynamics: str = "coupled"
    clearance: float | None = None
    rho: float = 1.0
    tol: float = DEFAULT_TOL
    frame: str | None = None
    frame_box: float = 2.6
    frame_grid: int = 25

    def __post_init__(self) -> None:
        links = self.links
        if not isinstance(links, (list, tuple)) or not LINKS[0] <= len(links) <= LINKS[1]:
            n = len(links) if isinstance(links, (list, tuple)) else links
            raise SwimmerParameterError("links", n, f"{LINKS[0]} to {LINKS[1]} links are allowed")
        links = [lk if isinstance(lk, Link) else Link(**lk) for lk in links]
        links[-1] = Link(links[-1].semi_major, links[-1].semi_minor, 0.0, links[-1].virtual)  # no hinge behind the tail
        object.__setattr__(self, "links", tuple(links))
        validate_links(self.links)
        if self.hydrodynamics not in HYDRODYNAMICS:
            raise SwimmerParameterError("hydrodynamics", self.hydrodynamics, f"one of {HYDRODYNAMICS} is allowed")
        lo, hi = RANGES["rho"]
        if not (is_number(self.rho) and lo <= self.rho <= hi):
            raise SwimmerParameterError("rho", self.rho, f"a finite number in [{lo:g}, {hi:g}] is allowed")
        default = self.default_frame(len(self.links), [lk.virtual for lk in self.links])
        if not (is_number(self.frame_box) and 0.1 <= self.frame_box <= np.pi):
            raise SwimmerParameterError("frame_box", self.frame_box, "a finite number in [0.1, pi] is allowed")
        if not (isinstance(self.frame_grid, (int, np.integer)) and 9 <= self.frame_grid <= 201):
            raise SwimmerParameterError("frame_grid", self.frame_grid, "an integer in [9, 201] is allowed")
        object.__setattr__(self, "frame", fr.parse_frame(default if self.frame is None else self.frame, self.n_links,
                                                         self.n_shape))
        given = self.clearance is not None
        if not given:
            object.__setattr__(self, "clearance", DEFAULT_CLEARANCE_FACTOR * min(self.b[j - 1] for j in self.physical))
        if not (is_number(self.clearance) and self.clearance >= 0):
            raise SwimmerParameterError("clearance", self.clearance, "a finite number >= 0 is allowed")
        d = self.link_distances(np.zeros(self.n_shape))
        k = int(np.argmin(d))
        if not d[k] > self.clearance:
            i, j = self.link_pairs()[k]
            if given or j != i + 1:
                raise SwimmerParameterError(
                    "clearance", self.clearance,
                    f"links {i} and {j} are only {d[k]:.4g} apart at the straight shape (the largest gap); "
                    f"a clearance below it is allowed")
            raise SwimmerParameterError(
                f"hinge_gap[{i}]", self.links[i - 1].hinge_gap,
                f"links {i} and {j} would be closer than the clearance {self.clearance:.4g} at every shape; "
                f"a gap above {self.clearance / 2:.4g} is allowed")

    # -- construction -----------------------------------------------------------------------
    @classmethod
    def equal(cls, n: int, semi_major: float = 20.0, aspect_ratio: float = 10.0, hinge_gap: float = 2.0,
              **kw) -> Chain:
        """``n`` equal links.

        Examples
        --------
        >>> Chain.equal(5, hydrodynamics="decoupled").total_length
        216.0
        """
        if not (is_number(aspect_ratio) and aspect_ratio > 0):
            raise SwimmerParameterError("aspect_ratio", aspect_ratio, "a finite number in [1, 100] is allowed")
        if not isinstance(n, (int, np.integer)) or isinstance(n, bool) or not LINKS[0] <= n <= LINKS[1]:
            raise SwimmerParameterError("links", n, f"an integer {LINKS[0]} to {LINKS[1]} is allowed")
        return cls(links=(Link(semi_major, semi_major / aspect_ratio, hinge_gap),) * n, **kw)

    @classmethod
    def paper(cls, links: int = 3, semi_major: float = 20.0, aspect_ratio: float = 10.0, hinge_gap: float = 2.0,
              **kw) -> Chain:
        """The paper's bodies in chain angles: three equal links, or two with a virtual middle link.

        Examples
        --------
        >>> [lk.virtual for lk in Chain.paper(2, hydrodynamics="decoupled").links]
        [False, True, False]
        """
        body = cls.equal(3, semi_major, aspect_ratio, hinge_gap, **({"frame": "link:2"} | kw))
        if links == 2:
            lk = body.links[0]
            return cls(**(body.as_init() | {"links": (lk, Link(lk.semi_major, lk.semi_minor, lk.hinge_gap, True), lk)}))
        if links != 3:
            raise SwimmerParameterError("links", links, "2 or 3 is allowed")
        return body

    @staticmethod
    def default_frame(n: int, virtual=None) -> str:
        """``"link:(N+1)//2"`` for odd N (or a virtual middle link), ``"centroid"`` otherwise."""
        mid = (n + 1) // 2
        return f"link:{mid}" if n % 2 == 1 or (virtual is not None and virtual[mid - 1]) else "centroid"

    def as_init(self) -> dict:
        return {"links": self.links, "hydrodynamics": self.hydrodynamics, "clearance": self.clearance, "rho": self.rho,
                "tol": self.tol, "frame": self.frame, "frame_box": self.frame_box, "frame_grid": self.frame_grid}

    def as_dict(self) -> dict:
        """JSON-able description; :meth:`from_dict` rebuilds the chain.

        Examples
        --------
        >>> ch = Chain.equal(4, hydrodynamics="decoupled")
        >>> Chain.from_dict(ch.as_dict()) == ch
        True
        """
        d = self.as_init()
        d["links"] = [{"semi_major": float(lk.semi_major), "semi_minor": float(lk.semi_minor),
                       "hinge_gap": float(lk.hinge_gap), "virtual": bool(lk.virtual)} for lk in self.links]
        d["clearance"], d["rho"], d["tol"] = float(self.clearance), float(self.rho), float(self.tol)
        d["angle_convention"] = ANGLE_CONVENTION
        return d

    def with_(self, **changes) -> Chain:
        """A copy with some parameters changed (as :meth:`gaitopt.Swimmer.with_`).

        Examples
        --------
        >>> Chain.equal(4, hydrodynamics="decoupled").with_(tol=1e-8).tol
        1e-08
        """
        return replace(self, **changes)

    @classmethod
    def from_dict(cls, d: dict) -> Chain:
        """Inverse of :meth:`as_dict` (``angle_convention`` is checked, not stored)."""
        d = dict(d)
        conv = d.pop("angle_convention", ANGLE_CONVENTION)
        if conv != ANGLE_CONVENTION:
            raise SwimmerParameterError("angle_convention", conv, f"{ANGLE_CONVENTION!r} is allowed")
        return cls(**(d | {"links": tuple(Link(**lk) for lk in d["links"])}))

    # -- geometry ---------------------------------------------------------------------------
    @property
    def n_links(self) -> int:
        return len(self.links)

    @property
    def n_shape(self) -> int:
        return len(self.links) - 1

    @cached_property
    def physical(self) -> tuple[int, ...]:
        """Link numbers (1-based) of the physical links."""
        return tuple(k for k, lk in enumerate(self.links, start=1) if not lk.virtual)

    @property
    def a(self) -> tuple[float, ...]:
        return tuple(float(lk.semi_major) for lk in self.links)

    @property
    def b(self) -> tuple[float, ...]:
        return tuple(float(lk.semi_minor) for lk in self.links)

    @property
    def total_length(self) -> float:
        """Tip-to-tip length at the straight shape."""
        return float(2 * sum(self.a) + 2 * sum(lk.hinge_gap for lk in self.links[:-1]))

    @cached_property
    def ref(self) -> int:
        """The link (0-based) whose frame the hydrodynamics is solved in: the frame link, else the middle."""
        return fr.frame_link(self.frame) if fr.frame_link(self.frame) is not None else (self.n_links - 1) // 2

    @cached_property
    def linkage(self) -> Linkage:
        return Linkage(self.a, tuple(float(lk.hinge_gap) for lk in self.links[:-1]), self.ref)

    def _flat(self, theta: ArrayLike) -> tuple[NDArray, tuple]:
        th = np.asarray(theta, dtype=float)
        if th.shape[-1:] != (self.n_shape,):
            raise ValueError(f"theta must have shape (..., {self.n_shape}), got {th.shape}")
        return th.reshape(-1, self.n_shape), th.shape[:-1]

    def link_poses(self, theta: ArrayLike) -> NDArray:
        """Poses ``(x, y, phi)`` of all links in the body frame, shape (..., N, 3).

        Examples
        --------
        >>> Chain.equal(3, hydrodynamics="decoupled").link_poses([0.0, 0.0])[:, 0].tolist()
        [44.0, 0.0, -44.0]
        """
        flat, lead = self._flat(theta)
        poses = self.linkage.poses(flat)
        if fr.frame_link(self.frame) is None:
            poses = fr.relative_poses(self._frame_pose(flat)[0], poses)
        return poses.reshape(lead + (self.n_links, 3))

    def ellipses(self, theta: ArrayLike, frame: ArrayLike = (0.0, 0.0, 0.0)) -> list[Ellipse]:
        """The physical links as ellipses at one shape, in the frame where the body frame has pose ``frame``."""
        poses = fr.compose_poses(np.asarray(frame, dtype=float), self.link_poses(theta))
        return [Ellipse(self.a[j - 1], self.b[j - 1], poses[j - 1, :2], poses[j - 1, 2]) for j in self.physical]

    def centroid(self, theta: ArrayLike, poses: ArrayLike | None = None) -> NDArray:
        """Centre of mass of the physical links in the body frame or, with body poses ``poses``, in the plane.

        Examples
        --------
        >>> Chain.equal(3, hydrodynamics="decoupled").centroid([0.3, 0.3]).round(9).tolist()[1] != 0
        True
        """
        lp = self.link_poses(theta)[..., [j - 1 for j in self.physical], :2]
        c = np.einsum("...jk,j->...k", lp, self.masses / self.masses.sum())
        if poses is None:
            return c
        p = np.asarray(poses, dtype=float)
        return fr.compose_poses(p, np.concatenate([c, np.zeros(c.shape[:-1] + (1,))], axis=-1))[..., :2]

    @cached_property
    def masses(self) -> NDArray:
        """Masses of the physical links."""
        return np.array([self.rho * np.pi * self.a[j - 1] * self.b[j - 1] for j in self.physical])

    # -- hydrodynamics ----------------------------------------------------------------------
    @cached_property
    def _rigid(self) -> tuple[NDArray, NDArray]:
        """Rigid-body inertia and isolated-ellipse added mass of the physical links, block diagonal."""
        P = len(self.physical)
        body, fluid = np.zeros((3 * P, 3 * P)), np.zeros((3 * P, 3 * P))
        for c, j in enumerate(self.physical):
            e = Ellipse(self.a[j - 1], self.b[j - 1])
            body[3 * c:3 * c + 3, 3 * c:3 * c + 3] = rigid_inertia(e, self.rho)
            fluid[3 * c:3 * c + 3, 3 * c:3 * c + 3] = isolated_added_mass(e, self.rho)
        return body, fluid

    def body_inertia(self) -> NDArray:
        """Block-diagonal rigid-body inertia (3P, 3P) of the physical links (neutrally buoyant), own frames."""
        return self._rigid[0].copy()

    def _ellipses_ref(self, poses: NDArray) -> list[Ellipse]:
        return [Ellipse(self.a[j - 1], self.b[j - 1], poses[j - 1, :2], poses[j - 1, 2]) for j in self.physical]

    def fluid_added_mass(self, theta: ArrayLike, terms=None) -> NDArray:
        """Fluid added mass (3P, 3P) of the physical links at one shape (blocks in each link's frame)."""
        if self.hydrodynamics == "decoupled":
            return self._rigid[1].copy()
        flat, _ = self._flat(theta)
        return added_mass(self._ellipses_ref(self.linkage.poses(flat)[0]), self.rho, terms=terms, tol=self.tol)

    def bem_terms(self, theta: ArrayLike) -> list[int] | None:
        """Laurent terms per physical link the BEM would use at one shape (None when decoupled)."""
        if self.hydrodynamics == "decoupled":
            return None
        flat, _ = self._flat(theta)
        return auto_terms(self._ellipses_ref(self.linkage.poses(flat)[0]), self.tol)

    def total_inertia(self, theta: ArrayLike, check: bool = True, terms=None) -> NDArray:
        """Total (body + fluid) inertia ``I`` of eq. (2.5) at one shape, (3P, 3P), physical links in order."""
        flat, _ = self._flat(theta)
        if check:
            self.check_shapes(flat)
        try:
            return self._rigid[0] + self.fluid_added_mass(flat[0], terms)
        except OverlapError as err:
            raise self._overlap(flat, err) from None

    def _inertia(self, poses: NDArray, motions=None):
        """Total inertia (m, 3P, 3P) of the physical links at reference-frame poses (m, N, 3) (eq. 2.5);
        with ``motions`` (one shape), also its derivatives along them."""
        body, iso = self._rigid
        if self.hydrodynamics == "decoupled":
            I = np.broadcast_to(body + iso, (poses.shape[0],) + body.shape)
            return (I[0], [np.zeros_like(body) for _ in motions]) if motions is not None else I
        if motions is not None:
            M, dM = added_mass(self._ellipses_ref(poses[0]), self.rho, tol=self.tol, motions=motions)
            return body + M, dM
        ph = [j - 1 for j in self.physical]
        Pp = poses[:, ph]
        a, b = np.array(self.a)[ph], np.array(self.b)[ph]
        return body + added_masses(a, b, Pp[..., 0] + 1j * Pp[..., 1], Pp[..., 2], self.rho, self.tol)

    def _overlap(self, flat: NDArray, err: OverlapError) -> InvalidShapeError:
        """The BEM's overlap as an :class:`InvalidShapeError` naming the shape and links (``.index``, ``.links``)."""
        k = getattr(err, "index", 0)
        i, j = (self.physical[c] for c in getattr(err, "bodies", (0, 1)))
        out = InvalidShapeError(f"invalid shape theta=({', '.join(f'{v:.6g}' for v in flat[k])}): "
                                f"links {i} and {j} overlap or touch")
        out.index, out.links = k, (i, j)
        return out

    def connection_from_inertia(self, theta: ArrayLike, I: NDArray) -> NDArray:
        """``A = I_loc^-1 B^T I Z`` (eqs. 2.8, 2.9) in the reference link's frame from a total inertia
        ``I`` (3P, 3P) at one shape (e.g. from another added-mass method, for comparisons)."""
        flat, _ = self._flat(theta)
        _, B, Z = (v[0] for v in self._BZ(self.linkage.derivatives(flat)))
        return np.linalg.solve(B.T @ I @ B, B.T @ I @ Z)

    def locked_inertia(self, theta: ArrayLike, check: bool = True) -> NDArray:
        """Locked inertia ``I_loc = B^T I B`` (eq. 2.8) in the reference link's frame, one shape."""
        flat, _ = self._flat(theta)
        _, B, _ = (v[0] for v in self._BZ(self.linkage.derivatives(flat)))
        return B.T @ self.total_inertia(flat[0], check) @ B

    def link_velocities(self, theta: ArrayLike, dtheta: ArrayLike, xi: ArrayLike) -> NDArray:
        """Body velocities (3P,) of the physical links, ``Xi = B xi_r + Z theta'`` (eq. 2.6), for the
        body-frame velocity ``xi``."""
        th = np.asarray(theta, dtype=float)[None]
        dth = np.asarray(dtheta, dtype=float)
        _, B, Z = (v[0] for v in self._BZ(self.linkage.derivatives(th)))
        return B @ self._reference_velocity(th, dth, np.asarray(xi, dtype=float)) + Z @ dth

    def _reference_velocity(self, th: NDArray, dth: NDArray, xi: NDArray) -> NDArray:
        """The reference link's body velocity from the body frame's (one shape ``th`` (1, n))."""
        if fr.frame_link(self.frame) is not None:
            return xi
        g, dg, _ = (v[0] for v in self._frame_pose(th))
        return se2.adjoint(g) @ (xi - fr.frame_twists(g, dg) @ dth)

    def _BZ(self, kin: dict) -> tuple[NDArray, NDArray, NDArray]:
        """``Ad_{x_j^-1}`` (m, P, 3, 3), ``B`` (m, 3P, 3) and ``Z`` (m, 3P, n) of the physical links."""
        ph = [j - 1 for j in self.physical]
        Ad = ad_inverse(kin["poses"][:, ph])
        m = Ad.shape[0]
        Z = np.einsum("mjab,mjbk->mjak", Ad, kin["W"][:, ph]).reshape(m, -1, self.n_shape)
        return Ad, Ad.reshape(m, -1, 3), Z

    def reference_connection(self, theta: ArrayLike, check: bool = True) -> NDArray:
        """``A`` (..., 3, n) in the reference link's frame (:attr:`ref`), eqs. (2.8), (2.9)."""
        flat, lead = self._flat(theta)
        if check:
            self.check_shapes(flat)
        kin = {"poses": self.linkage.poses(flat)}
        kin["W"] = self.linkage.derivatives(flat)["W"]
        try:
            I = self._inertia(kin["poses"])
        except OverlapError as err:
            raise self._overlap(flat, err) from None
        _, B, Z = self._BZ(kin)
        BtI = np.swapaxes(B, -1, -2) @ I
        return np.linalg.solve(BtI @ B, BtI @ Z).reshape(lead + (3, self.n_shape))

    def connection(self, theta: ArrayLike, check: bool = True) -> NDArray:
        """Local connection in the body frame, (..., 3, n): ``xi = -A theta'`` (eq. 2.9 generalised).

        Examples
        --------
        >>> Chain.equal(4, hydrodynamics="decoupled").connection(np.zeros((5, 3))).shape
        (5, 3, 3)
        """
        A = self.reference_connection(theta, check)
        if fr.frame_link(self.frame) is not None:
            return A
        flat, lead = self._flat(theta)
        g, dg, _ = self._frame_pose(flat)
        return fr.change_connection(A.reshape(-1, 3, self.n_shape), g, dg).reshape(A.shape)

    def connection_and_derivatives(self, theta: ArrayLike, check: bool = True, metric: bool = False):
        """``A`` (3, n), ``[dA/dtheta_k]`` and (with ``metric``) ``M_r`` at one shape, exactly.

        The BEM is differentiated along the links' motions (:func:`gaitopt.physics.bem.added_mass`
        with ``motions``), the kinematics analytically; then
        ``dA = I_loc^-1 (dB^T I Z + B^T dI Z + B^T I dZ - dI_loc A)``.

        Examples
        --------
        >>> ch = Chain.equal(4, hydrodynamics="decoupled")
        >>> A, dA = ch.connection_and_derivatives(np.full(3, 0.2))
        >>> A.shape, len(dA)
        ((3, 3), 3)
        """
        th = np.asarray(theta, dtype=float)
        if th.shape != (self.n_shape,):
            raise ValueError(f"theta must be one shape of {self.n_shape} angles, got shape {th.shape}")
        if check:
            self.check_shapes(th)
        A, dA, Mr = self._reference_derivatives(th)
        if fr.frame_link(self.frame) is None:
            A, dA = fr.change_connection_derivatives(A, dA, *(v[0] for v in self._frame_pose(th[None], second=True)))
        return (A, dA, Mr) if metric else (A, dA)

    def _reference_derivatives(self, th: NDArray):
        kin = self.linkage.derivatives(th[None])
        ph = [j - 1 for j in self.physical]
        dpos = kin["dposes"][0][:, ph]  # (n, P, 3)
        motions = [[(complex(d[0], d[1]), float(d[2])) for d in dk] for dk in dpos]
        try:
            I, dI = self._inertia(kin["poses"], motions)
        except OverlapError as err:
            raise self._overlap(th[None], err) from None
        Ad, B, Z = (v[0] for v in self._BZ(kin))
        P = len(ph)
        dAd = ad_inverse_derivative(np.broadcast_to(kin["poses"][0][ph], dpos.shape), dpos)  # (n, P, 3, 3)
        W, dW = kin["W"][0][ph], kin["dW"][0][:, ph]
        IB, IZ = I @ B, I @ Z
        Iloc, BtIZ = B.T @ IB, B.T @ IZ
        A = np.linalg.solve(Iloc, BtIZ)  # eqs. (2.8), (2.9)
        dA = []
        for k in range(self.n_shape):
            dB = dAd[k].reshape(3 * P, 3)
            dZ = (np.einsum("jab,jbn->jan", dAd[k], W) + np.einsum("jab,jbn->jan", Ad, dW[k])).reshape(3 * P, -1)
            dIloc = dB.T @ IB + B.T @ dI[k] @ B + IB.T @ dB
            dA.append(np.linalg.solve(Iloc, dB.T @ IZ + B.T @ dI[k] @ Z + IB.T @ dZ - dIloc @ A))
        Mr = Z.T @ IZ - BtIZ.T @ A
        return A, dA, 0.5 * (Mr + Mr.T)

    def curvature(self, theta: ArrayLike, pair: tuple[int, int] = (0, 1), check: bool = True) -> NDArray:
        """Curvature (..., 3) on the 2-D slice of joints ``pair`` (0-based), eq. (4.2).

        Examples
        --------
        >>> Chain.equal(4, hydrodynamics="decoupled").curvature(np.zeros((2, 3)), pair=(1, 2)).shape
        (2, 3)
        """
        flat, lead = self._flat(theta)
        i, j = pair
        out = np.empty((flat.shape[0], 3))
        for k, t in enumerate(flat):
            A, dA = self.connection_and_derivatives(t, check)
            out[k] = se2.curvature(A[:, [i, j]], dA[i][:, [i, j]], dA[j][:, [i, j]])
        return out.reshape(lead + (3,))

    def metric(self, theta: ArrayLike, check: bool = True) -> NDArray:
        """Reduced (zero-impulse) shape metric (..., n, n): ``T = 1/2 theta'^T M_r theta'`` (frame independent).

        Examples
        --------
        >>> M = Chain.equal(4, hydrodynamics="decoupled").metric(np.zeros(3))
        >>> M.shape, bool(np.all(np.linalg.eigvalsh(M) > 0))
        ((3, 3), True)
        """
        flat, lead = self._flat(theta)
        if check:
            self.check_shapes(flat)
        kin = self.linkage.derivatives(flat)
        try:
            I = self._inertia(kin["poses"])
        except OverlapError as err:
            raise self._overlap(flat, err) from None
        _, B, Z = self._BZ(kin)
        IZ = I @ Z
        BtIZ = np.swapaxes(B, -1, -2) @ IZ
        A = np.linalg.solve(np.swapaxes(B, -1, -2) @ I @ B, BtIZ)
        Mr = np.swapaxes(Z, -1, -2) @ IZ - np.swapaxes(BtIZ, -1, -2) @ A
        return (0.5 * (Mr + np.swapaxes(Mr, -1, -2))).reshape(lead + (self.n_shape, self.n_shape))

    def impulse(self, theta: ArrayLike, dtheta: ArrayLike, xi: ArrayLike) -> NDArray:
        """Total body + fluid impulse (3,) in the body frame (eq. 2.4) for body-frame velocity ``xi``
        and joint rates ``dtheta``; zero for ``xi = -A theta'`` (eq. 2.7).

        Examples
        --------
        >>> ch = Chain.equal(4, hydrodynamics="decoupled")
        >>> th, dth = np.array([0.3, -0.2, 0.5]), np.array([1.0, 0.5, -1.0])
        >>> bool(np.allclose(ch.impulse(th, dth, -ch.connection(th) @ dth), 0, atol=1e-6))
        True
        """
        th = np.asarray(theta, dtype=float)[None]
        kin = self.linkage.derivatives(th)
        _, B, _ = (v[0] for v in self._BZ(kin))
        h = B.T @ self._inertia(kin["poses"])[0] @ self.link_velocities(th[0], dtheta, xi)
        if fr.frame_link(self.frame) is None:
            return se2.adjoint(self._frame_pose(th)[0][0]).T @ h
        return h

    # -- frames -----------------------------------------------------------------------------
    def _frame_pose(self, flat: NDArray, second: bool = False):
        """The body frame's pose in the reference link's frame, with derivatives (:mod:`frames`)."""
        if self.frame == "centroid":
            return fr.centroid_pose(self.linkage.derivatives(flat, second=True), [j - 1 for j in self.physical],
                                    self.masses)
        return self._min_perturbation.pose(flat)

    @cached_property
    def _min_perturbation(self) -> fr.MinPerturbation:
        ref = Chain(**(self.as_init() | {"frame": f"link:{self.ref + 1}"}))
        # fitted a little beyond frame_box, so that shapes on the box (bounds, finite-difference steps) are inside
        return fr.MinPerturbation.fit(ref.reference_connection, ref.min_distances, self.frame_box + fr.FIT_MARGIN,
                                      self.frame_grid)


def compare_frames(hydrodynamics: str = "decoupled", box: float = 2.6, n: int = 11, grid: int = 25) -> dict:
    """RMS norms of the connection and curvature of the paper's 3-link body in the middle-link and
    minimum-perturbation frames, over the valid shapes of an ``n x n`` grid of ``|theta_k| <= box``.

    Returns, per frame, the RMS of ``|A_xy|`` (Frobenius norm of the two translational rows),
    ``|A_omega|``, ``|gamma_xy|`` and ``|gamma_omega|``, and the ratios min-perturbation / middle link.

    Examples
    --------
    >>> r = compare_frames(n=4, grid=9)
    >>> r["ratio"]["A_xy"] < 1
    True
    """
    ref = Chain.paper(3, hydrodynamics=hydrodynamics)
    mp = Chain.paper(3, hydrodynamics=hydrodynamics, frame="min-perturbation", frame_box=box, frame_grid=grid)
    t = np.linspace(-box, box, n)
    G = np.stack(np.meshgrid(t, t, indexing="ij"), axis=-1).reshape(-1, 2)
    G = G[ref.min_distances(G) > ref.clearance]
    out = {"shapes": int(G.shape[0])}
    for name, ch in (("link:2", ref), ("min-perturbation", mp)):
        A, gam = ch.connection(G), ch.curvature(G)
        out[name] = {"A_xy": float(np.sqrt(np.mean(np.sum(A[:, :2] ** 2, axis=(1, 2))))),
                     "A_omega": float(np.sqrt(np.mean(np.sum(A[:, 2] ** 2, axis=-1)))),
                     "gamma_xy": float(np.sqrt(np.mean(np.sum(gam[:, :2] ** 2, axis=-1)))),
                     "gamma_omega": float(np.sqrt(np.mean(gam[:, 2] ** 2)))}
    out["ratio"] = {k: out["min-perturbation"][k] / out["link:2"][k] for k in out["link:2"]}
    return out
