"""Multistart solves of the gait NLP: seeded starts in worker processes, distinct minima, the best :class:`Solution`.

:func:`solve_problem` turns the problem's seeded initial loops (and any given guesses) into NLP
start vectors, solves them (in this process or in worker processes, each with its own built
:class:`~gaitopt.optimal.nlp.GaitOCP`: CasADi solvers are not thread-safe), reports one line
per start (:func:`progress_line`), groups the converged starts into :func:`distinct_minima`
and returns the best as a :class:`~gaitopt.optimal.solution.Solution`.  :func:`solve_once` is
one solve of a built OCP (sweeps over the target, warm starts); :func:`solution_from_raw` is the
one place where an NLP result becomes a :class:`~gaitopt.optimal.solution.Solution`.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from gaitopt.io.atomic import write_text
from gaitopt.optimal.guesses import initial_loops
from gaitopt.optimal.ipopt import explain_status
from gaitopt.optimal.nlp import GaitOCP
from gaitopt.optimal.problem import Problem, Target
from gaitopt.optimal.solution import Solution
from gaitopt.surrogate.store import surrogate_for

_WORKER: dict = {}


def _worker_init(problem: Problem, surrogate) -> None:
    _WORKER["limits"] = threadpool_limits(1)
    ocp = GaitOCP(problem, surrogate)
    ocp.build()
    _WORKER["ocp"] = ocp


def _worker_solve(index: int, w0: NDArray, p: NDArray) -> tuple[int, dict]:
    ocp: GaitOCP = _WORKER["ocp"]
    raw = ocp.solve_raw(w0, p)
    raw["build_s"] = ocp.timings["build_s"]
    return index, raw


def solution_from_raw(ocp: GaitOCP, raw: dict, target=None, label: str = "") -> Solution:
    """A :class:`~gaitopt.optimal.solution.Solution` from a :meth:`GaitOCP.solve_raw` result.

    Examples
    --------
    >>> sol = solution_from_raw(ocp, ocp.solve_raw(ocp.guess()[0], ocp.parameters()))  # doctest: +SKIP
    """
    target = ocp.problem.target if target is None else (Target(**target) if isinstance(target, dict) else target)
    return Solution(
        problem=ocp.problem,
        surrogate=ocp.surrogate,
        trajectory=ocp.trajectory(raw["w"]),
        target=target,
        objective=raw["objective"],
        status=raw["status"],
        iterations=raw["iterations"],
        constraint_violation=raw["constraint_violation"],
        timings={"build_s": ocp.timings.get("build_s", 0.0), "solve_s": raw["solve_s"]},
        log=raw["log"],
        nlp_vector=raw["w"],
        multipliers={"lam_x0": raw["lam_x"], "lam_g0": raw["lam_g"]},
        label=label,
        success=raw["success"],
        explanation=explain_status(raw["status"]),
    )


def solve_once(ocp: GaitOCP, target=None, initial_guess=None) -> Solution:
    """Solve once; ``target`` (Target or dict, same components) overrides the problem's.

    ``initial_guess``: see :meth:`GaitOCP.guess`; a previous :class:`Solution` warm-starts the solve.

    Examples
    --------
    >>> first = solve_once(ocp)  # doctest: +SKIP
    >>> sweep = [solve_once(ocp, target={"beta": b}, initial_guess=first) for b in (0.5, 0.6)]  # doctest: +SKIP
    """
    if isinstance(target, dict):
        target = Target(**target)
    p = ocp.parameters(target)
    ocp.build()
    w0, warm = ocp.guess(initial_guess, target)
    return solution_from_raw(ocp, ocp.solve_raw(w0, p, warm), target)


def progress_line(index: int, total: int, label: str, raw: dict) -> str:
    """The concise per-start terminal line."""
    return (
        f"start {index + 1:>{len(str(total))}}/{total} ({label}): {raw['iterations']:4d} it, "
        f"J = {raw['objective']:.8g}, viol = {raw['constraint_violation']:.1e}, "
        f"{raw['status']} ({raw['solve_s']:.2f} s)"
    )


def distinct_minima(results: Sequence[tuple[int, dict]], ocp: GaitOCP, rel_tol: float = 1e-4, shape_tol: float = 1e-2):
    """Group converged starts into distinct local minima (best first).

    Two converged starts are the same minimum when their objectives agree to ``rel_tol`` and their
    shape loops (sampled at 200 points) lie within ``shape_tol`` radians of each other.
    """
    ts = np.linspace(0.0, ocp.T, 200)
    groups: list[dict] = []
    for index, raw in sorted(results, key=lambda r: r[1]["objective"]):
        if not raw["success"]:
            continue
        th = ocp.trajectory(raw["w"]).theta(ts)
        for gr in groups:
            if abs(raw["objective"] - gr["objective"]) <= rel_tol * max(1.0, abs(gr["objective"])):
                dist = np.max(np.min(np.linalg.norm(th[:, None, :] - gr["_theta"][None, :, :], axis=-1), axis=1))
                if dist <= shape_tol:
                    gr["starts"].append(index)
                    break
        else:
            pose = ocp.trajectory(raw["w"]).final_pose()
            groups.append(
                {
                    "objective": raw["objective"],
                    "starts": [index],
                    "centre": th.mean(axis=0).tolist(),
                    "final_pose_nlp": pose.tolist(),
                    "_theta": th,
                }
            )
    for gr in groups:
        gr.pop("_theta")
    return groups


def _start_vectors(ocp: GaitOCP, starts: int, initial_guesses: Sequence | None) -> tuple[list[NDArray], list[str]]:
    """Start vectors and labels: the given guesses first, then the seeded loops."""
    given = list(initial_guesses or [])
    guesses = given + initial_loops(ocp.problem, ocp.surrogate, starts)
    if not guesses:
        raise ValueError("no starts: give starts >= 1 or initial guesses")
    labels = [f"guess {i}" if i < len(given) else (getattr(g, "label", "") or f"guess {i}") for i, g in enumerate(guesses)]
    return [ocp.guess(g)[0] for g in guesses], labels


def _run_starts(ocp: GaitOCP, w0s: list[NDArray], workers: int, report: Callable[[int, dict], None]) -> float:
    """Solve every start (in ``workers`` processes when more than one); returns the build time."""
    p = ocp.parameters()
    if workers == 1:
        ocp.build()
        for i, w0 in enumerate(w0s):
            report(i, ocp.solve_raw(w0, p))
        return ocp.timings["build_s"]
    ctx = mp.get_context("fork" if os.name == "posix" else "spawn")
    build = []
    with ProcessPoolExecutor(workers, mp_context=ctx, initializer=_worker_init, initargs=(ocp.problem, ocp.surrogate)) as ex:
        futures = [ex.submit(_worker_solve, i, w0, p) for i, w0 in enumerate(w0s)]
        for fut in as_completed(futures):
            index, raw = fut.result()
            build.append(raw.get("build_s", 0.0))
            report(index, raw)
    return max(build)


def _summary_line(sol: Solution, n_ok: int, total: int, best: dict, workers: int) -> str:
    t = sol.timings
    return (
        f"{n_ok}/{total} starts converged, {len(sol.local_minima)} distinct local minima; "
        + (f"best J = {best['objective']:.8g} (start {sol.best_start + 1})" if n_ok
           else "none converged: " + explain_status(best["status"]))
        + f"; NLP + solver build {t['build_s']:.2f} s, {total} solves {t['all_starts_s']:.2f} s, "
        f"wall {t['wall_s']:.1f} s ({workers} worker{'s' if workers > 1 else ''})"
    )


def _start_record(i: int, label: str, raw: dict) -> dict:
    keys = ("status", "iterations", "objective", "constraint_violation", "solve_s")
    return {"index": i, "label": label, **{k: raw[k] for k in keys}}


def solve_problem(
    problem: Problem,
    surrogate=None,
    starts: int | None = None,
    workers: int | None = None,
    verbose: bool = False,
    log_path: str | os.PathLike | None = None,
    initial_guesses: Sequence | None = None,
    progress: Callable[[str], None] | None = print,
) -> Solution:
    """Multistart solve of a problem; the best converged start as a :class:`Solution`.

    Parameters
    ----------
    problem
        The problem.
    surrogate
        Default: the table surrogate of the problem's swimmer (:func:`gaitopt.surrogate.store.surrogate_for`).
    starts
        Number of seeded initial loops (default ``problem.solver.starts``); they run after the
        ``initial_guesses``.  Start ``k``'s loop depends only on ``(problem.solver.seed, k)``.
    workers
        Worker processes (CasADi solvers are not thread-safe); default ``min(starts, cpus)``.
        1 solves in this process.
    verbose
        Print IPOPT's raw output of every start (also when ``problem.solver.verbose``).
    log_path
        Also write the full IPOPT log of all starts there (atomically).
    initial_guesses
        Extra initial guesses (anything :meth:`GaitOCP.guess` accepts), solved first.
    progress
        Receives one line per start and a summary (default ``print``; None for silence).

    Returns
    -------
    Solution
        The converged start with the smallest objective (or, if none converged, the start with
        the smallest constraint violation, ``success`` False), with ``local_minima`` and
        ``starts`` filled in.

    Examples
    --------
    >>> sol = solve_problem(load_problem("problems/rotate_pi4.toml"))  # doctest: +SKIP
    """
    t_start = time.perf_counter()
    surrogate = surrogate_for(problem.swimmer) if surrogate is None else surrogate
    verbose = verbose or problem.solver.verbose
    say = progress or (lambda line: None)
    ocp = GaitOCP(problem, surrogate)
    w0s, labels = _start_vectors(ocp, problem.solver.starts if starts is None else int(starts), initial_guesses)
    total = len(w0s)
    workers = min(total, os.cpu_count() or 1) if workers is None else max(1, min(int(workers), total))
    results: list[tuple[int, dict]] = []

    def report(index: int, raw: dict) -> None:
        results.append((index, raw))
        say(progress_line(index, total, labels[index], raw))
        if verbose and raw["log"]:
            say(raw["log"].rstrip("\n"))

    build_s = _run_starts(ocp, w0s, workers, report)
    sol, best, n_ok = _best_solution(ocp, sorted(results, key=lambda r: r[0]), labels, build_s)
    sol.timings.update({"wall_s": time.perf_counter() - t_start, "workers": workers})
    if log_path is not None:
        write_text(log_path, sol.log)
    say(_summary_line(sol, n_ok, total, best, workers))
    return sol


def _best_solution(ocp: GaitOCP, results: list[tuple[int, dict]], labels: list[str], build_s: float):
    """The best start as a Solution with the multistart records; also its raw result and the number converged."""
    converged = [r for r in results if r[1]["success"]]
    if converged:
        best_index, best = min(converged, key=lambda r: r[1]["objective"])
    else:
        best_index, best = min(results, key=lambda r: r[1]["constraint_violation"])
    ocp.timings = {"build_s": build_s}
    sol = solution_from_raw(ocp, best, label=labels[best_index])
    sol.local_minima = distinct_minima(results, ocp)
    sol.starts = [_start_record(i, labels[i], raw) for i, raw in results]
    sol.best_start = best_index
    total = len(results)
    sol.log = "".join(
        f"===== start {i + 1}/{total} ({labels[i]}): {raw['status']} =====\n{raw['log']}\n" for i, raw in results
    )
    sol.timings = {
        "build_s": build_s,
        "solve_s": best["solve_s"],
        "all_starts_s": float(sum(raw["solve_s"] for _, raw in results)),
    }
    return sol, best, len(converged)
