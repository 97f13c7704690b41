"""Feasibility of a solved gait: the exact clearance between the NLP's points, refinement, and reachability of the target.

The NLP imposes the clearance with the smooth pair-distance splines at its own points only
(:mod:`gaitopt.optimal.nlp`).  Two things can then leave links closer than the clearance while
IPOPT reports success: the shape polynomial dips into the clearance *between* the points (when
the gait moves fast, several radians per interval as for an unreachable target, it can pass right
through shapes where links overlap), and the distance spline itself can overstate the exact gap
*at* a point (where the pair distance is steep or kinked and the table grid is coarse).

:func:`exact_gap` measures the exact gap (exact ellipse distances,
:meth:`gaitopt.physics.swimmer.Swimmer.min_distances`) on a grid much finer than the points.
:func:`enforce_clearance` re-solves, warm-started, with more clearance points per interval
(:data:`FIRST_POINTS`, doubled each round) and, at every clearance point, the lower bound raised
by the spline's overstatement there (:func:`spline_offsets`, measured on the previous solution: a
modifier correction of the constraint), until the exact gap holds, in at most :data:`ROUNDS`
rounds.  It records the outcome in ``Solution.feasibility`` (with the reason when it does not
hold).  :func:`reachable` bisects for the largest fraction of the target the same bounds allow,
and :func:`limiting_bounds` names the bounds active there.

This module does not import :mod:`gaitopt.optimal.multistart` (which calls it): the function that
turns a raw NLP result into a :class:`Solution` (``multistart.solution_from_raw``) is passed in.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from gaitopt.optimal.nlp import GaitOCP
from gaitopt.optimal.problem import Target
from gaitopt.optimal.solution import Solution

#: exact-gap samples per collocation interval
CHECK_PER_INTERVAL = 32
#: re-solves with denser clearance points at most
ROUNDS = 3
#: clearance points per interval of the first refinement round (doubled each round)
FIRST_POINTS = 2
#: bisection steps of :func:`reachable` (the largest reachable fraction to 2**-steps)
REACH_STEPS = 4
#: largest uniform rise of the NLP clearance (for the dip left between the clearance points), as a fraction of it
MAX_MARGIN = 0.02
#: ``to_solution(ocp, raw, target, label) -> Solution``: ``multistart.solution_from_raw``
ToSolution = Callable[..., Solution]


def exact_gap(sol: Solution, per_interval: int = CHECK_PER_INTERVAL) -> tuple[float, float]:
    """The smallest exact link gap of the solution's shape path and its time, on ``per_interval`` samples per interval.

    Examples
    --------
    >>> gap, t = exact_gap(sol)  # doctest: +SKIP
    """
    tr = sol.trajectory
    t = np.linspace(0.0, tr.T, tr.N * per_interval + 1)
    d = sol.problem.swimmer.min_distances(tr.theta(t))
    k = int(np.argmin(d))
    return float(d[k]), float(t[k])


def required_gap(problem) -> float:
    """The gap the verification accepts: ``clearance (1 - verify.clearance_tol)``."""
    return float(problem.swimmer.clearance) * (1.0 - problem.verify.clearance_tol)


def clearance_point_times(ocp: GaitOCP) -> NDArray:
    """Times of the OCP's distance-constraint points, in its row order: every point, then the extra clearance points.

    Examples
    --------
    >>> clearance_point_times(ocp).shape  # doctest: +SKIP
    (248,)
    """
    t = [ocp.times().reshape(-1)]
    m = ocp.clearance_points
    if m:
        t.append(((np.arange(ocp.N)[:, None] + (np.arange(m)[None, :] + 0.5) / m) * ocp.h).reshape(-1))
    return np.concatenate(t)


def spline_offsets(ocp: GaitOCP, sol: Solution) -> NDArray:
    """How much the distance splines overstate the exact pair distances at ``sol``'s shapes at the OCP's clearance points.

    One value per distance row (point-major, pairs in ``swimmer.link_pairs()`` order), >= 0:
    raising each row's lower bound by it makes the constraint hold for the exact distance at
    those shapes.

    Examples
    --------
    >>> float(spline_offsets(ocp, sol).max()) >= 0.0  # doctest: +SKIP
    True
    """
    th = sol.trajectory.theta(clearance_point_times(ocp))
    err = np.asarray(ocp.surrogate.distances(th)) - sol.problem.swimmer.link_distances(th)
    return np.maximum(err, 0.0).reshape(-1)


def _resolve(sol: Solution, points: int, to_solution: ToSolution, target: Target | None = None,
             margin: float = 0.0) -> Solution:
    """Solve again from ``sol`` (its NLP vector) with ``points`` clearance points per interval, the spline
    offsets of ``sol`` and the NLP clearance raised by ``margin``."""
    ocp = GaitOCP(sol.problem, sol.surrogate)
    ocp.clearance_points = int(points)
    ocp.build()
    offsets = spline_offsets(ocp, sol)
    if offsets.size != ocp.lbg.size - ocp.n_core:  # the distance rows come last (GaitOCP._sx_problem)
        raise RuntimeError(f"{offsets.size} clearance rows expected, the NLP has {ocp.lbg.size - ocp.n_core}")
    ocp.lbg = np.array(ocp.lbg, dtype=float)
    ocp.lbg[ocp.n_core:] += offsets + margin
    target = sol.target if target is None else target
    raw = ocp.solve_raw(np.asarray(sol.nlp_vector, dtype=float), ocp.parameters(target))
    out = to_solution(ocp, raw, target, label=f"{sol.label}, {points} clearance points per interval")
    out.local_minima, out.starts, out.best_start = sol.local_minima, sol.starts, sol.best_start
    out.log = f"{sol.log}===== refinement: {points} clearance points per interval: {raw['status']} =====\n{raw['log']}\n"
    out.timings = {**sol.timings, "refine_s": sol.timings.get("refine_s", 0.0) + raw["solve_s"] + ocp.timings["build_s"]}
    out.refinement = {"clearance_points": int(points), "largest_offset": float(offsets.max(initial=0.0)), "margin": margin}
    return out


def _record(sol: Solution, rounds: int, reason: str | None) -> Solution:
    gap, t = exact_gap(sol)
    sol.feasibility = {
        "exact_gap": gap, "at_t": t, "required": required_gap(sol.problem), "held": reason is None,
        "rounds": rounds, "clearance_points": getattr(sol, "refinement", {}).get("clearance_points", 0),
        "reason": reason,
    }
    return sol


def enforce_clearance(sol: Solution, to_solution: ToSolution, rounds: int = ROUNDS,
                      say: Callable[[str], None] | None = None) -> Solution:
    """``sol``, or a re-solve of it whose exact gap holds between the NLP's points (at most ``rounds`` re-solves).

    Each round doubles the clearance points per interval (from :data:`FIRST_POINTS`), raises
    every distance row's lower bound by the spline's overstatement there (:func:`spline_offsets`)
    and the NLP clearance by 1.5 times the shortfall left (in all at most :data:`MAX_MARGIN` of
    the clearance).  It stops early when links overlap and a round did not halve the shortfall.
    Returns the last converged solution with ``feasibility`` set: ``held``, the exact gap and
    its time, and the ``reason`` when it does not hold (``"overlap"``: links still overlap, or
    ``"not converged"``: a re-solve failed, both typical of an unreachable target; ``"dip"``: a
    small dip remains, see :func:`clearance_hint`).  A solution that did not converge is
    returned as it is, ``feasibility`` None.

    Examples
    --------
    >>> sol = enforce_clearance(sol, solution_from_raw)  # doctest: +SKIP
    >>> sol.feasibility["held"]  # doctest: +SKIP
    True
    """
    if not sol.success:
        return sol
    say = say or (lambda line: None)
    need = required_gap(sol.problem)
    gap, t = exact_gap(sol)
    points = getattr(sol, "refinement", {}).get("clearance_points", 0)
    margin = getattr(sol, "refinement", {}).get("margin", 0.0)
    k = 0
    while gap < need and k < rounds:
        points, k = max(FIRST_POINTS, 2 * points), k + 1
        margin = min(margin + 1.5 * (need - gap), MAX_MARGIN * need)
        say(f"exact link gap {gap:.4g} < {need:.4g} at t = {t:.4g} (the NLP imposes it with the distance splines at its "
            f"points only): re-solving with {points} clearance points per interval and the splines' error corrected")
        trial = _resolve(sol, points, to_solution, margin=margin)
        if not trial.success:
            say(f"the re-solve did not converge ({trial.status}); keeping the previous gait")
            return _record(sol, k, "not converged")
        before, sol = gap, trial
        gap, t = exact_gap(sol)
        if gap < 0.0 and need - gap > 0.5 * (need - before):  # not converging: links still overlap
            break
    return _record(sol, k, None if gap >= need else ("overlap" if gap < 0.0 else "dip"))


def reachable(sol: Solution, to_solution: ToSolution, steps: int = REACH_STEPS) -> tuple[float, Solution | None]:
    """The largest fraction ``f`` of the target found reachable (exact gap held) and its solution.

    Bisection on ``f`` in ``[0, 1]`` (``steps`` steps, each one warm-started solve with the
    clearance points and margin of ``sol``, at least :data:`FIRST_POINTS` points per interval,
    refined by :func:`enforce_clearance`, which stops early where links keep overlapping);
    ``(0.0, None)`` when none was found.  Local solves from one gait: the fraction is a lower
    bound of the largest reachable one.

    Examples
    --------
    >>> f, best = reachable(sol, solution_from_raw)  # doctest: +SKIP
    """
    need = required_gap(sol.problem)
    points = max(FIRST_POINTS, getattr(sol, "refinement", {}).get("clearance_points", 0))
    margin = getattr(sol, "refinement", {}).get("margin", 0.0)
    lo, hi, best, start = 0.0, 1.0, None, sol
    for _ in range(steps):
        f = 0.5 * (lo + hi)
        target = Target(**{k: f * v for k, v in sol.target.as_dict().items()})
        trial = enforce_clearance(_resolve(start, points, to_solution, target, margin), to_solution)
        if trial.success and exact_gap(trial)[0] >= need:
            lo, best, start = f, trial, trial
        else:
            hi = f
    return lo, best


def limiting_bounds(sol: Solution, rel: float = 1e-3) -> list[str]:
    """The problem-file keys of the bounds active on the gait: ``gait.theta_max``, ``swimmer.clearance``, ``gait.rate_max``.

    Examples
    --------
    >>> limiting_bounds(best)  # doctest: +SKIP
    ['swimmer.clearance = 1']
    """
    g, tr = sol.problem.gait, sol.trajectory
    t = np.linspace(0.0, tr.T, tr.N * CHECK_PER_INTERVAL + 1)
    out = []
    if np.max(np.abs(tr.theta(t))) >= g.theta_max * (1.0 - rel):
        out.append(f"gait.theta_max = {g.theta_max:g}")
    if exact_gap(sol)[0] <= sol.problem.swimmer.clearance * (1.0 + 0.05):
        out.append(f"swimmer.clearance = {sol.problem.swimmer.clearance:g}")
    if g.rate_max is not None and np.max(np.abs(tr.dtheta(t))) >= g.rate_max * (1.0 - rel):
        out.append(f"gait.rate_max = {g.rate_max:g}")
    return out


def unreachable_message(sol: Solution, fraction: float, best: Solution | None) -> str:
    """The one line saying the target is not reachable within the bounds, the largest reachable target found and what limits it.

    Examples
    --------
    >>> unreachable_message(sol, 0.5, best)  # doctest: +SKIP
    'rotate_pi4: target not reachable within the bounds (beta = 20); the largest reachable found: beta = 10 ...'
    """
    name = sol.problem.name
    want = ", ".join(f"{k} = {v:.6g}" for k, v in sol.target.as_dict().items())
    if best is None:
        return (f"{name}: target not reachable within the bounds ({want}): no gait keeps the exact link gap >= "
                f"{required_gap(sol.problem):.4g}; nothing reachable found between 0 and the target")
    got = ", ".join(f"{k} = {fraction * v:.6g}" for k, v in sol.target.as_dict().items())
    limits = limiting_bounds(best) or ["the gait period and intervals"]
    return (f"{name}: target not reachable within the bounds ({want}); the largest reachable found: {got} "
            f"(limited by {', '.join(limits)}); lower the target or relax these bounds")


def clearance_hint(sol: Solution) -> str:
    """Which problem-file change should make the exact gap hold when refinement did not: more intervals, a larger safety factor.

    Examples
    --------
    >>> clearance_hint(sol)  # doctest: +SKIP
    'the exact link gap dips to 0.995 (required 1) between the NLP's points; set gait.intervals = 120 or ...'
    """
    g = sol.problem.gait
    gap = exact_gap(sol)[0]
    short = max(0.0, required_gap(sol.problem) - gap) / float(sol.problem.swimmer.clearance)
    safety = min(1.0, g.clearance_safety + 2.0 * short + 0.01)
    return (f"the exact link gap dips to {gap:.4g} (required {required_gap(sol.problem):.4g}) between the NLP's points; "
            f"set gait.intervals = {min(2000, 2 * g.intervals)} or gait.clearance_safety = {safety:.3g}")
