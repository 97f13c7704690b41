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

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from gaitopt.io.atomic import write_text
from gaitopt.optimal.efficiency import seed_problem
from gaitopt.optimal.feasibility import enforce_clearance
from gaitopt.optimal.guesses import SYMMETRY_MATRIX, ShapeGuess, initial_loops, mirrored
from gaitopt.optimal.ipopt import explain_status
from gaitopt.optimal.nlp import GaitOCP
from gaitopt.optimal.pool import die_with_parent, worker_pool  # noqa: F401 (die_with_parent re-exported)
from gaitopt.optimal.problem import Problem, Target
from gaitopt.optimal.sensitivity import active_constraints
from gaitopt.optimal.solution import Solution
from gaitopt.surrogate.store import surrogate_for

_WORKER: dict = {}

def _worker_init(parent: int, ocp: GaitOCP | None, problem: Problem, surrogate) -> None:
    """Worker start (in a :func:`~gaitopt.optimal.pool.worker_pool`): one BLAS thread,
    and the OCP: inherited already built (fork) or built here (spawn)."""
    _WORKER["limits"] = threadpool_limits(1)
    if ocp is None:
        ocp = GaitOCP(problem, surrogate)
    ocp.build()
    _WORKER["ocp"] = ocp


def _worker_solve(job: tuple[int, NDArray, NDArray]) -> tuple[int, dict]:
    index, w0, p = job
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
        active=active_constraints(ocp, raw) if isinstance(ocp, GaitOCP) and "g" in raw else None,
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


def _polyline_distance(a: NDArray, b: NDArray) -> float:
    """Largest distance from the points of closed loop ``a`` (n, 2) to the closed polyline through ``b`` (m, 2)."""
    p, q = b, np.roll(b, -1, axis=0)
    d = q - p
    s = np.clip(np.einsum("nmk,mk->nm", a[:, None, :] - p[None], d) / np.maximum(np.einsum("mk,mk->m", d, d), 1e-300), 0.0, 1.0)
    return float(np.max(np.min(np.linalg.norm(a[:, None, :] - (p[None] + s[..., None] * d[None]), axis=-1), axis=1)))


#: the images of a loop compared: the identity and the body's symmetries (:data:`~gaitopt.optimal.guesses.SYMMETRY_MATRIX`)
LOOP_IMAGES = {"same": np.eye(2), **SYMMETRY_MATRIX, "negate+swap": SYMMETRY_MATRIX["negate"] @ SYMMETRY_MATRIX["swap"]}


def same_loop(a: NDArray, b: NDArray, tol: float) -> str | None:
    """How closed loop ``b`` is the same as ``a`` (samples over one period, (n, 2) each), or None.

    The loops are compared as point sets (so modulo phase shift and traversal direction): the
    symmetric distance between the points of one and the polyline through the other, for ``b``
    and its images under the body's symmetries (:data:`LOOP_IMAGES`); returns the first image
    within ``tol`` radians (``"same"``, ``"negate"``, ``"swap"``, ``"negate+swap"``).

    Examples
    --------
    >>> t = np.linspace(0.0, 2 * np.pi, 100, endpoint=False)
    >>> loop = np.c_[1.0 + 0.3 * np.cos(t), 0.5 + 0.2 * np.sin(t)]
    >>> same_loop(loop, -np.roll(loop[::-1], 17, axis=0), 1e-3), same_loop(loop, loop + 0.1, 1e-3)
    ('negate', None)
    """
    n = b.shape[-1]  # n > 2 joint angles: the mirror image only (every chain is symmetric about its axis)
    images = LOOP_IMAGES if n == 2 else {"same": np.eye(n), "negate": -np.eye(n)}
    for name, P in images.items():
        image = b @ P.T
        if max(_polyline_distance(a, image), _polyline_distance(image, a)) <= tol:
            return name
    return None


def group_loops(loops: Sequence[tuple[float, NDArray]], rel_tol: float = 1e-4, shape_tol: float = 1e-2) -> list[list[int]]:
    """Indices of ``(objective, loop samples)`` grouped into distinct minima, each group in input order.

    Two entries are one minimum when their objectives agree to ``rel_tol`` (relative, or absolute
    below 1) and the loops are the same modulo phase, direction and the body's symmetries
    (:func:`same_loop` within ``shape_tol`` radians).

    Examples
    --------
    >>> t = np.linspace(0.0, 1.0, 64, endpoint=False)
    >>> a = np.c_[np.cos(2 * np.pi * t), np.sin(2 * np.pi * t)]
    >>> group_loops([(1.0, a), (1.0, a[::-1]), (1.0, 2 * a)])
    [[0, 1], [2]]
    """
    groups: list[list[int]] = []
    for i, (obj, th) in enumerate(loops):
        for gr in groups:
            ref_obj, ref = loops[gr[0]]
            if abs(obj - ref_obj) <= rel_tol * max(1.0, abs(ref_obj)) and same_loop(ref, th, shape_tol) is not None:
                gr.append(i)
                break
        else:
            groups.append([i])
    return groups


def distinct_minima(results: Sequence[tuple[int, dict]], ocp: GaitOCP, rel_tol: float = 1e-4, shape_tol: float = 1e-2):
    """Group converged starts into distinct local minima (best first).

    Two converged starts are the same minimum when their objectives agree to ``rel_tol`` and their
    shape loops (sampled at 200 points) are the same loop modulo phase shift, traversal direction
    and the body's symmetries, within ``shape_tol`` radians (:func:`group_loops`); ``images``
    says how each start's loop relates to the group's first.
    """
    ts = np.linspace(0.0, ocp.T, 200, endpoint=not ocp.problem.gait.closed)
    done = [(index, raw) for index, raw in sorted(results, key=lambda r: r[1]["objective"]) if raw["success"]]
    loops = [(raw["objective"], ocp.trajectory(raw["w"]).theta(ts)) for _, raw in done]
    groups = []
    for members in group_loops(loops, rel_tol, shape_tol):
        index, raw = done[members[0]]
        ref = loops[members[0]][1]
        groups.append({
            "objective": raw["objective"],
            "starts": [done[m][0] for m in members],
            "images": [same_loop(ref, loops[m][1], shape_tol) for m in members],
            "centre": ref.mean(axis=0).tolist(),
            "final_pose_nlp": ocp.trajectory(raw["w"]).final_pose().tolist(),
        })
    return groups


def _start_vectors(ocp: GaitOCP, starts: int, initial_guesses: Sequence | None
                   ) -> tuple[list[NDArray], list[str], int, str | None]:
    """Start vectors and labels: the given guesses first, then the seeded loops that are not the
    mirror image of another under a symmetry of the body (:func:`~gaitopt.optimal.guesses.curvature_loops`:
    they lead to the same cost); also the number of seeded loops skipped so and that symmetry."""
    given = list(initial_guesses or [])
    seeded = initial_loops(seed_problem(ocp.problem), ocp.surrogate, starts)
    kept = [g for g in seeded if getattr(g, "mirror_of", None) is None]
    guesses = given + kept
    if not guesses:
        raise ValueError("no starts: give starts >= 1 or initial guesses")
    labels = [f"guess {i}" if i < len(given) else (getattr(g, "label", "") or f"guess {i}") for i, g in enumerate(guesses)]
    symmetry = next((g.symmetry for g in seeded if getattr(g, "mirror_of", None) is not None), None)
    return [ocp.guess(g)[0] for g in guesses], labels, len(seeded) - len(kept), symmetry


def _mirror_start(ocp: GaitOCP, results: list[tuple[int, dict]], symmetry: str) -> tuple[NDArray, str] | None:
    """The start vector of the mirror image of the best converged start (its symmetric twin: the same
    cost up to the table's asymmetry, which can favour either), and its label; None if none converged."""
    converged = [r for r in results if r[1]["success"]]
    if not converged:
        return None
    index, best = min(converged, key=lambda r: r[1]["objective"])
    trajectory = ocp.trajectory(best["w"])
    loop = ShapeGuess(lambda t: trajectory.theta(np.mod(t, ocp.T)), lambda t: trajectory.dtheta(np.mod(t, ocp.T)))
    twin = mirrored(loop, symmetry, ocp.T)
    return ocp.guess(twin)[0], f"mirror image of start {index + 1}"


def _run_starts(ocp: GaitOCP, w0s: list[NDArray], workers: int, report: Callable[[int, dict], None]) -> float:
    """Solve every start (in ``workers`` processes when more than one); returns the build time.

    The OCP is built here first; forked workers inherit it built (spawned ones build their own).
    Workers ignore Ctrl-C and die with this process; on KeyboardInterrupt (or any error) the pool
    is terminated and the exception propagates.
    """
    p = ocp.parameters()
    fork = "fork" in mp.get_all_start_methods()
    if workers == 1 or fork:
        ocp.build()
    if workers == 1:
        for i, w0 in enumerate(w0s):
            report(i, ocp.solve_raw(w0, p))
        return ocp.timings["build_s"]
    build = []
    with worker_pool(workers, _worker_init, (os.getpid(), ocp if fork else None, ocp.problem, ocp.surrogate)) as pool:
        for index, raw in pool.imap_unordered(_worker_solve, [(i, w0, p) for i, w0 in enumerate(w0s)]):
            build.append(raw.get("build_s", 0.0))
            report(index, raw)
    return ocp.timings["build_s"] if fork else max(build)


def minima_phrase(n: int) -> str:
    """``"1 distinct local minimum"``, ``"3 distinct local minima"``.

    Examples
    --------
    >>> minima_phrase(1), minima_phrase(2)
    ('1 distinct local minimum', '2 distinct local minima')
    """
    return f"{n} distinct local minim{'um' if n == 1 else 'a'}"


def _summary_line(sol: Solution, n_ok: int, total: int, best: dict, workers: int, mirrors: int = 0) -> str:
    t = sol.timings
    plural = "s" if mirrors != 1 else ""
    skipped = f" ({mirrors} seed{plural} skipped as mirror image{plural}, the best start's image solved instead)" if mirrors else ""
    return (
        f"{n_ok}/{total} starts converged{skipped}, {minima_phrase(len(sol.local_minima))}; "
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
        ``initial_guesses``.  Seed ``k`` depends only on ``(problem.solver.seed, k)``.  Seeds that
        are mirror images of earlier ones (a symmetric body) are skipped, and the mirror image of
        the best converged start is solved once after the others
        (:func:`~gaitopt.optimal.guesses.curvature_loops`, docs/optimal-gaits.md).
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
        ``starts`` filled in; a converged one re-solved where needed so that the exact link gap
        holds between the NLP's points, with ``feasibility`` saying whether it does and why not
        (:func:`gaitopt.optimal.feasibility.enforce_clearance`).

    Examples
    --------
    >>> sol = solve_problem(load_problem("problems/rotate_pi4.toml"))  # doctest: +SKIP
    """
    t_start = time.perf_counter()
    surrogate = surrogate_for(problem.swimmer) if surrogate is None else surrogate
    verbose = verbose or problem.solver.verbose
    say = progress or (lambda line: None)
    ocp = GaitOCP(problem, surrogate)
    w0s, labels, mirrors, symmetry = _start_vectors(ocp, problem.solver.starts if starts is None else int(starts),
                                                    initial_guesses)
    total = len(w0s) + (1 if mirrors else 0)
    workers = min(total, os.cpu_count() or 1) if workers is None else max(1, min(int(workers), total))
    results: list[tuple[int, dict]] = []

    def report(index: int, raw: dict) -> None:
        results.append((index, raw))
        say(progress_line(index, total, labels[index], raw))
        if verbose and raw["log"]:
            say(raw["log"].rstrip("\n"))

    build_s = _run_starts(ocp, w0s, workers, report)
    twin = _mirror_start(ocp, results, symmetry) if mirrors else None
    if twin is not None:  # the skipped mirror seeds' minimum, from the best start's image (few iterations)
        labels.append(twin[1])
        ocp.build()
        report(len(w0s), ocp.solve_raw(twin[0], ocp.parameters()))
    total = len(results)
    sol, best, n_ok = _best_solution(ocp, sorted(results, key=lambda r: r[0]), labels, build_s)
    sol.timings.update({"wall_s": time.perf_counter() - t_start, "workers": workers})
    say(_summary_line(sol, n_ok, total, best, workers, mirrors))
    sol = enforce_clearance(sol, solution_from_raw, say=say)  # the exact gap between the NLP's points (issue 14)
    if log_path is not None:
        write_text(log_path, sol.log)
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
