"""Gait costs: path effort, kinetic energy and joint torque, for numpy samples and CasADi symbols.

With the shape ``theta`` (2), its rate ``v = theta'`` and acceleration ``a = theta''``, and the
reduced metric ``M_r(theta)`` (kinetic energy of body + fluid at zero impulse,
``T = 1/2 v^T M_r v``; see :mod:`gaitopt.physics.swimmer`):

* ``path``   ``J = int_0^T |v|^2 dt``, the squared length of the shape path in a flat metric;
* ``energy`` ``J = int_0^T v^T M_r(theta) v dt`` (twice the time integral of the kinetic energy);
* ``torque`` ``J = int_0^T |tau|^2 dt`` with the joint torques of the reduced Lagrangian
  ``L = 1/2 v^T M_r(theta) v`` (no potential; at zero impulse the shape dynamics are those of
  this Lagrangian).  Euler-Lagrange, ``tau = d/dt dL/dv - dL/dtheta``, gives

      tau_i = sum_j M_ij a_j + sum_jk Gamma_ijk v_j v_k,
      Gamma_ijk = 1/2 (dM_ij/dtheta_k + dM_ik/dtheta_j - dM_jk/dtheta_i)

  (Christoffel symbols of the first kind of ``M_r``).

The formulas below are written with scalar arithmetic only, so the same code evaluates numpy
arrays (vectorised over samples) and CasADi ``SX`` scalars inside :mod:`gaitopt.optimal.nlp`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import simpson

#: objectives and whether their integrand needs the acceleration theta''
NEEDS_ACCELERATION = {"path": False, "energy": False, "torque": True}
#: objectives whose integrand needs the metric M_r (and its derivatives, for torque)
NEEDS_METRIC = {"path": False, "energy": True, "torque": True}


def torques(M, dM, v, a) -> list:
    """Joint torques ``tau_i = M_ij a_j + Gamma_ijk v_j v_k`` of ``L = 1/2 v^T M v``.

    Parameters
    ----------
    M
        Nested 2x2 list ``M[i][j]`` of the metric entries (scalars or arrays).
    dM
        ``dM[k][i][j] = dM_ij / dtheta_k``.
    v, a
        Rates and accelerations ``[v_1, v_2]``, ``[a_1, a_2]``.

    Examples
    --------
    >>> M = [[2.0, 0.0], [0.0, 1.0]]; dM = [[[0.0, 0.0], [0.0, 0.0]]] * 2
    >>> torques(M, dM, [1.0, 1.0], [0.5, 3.0])
    [1.0, 3.0]
    """
    out = []
    for i in range(2):
        tau = M[i][0] * a[0] + M[i][1] * a[1]
        for j in range(2):
            for k in range(2):
                gamma = 0.5 * (dM[k][i][j] + dM[j][i][k] - dM[i][j][k])
                tau = tau + gamma * v[j] * v[k]
        out.append(tau)
    return out


def integrand(objective: str, v, a=None, M=None, dM=None):
    """The running cost ``L`` of ``objective`` (``J = int L dt``) from scalar components.

    ``v``, ``a``: ``[v_1, v_2]``, ``[a_1, a_2]``; ``M``: nested 2x2; ``dM[k]``: nested 2x2.

    Examples
    --------
    >>> integrand("path", [3.0, 4.0])
    25.0
    >>> integrand("energy", [1.0, 2.0], M=[[1.0, 0.5], [0.5, 2.0]])
    11.0
    """
    if objective == "path":
        return v[0] * v[0] + v[1] * v[1]
    if objective == "energy":
        return M[0][0] * v[0] * v[0] + 2.0 * M[0][1] * v[0] * v[1] + M[1][1] * v[1] * v[1]
    if objective == "torque":
        tau = torques(M, dM, v, a)
        return tau[0] * tau[0] + tau[1] * tau[1]
    raise ValueError(f"unknown objective {objective!r}")


def _nested(m: NDArray) -> list:
    return [[m[..., 0, 0], m[..., 0, 1]], [m[..., 1, 0], m[..., 1, 1]]]


def gait_costs(
    t: ArrayLike, theta: ArrayLike, dtheta: ArrayLike, surrogate, ddtheta: ArrayLike | None = None
) -> dict[str, float]:
    """All three objectives of a sampled gait, by Simpson's rule on the samples.

    Parameters
    ----------
    t
        Sample times (increasing), shape (n,).
    theta, dtheta
        Shapes and shape rates, shape (n, 2).
    surrogate
        Anything with ``.metric(theta)`` and ``.metric_derivative(theta, wrt)``
        (a :class:`~gaitopt.surrogate.splines.Surrogate`).
    ddtheta
        Accelerations (n, 2); default: ``numpy.gradient`` of ``dtheta`` (second order).

    Returns
    -------
    dict
        ``{"path": ..., "energy": ..., "torque": ...}``.

    Examples
    --------
    >>> class Flat:  # unit metric: energy equals path effort, torque = int |theta''|^2
    ...     def metric(self, th): return np.broadcast_to(np.eye(2), th.shape[:-1] + (2, 2))
    ...     def metric_derivative(self, th, wrt): return np.zeros(th.shape[:-1] + (2, 2))
    >>> t = np.linspace(0, 2 * np.pi, 401)
    >>> th = np.c_[np.cos(t), np.sin(t)]; dth = np.c_[-np.sin(t), np.cos(t)]
    >>> {k: round(v, 6) for k, v in gait_costs(t, th, dth, Flat(), ddtheta=-th).items()}
    {'path': 6.283185, 'energy': 6.283185, 'torque': 6.283185}
    """
    t = np.asarray(t, dtype=float)
    th = np.asarray(theta, dtype=float)
    v = np.asarray(dtheta, dtype=float)
    a = np.gradient(v, t, axis=0, edge_order=2) if ddtheta is None else np.asarray(ddtheta, dtype=float)
    M = _nested(np.asarray(surrogate.metric(th)))
    dM = [_nested(np.asarray(surrogate.metric_derivative(th, k))) for k in range(2)]
    vv, aa = [v[:, 0], v[:, 1]], [a[:, 0], a[:, 1]]
    return {name: float(simpson(integrand(name, vv, aa, M, dM), x=t)) for name in ("path", "energy", "torque")}
