"""Small-amplitude theory: the Magnus expansion of the net motion of a small closed shape loop.

Paper section 4.5, eqs. (4.7)-(4.8), derived here for *our* reconstruction equation
``s' = s xi``, ``xi = -A(theta) theta'`` (paper eq. 2.11; :mod:`gaitopt.physics.se2`).

Derivation
----------
For ``s' = s xi(t)`` the solution from the identity is ``s(T) = exp(Omega)`` with the Magnus
series (obtained from the textbook series for ``Y' = xi Y`` applied to ``Y = s^-1``)

    Omega = int xi - 1/2 int_{t2<t1} [xi(t1), xi(t2)]
            + 1/6 int_{t3<t2<t1} ([xi1, [xi2, xi3]] + [xi3, [xi2, xi1]]) + ...

Put ``xi dt = -A_i(theta) dtheta^i``, Taylor-expand ``A_i`` about a base shape ``theta_0`` and
collect powers of the loop size ``eps``.  With the Chen iterated integrals of the increments
``X = theta - theta(0)`` (earlier index first),

    S^{ij} = int_{t1<t2} dX^i(t1) dX^j(t2),     S^{ijk} = int_{t1<t2<t3} dX^i dX^j dX^k,

the curvature ``F_ij = A_{j,i} - A_{i,j} - [A_i, A_j]`` of eq. (4.8) (so ``F_12 = gamma`` of
eq. 4.3) and the offset ``a = theta(0) - theta_0`` of the loop's start from the base, the result
to third order is

    Omega_2 = -1/2 F_ij S^{ij}                                       (= -gamma * area)
    Omega_3 = -1/2 a^k F_ij,k S^{ij} + 1/3 (F_ij,k + [A_i, F_jk]) S^{ijk}

with every coefficient evaluated at ``theta_0``.  In two shape dimensions this is

    Omega_2 + Omega_3 = -sigma gamma - M^k d_k gamma + N^k [A_k, gamma],

``sigma`` the signed (counter-clockwise positive) enclosed area, ``M^k`` and ``N^k`` the first
moments of the enclosed area about the base and about the start point.  The ``omega`` row is
Theorem 3.1 (``beta = -iint gamma_omega``) expanded to this order; the ``[A_k, gamma]`` term is
the start-point dependence of the translation (paper Fig. 6): moving the start conjugates the
holonomy.  Compared with the paper's (4.7), read with ``F_12 = gamma`` and Chen-ordered
integrals, our ``Omega_2`` and ``F_ij,k`` term agree and the ``[A_i, F_jk]`` term has the
opposite sign; tests/theory/test_magnus.py checks numerically that our sign gives the ``eps^4``
error and the paper's sign does not.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gaitopt.physics import se2

#: default number of polyline segments used to sample a callable loop
DEFAULT_SAMPLES = 4096
#: finite-difference steps (radians): first derivatives of the connection, and of the curvature
_H_A = 1e-4
_H_GAMMA = 1e-2


# ---------------------------------------------------------------------------------------------
# iterated path integrals of a closed curve
# ---------------------------------------------------------------------------------------------


@dataclass
class LoopIntegrals:
    """Iterated integrals of a closed shape loop (Chen order: earlier index first).

    Attributes
    ----------
    start : ndarray (2,)
        First point of the loop.
    S2 : ndarray (2, 2)
        ``S2[i, j] = int dtheta^i dtheta^j`` over ``t1 < t2``.
    S3 : ndarray (2, 2, 2)
        ``S3[i, j, k] = int dtheta^i dtheta^j dtheta^k`` over ``t1 < t2 < t3``.
    points : ndarray (n + 1, 2)
        The polyline used (closed: last point equals the first).
    """

    start: NDArray
    S2: NDArray
    S3: NDArray
    points: NDArray

    @property
    def area(self) -> float:
        """Signed enclosed area (counter-clockwise positive), ``(S^12 - S^21) / 2``."""
        return float(0.5 * (self.S2[0, 1] - self.S2[1, 0]))

    @property
    def moment_start(self) -> NDArray:
        """First moment of the enclosed (signed) area about the start point, ``(S^112, -S^122)``."""
        return np.array([self.S3[0, 0, 1], -self.S3[0, 1, 1]])

    def moment(self, base: ArrayLike) -> NDArray:
        """First moment of the enclosed (signed) area about ``base``."""
        return self.moment_start + (self.start - np.asarray(base, dtype=float)) * self.area

    def centroid(self) -> NDArray:
        """Centroid of the enclosed area (undefined for zero area)."""
        if abs(self.area) < 1e-300:
            raise ValueError("the loop encloses zero net area; its centroid is undefined")
        return self.start + self.moment_start / self.area


def loop_points(curve, samples: int = DEFAULT_SAMPLES, t_span: tuple[float, float] = (0.0, 1.0)) -> NDArray:
    """A closed polyline (n + 1, 2) from samples or a callable loop.

    ``curve`` is an array of shapes (m, 2) (closed with a straight segment if the last point is
    not the first), a callable ``theta(t)`` on ``t_span`` (sampled at ``samples + 1`` points),
    or anything with a callable ``.theta`` attribute such as :class:`gaitopt.physics.motion.ShapePath`.
    """
    if hasattr(curve, "theta") and callable(curve.theta):
        curve = curve.theta
    if callable(curve):
        t = np.linspace(t_span[0], t_span[1], int(samples) + 1)
        try:
            pts = np.asarray(curve(t), dtype=float)
            if pts.shape == (2, t.size):
                pts = pts.T
            if pts.shape != (t.size, 2):
                raise ValueError
        except (ValueError, TypeError):
            pts = np.array([np.asarray(curve(tt), dtype=float).reshape(2) for tt in t])
    else:
        pts = np.asarray(curve, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 3:
        raise ValueError(f"a loop needs at least 3 shapes of 2 angles, got an array of shape {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise ValueError("loop samples must be finite")
    if not np.allclose(pts[0], pts[-1], rtol=0.0, atol=1e-12):
        pts = np.vstack([pts, pts[:1]])
    else:
        pts = pts.copy()
        pts[-1] = pts[0]
    return pts


def iterated_integrals(curve, samples: int = DEFAULT_SAMPLES, t_span: tuple[float, float] = (0.0, 1.0)) -> LoopIntegrals:
    """Second- and third-order iterated integrals of a closed loop (exact for its polyline).

    The polyline's signature is assembled segment by segment with Chen's identity: a straight
    segment ``d`` has signature ``(1, d, d (x) d / 2, d (x) d (x) d / 6)``.

    Examples
    --------
    >>> import numpy as np
    >>> c = lambda t: np.c_[np.cos(2 * np.pi * t), np.sin(2 * np.pi * t)]
    >>> round(iterated_integrals(c).area, 4)   # counter-clockwise unit circle
    3.1416
    """
    pts = loop_points(curve, samples, t_span)
    d = np.diff(pts, axis=0)  # (n, 2)
    X = np.cumsum(np.vstack([np.zeros((1, 2)), d[:-1]]), axis=0)  # increment before each segment
    seg2 = np.einsum("mi,mj->mij", X, d) + 0.5 * np.einsum("mi,mj->mij", d, d)
    S2_before = np.cumsum(np.concatenate([np.zeros((1, 2, 2)), seg2[:-1]]), axis=0)
    S2 = S2_before[-1] + seg2[-1]
    S3 = (
        np.einsum("mij,mk->ijk", S2_before, d)
        + 0.5 * np.einsum("mi,mj,mk->ijk", X, d, d)
        + np.einsum("mi,mj,mk->ijk", d, d, d) / 6.0
    )
    return LoopIntegrals(start=pts[0].copy(), S2=S2, S3=S3, points=pts)


# ---------------------------------------------------------------------------------------------
# coefficients of the expansion at the base shape
# ---------------------------------------------------------------------------------------------


@dataclass
class MagnusCoefficients:
    """Connection and curvature data at a base shape.

    Attributes
    ----------
    base : ndarray (2,)
    A : ndarray (3, 2)
        Connection columns ``A_1, A_2`` (rows u, v, omega).
    gamma : ndarray (3,)
        Curvature ``gamma = F_12`` (eq. 4.3 / 4.8).
    dgamma : ndarray (2, 3)
        ``dgamma[k] = d gamma / d theta_k``.
    """

    base: NDArray
    A: NDArray
    gamma: NDArray
    dgamma: NDArray

    @property
    def F(self) -> NDArray:
        """``F[i, j] = F_ij`` of eq. (4.8), shape (2, 2, 3), antisymmetric in i, j."""
        F = np.zeros((2, 2, 3))
        F[0, 1], F[1, 0] = self.gamma, -self.gamma
        return F

    @property
    def dF(self) -> NDArray:
        """``dF[i, j, k] = F_ij,k``, shape (2, 2, 2, 3)."""
        dF = np.zeros((2, 2, 2, 3))
        dF[0, 1], dF[1, 0] = self.dgamma, -self.dgamma
        return dF

    def covariant_derivative(self) -> NDArray:
        """``D_k gamma = d_k gamma - [A_k, gamma]``, shape (2, 3) (:func:`covariant_derivative`)."""
        return covariant_derivative(self.A, self.gamma, self.dgamma)


def covariant_derivative(A: ArrayLike, gamma: ArrayLike, dgamma: ArrayLike) -> NDArray:
    """``D_k gamma = d gamma / d theta_k - [A_k, gamma]``, vectorised (see :mod:`gaitopt.theory.controllability`).

    Parameters
    ----------
    A
        Connection (..., 3, 2), columns ``A_1, A_2``.
    gamma
        Curvature (..., 3).
    dgamma
        ``dgamma[..., k, :] = d gamma / d theta_k``, shape (..., 2, 3).

    Returns
    -------
    ndarray
        (..., 2, 3), row ``k`` is ``D_k gamma``.

    Examples
    --------
    >>> A = np.zeros((3, 2)); A[2, 0] = 1.0   # A_1 = (0, 0, 1): a rotation
    >>> covariant_derivative(A, [1.0, 0.0, 0.0], np.zeros((2, 3)))[0].tolist()   # -[A_1, gamma]
    [0.0, -1.0, 0.0]
    """
    A = np.asarray(A, dtype=float)
    g = np.asarray(gamma, dtype=float)
    return np.asarray(dgamma, dtype=float) - se2.bracket(np.swapaxes(A, -1, -2), g[..., None, :])


def _central(f: Callable[[NDArray], NDArray], x: NDArray, k: int, h: float) -> NDArray:
    """4th-order central difference of ``f`` along coordinate ``k``."""
    e = np.zeros(2)
    e[k] = h
    return (8.0 * (f(x + e) - f(x - e)) - (f(x + 2 * e) - f(x - 2 * e))) / (12.0 * h)


def curvature_from_connection(model, theta: ArrayLike) -> tuple[NDArray, NDArray]:
    """``A`` and ``gamma`` computed from ``model``'s own connection (consistent with simulating it).

    Uses ``model.connection_derivative`` (exact spline derivatives of a
    :class:`~gaitopt.surrogate.splines.Surrogate`) when it exists, else central differences of
    ``model.connection``.
    """
    th = np.asarray(theta, dtype=float)
    A = np.asarray(model.connection(th), dtype=float)
    if hasattr(model, "connection_derivative"):
        d1 = np.asarray(model.connection_derivative(th, 0))
        d2 = np.asarray(model.connection_derivative(th, 1))
    else:
        d1 = _central(model.connection, th, 0, _H_A)
        d2 = _central(model.connection, th, 1, _H_A)
    return A, se2.curvature(A, d1, d2)  # eq. (4.2)


def magnus_coefficients(model, base: ArrayLike, source: str = "connection") -> MagnusCoefficients:
    """Connection, curvature and curvature gradient of ``model`` at ``base``.

    Parameters
    ----------
    model
        A :class:`~gaitopt.surrogate.splines.Surrogate`, a :class:`~gaitopt.Swimmer` or anything with
        ``.connection(theta)``.
    base
        The base shape ``theta_0``.
    source
        ``"connection"`` (default): ``gamma`` and its gradient from the model's connection
        (``dA_2/dth1 - dA_1/dth2 - [A_1, A_2]``), the curvature of exactly the ODE that
        :func:`gaitopt.physics.motion.simulate` integrates for this model.  ``"curvature"``: the
        model's own ``.curvature`` (for a surrogate: the spline of the table's BEM curvature
        samples) and ``.curvature_derivative`` when present.

    Examples
    --------
    >>> from gaitopt import Swimmer
    >>> c = magnus_coefficients(Swimmer(hydrodynamics="decoupled"), [-1.5, 1.5])
    >>> c.gamma.shape, c.dgamma.shape
    ((3,), (2, 3))
    """
    th = np.asarray(base, dtype=float).reshape(2)
    if source == "connection":

        def g(x):
            return curvature_from_connection(model, x)[1]

        A, gamma = curvature_from_connection(model, th)
    elif source == "curvature":
        A = np.asarray(model.connection(th), dtype=float)

        def g(x):
            return np.asarray(model.curvature(x), dtype=float)

        gamma = g(th)
        if hasattr(model, "curvature_derivative"):
            dgamma = np.stack([np.asarray(model.curvature_derivative(th, k)) for k in range(2)])
            return MagnusCoefficients(th, A, gamma, dgamma)
    else:
        raise ValueError(f"source must be 'connection' or 'curvature', got {source!r}")
    dgamma = np.stack([_central(g, th, k, _H_GAMMA) for k in range(2)])
    return MagnusCoefficients(th, A, gamma, dgamma)


# ---------------------------------------------------------------------------------------------
# the expansion
# ---------------------------------------------------------------------------------------------


@dataclass
class SmallLoopPrediction:
    """Predicted net motion of a small closed shape loop.

    Attributes
    ----------
    xi : ndarray (3,)
        ``log(s(0)^-1 s(T))`` (u, v, omega), the sum of the terms up to ``order``.
    terms : dict
        ``{2: Omega_2, 3: Omega_3}`` (those up to ``order``).
    pose : ndarray (3,)
        ``exp(xi)``: the pose at the end in the frame of the start.
    base, start : ndarray (2,)
    area : float
        Signed enclosed area (counter-clockwise positive).
    integrals : LoopIntegrals
    coefficients : MagnusCoefficients
    """

    xi: NDArray
    terms: dict
    pose: NDArray
    base: NDArray
    start: NDArray
    area: float
    integrals: LoopIntegrals = field(repr=False)
    coefficients: MagnusCoefficients = field(repr=False)


def magnus_terms(coef: MagnusCoefficients, loop: LoopIntegrals, bracket_sign: float = 1.0) -> dict[int, NDArray]:
    """The second- and third-order terms (see the module docstring) for given coefficients.

    ``bracket_sign = -1`` gives the paper's printed sign of the ``[A_i, F_jk]`` term (kept for
    the test that tells the two apart).
    """
    F, dF, A = coef.F, coef.dF, coef.A
    a = loop.start - coef.base
    om2 = -0.5 * np.einsum("ijc,ij->c", F, loop.S2)
    bra = np.zeros((2, 2, 2, 3))  # [A_i, F_jk]
    for i in range(2):
        bra[i] = se2.bracket(A[:, i], F)
    om3 = (
        -0.5 * np.einsum("k,ijkc,ij->c", a, dF, loop.S2)
        + np.einsum("ijkc,ijk->c", dF, loop.S3) / 3.0
        + bracket_sign * np.einsum("ijkc,ijk->c", bra, loop.S3) / 3.0
    )
    return {2: om2, 3: om3}


def predict_small_loop(
    model,
    curve,
    base: ArrayLike | None = None,
    order: int = 3,
    source: str = "connection",
    samples: int = DEFAULT_SAMPLES,
    t_span: tuple[float, float] = (0.0, 1.0),
) -> SmallLoopPrediction:
    """Net motion of a small closed shape loop from the Magnus expansion (4.7), to ``order``.

    Parameters
    ----------
    model
        A surrogate or swimmer (anything with ``.connection``); see :func:`magnus_coefficients`.
    curve
        The loop: shapes (m, 2) in traversal order, or a callable ``theta(t)`` on ``t_span``.
        The loop starts (and the motion is measured from) its first point.
    base
        Shape about which the connection is expanded; default the start point (as in the
        paper).  Any point within O(loop size) of the loop gives the same order of accuracy.
    order
        2 (curvature term only) or 3.
    source
        Where ``gamma`` comes from, see :func:`magnus_coefficients`.

    Returns
    -------
    SmallLoopPrediction
        ``.xi`` is the predicted ``log`` of the net displacement in the start frame, ``.pose``
        its exponential: ``s(T) = s(0) exp(xi)``.

    Examples
    --------
    >>> import numpy as np
    >>> from gaitopt import Swimmer
    >>> sw = Swimmer(hydrodynamics="decoupled")
    >>> c = lambda t: np.c_[-1.5 + 0.05 * np.cos(2 * np.pi * t), 1.5 + 0.05 * np.sin(2 * np.pi * t)]
    >>> p = predict_small_loop(sw, c, base=[-1.5, 1.5])
    >>> p.xi.shape
    (3,)
    """
    if order not in (2, 3):
        raise ValueError(f"order must be 2 or 3, got {order!r}")
    loop = iterated_integrals(curve, samples, t_span)
    b = loop.start.copy() if base is None else np.asarray(base, dtype=float).reshape(2)
    coef = magnus_coefficients(model, b, source)
    terms = magnus_terms(coef, loop)
    if order == 2:
        terms = {2: terms[2]}
    xi = sum(terms.values())
    return SmallLoopPrediction(
        xi=xi, terms=terms, pose=se2.exp(xi), base=b, start=loop.start, area=loop.area, integrals=loop, coefficients=coef
    )


def net_twist(poses: ArrayLike) -> NDArray:
    """``log(s(0)^-1 s(T))`` of a simulated pose history (n, 3): what :func:`predict_small_loop` predicts."""
    p = np.asarray(poses, dtype=float)
    return se2.log(se2.compose(se2.inverse(p[0]), p[-1]))
