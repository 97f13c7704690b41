"""Solves with the direct BEM in the loop: multistart, the polish of a surrogate optimum, and the ``[solver] model`` dispatch.

:func:`solve` is the entry point of ``gaitopt solve``: ``[solver] model = "bem"`` (the default
for bodies with more than two shape angles, :attr:`gaitopt.optimal.problem.Problem.model`) solves
:class:`~gaitopt.optimal.bem_nlp.BemOCP` from travelling-wave loops (:func:`solve_bem`);
``"surrogate"`` runs :func:`gaitopt.optimal.multistart.solve_problem` on the table and, with
``[solver] polish = "bem"``, re-solves its optimum on the BEM (:func:`polish`), which removes the
surrogate error from the optimum.  Results are :class:`~gaitopt.optimal.solution.Solution` objects
(their model a :class:`~gaitopt.optimal.bem_model.BemModel`) that verify and export as any other.

Examples
--------
>>> sol = solve(load_problem("problems/rotate_pi4.toml"))  # doctest: +SKIP
>>> sol.verify().passed  # doctest: +SKIP
True
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np

from gaitopt.optimal.bem_nlp import BemOCP, wave_loops
from gaitopt.optimal.feasibility import exact_gap, required_gap
from gaitopt.optimal.ipopt import explain_status
from gaitopt.optimal.multistart import distinct_minima, minima_phrase, progress_line, solution_from_raw, solve_problem
from gaitopt.optimal.problem import Problem


def record_feasibility(sol):
    """Set ``sol.feasibility`` (the keys of :func:`gaitopt.optimal.feasibility.enforce_clearance`'s record).

    The BEM NLP imposes the exact gaps at its points, so there is no refinement; the exact gap
    between them is measured (:func:`~gaitopt.optimal.feasibility.exact_gap`) and reported.
    Returns ``sol``.
    """
    gap, t = exact_gap(sol)
    need = required_gap(sol.problem)
    reason = None if gap >= need else (f"the exact gap dips to {gap:.4g} < {need:.4g} at t = {t:.4g}, between the "
                                       "BEM NLP's points (raise gait.intervals or gait.clearance_safety)")
    sol.feasibility = {"exact_gap": gap, "at_t": t, "required": need, "held": reason is None, "rounds": 0,
                       "clearance_points": 0, "reason": reason}
    return sol


def solve_bem(problem: Problem, starts: int | None = None, initial_guesses: Sequence | None = None,
              progress: Callable[[str], None] | None = print, body=None):
    """Multistart solve of ``problem`` with the direct BEM in the loop (in this process).

    ``starts`` travelling-wave loops (:func:`~gaitopt.optimal.bem_nlp.wave_loops`, default
    ``problem.solver.starts``) after the ``initial_guesses`` (anything :meth:`BemOCP.guess` takes);
    the best converged start (else the least infeasible) as a Solution with ``starts``,
    ``local_minima``, the log of every start and ``timings["bem_calls"]``.

    Examples
    --------
    >>> sol = solve_bem(problem, starts=2)  # doctest: +SKIP
    """
    t_start = time.perf_counter()
    say = progress or (lambda line: None)
    ocp = BemOCP(problem, body)
    count = problem.solver.starts if starts is None else int(starts)
    guesses = list(initial_guesses or []) + (wave_loops(problem, ocp.surrogate, count) if count else [])
    if not guesses:
        raise ValueError("no starts: give starts >= 1 or initial guesses")
    labels = [getattr(gu, "label", "") or f"guess {i}" for i, gu in enumerate(guesses)]
    ocp.build()
    p, results = ocp.parameters(), []
    for i, gu in enumerate(guesses):
        raw = ocp.solve_raw(ocp.guess(gu)[0], p)
        results.append((i, raw))
        say(progress_line(i, len(guesses), labels[i] + ", BEM", raw))
        if problem.solver.verbose and raw["log"]:
            say(raw["log"].rstrip("\n"))
    converged = [r for r in results if r[1]["success"]]
    index, best = (min(converged, key=lambda r: r[1]["objective"]) if converged
                   else min(results, key=lambda r: np.nan_to_num(r[1]["constraint_violation"], nan=np.inf)))
    sol = solution_from_raw(ocp, best, label=labels[index])
    sol.local_minima = distinct_minima(results, ocp)
    sol.best_start = index
    sol.starts = [{"index": i, "label": labels[i], **{k: raw[k] for k in ("status", "iterations", "objective",
                   "constraint_violation", "solve_s")}} for i, raw in results]
    sol.log = "".join(f"===== start {i + 1}/{len(results)} ({labels[i]}, BEM): {raw['status']} =====\n{raw['log']}\n"
                      for i, raw in results)
    sol.timings.update({"all_starts_s": float(sum(raw["solve_s"] for _, raw in results)), "workers": 1,
                        "wall_s": time.perf_counter() - t_start, "bem_calls": ocp.fields.bem_calls})
    say(f"{len(converged)}/{len(results)} starts converged on the direct BEM, {minima_phrase(len(sol.local_minima))}; "
        + (f"best J = {best['objective']:.8g} (start {index + 1})" if converged
                      else "none converged: " + explain_status(best["status"]))
        + f"; {sol.timings['all_starts_s']:.1f} s, {ocp.fields.bem_calls} BEM solves")
    return record_feasibility(sol)


def polish(sol, progress: Callable[[str], None] | None = print):
    """Re-solve a surrogate optimum with the direct BEM in the loop, warm-started from it.

    Returns the polished Solution (the surrogate solve's start records and timings kept;
    ``polish_s``, ``polish_iterations`` and ``surrogate_objective`` added), or ``sol`` itself
    when the polish does not converge (with ``timings["polish"]`` saying so, and the polish's log appended).

    Examples
    --------
    >>> better = polish(solve_problem(problem))  # doctest: +SKIP
    """
    say = progress or (lambda line: None)
    ocp = BemOCP(sol.problem)
    ocp.build()
    raw = ocp.solve_raw(ocp.guess(sol)[0], ocp.parameters(sol.target))
    say(f"BEM polish: {raw['iterations']} it, J = {raw['objective']:.8g} (surrogate {sol.objective:.8g}), "
        f"viol = {raw['constraint_violation']:.1e}, {raw['status']} ({raw['solve_s']:.2f} s)")
    if not raw["success"]:  # recorded in the timings (gait.json) and the log, not only printed
        say("BEM polish did not converge: keeping the surrogate optimum")
        sol.timings["polish"] = f"failed: {raw['status']}; the surrogate optimum is kept"
        sol.log = f"{sol.log}===== BEM polish (failed, surrogate optimum kept): {raw['status']} =====\n{raw['log']}\n"
        return sol
    out = solution_from_raw(ocp, raw, sol.target, label=f"BEM polish of {sol.label}")
    out.local_minima, out.starts, out.best_start = sol.local_minima, sol.starts, sol.best_start
    out.timings = {**sol.timings, "polish_build_s": ocp.timings["build_s"], "polish_s": raw["solve_s"],
                   "polish_iterations": raw["iterations"], "surrogate_objective": sol.objective,
                   "bem_calls": ocp.fields.bem_calls}
    out.log = f"{sol.log}===== BEM polish: {raw['status']} =====\n{raw['log']}\n"
    return record_feasibility(out)


def solve(problem: Problem, surrogate=None, progress: Callable[[str], None] | None = print, **kwargs):
    """Solve ``problem`` with its model (``problem.model``) and polish (``solver.polish``).

    ``"bem"``: :func:`solve_bem` (``starts`` and ``initial_guesses`` from ``kwargs``; ``workers``
    and ``verbose`` are ignored: one process); ``"surrogate"``:
    :func:`~gaitopt.optimal.multistart.solve_problem` with ``surrogate`` and ``kwargs``, then
    :func:`polish` when ``solver.polish = "bem"`` and it converged.

    Examples
    --------
    >>> sol = solve(load_problem("problems/rotate_pi4.toml"), starts=2)  # doctest: +SKIP
    """
    if problem.model == "bem":
        return solve_bem(problem, kwargs.get("starts"), kwargs.get("initial_guesses"), progress)
    sol = solve_problem(problem, surrogate, progress=progress, **kwargs)
    if problem.solver.polish == "bem" and sol.success:
        sol = polish(sol, progress)
    return sol
