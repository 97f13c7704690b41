"""The swimmer: total inertia, local mechanical connection A(theta), curvature and reduced metric.

Paper section 2.  With ``g_j = g_3 x_j`` the pose of link j, the body velocity of link j is
``xi_j = Ad_{x_j^-1} xi_3 + zeta_j`` (eq. 2.6), ``zeta = Z theta'``.  Stacking all links,
``Xi = B xi_3 + Z theta'`` with ``B = [Ad_{x_1^-1}; Ad_{x_2^-1}; I]``.  The kinetic energy of
body plus fluid is ``T = 1/2 Xi^T I Xi`` (eq. 2.5) and the impulse in the middle link's frame is
``h = B^T I Xi`` (eq. 2.4).  Starting from rest ``h = 0`` for all time (eq. 2.7), so

    xi_3 = -A(theta) theta',   A = I_loc^-1 B^T I Z,   I_loc = B^T I B     (eqs. 2.8, 2.9)

and the motion is ``s' = s xi_3`` (eq. 2.10/2.11).  The curvature is (eq. 4.2, 4.3)

    gamma = dA_2/dth1 - dA_1/dth2 - [A_1, A_2],

and the reduced (locked, zero-impulse) shape metric is
``M_r = Z^T I Z - Z^T I B I_loc^-1 B^T I Z``, so ``T = 1/2 theta'^T M_r theta'``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gaitopt.physics import se2
from gaitopt.physics.bem import DEFAULT_TOL, OverlapError, added_mass, added_masses, auto_terms, isolated_added_mass
from gaitopt.physics.distance import distance_lower_bound, ellipse_distances, lower_bounds
from gaitopt.physics.geometry import Ellipse, link_poses, link_velocity_jacobian, rigid_inertia

HYDRODYNAMICS = ("coupled", "decoupled")
#: default minimum allowed gap between any two links, in units of the semi-minor axis b
DEFAULT_CLEARANCE_FACTOR = 0.5


#: allowed ranges of the body's parameters (``aspect_ratio`` above 100 is beyond the BEM's terms;
#: ``hinge_gap`` also bounds the clearance, :attr:`Swimmer.max_clearance`)
PARAMETER_RANGES = {"semi_major": (1e-3, 1e3), "aspect_ratio": (1.0, 100.0), "hinge_gap": (0.0, 1e4), "rho": (1e-6, 1e6)}
#: largest hinge gap, in semi-major axes
MAX_HINGE_GAP = 10.0


class InvalidShapeError(ValueError):
    """A shape at which two links overlap or come closer than the clearance."""


class SwimmerParameterError(ValueError):
    """A body parameter outside its allowed range: ``name``, ``value`` and what is allowed.

    Examples
    --------
    >>> try:
    ...     Swimmer(semi_major=1e-300)
    ... except SwimmerParameterError as err:
    ...     print(err.name, "|", err)
    semi_major | semi_major = 1e-300: a finite number in [0.001, 1000] is allowed
    """

    def __init__(self, name: str, value, allowed: str) -> None:
        super().__init__(f"{name} = {value!r}: {allowed}")
        self.name, self.value, self.allowed = name, value, allowed


@dataclass(frozen=True)
class Swimmer:
    """An articulated chain of elliptical links in an ideal fluid.

    Parameters
    ----------
    links
        3 (the paper's body) or 2 (middle link removed, paper sec. 4.4; the hinges stay at
        ``(+-l, 0)`` on a massless, fluid-free virtual middle link carrying the body frame).
    semi_major
        Semi-major axis ``a`` of every link.
    aspect_ratio
        ``a / b``.
    hinge_gap
        Distance from an ellipse tip to its hinge along the major axis; ``l = a + hinge_gap``.
    hydrodynamics
        ``"coupled"`` (all links in one BEM solve) or ``"decoupled"`` (isolated-ellipse
        added masses, no cross terms; paper sec. 4.3).
    clearance
        Smallest allowed gap between two links; default ``0.5 b``.
    rho
        Fluid density; the links are neutrally buoyant (same density).
    tol
        Tolerance passed to the BEM's choice of terms.

    Examples
    --------
    >>> sw = Swimmer(hydrodynamics="decoupled")
    >>> sw.connection([0.0, 0.0]).shape
    (3, 2)
    """

    links: int = 3
    semi_major: float = 20.0
    aspect_ratio: float = 10.0
    hinge_gap: float = 2.0
    hydrodynamics: str = "coupled"
    clearance: float | None = None
    rho: float = 1.0
    tol: float = DEFAULT_TOL

    def __post_init__(self) -> None:
        if self.links not in (2, 3):
            raise SwimmerParameterError("links", self.links, "2 or 3 is allowed")
        if self.hydrodynamics not in HYDRODYNAMICS:
            raise SwimmerParameterError("hydrodynamics", self.hydrodynamics, f"one of {HYDRODYNAMICS} is allowed")
        for name, (lo, hi) in PARAMETER_RANGES.items():
            v = getattr(self, name)
            if not (isinstance(v, (int, float, np.floating, np.integer)) and lo <= v <= hi):
                raise SwimmerParameterError(name, v, f"a finite number in [{lo:g}, {hi:g}] is allowed")
        if self.hinge_gap > MAX_HINGE_GAP * self.semi_major:
            raise SwimmerParameterError("hinge_gap", self.hinge_gap, f"at most {MAX_HINGE_GAP:g} semi_major is allowed")
        if self.clearance is None:
            object.__setattr__(self, "clearance", DEFAULT_CLEARANCE_FACTOR * self.b)
        if not (isinstance(self.clearance, (int, float, np.floating, np.integer)) and np.isfinite(self.clearance)
                and self.clearance >= 0):
            raise SwimmerParameterError("clearance", self.clearance, "a finite number >= 0 is allowed")
        if not self.clearance < self.max_clearance:
            raise SwimmerParameterError(
                "clearance", self.clearance,
                f"no shape keeps the links that far apart: the largest gap (at the straight shape) is "
                f"{self.max_clearance:.4g}; a clearance below it is allowed",
            )

    @property
    def max_clearance(self) -> float:
        """The largest gap any shape allows between the closest two links: the straight shape's
        (exact ellipse distances; each hinged pair is farthest apart straight).

        Examples
        --------
        >>> Swimmer(hydrodynamics="decoupled").max_clearance  # twice the hinge gap
        4.0
        """
        return float(self.min_distances(np.zeros(2)))

    # -- geometry ---------------------------------------------------------------------------
    @property
    def a(self) -> float:
        return float(self.semi_major)

    @property
    def b(self) -> float:
        return float(self.semi_major / self.aspect_ratio)

    @property
    def l(self) -> float:  # noqa: E743 - the paper's symbol
        """Centroid-to-hinge distance ``a + hinge_gap``."""
        return float(self.semi_major + self.hinge_gap)

    def with_(self, **changes) -> Swimmer:
        """A copy with some parameters changed."""
        return replace(self, **changes)

    def as_dict(self) -> dict:
        """The parameters as a JSON-able dict; ``Swimmer(**sw.as_dict())`` rebuilds it.

        Examples
        --------
        >>> Swimmer(links=2).as_dict()["links"]
        2
        """
        return {k: (float(v) if isinstance(v, float) else v) for k, v in asdict(self).items()}

    def centroid_in_body(self, theta1, theta2) -> list:
        """Centroid ``[x, y]`` of the physical links (equal masses) in the body frame, in scalar
        arithmetic: numpy arrays or CasADi expressions of the two joint angles.

        The link centroids (:func:`gaitopt.physics.geometry.link_poses`) are
        ``l (1 + cos t1, -sin t1)``, ``-l (1 + cos t2, -sin t2)`` and ``(0, 0)``.

        Examples
        --------
        >>> [float(c) for c in Swimmer(hydrodynamics="decoupled").centroid_in_body(0.0, 0.0)]
        [0.0, 0.0]
        """
        cos, sin = se2.trig(theta1)
        l, n = self.l, self.links
        return [l * (cos(theta1) - cos(theta2)) / n, l * (sin(theta2) - sin(theta1)) / n]

    def centroid(self, theta: ArrayLike, poses: ArrayLike | None = None) -> NDArray:
        """Centroid of the physical links (equal masses) in the body frame or, with ``poses``
        (body-frame poses ``(x, y, beta)``), in the plane.  Shapes (..., 2) -> (..., 2).

        Examples
        --------
        >>> Swimmer(hydrodynamics="decoupled").centroid([0.0, 0.0]).round(12).tolist()
        [0.0, 0.0]
        """
        th = np.asarray(theta, dtype=float)
        cx, cy = self.centroid_in_body(th[..., 0], th[..., 1])
        if poses is None:
            return np.stack([cx, cy], axis=-1)
        p = np.asarray(poses, dtype=float)
        return p[..., :2] + np.stack(se2.rotate(p[..., 2], cx, cy), axis=-1)

    def ellipses(self, theta: ArrayLike, frame: ArrayLike = (0.0, 0.0, 0.0)) -> list[Ellipse]:
        """The links as ellipses (order link 1, link 2[, link 3]) in the frame ``frame``.

        ``frame`` is the pose of the middle link in the frame wanted (default: body frame).
        """
        poses = link_poses(theta, self.l, self.links)
        out = []
        for p in poses:
            g = se2.compose(frame, p)
            out.append(Ellipse(self.a, self.b, (g[0], g[1]), g[2]))
        return out

    def link_pairs(self) -> list[tuple[int, int]]:
        """Pairs of physical links (1-based link numbers) whose distance is constrained."""
        return [(1, 2), (1, 3), (2, 3)] if self.links == 3 else [(1, 2)]

    def link_distances(
        self, theta: ArrayLike, pairs: list[tuple[int, int]] | None = None, return_params: bool = False
    ):
        """Exact signed distances of link pairs at shapes ``theta`` (..., 2), vectorised over shapes.

        Parameters
        ----------
        theta
            Shapes, shape (..., 2).
        pairs
            Link pairs (1-based), default :meth:`link_pairs`.
        return_params
            Also return the boundary parameters ``t, s`` of the closest points of each pair
            (:func:`gaitopt.physics.distance.ellipse_distances`; NaN where the links overlap).

        Returns
        -------
        ndarray (..., npairs)
            Gap of each pair (negative: minus the overlap depth), with ``t, s`` of the same shape
            when ``return_params``.

        Examples
        --------
        >>> Swimmer(hydrodynamics="decoupled").link_distances([[0.0, 0.0]]).round(9).tolist()
        [[48.0, 4.0, 4.0]]
        """
        th = np.asarray(theta, dtype=float)
        if th.shape[-1:] != (2,):
            raise ValueError(f"theta must have shape (..., 2), got {th.shape}")
        pairs = self.link_pairs() if pairs is None else [tuple(p) for p in pairs]
        for p in pairs:
            if p not in self.link_pairs():
                raise ValueError(f"pair {p} is not a constrained pair of this swimmer: {self.link_pairs()}")
        poses = link_poses(th, self.l, self.links)
        pi = poses[..., [i - 1 for i, _ in pairs], :]
        pj = poses[..., [j - 1 for _, j in pairs], :]
        a, b = self.a, self.b
        zi, zj = pi[..., 0] + 1j * pi[..., 1], pj[..., 0] + 1j * pj[..., 1]
        return ellipse_distances(a, b, zi, pi[..., 2], a, b, zj, pj[..., 2], return_params=return_params)

    def distances(self, theta: ArrayLike) -> dict[tuple[int, int], float | NDArray]:
        """Exact signed distance between each pair of links at shape(s) ``theta`` (2,) or (..., 2).

        A float per pair for one shape, an array of shape (...) per pair for many
        (:meth:`link_distances`).

        Examples
        --------
        >>> {p: round(d, 9) for p, d in Swimmer(links=2, hydrodynamics="decoupled").distances([0.0, 0.0]).items()}
        {(1, 2): 48.0}
        """
        d = self.link_distances(theta)
        one = np.ndim(theta) == 1
        return {p: (float(d[k]) if one else d[..., k]) for k, p in enumerate(self.link_pairs())}

    def min_distance(self, theta: ArrayLike) -> float:
        """Smallest gap between any two links (negative when they overlap) at one shape."""
        th = np.asarray(theta, dtype=float)
        if th.shape != (2,):
            raise ValueError(f"theta must be one shape (theta1, theta2), got shape {th.shape}")
        return float(self.min_distances(th))

    def min_distances(self, theta: ArrayLike) -> NDArray:
        """:meth:`min_distance` at each of the shapes ``(..., 2)``, shape ``(...)``, vectorised.

        Examples
        --------
        >>> Swimmer(hydrodynamics="decoupled").min_distances(np.zeros((4, 2))).round(9).tolist()
        [4.0, 4.0, 4.0, 4.0]
        """
        return np.min(self.link_distances(theta), axis=-1)

    def min_gap(self, theta: ArrayLike) -> tuple[float, NDArray]:
        """Closest approach of any two links (exact ellipse distances) over shapes ``(n, 2)``,
        and the shape where it occurs.

        Examples
        --------
        >>> sw = Swimmer(hydrodynamics="decoupled")
        >>> d, where = sw.min_gap([[0.0, 0.0], [1.0, -1.0]])
        >>> where.tolist(), d < sw.min_distance([0.0, 0.0])
        ([1.0, -1.0], True)
        """
        th = np.asarray(theta, dtype=float).reshape(-1, 2)
        d = self.min_distances(th)
        k = int(np.argmin(d))
        return float(d[k]), th[k].copy()

    def is_valid(self, theta: ArrayLike) -> bool:
        """True if every pair of links is at least ``clearance`` apart."""
        return self.min_distance(theta) >= self.clearance

    def check_shape(self, theta: ArrayLike) -> None:
        """Raise :class:`InvalidShapeError` naming the shape and links if it is invalid."""
        th = np.asarray(theta, dtype=float)
        if th.shape != (2,) or not np.all(np.isfinite(th)):
            raise InvalidShapeError(f"shape must be two finite angles (theta1, theta2), got {theta!r}")
        el = self.ellipses(th)
        close = [(i, j) for i, j in self.link_pairs() if distance_lower_bound(el[i - 1], el[j - 1]) < self.clearance]
        for (i, j), d in zip(close, self.link_distances(th, close)):
            if d < self.clearance:
                what = "overlap" if d < 0 else f"are {d:.4g} apart, closer than the clearance {self.clearance:.4g}"
                raise InvalidShapeError(
                    f"invalid shape theta=({th[0]:.6g}, {th[1]:.6g}): links {i} and {j} {what}"
                )

    # -- inertia ----------------------------------------------------------------------------
    def body_inertia(self) -> NDArray:
        """Block-diagonal rigid-body inertia of the links (neutrally buoyant)."""
        return self._body_inertia.copy()

    @cached_property
    def _body_inertia(self) -> NDArray:
        el = self.ellipses((0.0, 0.0))
        n = len(el)
        out = np.zeros((3 * n, 3 * n))
        for k, e in enumerate(el):
            out[3 * k : 3 * k + 3, 3 * k : 3 * k + 3] = rigid_inertia(e, self.rho)
        return out

    def fluid_added_mass(self, theta: ArrayLike, terms=None) -> NDArray:
        """Fluid added-mass matrix of the links (blocks in each link's frame)."""
        el = self.ellipses(theta)
        if self.hydrodynamics == "decoupled":
            out = np.zeros((3 * len(el), 3 * len(el)))
            for k, e in enumerate(el):
                out[3 * k : 3 * k + 3, 3 * k : 3 * k + 3] = isolated_added_mass(e, self.rho)
            return out
        return added_mass(el, self.rho, terms=terms, tol=self.tol)

    def bem_terms(self, theta: ArrayLike) -> list[int] | None:
        """Laurent terms per link the BEM would use at ``theta`` (None when decoupled)."""
        if self.hydrodynamics == "decoupled":
            return None
        return auto_terms(self.ellipses(theta), self.tol)

    def total_inertia(self, theta: ArrayLike, check: bool = True, terms=None) -> NDArray:
        """Total (body + fluid) inertia ``I`` of eq. (2.5), shape (3 n, 3 n)."""
        th = np.asarray(theta, dtype=float)
        if th.ndim > 1:
            return np.stack([self.total_inertia(t, check, terms) for t in th.reshape(-1, 2)]).reshape(
                th.shape[:-1] + (3 * self.links, 3 * self.links)
            )
        if check:
            self.check_shape(th)
        try:
            return self.body_inertia() + self.fluid_added_mass(th, terms)
        except OverlapError as err:
            raise InvalidShapeError(f"invalid shape theta=({th[0]:.6g}, {th[1]:.6g}): {err}") from None

    def _B_Z(self, theta: NDArray) -> tuple[NDArray, NDArray]:
        poses = link_poses(theta, self.l, self.links)
        B = np.vstack([se2.adjoint(se2.inverse(p)) for p in poses])
        return B, link_velocity_jacobian(self.l, self.links)

    def connection_from_inertia(self, theta: ArrayLike, I: NDArray) -> NDArray:
        """``A = I_loc^-1 B^T I Z`` (eqs. 2.8, 2.9) from a total inertia ``I`` of eq. (2.5) at ``theta``
        (e.g. from another added-mass method, for comparisons)."""
        B, Z = self._B_Z(np.asarray(theta, dtype=float))
        Iloc = B.T @ I @ B
        return np.linalg.solve(Iloc, B.T @ I @ Z)

    def connection(self, theta: ArrayLike, check: bool = True) -> NDArray:
        """Local connection ``A(theta)``, shape (..., 3, 2); rows (u, v, omega), columns th1, th2.

        The middle link's body velocity is ``xi = -A(theta) theta'`` (eq. 2.9).  Many shapes
        (..., 2) are evaluated as one batch: the link poses, the clearance check and the BEM's
        term counts vectorised over the shapes (:func:`gaitopt.physics.bem.added_masses`), then
        one BEM solve per shape; each result equals the one-shape call.

        Examples
        --------
        >>> sw = Swimmer(hydrodynamics="decoupled")
        >>> th = np.array([[0.3, -0.2], [1.0, 1.0]])
        >>> bool(np.array_equal(sw.connection(th)[1], sw.connection(th[1])))
        True
        """
        th = np.asarray(theta, dtype=float)
        if th.shape[-1:] != (2,):
            raise ValueError(f"theta must have shape (..., 2), got {th.shape}")
        flat = th.reshape(-1, 2)
        if check:
            self.check_shapes(flat)
        poses = link_poses(flat, self.l, self.links)  # (m, links, 3)
        try:
            I = self.body_inertia() + self._fluid_added_masses(poses)
        except OverlapError as err:
            t = flat[getattr(err, "index", 0)]
            raise InvalidShapeError(f"invalid shape theta=({t[0]:.6g}, {t[1]:.6g}): {err}") from None
        B = self._B_batch(poses)
        BtI = np.swapaxes(B, -1, -2) @ I
        A = np.linalg.solve(BtI @ B, BtI @ link_velocity_jacobian(self.l, self.links))  # eqs. (2.8), (2.9)
        return A.reshape(th.shape[:-1] + (3, 2))

    def check_shapes(self, theta: ArrayLike) -> None:
        """:meth:`check_shape` of every shape (m, 2), the gaps vectorised; raises for the first invalid one.

        Examples
        --------
        >>> sw = Swimmer(hydrodynamics="decoupled")
        >>> sw.check_shapes([[0.0, 0.0], [0.5, -0.5]])  # both valid: nothing happens
        >>> try:
        ...     sw.check_shapes([[0.0, 0.0], [3.0, -3.0]])
        ... except InvalidShapeError as err:
        ...     print(err)
        invalid shape theta=(3, -3): links 1 and 2 overlap
        """
        th = np.asarray(theta, dtype=float).reshape(-1, 2)
        if th.shape[0] == 1:
            return self.check_shape(th[0])
        finite = np.all(np.isfinite(th), axis=1)
        poses = link_poses(th[finite], self.l, self.links)
        z, r = poses[..., 0] + 1j * poses[..., 1], np.exp(1j * poses[..., 2])
        near = np.zeros(int(finite.sum()), dtype=bool)
        for i, j in self.link_pairs():  # the cheap certified bound first, as check_shape
            near |= lower_bounds(self.a, self.b, z[:, i - 1], r[:, i - 1], self.a, self.b, z[:, j - 1], r[:, j - 1]) < self.clearance
        suspect = ~finite
        suspect[finite] = near
        for k in np.flatnonzero(suspect):  # the one-shape check decides (and words the error)
            self.check_shape(th[k])

    def _fluid_added_masses(self, poses: NDArray) -> NDArray:
        """Fluid added masses (m, 3n, 3n) of the links at body-frame link poses (m, n, 3)."""
        if self.hydrodynamics == "decoupled":
            return np.broadcast_to(self.fluid_added_mass((0.0, 0.0)), (poses.shape[0], 3 * self.links, 3 * self.links))
        return added_masses(self.a, self.b, poses[..., 0] + 1j * poses[..., 1], poses[..., 2], self.rho, self.tol)

    @staticmethod
    def _B_batch(poses: NDArray) -> NDArray:
        """``B = [Ad_{x_j^-1}]`` (m, 3n, 3) from link poses (m, n, 3), vectorised :meth:`_B_Z`."""
        x, y, beta = poses[..., 0], poses[..., 1], poses[..., 2]
        c, s = np.cos(beta), np.sin(beta)
        # Ad of x^-1 = (-(c x + s y), s x - c y, -beta): [[c, s, s x - c y], [-s, c, c x + s y], [0, 0, 1]]
        B = np.zeros(poses.shape[:-1] + (3, 3))
        B[..., 0, 0], B[..., 0, 1], B[..., 0, 2] = c, s, s * x - c * y
        B[..., 1, 0], B[..., 1, 1], B[..., 1, 2] = -s, c, c * x + s * y
        B[..., 2, 2] = 1.0
        return B.reshape(poses.shape[0], -1, 3)

    def locked_inertia(self, theta: ArrayLike, check: bool = True) -> NDArray:
        """Locked inertia ``I_loc = B^T I B`` (eq. 2.8)."""
        th = np.asarray(theta, dtype=float)
        B, _ = self._B_Z(th)
        return B.T @ self.total_inertia(th, check) @ B

    def metric(self, theta: ArrayLike, check: bool = True) -> NDArray:
        """Reduced shape-space kinetic-energy metric ``M_r(theta)``, shape (..., 2, 2)."""
        th = np.asarray(theta, dtype=float)
        if th.ndim > 1:
            return np.stack([self.metric(t, check) for t in th.reshape(-1, 2)]).reshape(th.shape[:-1] + (2, 2))
        I = self.total_inertia(th, check)
        B, Z = self._B_Z(th)
        IZ = I @ Z
        Mr = Z.T @ IZ - (B.T @ IZ).T @ np.linalg.solve(B.T @ I @ B, B.T @ IZ)
        return 0.5 * (Mr + Mr.T)

    def _link_motions(self, theta: NDArray) -> list[list[tuple[complex, float]]]:
        """d(pose)/d(theta_i) of every physical link (centroid velocity, angular velocity)."""
        t1, t2 = theta
        l = self.l
        zero = (0j, 0.0)
        m1 = [(complex(-l * np.sin(t1), -l * np.cos(t1)), -1.0), zero] + [zero] * (self.links - 2)
        m2 = [zero, (complex(l * np.sin(t2), l * np.cos(t2)), -1.0)] + [zero] * (self.links - 2)
        return [m1, m2]

    def _dB(self, theta: NDArray) -> list[NDArray]:
        """Derivatives of ``B = [Ad_{x_j^-1}]`` with respect to theta1 and theta2 (analytic)."""
        poses = link_poses(theta, self.l, self.links)
        out = []
        for _i, motion in enumerate(self._link_motions(theta)):
            dB = np.zeros((3 * self.links, 3))
            for j, (dc, dphi) in enumerate(motion):
                if dc == 0 and dphi == 0:
                    continue
                px, py, phi = poses[j]
                c, s = np.cos(phi), np.sin(phi)
                # Ad_{x^-1} = [[c, s, s px - c py], [-s, c, c px + s py], [0, 0, 1]]
                dB[3 * j : 3 * j + 3] = [
                    [-s * dphi, c * dphi, dphi * (c * px + s * py) + s * dc.real - c * dc.imag],
                    [-c * dphi, -s * dphi, dphi * (-s * px + c * py) + c * dc.real + s * dc.imag],
                    [0.0, 0.0, 0.0],
                ]
            out.append(dB)
        return out

    def connection_and_derivatives(self, theta: ArrayLike, check: bool = True, metric: bool = False):
        """``A``, ``dA/dth1``, ``dA/dth2`` at one shape (and ``M_r`` with ``metric=True``).

        The derivatives are exact derivatives of the discrete connection: the BEM system is
        differentiated along the links' motions (:func:`gaitopt.physics.bem.added_mass` with
        ``motions``), and ``B`` analytically; then
        ``dA = I_loc^-1 (dB^T I Z + B^T dI Z - dI_loc A)``.  With ``metric``, the reduced metric
        ``M_r = Z^T I Z - (B^T I Z)^T A`` from the same inertia (one BEM solve for all four, as
        :meth:`metric`).

        Examples
        --------
        >>> sw = Swimmer(hydrodynamics="decoupled")
        >>> A, dA1, dA2, M = sw.connection_and_derivatives([0.3, -0.2], metric=True)
        >>> bool(np.allclose(M, sw.metric([0.3, -0.2])))
        True
        """
        th = np.asarray(theta, dtype=float)
        if check:
            self.check_shape(th)
        el = self.ellipses(th)
        if self.hydrodynamics == "coupled":
            try:
                Mf, dMf = added_mass(el, self.rho, tol=self.tol, motions=self._link_motions(th))
            except OverlapError as err:
                raise InvalidShapeError(f"invalid shape theta=({th[0]:.6g}, {th[1]:.6g}): {err}") from None
        else:
            Mf = self.fluid_added_mass(th)
            dMf = [np.zeros_like(Mf), np.zeros_like(Mf)]
        I = self.body_inertia() + Mf
        B, Z = self._B_Z(th)
        IB, IZ = I @ B, I @ Z
        Iloc = B.T @ IB  # eq. (2.8)
        BtIZ = B.T @ IZ
        A = np.linalg.solve(Iloc, BtIZ)  # eq. (2.9)
        out = [A]
        for dB, dI in zip(self._dB(th), dMf):
            dIloc = dB.T @ IB + B.T @ dI @ B + IB.T @ dB
            out.append(np.linalg.solve(Iloc, dB.T @ IZ + B.T @ dI @ Z - dIloc @ A))
        if not metric:
            return out[0], out[1], out[2]
        Mr = Z.T @ IZ - BtIZ.T @ A
        return out[0], out[1], out[2], 0.5 * (Mr + Mr.T)

    def curvature(self, theta: ArrayLike, check: bool = True) -> NDArray:
        """Curvature ``gamma(theta)`` of eq. (4.2)-(4.3), shape (..., 3), order (u, v, omega)."""
        th = np.asarray(theta, dtype=float)
        if th.ndim > 1:
            return np.stack([self.curvature(t, check) for t in th.reshape(-1, 2)]).reshape(th.shape[:-1] + (3,))
        return se2.curvature(*self.connection_and_derivatives(th, check))

    # -- impulse ----------------------------------------------------------------------------
    def link_velocities(self, theta: ArrayLike, dtheta: ArrayLike, xi3: ArrayLike) -> NDArray:
        """Body velocities of all links ``Xi = B xi_3 + Z theta'`` (eq. 2.6)."""
        B, Z = self._B_Z(np.asarray(theta, dtype=float))
        return B @ np.asarray(xi3, dtype=float) + Z @ np.asarray(dtheta, dtype=float)
