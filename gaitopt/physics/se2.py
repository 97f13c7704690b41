"""SE(2) machinery: poses s = (x, y, beta), twists xi = (u, v, omega), Ad, bracket, exp.

Conventions (fixed project wide):

* a twist ``xi = (u, v, omega)`` is a body velocity in the body's own frame;
* a pose ``s = (x, y, beta)`` places a frame in its parent frame;
* the reconstruction equation is ``s' = s xi`` (paper eq. 2.10/2.11 with ``xi = -A(theta) theta'``),
  i.e. ``x' = cos(beta) u - sin(beta) v``, ``y' = sin(beta) u + cos(beta) v``, ``beta' = omega``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

J = np.array([[0.0, -1.0], [1.0, 0.0]])


def bracket(xi1: ArrayLike, xi2: ArrayLike) -> NDArray:
    """se(2) Lie bracket (matrix commutator) of twists in (u, v, omega) order.

    ``[(v1, w1), (v2, w2)] = (w1 J v2 - w2 J v1, 0)``, vectorised over leading axes.

    Examples
    --------
    >>> bracket([1.0, 0.0, 0.0], [0.0, 0.0, 1.0])
    array([ 0., -1.,  0.])
    """
    a = np.asarray(xi1, dtype=float)
    b = np.asarray(xi2, dtype=float)
    out = np.zeros(np.broadcast_shapes(a.shape, b.shape))
    # J v = (-v_y, v_x)
    out[..., 0] = a[..., 2] * (-b[..., 1]) - b[..., 2] * (-a[..., 1])
    out[..., 1] = a[..., 2] * b[..., 0] - b[..., 2] * a[..., 0]
    return out


def adjoint(pose: ArrayLike) -> NDArray:
    """Ad_g as a 3x3 matrix acting on twists (u, v, omega): ``[[R, (y, -x)], [0, 0, 1]]``."""
    x, y, beta = np.asarray(pose, dtype=float)
    c, s = np.cos(beta), np.sin(beta)
    return np.array([[c, -s, y], [s, c, -x], [0.0, 0.0, 1.0]])


def inverse(pose: ArrayLike) -> NDArray:
    """Inverse pose g^-1."""
    x, y, beta = np.asarray(pose, dtype=float)
    c, s = np.cos(beta), np.sin(beta)
    return np.array([-(c * x + s * y), s * x - c * y, -beta])


def compose(g1: ArrayLike, g2: ArrayLike) -> NDArray:
    """Group product g1 g2 (place g2, given in g1's frame, in g1's parent frame)."""
    x1, y1, b1 = np.asarray(g1, dtype=float)
    x2, y2, b2 = np.asarray(g2, dtype=float)
    c, s = np.cos(b1), np.sin(b1)
    return np.array([x1 + c * x2 - s * y2, y1 + s * x2 + c * y2, b1 + b2])


def exp(xi: ArrayLike) -> NDArray:
    """Exponential map se(2) -> SE(2): the pose reached from e by ``s' = s xi`` in unit time.

    Paper eq. (4.4) ``beta = omega``; the translation is the one that matches our
    reconstruction equation ``s' = s xi`` (counterclockwise beta).  The paper's printed
    (4.5) has the opposite sign on the cross terms (a clockwise convention); only (4.4) is used
    in the paper, so nothing downstream depends on that difference.  Vectorised over leading
    axes (twists ``(..., 3)``).

    Examples
    --------
    >>> (exp([[1.0, 0.0, 0.0], [0.0, 0.0, np.pi]]).round(10) + 0.0).tolist()
    [[1.0, 0.0, 0.0], [0.0, 0.0, 3.1415926536]]
    """
    xi = np.asarray(xi, dtype=float)
    u, v, w = xi[..., 0], xi[..., 1], xi[..., 2]
    small = np.abs(w) < 1e-12
    ws = np.where(small, 1.0, w)
    a = np.where(small, 1.0, np.sin(ws) / ws)  # sin(w)/w
    b = np.where(small, 0.5 * w, 2.0 * np.sin(0.5 * ws) ** 2 / ws)  # (1 - cos(w))/w without cancellation
    return np.stack([a * u - b * v, b * u + a * v, w], axis=-1)


def log(pose: ArrayLike) -> NDArray:
    """Logarithm SE(2) -> se(2) (principal branch, |beta| < pi); inverse of :func:`exp`."""
    x, y, w = np.asarray(pose, dtype=float)
    if abs(w) < 1e-12:
        return np.array([x + 0.5 * w * y, y - 0.5 * w * x, w])
    half = 0.5 * w
    cot = half / np.tan(half)
    return np.array([cot * x + half * y, -half * x + cot * y, w])




# ---------------------------------------------------------------------------------------------
# the local connection: body velocity, reconstruction and curvature, written once
# ---------------------------------------------------------------------------------------------
def trig(x):
    """``(cos, sin)`` of the array library that ``x`` belongs to (CasADi symbols or numpy).

    Examples
    --------
    >>> trig(0.5)[0] is np.cos
    True
    """
    if type(x).__module__.startswith("casadi"):
        import casadi as ca

        return ca.cos, ca.sin
    return np.cos, np.sin


def body_velocity(A, dtheta) -> list:
    """Body velocity ``xi = -A(theta) theta'`` (eq. 2.9) in scalar arithmetic.

    Parameters
    ----------
    A
        Nested 3 x n list ``A[i][j]`` (row ``i`` in ``u, v, omega``, column ``j`` a joint angle)
        of numbers, numpy arrays or CasADi expressions of one common shape.
    dtheta
        ``[theta1', ..., thetan']`` of the same kind.

    Returns
    -------
    list
        ``[u, v, omega]``.

    Examples
    --------
    >>> body_velocity([[1.0, 0.0], [0.0, 2.0], [0.5, 0.5]], [1.0, 2.0])
    [-1.0, -4.0, -1.5]
    """
    out = []
    for row in A:
        acc = row[0] * dtheta[0]
        for a, d in zip(row[1:], dtheta[1:]):
            acc = acc + a * d
        out.append(-acc)
    return out


def rotate(beta, x, y) -> list:
    """The plane vector ``(x, y)`` rotated by ``beta``, ``R(beta) (x, y)``, in scalar arithmetic
    (numpy arrays or CasADi expressions).

    Examples
    --------
    >>> [round(float(c), 12) for c in rotate(np.pi / 2, 1.0, 0.0)]
    [0.0, 1.0]
    """
    cos, sin = trig(beta)
    c, s = cos(beta), sin(beta)
    return [c * x - s * y, s * x + c * y]


def reconstruction(beta, xi) -> list:
    """Pose rate of ``s' = s xi`` (eqs. 2.10, 2.11) from the heading and body velocity components.

    ``x' = cos(beta) u - sin(beta) v``, ``y' = sin(beta) u + cos(beta) v``, ``beta' = omega``,
    in scalar arithmetic so that numpy arrays and CasADi expressions both work.

    Examples
    --------
    >>> [round(float(c), 12) for c in reconstruction(np.pi / 2, [1.0, 0.0, 0.3])]
    [0.0, 1.0, 0.3]
    """
    u, v, w = xi
    return [*rotate(beta, u, v), w]


def pose_rate(pose: ArrayLike, xi: ArrayLike) -> NDArray:
    """Right-trivialised reconstruction ``s' = s xi`` in coordinates (x, y, beta), vectorised.

    Examples
    --------
    >>> pose_rate([0.0, 0.0, np.pi], [1.0, 0.0, 0.0]).round(12).tolist()
    [-1.0, 0.0, 0.0]
    """
    beta = np.asarray(pose, dtype=float)[..., 2]
    return np.stack(reconstruction(beta, list(np.moveaxis(np.asarray(xi, dtype=float), -1, 0))), axis=-1)


def curvature(A: ArrayLike, dA1: ArrayLike, dA2: ArrayLike) -> NDArray:
    """Curvature of a local connection, ``gamma = dA_2/dth1 - dA_1/dth2 - [A_1, A_2]`` (eq. 4.2).

    Parameters
    ----------
    A
        Connection ``(..., 3, 2)`` (rows ``u, v, omega``; columns ``theta1, theta2``).
    dA1, dA2
        Its derivatives with respect to ``theta1`` and ``theta2``, same shape.

    Returns
    -------
    ndarray
        ``(..., 3)``.

    Examples
    --------
    >>> A = np.zeros((3, 2)); A[0, 0] = 1.0; A[2, 1] = 1.0   # A_1 = (1, 0, 0), A_2 = (0, 0, 1)
    >>> curvature(A, np.zeros((3, 2)), np.zeros((3, 2))).tolist()   # -[A_1, A_2]
    [0.0, 1.0, 0.0]
    """
    A, dA1, dA2 = (np.asarray(x, dtype=float) for x in (A, dA1, dA2))
    return dA1[..., :, 1] - dA2[..., :, 0] - bracket(A[..., :, 0], A[..., :, 1])
