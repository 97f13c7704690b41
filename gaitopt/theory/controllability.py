"""Controllability: the Lie algebra rank condition (LARC) checked numerically over shape space.

Paper section 4.5: "one checks numerically that the vector fields of the local connection plus
iterated Lie brackets of those vector fields span the Lie algebra se(2) at each point in shape
space (... only the first Lie bracket is required for most points ..., second-order brackets
span the remaining directions at degenerate points)".

Definitions (Kelly & Murray, "Geometric phases and robotic locomotion", J. Robotic Systems
12(6), 1995, sec. 3; Radford & Burdick, "Local motion planning for nonholonomic control
systems evolving on principal bundles", MTNS 1998).  The system is the principal kinematic
system on ``Q x SE(2)`` with inputs ``u = theta'``:

    theta' = u,   s' = -s A(theta) u   (eq. 2.11)   i.e.   x' = u_1 X_1 + u_2 X_2,
    X_i = d/dtheta_i - (A_i)^L,

``A_i`` the i-th column of the connection and ``xi^L(s) = s xi`` the left-invariant field of
``xi`` in se(2).  With the Jacobi-Lie bracket of vector fields and ``[xi^L, eta^L] = [xi, eta]^L``
(matrix commutator, :func:`gaitopt.physics.se2.bracket`):

    [X_1, X_2]         = -(gamma)^L,             gamma = dA_2/dth1 - dA_1/dth2 - [A_1, A_2]  (4.3)
    [X_k, [X_1, X_2]]  = -(D_k gamma)^L,         D_k gamma = d gamma/dth_k - [A_k, gamma]
    [X_j, [X_k, [X_1, X_2]]] = -(D_j D_k gamma)^L,  [[X_1, X_2], [X_k, [X_1, X_2]]] = [gamma, D_k gamma]^L

so every bracket is vertical and is represented by an element of se(2) at each shape.  Two
rank conditions follow:

* **fibre (group) condition** -- the one the paper states: the se(2) elements of the
  connection's vector fields and their brackets, ``{A_1, A_2, gamma}`` (first bracket), then
  ``{D_1 gamma, D_2 gamma}`` (second-order brackets) where that drops, span se(2).  It says any
  nearby body pose is reachable, the final shape being free.
* **gait (total-space) condition** -- the LARC of the full 5-dimensional system: ``X_1, X_2``
  supply only the two shape directions, so the vertical brackets alone must span se(2):
  ``{gamma, D_1 gamma, D_2 gamma}`` (+ third order ``D_j D_k gamma``, ``[gamma, D_k gamma]``).
  It says any nearby pose is reachable *with the shape returned*: by small gaits.  The first
  bracket alone (one element) can never satisfy it.

The rank is judged on scaled, unit-normalised columns: translation rows divided by a body length
(``length``, default the centre-to-hinge distance ``l``), every column scaled to unit norm; the
smallest singular value of the resulting matrix (1 for orthogonal directions, 0 for rank loss)
is what the maps show.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gaitopt.physics import se2
from gaitopt.theory.magnus import covariant_derivative, magnus_coefficients

#: a column smaller than this (after scaling) counts as zero
_TINY = 1e-12


def bracket_elements(model, theta: ArrayLike, source: str = "curvature", h: float = 1e-3) -> dict[str, NDArray]:
    """se(2) elements of the connection's vector fields and their brackets at shapes ``theta``.

    Parameters
    ----------
    model
        A :class:`~gaitopt.surrogate.splines.Surrogate` (vectorised) or a :class:`~gaitopt.Swimmer`.
    theta
        Shapes, shape (..., 2).
    source
        ``"curvature"``: the model's curvature (and its derivative when provided);
        ``"connection"``: the curl of the model's connection (see
        :func:`gaitopt.theory.magnus.magnus_coefficients`).
    h
        Step of the central differences used for the second covariant derivatives.

    Returns
    -------
    dict
        ``A`` (..., 3, 2), ``gamma`` (..., 3), ``D`` (..., 2, 3) with ``D[..., k] = D_k gamma``,
        ``DD`` (..., 2, 2, 3) with ``DD[..., j, k] = D_j D_k gamma`` and ``GD`` (..., 2, 3) with
        ``GD[..., k] = [gamma, D_k gamma]``.

    Examples
    --------
    >>> from gaitopt import Swimmer
    >>> e = bracket_elements(Swimmer(hydrodynamics="decoupled"), [[-1.5, 1.5]])
    >>> e["D"].shape
    (1, 2, 3)
    """
    th = np.asarray(theta, dtype=float)
    flat = th.reshape(-1, 2)

    def first(p: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        if source == "curvature" and hasattr(model, "curvature_derivative"):
            A = np.asarray(model.connection(p))
            g = np.asarray(model.curvature(p))
            dg = np.stack([np.asarray(model.curvature_derivative(p, k)) for k in range(2)], axis=-2)
        else:
            cs = [magnus_coefficients(model, q, source) for q in p]
            A = np.stack([c.A for c in cs])
            g = np.stack([c.gamma for c in cs])
            dg = np.stack([c.dgamma for c in cs])
        return A, g, covariant_derivative(A, g, dg)

    A, g, D = first(flat)
    DD = np.zeros(flat.shape[:1] + (2, 2, 3))
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        dD = (first(flat + e)[2] - first(flat - e)[2]) / (2 * h)  # d_j (D_k gamma), (n, 2, 3)
        DD[:, j] = dD - se2.bracket(A[:, None, :, j], D)
    GD = se2.bracket(g[:, None, :], D)
    lead = th.shape[:-1]
    return {
        "A": A.reshape(lead + (3, 2)),
        "gamma": g.reshape(lead + (3,)),
        "D": D.reshape(lead + (2, 3)),
        "DD": DD.reshape(lead + (2, 2, 3)),
        "GD": GD.reshape(lead + (2, 3)),
    }


def normalized_columns(cols: ArrayLike, length: float) -> NDArray:
    """Scale translation rows by ``1/length`` and every column (last axis = se(2)) to unit norm."""
    c = np.array(cols, dtype=float)
    c[..., :2] /= length
    n = np.linalg.norm(c, axis=-1, keepdims=True)
    return np.where(n > _TINY, c / np.maximum(n, _TINY), 0.0)


def span_measure(cols: ArrayLike, length: float) -> NDArray:
    """Smallest of the three singular values of the normalised columns (..., m, 3), m >= 3.

    0 means the elements do not span se(2); ``1`` means three orthonormal directions.  For
    ``m > 3`` the measure is divided by ``sqrt(m / 3)`` so that it stays in [0, 1].
    """
    c = normalized_columns(cols, length)
    m = c.shape[-2]
    sv = np.linalg.svd(c, compute_uv=False)
    return sv[..., 2] / np.sqrt(max(m, 3) / 3.0)


@dataclass
class ControllabilityMap:
    """LARC over a grid of shapes (``[i, j]`` is ``theta1[i], theta2[j]``).

    Attributes
    ----------
    det1 : ndarray (n1, n2)
        ``det`` of the normalised ``[A_1, A_2, gamma]``: its zero set is where the first
        bracket fails to complete ``A_1, A_2`` to a basis of se(2).
    span1, span2 : ndarray
        :func:`span_measure` of ``{A_1, A_2, gamma}`` and ``{A_1, A_2, gamma, D_1 gamma, D_2 gamma}``.
    level : ndarray of int
        Fibre condition: 1 where ``span1 >= tol`` (first bracket suffices), 2 where only the
        second-order brackets reach ``tol``, 3 where neither does; -1 at invalid shapes.
    gait_span2, gait_span3 : ndarray
        :func:`span_measure` of ``{gamma, D_1 gamma, D_2 gamma}`` and of those plus the
        third-order brackets.
    gait_level : ndarray of int
        Gait condition: 2 where ``gait_span2 >= tol``, 3 where third order is needed and
        reaches ``tol``, 4 otherwise; -1 invalid.
    degenerate : ndarray (k, 2)
        Points on the zero contour of ``det1`` (inside the valid region).
    degenerate_span1, degenerate_span2 : ndarray (k,)
        ``span1`` and ``span2`` evaluated at those points.
    gait_degenerate, gait_degenerate_span3 : ndarray
        The same for the zero contour of ``det(gamma, D_1 gamma, D_2 gamma)`` and the
        third-order span there.
    """

    theta1: NDArray
    theta2: NDArray
    valid: NDArray
    det1: NDArray
    span1: NDArray
    span2: NDArray
    level: NDArray
    gait_det: NDArray
    gait_span2: NDArray
    gait_span3: NDArray
    gait_level: NDArray
    degenerate: NDArray
    degenerate_span1: NDArray
    degenerate_span2: NDArray
    gait_degenerate: NDArray
    gait_degenerate_span3: NDArray
    tol: float
    length: float

    def summary(self) -> dict:
        """Fractions of the valid shapes at each level, and the worst spans at degenerate points."""
        v = self.valid
        n = max(int(v.sum()), 1)

        def frac(a, k):
            return float(np.sum((a == k) & v) / n)

        def worst(x):
            return float(np.min(x)) if np.size(x) else None

        return {
            "tolerance": self.tol,
            "length_scale": self.length,
            "valid_shapes": int(v.sum()),
            "fibre_first_bracket_fraction": frac(self.level, 1),
            "fibre_second_order_fraction": frac(self.level, 2),
            "fibre_not_spanned_fraction": frac(self.level, 3),
            "fibre_degenerate_points": int(len(self.degenerate)),
            "fibre_min_span1_at_degenerate": worst(self.degenerate_span1),
            "fibre_min_span2_at_degenerate": worst(self.degenerate_span2),
            "gait_second_order_fraction": frac(self.gait_level, 2),
            "gait_third_order_fraction": frac(self.gait_level, 3),
            "gait_not_spanned_fraction": frac(self.gait_level, 4),
            "gait_degenerate_points": int(len(self.gait_degenerate)),
            "gait_min_span3_at_degenerate": worst(self.gait_degenerate_span3),
        }


def _zero_contour(x: NDArray, y: NDArray, z: NDArray, valid: NDArray) -> NDArray:
    """Points of the zero contour of ``z[i, j]`` on the grid (x[i], y[j]), valid cells only."""
    import contourpy

    zz = np.ma.array(z, mask=~valid).T  # contourpy wants z[y, x]
    gen = contourpy.contour_generator(x, y, zz)
    lines = gen.lines(0.0)
    pts = [ln for ln in lines if len(ln)]
    return np.vstack(pts) if pts else np.zeros((0, 2))


def _det(cols: NDArray, length: float) -> NDArray:
    return np.linalg.det(normalized_columns(cols, length))


def _spans(e: dict[str, NDArray], length: float) -> dict[str, NDArray]:
    A = np.swapaxes(e["A"], -1, -2)  # (..., 2, 3)
    g = e["gamma"][..., None, :]
    c1 = np.concatenate([A, g], axis=-2)
    c2 = np.concatenate([c1, e["D"]], axis=-2)
    g2 = np.concatenate([g, e["D"]], axis=-2)
    DD = e["DD"].reshape(e["DD"].shape[:-3] + (4, 3))
    g3 = np.concatenate([g2, DD, e["GD"]], axis=-2)
    return {
        "det1": _det(c1, length),
        "span1": span_measure(c1, length),
        "span2": span_measure(c2, length),
        "gait_det": _det(g2, length),
        "gait_span2": span_measure(g2, length),
        "gait_span3": span_measure(g3, length),
    }


def controllability_map(
    model,
    theta1: ArrayLike,
    theta2: ArrayLike,
    valid: ArrayLike | None = None,
    length: float | None = None,
    tol: float = 0.05,
    source: str = "curvature",
) -> ControllabilityMap:
    """Check the fibre and gait rank conditions on the grid ``theta1 x theta2``.

    Parameters
    ----------
    model
        Surrogate (fast, vectorised) or swimmer.
    theta1, theta2
        Grid axes (radians).
    valid
        Boolean (n1, n2) mask of admissible shapes (default: all).
    length
        Length scale for the translation rows (default ``model.l`` if it exists, else 1).
    tol
        Threshold on :func:`span_measure` below which a set is treated as rank deficient.
    source
        See :func:`bracket_elements`.

    Examples
    --------
    >>> import numpy as np
    >>> from gaitopt import Swimmer
    >>> g = np.linspace(-0.6, 0.6, 3)
    >>> cm = controllability_map(Swimmer(hydrodynamics="decoupled"), g, g)
    >>> cm.level.shape
    (3, 3)
    """
    t1 = np.asarray(theta1, dtype=float)
    t2 = np.asarray(theta2, dtype=float)
    P = np.stack(np.meshgrid(t1, t2, indexing="ij"), axis=-1)
    v = np.ones(P.shape[:2], bool) if valid is None else np.asarray(valid, bool)
    if v.shape != P.shape[:2]:
        raise ValueError(f"valid has shape {v.shape}, the grid is {P.shape[:2]}")
    L = float(length if length is not None else getattr(model, "l", 1.0))
    s = _spans(bracket_elements(model, P, source), L)
    level = np.where(s["span1"] >= tol, 1, np.where(s["span2"] >= tol, 2, 3))
    gait_level = np.where(s["gait_span2"] >= tol, 2, np.where(s["gait_span3"] >= tol, 3, 4))
    level = np.where(v, level, -1)
    gait_level = np.where(v, gait_level, -1)

    def at(points: NDArray) -> dict[str, NDArray]:
        if len(points) == 0:
            return {k: np.zeros(0) for k in ("span1", "span2", "gait_span3")}
        return _spans(bracket_elements(model, points, source), L)

    deg = _zero_contour(t1, t2, s["det1"], v)
    gdeg = _zero_contour(t1, t2, s["gait_det"], v)
    sd, sg = at(deg), at(gdeg)
    return ControllabilityMap(
        theta1=t1,
        theta2=t2,
        valid=v,
        det1=s["det1"],
        span1=s["span1"],
        span2=s["span2"],
        level=level,
        gait_det=s["gait_det"],
        gait_span2=s["gait_span2"],
        gait_span3=s["gait_span3"],
        gait_level=gait_level,
        degenerate=deg,
        degenerate_span1=sd["span1"],
        degenerate_span2=sd["span2"],
        gait_degenerate=gdeg,
        gait_degenerate_span3=sg["gait_span3"],
        tol=float(tol),
        length=L,
    )
