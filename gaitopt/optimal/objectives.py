"""Gait costs: path effort, kinetic energy and joint torque, for numpy samples and CasADi symbols.

With the shape ``theta`` (n joint angles; 2 for the paper's bodies), its rate ``v = theta'`` and acceleration ``a = theta''``, and the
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
        Nested n x n list ``M[i][j]`` of the metric entries (scalars or arrays), n joint angles.
    dM
        ``dM[k][i][j] = dM_ij / dtheta_k``.
    v, a
        Rates and accelerations ``[v_1, ..., v_n]``, ``[a_1, ..., a_n]``.

    Examples
    --------
    >>> M = [[2.0, 0.0], [0.0, 1.0]]; dM = [[[0.0, 0.0], [0.0, 0.0]]] * 2
    >>> torques(M, dM, [1.0, 1.0], [0.5, 3.0])
    [1.0, 3.0]
    """
    n = len(v)
    out = []
    for i in range(n):
        tau = M[i][0] * a[0]
        for j in range(1, n):
            tau = tau + M[i][j] * a[j]
        for j in range(n):
            for k in range(n):
                gamma = 0.5 * (dM[k][i][j] + dM[j][i][k] - dM[i][j][k])
                tau = tau + gamma * v[j] * v[k]
        out.append(tau)
    return out


def integrand(objective: str, v, a=None, M=None, dM=None):
    """The running cost ``L`` of ``objective`` (``J = int L dt``) from scalar components.

    ``v``, ``a``: ``[v_1, ..., v_n]``, ``[a_1, ..., a_n]``; ``M``: nested n x n; ``dM[k]``: nested n x n.

    Examples
    --------
    >>> integrand("path", [3.0, 4.0])
    25.0
    >>> integrand("energy", [1.0, 2.0], M=[[1.0, 0.5], [0.5, 2.0]])
    11.0
    """
    n = len(v)
    if objective == "path":
        return _sum([v[i] * v[i] for i in range(n)])
    if objective == "energy":  # sum_i M_ii v_i^2 + 2 sum_{i<j} M_ij v_i v_j
        return _sum([(M[i][j] if i == j else 2.0 * M[i][j]) * v[i] * v[j] for i in range(n) for j in range(i, n)])
    if objective == "torque":
        return _sum([tau * tau for tau in torques(M, dM, v, a)])
    raise ValueError(f"unknown objective {objective!r}")


def _sum(terms: list):
    """``terms[0] + terms[1] + ...`` left to right (numpy arrays or CasADi scalars)."""
    out = terms[0]
    for term in terms[1:]:
        out = out + term
    return out


def _nested(m: NDArray) -> list:
    n = m.shape[-1]
    return [[m[..., i, j] for j in range(n)] for i in range(n)]


def gait_costs(
    t: ArrayLike, theta: ArrayLike, dtheta: ArrayLike, surrogate, ddtheta: ArrayLike | None = None
) -> dict[str, float]:
    """All three objectives of a sampled gait, by Simpson's rule on the samples.

    Parameters
    ----------
    t
        Sample times (increasing), shape (n,).
    theta, dtheta
        Shapes and shape rates, shape (n, k) for k joint angles.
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
    n = th.shape[-1]
    dM = [_nested(np.asarray(surrogate.metric_derivative(th, k))) for k in range(n)]
    vv, aa = [v[:, i] for i in range(n)], [a[:, i] for i in range(n)]
    return {name: float(simpson(integrand(name, vv, aa, M, dM), x=t)) for name in ("path", "energy", "torque")}


#: units of the costs: lengths in the body's length unit L (that of ``swimmer.semi_major``), time in
#: the gait's unit (that of ``gait.period``), fluid density rho (mass per L^2: a planar fluid); the
#: reduced metric M_r is a moment of inertia, rho L^4, and a torque is rho L^4 / time^2
UNITS = {"path": "rad^2/time", "energy": "rho L^4 rad^2/time", "torque": "(rho L^4)^2 rad^2/time^3"}

#: the normalised costs: period-independent and dimensionless, with the gait frequency w = 2 pi / T,
#: the links' mass m (neutrally buoyant: rho times their area) and the straight body's length L_b
NORMALISED = {
    "path": "T J / (2 pi)^2 = mean |theta'|^2 / w^2 (rad^2; a circle of radius r in the shape plane gives r^2)",
    "energy": "T J / ((2 pi)^2 m L_b^2) = mean kinetic energy / (1/2 m L_b^2 w^2)",
    "torque": "T^3 J / ((2 pi)^4 m^2 L_b^4) = mean |tau|^2 / (m L_b^2 w^2)^2",
}


def body_scales(swimmer) -> tuple[float, float] | None:
    """``(m, L_b)``: the links' total mass (``rho pi a b`` each) and the straight body's tip-to-tip length.

    Examples
    --------
    >>> from gaitopt.physics.swimmer import Swimmer
    >>> m, L = body_scales(Swimmer())
    >>> round(m, 4), L
    (376.9911, 128.0)
    >>> from gaitopt.physics.chain import Chain
    >>> round(body_scales(Chain.equal(4, semi_major=14.5, frame="link:1"))[1], 9)  # 8 a + 6 gaps of 2
    128.0
    """
    try:  # the straight shape (every link along the frame's x axis, in any body frame)
        links = swimmer.ellipses(np.zeros(getattr(swimmer, "n_shape", 2)))
        mass = sum(float(swimmer.rho) * np.pi * e.a * e.b for e in links)
        length = max(e.center[0] + e.a for e in links) - min(e.center[0] - e.a for e in links)
    except (AttributeError, TypeError, ValueError):
        return None
    return mass, float(length)


def normalised_cost(name: str, value: float, period: float, swimmer) -> float | None:
    """The period-independent, dimensionless form of a cost (:data:`NORMALISED`); None without body scales.

    Examples
    --------
    >>> from gaitopt.physics.swimmer import Swimmer
    >>> round(normalised_cost("path", 2 * np.pi, 2 * np.pi, Swimmer()), 12)  # unit circle at one cycle per 2 pi
    1.0
    """
    w2 = (2.0 * np.pi / period) ** 2
    if name == "path":
        return float(value / (period * w2))
    scales = body_scales(swimmer)
    if scales is None:
        return None
    ref = scales[0] * scales[1] ** 2 * w2  # m L_b^2 w^2: an energy (and a torque)
    return float(value / (period * ref)) if name == "energy" else float(value / (period * ref * ref))


def cost_report(costs: dict[str, float], period: float, swimmer) -> dict[str, dict]:
    """Each cost with its unit and its normalised form (:data:`UNITS`, :data:`NORMALISED`).

    Examples
    --------
    >>> from gaitopt.physics.swimmer import Swimmer
    >>> r = cost_report({"path": 2 * np.pi}, 2 * np.pi, Swimmer())["path"]
    >>> r["unit"], round(r["normalised"], 9)
    ('rad^2/time', 1.0)
    """
    return {name: {"value": float(v), "unit": UNITS[name], "normalised": normalised_cost(name, v, period, swimmer),
                   "normalised_as": NORMALISED[name]} for name, v in costs.items()}
