"""The swimmer: the paper's bodies (sec. 2) as presets of the general chain, in the paper's angles.

Every number comes from :class:`gaitopt.physics.chain.Chain` (no physics here): the shape map
``(theta1, theta2)_paper = (theta_1, -theta_2)`` (``S = diag(1, -1)``) turns the chain's
connection ``A`` into ``A S``, its derivatives into ``dA/dth1 S`` and ``-dA/dth2 S``, the
curvature into ``-gamma`` and the metric into ``S M_r S``; the links are numbered as the paper
(link 3, the middle, carries the body frame).  The physics, for reference:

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
from gaitopt.physics.bem import DEFAULT_TOL
from gaitopt.physics.chain import HYDRODYNAMICS, Chain
from gaitopt.physics.geometry import Ellipse
from gaitopt.physics.linkage import DEFAULT_CLEARANCE_FACTOR, InvalidShapeError, SwimmerParameterError

__all__ = ["DEFAULT_CLEARANCE_FACTOR", "HYDRODYNAMICS", "MAX_HINGE_GAP", "PARAMETER_RANGES", "InvalidShapeError",
           "Swimmer", "SwimmerParameterError"]

#: allowed ranges of the body's parameters (``aspect_ratio`` above 100 is beyond the BEM's terms;
#: ``hinge_gap`` also bounds the clearance, :attr:`Swimmer.max_clearance`)
PARAMETER_RANGES = {"semi_major": (1e-3, 1e3), "aspect_ratio": (1.0, 100.0), "hinge_gap": (0.0, 1e4), "rho": (1e-6, 1e6)}
#: largest hinge gap, in semi-major axes
MAX_HINGE_GAP = 10.0
#: the shape map to the chain's angles, ``theta_chain = theta_paper S``
S = np.diag([1.0, -1.0])
#: the chain's link (1-based) of each of the Swimmer's links, and the Swimmer's order of the chain's physical links
CHAIN_LINK = {3: {1: 1, 2: 3, 3: 2}, 2: {1: 1, 2: 3}}
ORDER = {3: [0, 2, 1], 2: [0, 1]}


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
        body = dict(semi_major=self.semi_major, aspect_ratio=self.aspect_ratio, hinge_gap=self.hinge_gap,
                    hydrodynamics=self.hydrodynamics, rho=self.rho, tol=self.tol)
        try:
            chain = Chain.paper(self.links, clearance=self.clearance, **body)
        except SwimmerParameterError:
            try:
                largest = float(Chain.paper(self.links, clearance=0.0, **body).min_distances(np.zeros(2)))
            except SwimmerParameterError:
                largest = 0.0
            raise SwimmerParameterError(
                "clearance", self.clearance,
                f"no shape keeps the links that far apart: the largest gap (at the straight shape) is "
                f"{largest:.4g}; a clearance below it is allowed",
            ) from None
        object.__setattr__(self, "chain", chain)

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
    def n_shape(self) -> int:
        """Number of shape variables (2)."""
        return 2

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

    def _pairs(self, pairs) -> list[tuple[int, int]]:
        """The chain's link pairs of the Swimmer's pairs (same order)."""
        m = CHAIN_LINK[self.links]
        return [(m[i], m[j]) for i, j in pairs]

    def _theta(self, theta: ArrayLike) -> NDArray:
        th = np.asarray(theta, dtype=float)
        if th.shape[-1:] != (2,):
            raise ValueError(f"theta must have shape (..., 2), got {th.shape}")
        return th @ S

    def ellipses(self, theta: ArrayLike, frame: ArrayLike = (0.0, 0.0, 0.0)) -> list[Ellipse]:
        """The links as ellipses (order link 1, link 2[, link 3]) in the frame ``frame``.

        ``frame`` is the pose of the middle link in the frame wanted (default: body frame).
        """
        el = self.chain.ellipses(self._theta(theta), frame)
        return [el[k] for k in ORDER[self.links]]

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
        th = self._theta(theta)
        pairs = self.link_pairs() if pairs is None else [tuple(p) for p in pairs]
        for p in pairs:
            if p not in self.link_pairs():
                raise ValueError(f"pair {p} is not a constrained pair of this swimmer: {self.link_pairs()}")
        return self.chain.link_distances(th, self._pairs(pairs), return_params=return_params)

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
        self.check_shapes(th[None])

    def check_shapes(self, theta: ArrayLike) -> None:
        """:meth:`check_shape` of every shape (m, 2), the gaps vectorised; raises for the first invalid one
        (:meth:`gaitopt.physics.chain.Chain.first_violation`).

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
        finite = np.all(np.isfinite(th), axis=1)
        v = self.chain.first_violation(th[finite] @ S, self._pairs(self.link_pairs()))
        first = np.flatnonzero(finite)[v[0]] if v is not None else th.shape[0]
        if not np.all(finite[:first]):
            raise InvalidShapeError(
                f"shape must be two finite angles (theta1, theta2), got {th[np.flatnonzero(~finite)[0]]!r}")
        if v is not None:
            back = {c: s for s, c in CHAIN_LINK[self.links].items()}
            i, j = sorted(back[c] for c in v[1])
            d, t = v[2], th[first]
            what = "overlap" if d < 0 else f"are {d:.4g} apart, closer than the clearance {self.clearance:.4g}"
            raise InvalidShapeError(f"invalid shape theta=({t[0]:.6g}, {t[1]:.6g}): links {i} and {j} {what}")

    def _chain_call(self, f, th: NDArray, *args):
        """``f(th S, *args)`` with the chain's BEM overlap errors worded in the paper's shape and links."""
        try:
            return f(th @ S, *args)
        except InvalidShapeError as err:
            if not hasattr(err, "links"):
                raise
            back = {c: s for s, c in CHAIN_LINK[self.links].items()}
            i, j = sorted(back[c] for c in err.links)
            t = th.reshape(-1, 2)[err.index]
            raise InvalidShapeError(  # the BEM's wording, its bodies in the Swimmer's order from 0
                f"invalid shape theta=({t[0]:.6g}, {t[1]:.6g}): bodies {i - 1} and {j - 1} overlap or touch") from None

    # -- inertia (the links in the Swimmer's order) -----------------------------------------------
    @cached_property
    def _perm(self) -> NDArray:
        """``P`` with ``I_swimmer = P I_chain P^T`` (3-blocks of the chain's physical links reordered)."""
        order = ORDER[self.links]
        P = np.zeros((3 * len(order), 3 * len(order)))
        for s, c in enumerate(order):
            P[3 * s:3 * s + 3, 3 * c:3 * c + 3] = np.eye(3)
        return P

    def body_inertia(self) -> NDArray:
        """Block-diagonal rigid-body inertia of the links (neutrally buoyant)."""
        return self._perm @ self.chain.body_inertia() @ self._perm.T

    def fluid_added_mass(self, theta: ArrayLike, terms=None) -> NDArray:
        """Fluid added-mass matrix of the links (blocks in each link's frame)."""
        if terms is not None and not np.isscalar(terms):
            terms = [list(terms)[k] for k in np.argsort(ORDER[self.links])]
        return self._perm @ self.chain.fluid_added_mass(self._theta(theta), terms) @ self._perm.T

    def bem_terms(self, theta: ArrayLike) -> list[int] | None:
        """Laurent terms per link the BEM would use at ``theta`` (None when decoupled)."""
        n = self.chain.bem_terms(self._theta(theta))
        return None if n is None else [n[k] for k in ORDER[self.links]]

    def total_inertia(self, theta: ArrayLike, check: bool = True, terms=None) -> NDArray:
        """Total (body + fluid) inertia ``I`` of eq. (2.5), shape (3 n, 3 n)."""
        th = np.asarray(theta, dtype=float)
        if th.ndim > 1:
            return np.stack([self.total_inertia(t, check, terms) for t in th.reshape(-1, 2)]).reshape(
                th.shape[:-1] + (3 * self.links, 3 * self.links)
            )
        if check:
            self.check_shape(th)
        if terms is not None and not np.isscalar(terms):
            terms = [list(terms)[k] for k in np.argsort(ORDER[self.links])]
        return self._perm @ self._chain_call(self.chain.total_inertia, th, False, terms) @ self._perm.T

    def connection_from_inertia(self, theta: ArrayLike, I: NDArray) -> NDArray:
        """``A = I_loc^-1 B^T I Z`` (eqs. 2.8, 2.9) from a total inertia ``I`` of eq. (2.5) at ``theta``
        (e.g. from another added-mass method, for comparisons)."""
        return self.chain.connection_from_inertia(self._theta(theta), self._perm.T @ I @ self._perm) @ S

    def locked_inertia(self, theta: ArrayLike, check: bool = True) -> NDArray:
        """Locked inertia ``I_loc = B^T I B`` (eq. 2.8)."""
        if check:
            self.check_shape(theta)
        return self._chain_call(self.chain.locked_inertia, np.asarray(theta, dtype=float), False)

    def link_velocities(self, theta: ArrayLike, dtheta: ArrayLike, xi3: ArrayLike) -> NDArray:
        """Body velocities of all links ``Xi = B xi_3 + Z theta'`` (eq. 2.6)."""
        X = self.chain.link_velocities(self._theta(theta), S @ np.asarray(dtheta, dtype=float), xi3)
        return self._perm @ X

    # -- connection, curvature, metric ------------------------------------------------------
    def connection(self, theta: ArrayLike, check: bool = True) -> NDArray:
        """Local connection ``A(theta)``, shape (..., 3, 2); rows (u, v, omega), columns th1, th2.

        The middle link's body velocity is ``xi = -A(theta) theta'`` (eq. 2.9): the chain's
        connection (:meth:`gaitopt.physics.chain.Chain.connection`, one batch: the link poses,
        the clearance check and the BEM's term counts vectorised over the shapes, then one BEM
        solve per shape) times ``S``; each result equals the one-shape call.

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
        return (self._chain_call(self.chain.connection, flat, False) @ S).reshape(th.shape[:-1] + (3, 2))

    def metric(self, theta: ArrayLike, check: bool = True) -> NDArray:
        """Reduced shape-space kinetic-energy metric ``M_r(theta)``, shape (..., 2, 2)."""
        th = np.asarray(theta, dtype=float)
        flat = th.reshape(-1, 2)
        if check:
            self.check_shapes(flat)
        return (S @ self._chain_call(self.chain.metric, flat, False) @ S).reshape(th.shape[:-1] + (2, 2))

    def connection_and_derivatives(self, theta: ArrayLike, check: bool = True, metric: bool = False):
        """``A``, ``dA/dth1``, ``dA/dth2`` at one shape (and ``M_r`` with ``metric=True``).

        The derivatives are exact derivatives of the discrete connection
        (:meth:`gaitopt.physics.chain.Chain.connection_and_derivatives`: the BEM system is
        differentiated along the links' motions, the kinematics analytically), mapped by ``S``.
        With ``metric``, the reduced metric from the same inertia (one BEM solve for all four).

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
        A, dA, M = self._chain_call(self.chain.connection_and_derivatives, th, False, True)
        if not metric:
            return A @ S, dA[0] @ S, -dA[1] @ S
        return A @ S, dA[0] @ S, -dA[1] @ S, S @ M @ S

    def curvature(self, theta: ArrayLike, check: bool = True) -> NDArray:
        """Curvature ``gamma(theta)`` of eq. (4.2)-(4.3), shape (..., 3), order (u, v, omega)."""
        th = np.asarray(theta, dtype=float)
        if th.ndim > 1:
            return np.stack([self.curvature(t, check) for t in th.reshape(-1, 2)]).reshape(th.shape[:-1] + (3,))
        return se2.curvature(*self.connection_and_derivatives(th, check))
