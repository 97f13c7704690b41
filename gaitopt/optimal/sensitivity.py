"""Active constraints of a solved gait NLP and their multipliers as sensitivities of the optimal cost.

After a solve, IPOPT's multipliers (``lam_x`` of the variable bounds, ``lam_g`` of the
constraints, CasADi's sign convention: positive where an upper bound is active, negative at a
lower bound) give the first-order change of the optimal value with a bound: the NLP minimises
``f = J / S`` (``S``: :attr:`~gaitopt.optimal.nlp.GaitOCP.objective_scale`), and raising a bound
``b`` of a constraint with multiplier ``lam`` changes ``f*`` by ``-lam db``.  So

* ``dJ*/d theta_max = -S sum |lam_x|`` over the shape entries (the box ``-theta_max <= theta_i <=
  theta_max``: both sides move out with ``theta_max``; entries fixed by ``gait.start`` excluded);
* ``dJ*/d clearance = -S (1 + gait.clearance_safety) sum lam_g`` over the distance rows (they come
  last, after :attr:`~gaitopt.optimal.nlp.GaitOCP.n_core`; their lower bound is
  ``clearance (1 + clearance_safety)``, plus a fixed offset after a refinement);
* ``dJ*/d rate_max = -S sum |lam|`` over the rate bounds (rows ``rate_rows`` for ``path`` and
  ``energy``, the ``theta'`` variable bounds for ``torque``).

``J`` is :attr:`Solution.objective` (for ``objective = "efficiency"`` that is ``-eta``).  A bound
is reported active at the points where it holds to :data:`ACTIVE_TOL` (relative to its value);
tests/optimal/test_sensitivity.py checks the sensitivity against re-solves at ``theta_max +- delta``;
:func:`gaitopt.optimal.solution.describe_active` is its line in the summary.
"""

from __future__ import annotations

import numpy as np

from gaitopt.optimal.feasibility import clearance_point_times
from gaitopt.optimal.problem import joint_bounds

#: a bound is active where it holds to this fraction of its value
ACTIVE_TOL = 1e-6


def _groups(times, labels) -> list[dict]:
    """Active points grouped by label (joint and side, or link pair): count and time range."""
    out: dict = {}
    for t, lab in zip(times, labels):
        g = out.setdefault(lab, {"where": lab, "points": 0, "t_min": float(t), "t_max": float(t)})
        g["points"] += 1
        g["t_min"], g["t_max"] = min(g["t_min"], float(t)), max(g["t_max"], float(t))
    return list(out.values())


def _box(ocp, raw: dict) -> dict:
    """The shape box ``|theta_i| <= theta_max``: active points and ``dJ/d theta_max``."""
    g = ocp.problem.gait
    w, lam = np.asarray(raw["w"], dtype=float), np.asarray(raw["lam_x"], dtype=float)
    idx = ocp.index[:, :, 0:2]
    free = (ocp.lbx[idx] < ocp.ubx[idx])  # gait.start fixes theta(0)
    th, lm = w[idx], lam[idx]
    bound = joint_bounds(g, 2)  # one per joint (gait.theta_max as a list) or theta_max for both
    active = free & (np.abs(th) >= bound * (1.0 - ACTIVE_TOL))
    t = np.broadcast_to(ocp.times()[:, :, None], th.shape)
    name = "theta_max" if g.joint_max is None else "theta_max[{}]"
    labels = [f"theta{j + 1} = {'+' if s > 0 else '-'}{name.format(j + 1)}" for j, s in zip(np.nonzero(active)[2], th[active])]
    per_joint = [float(-ocp.objective_scale * np.sum(np.abs(lm[..., j][free[..., j]]))) for j in range(2)]
    out = {"value": g.theta_max if g.joint_max is None else list(g.joint_max), "active": bool(active.any()),
           "where": _groups(t[active], labels), "d_objective": float(sum(per_joint))}
    if g.joint_max is not None:  # d J / d theta_max[k], each joint's bound on its own
        out["d_objective_per_joint"] = per_joint
    return out


def _rate(ocp, raw: dict) -> dict | None:
    """The joint-rate bound ``|theta_i'| <= rate_max`` (None without one)."""
    rate_max = ocp.rate_max  # gait.rate_max, or the efficiency's max_step per interval
    if rate_max is None:
        return None
    if ocp.order == 1:  # rows of u = theta' at the collocation points, column-major (joint, point)
        lo, hi = ocp.rate_rows
        val = np.asarray(raw["g"], dtype=float)[lo:hi]
        lm = np.asarray(raw["lam_g"], dtype=float)[lo:hi]
        t = np.repeat(ocp.times()[:, 1:].reshape(-1), 2)
        joint = np.tile([0, 1], t.size // 2)
    else:  # theta' is a state with variable bounds
        idx = ocp.index[:, :, 2:4]
        val, lm = np.asarray(raw["w"], dtype=float)[idx].reshape(-1), np.asarray(raw["lam_x"], dtype=float)[idx].reshape(-1)
        t = np.repeat(ocp.times().reshape(-1), 2)
        joint = np.tile([0, 1], t.size // 2)
    active = np.abs(val) >= rate_max * (1.0 - ACTIVE_TOL)
    labels = [f"theta{j + 1}' = {'+' if v > 0 else '-'}rate_max" for j, v in zip(joint[active], val[active])]
    return {"value": rate_max, "active": bool(active.any()), "where": _groups(t[active], labels),
            "d_objective": float(-ocp.objective_scale * np.sum(np.abs(lm)))}


def _clearance(ocp, raw: dict) -> dict:
    """The clearance rows ``d_pq(theta) >= clearance (1 + safety)``: active points, pairs, ``dJ/d clearance``."""
    problem = ocp.problem
    rows = slice(ocp.n_core, None)
    gval = np.asarray(raw["g"], dtype=float)[rows]
    lm = np.asarray(raw["lam_g"], dtype=float)[rows]
    lb = np.asarray(ocp.lbg, dtype=float)[rows]
    pairs = problem.swimmer.link_pairs()
    active = gval - lb <= ACTIVE_TOL * max(float(problem.swimmer.clearance), 1e-12)
    t = np.repeat(clearance_point_times(ocp), len(pairs))
    pair = np.tile(np.arange(len(pairs)), t.size // len(pairs))
    labels = [f"links {pairs[k][0]}-{pairs[k][1]}" for k in pair[active]]
    scale = 1.0 + problem.gait.clearance_safety
    return {"value": float(problem.swimmer.clearance), "active": bool(active.any()), "where": _groups(t[active], labels),
            "d_objective": float(-ocp.objective_scale * scale * np.sum(lm))}


def active_constraints(ocp, raw: dict) -> dict:
    """Which bounds are active at a solution and the optimal cost's sensitivity to each.

    Parameters
    ----------
    ocp
        The :class:`~gaitopt.optimal.nlp.GaitOCP` that produced ``raw``.
    raw
        Its :meth:`~gaitopt.optimal.nlp.GaitOCP.solve_raw` result (``w``, ``g``, ``lam_x``, ``lam_g``).

    Returns
    -------
    dict
        ``theta_max``, ``clearance`` and ``rate_max`` (None without a rate bound), each with
        ``value``, ``active``, ``where`` (groups of active points: ``where``, ``points``,
        ``t_min``, ``t_max``) and ``d_objective`` (``dJ*/d value``, first order).

    Examples
    --------
    >>> active_constraints(ocp, raw)["theta_max"]["active"]  # doctest: +SKIP
    True
    """
    return {"theta_max": _box(ocp, raw), "rate_max": _rate(ocp, raw), "clearance": _clearance(ocp, raw),
            "sensitivity_of": "the objective J as reported (efficiency: J = -eta)"}
