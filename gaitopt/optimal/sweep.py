"""Parameter sweeps of a gait problem: a grid of problem-file values, each point solved warm-started from its neighbour and verified with the BEM.

The grid (:mod:`gaitopt.optimal.sweep_grid`, its names re-exported here): problem-file keys set
to several values (:func:`parse_axis`), the product grid's points each validated as the file
would be before anything is solved (:func:`sweep_points`).

The points along the first axis form *lines* (one per value of the other axes); a line is cut
into ``chains`` of neighbouring points (:func:`chains`), none shorter than :data:`MIN_CHAIN`,
only as far as idle workers need.  A chain's first point is a multistart solve with the
problem's model and polish (:func:`gaitopt.optimal.bem_solve.solve`); every next point is one
solve warm-started from its neighbour's NLP vector (:func:`solve_chain`): on the surrogate, on
the same built :class:`~gaitopt.optimal.nlp.GaitOCP` where only the target changes (the target
is an NLP parameter), else on a new OCP, then the ``[solver] polish``; with ``[solver] model =
"bem"`` a direct-BEM solve (no surrogate is built).  A warm start that does not converge is
retried cold.  Each converged point gets the clearance refinement of an independent solve
(:func:`~gaitopt.optimal.feasibility.enforce_clearance`) and the direct-BEM verification
(:meth:`~gaitopt.optimal.solution.Solution.verify`).  Chains run here, on local worker
processes (:func:`gaitopt.optimal.pool.worker_pool`; each point reported as soon as it is done),
or on a Dask cluster through any :class:`concurrent.futures.Executor`
(:func:`gaitopt.surrogate.executors.open_executor`).  A point that fails is a row with its
status, never an abort.  :meth:`SweepResult.export` writes sweep.csv, sweep.json, sweep.png and
``points/`` (one gait folder per converged point) as one output set.
"""

from __future__ import annotations

import dataclasses
import json
import math
import queue
import time
import warnings
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from gaitopt.io.atomic import output_set, write_csv, write_json, write_with
from gaitopt.io.progress import Progress
from gaitopt.optimal.bem_solve import polish, solve, solve_bem
from gaitopt.optimal.feasibility import enforce_clearance
from gaitopt.optimal.multistart import solution_from_raw, solve_once
from gaitopt.optimal.nlp import GaitOCP
from gaitopt.optimal.pool import pool_context, worker_pool
from gaitopt.optimal.problem import Problem
from gaitopt.optimal.solution import Solution
from gaitopt.optimal.sweep_grid import (  # noqa: F401 (the grid's names, re-exported: gaitopt.optimal.sweep is the sweep API)
    MAX_POINTS,
    Axis,
    SweepPoint,
    expected_type,
    parse_axis,
    parse_value,
    set_key,
    sweep_points,
)
from gaitopt.plotting.common import figure_png
from gaitopt.plotting.sweep import sweep_figure
from gaitopt.surrogate.executors import limit_blas_threads
from gaitopt.surrogate.store import surrogate_for

#: IPOPT options of the warm-started solves (applied before the problem's ``[solver.ipopt]``): start from the
#: neighbour's multipliers with a small barrier parameter; on a target sweep 4 iterations per point
#: instead of 14-29 from the neighbour's vector alone (same optimum to 1e-7)
WARM_IPOPT = {"warm_start_init_point": "yes", "mu_init": 1e-6, "warm_start_bound_push": 1e-9,
              "warm_start_mult_bound_push": 1e-9, "warm_start_slack_bound_push": 1e-9}
#: fewest points of a chain cut from a line (a line shorter than this is one chain), so that most points are warm-started
MIN_CHAIN = 3
#: the columns of sweep.csv after the parameter columns
COLUMNS = ("cost", "objective", "status", "success", "start", "iterations", "x", "y", "beta",
           "rotation_error", "displacement_error", "min_clearance", "passed", "folder")


def chains(n_points: int, line_length: int, pieces: int = 1, min_length: int = MIN_CHAIN) -> list[list[int]]:
    """The chains of neighbouring point indices: each line of ``line_length`` consecutive points, cut
    into contiguous pieces of at least ``min_length`` points only where that gives idle workers work
    (up to ``pieces`` chains in all).

    Examples
    --------
    >>> chains(6, 6, 2), chains(4, 2, 1), chains(4, 4, 4)
    ([[0, 1, 2], [3, 4, 5]], [[0, 1], [2, 3]], [[0, 1, 2, 3]])
    """
    lines = [list(range(i, min(i + line_length, n_points))) for i in range(0, n_points, line_length)]
    per_line = max(1, math.ceil(pieces / len(lines)))
    return [c.tolist() for line in lines
            for c in np.array_split(np.array(line), max(1, min(per_line, len(line) // max(1, min_length))))]


def same_nlp(a: Problem, b: Problem) -> bool:
    """Whether ``a`` and ``b`` differ at most in the target's values (and name, description), so that
    one built :class:`GaitOCP` solves both (the target is an NLP parameter)."""
    da, db = a.as_dict(), b.as_dict()
    for d in (da, db):
        for k in ("name", "description", "source", "target"):
            d.pop(k)
    return da == db and a.target.components == b.target.components


def _warm_ocp(problem: Problem, surrogate, previous: Solution) -> GaitOCP:
    """The OCP of ``problem`` for warm starts from ``previous``: with :data:`WARM_IPOPT` (before the
    problem's own ``[solver.ipopt]``) where its NLP vector and multipliers fit, else a plain one."""
    ocp = GaitOCP(problem, surrogate)
    if previous.nlp_vector is None or np.size(previous.nlp_vector) != ocp.n_variables:
        return ocp
    solver = dataclasses.replace(problem.solver, ipopt={**WARM_IPOPT, **problem.solver.ipopt})
    return GaitOCP(dataclasses.replace(problem, solver=solver), surrogate)


def _warm_guess(ocp: GaitOCP, previous: Solution):
    """The neighbour as a start of ``ocp``: its NLP vector and multipliers where the layout is the
    same (the multipliers of a clearance refinement's extra rows, which come last, dropped), else its gait.
    A BEM-polished neighbour gives its vector only (the BEM NLP's multipliers belong to other rows)."""
    w = previous.nlp_vector
    if w is None or np.size(w) != ocp.n_variables:
        return previous.gait
    ocp.build()
    lam = previous.multipliers or {}
    if "polish_s" in (previous.timings or {}) or "lam_g0" not in lam or np.size(lam["lam_g0"]) < np.size(ocp.lbg):
        return np.asarray(w, dtype=float)
    multipliers = {"lam_x0": lam["lam_x0"], "lam_g0": np.asarray(lam["lam_g0"])[: np.size(ocp.lbg)]}
    return SimpleNamespace(nlp_vector=np.asarray(w, dtype=float), multipliers=multipliers)


def _warm_solve(problem: Problem, surrogate, previous: Solution, ocp, base):
    """One solve of ``problem`` from its converged neighbour ``previous``: on the surrogate (the
    built ``ocp`` reused while only the target changes), else with the direct BEM in the loop.
    Returns ``(solution or None when it did not converge, iterations, ocp, base)``."""
    if surrogate is None:  # [solver] model = "bem": the neighbour's NLP vector starts the BEM NLP (same layout)
        sol = solve_bem(problem, starts=0, initial_guesses=[previous], progress=None)
        return (sol if sol.success else None), sum(s["iterations"] for s in sol.starts), ocp, base
    if ocp is None or ocp.surrogate is not surrogate or not same_nlp(base, problem):
        ocp, base = _warm_ocp(problem, surrogate, previous), problem
    sol = solve_once(ocp, problem.target, initial_guess=_warm_guess(ocp, previous))
    sol.problem, sol.label, iterations = problem, "warm start from the neighbour", sol.iterations
    if not sol.success:
        return None, iterations, ocp, base
    sol = enforce_clearance(sol, solution_from_raw)
    if problem.solver.polish == "bem":  # as an independent solve would: re-solved on the direct BEM
        sol = polish(sol, None)
    return sol, iterations, ocp, base


def solve_chain(problems: Sequence[Problem], surrogates: Sequence, starts: int | None = None, warm: bool = True,
                on_point: Callable[[int, dict], None] | None = None) -> list[dict]:
    """Solve a chain of neighbouring problems in order, each warm-started from the last converged one.

    The first (and any whose warm start fails) is a multistart solve of ``starts`` starts with the
    problem's model and polish (:func:`gaitopt.optimal.bem_solve.solve`: on the point's surrogate,
    or with the direct BEM for ``[solver] model = "bem"``, whose surrogate is None).  The others are one solve from the
    neighbour: on the surrogate one IPOPT solve from its NLP vector and multipliers with IPOPT's
    warm-start options (:data:`WARM_IPOPT`), on one built :class:`GaitOCP` while only the target
    changes, then the ``[solver] polish`` the problem asks for; with the BEM model a BEM solve
    from its NLP vector.  Returns one dict per problem (each also passed to ``on_point(k, dict)``
    as soon as it is done): ``solution`` (its :class:`Solution`, verified with the BEM when it
    converged; the surrogate it was given removed, ``stripped`` True, so that the dict travels
    light between processes), ``start`` (``"cold"``, ``"warm"``, ``"cold (warm failed)"``),
    ``iterations`` (every IPOPT iteration spent on the point, refinements aside), ``solve_s`` and ``verify_s``.

    Examples
    --------
    >>> out = solve_chain([p1, p2], [surrogate, surrogate], starts=1)  # doctest: +SKIP
    """
    out, previous, ocp, base = [], None, None, None
    for k, (problem, surrogate) in enumerate(zip(problems, surrogates)):
        t0 = time.perf_counter()
        sol, start, iterations = None, "cold", 0
        if warm and previous is not None:
            sol, iterations, ocp, base = _warm_solve(problem, surrogate, previous, ocp, base)
            start = "warm" if sol is not None else "cold (warm failed)"
        if sol is None:
            sol = solve(problem, surrogate, progress=None, starts=starts, workers=1)  # its model and polish
            iterations += sum(s["iterations"] for s in sol.starts)
        t1 = time.perf_counter()
        if sol.success:
            sol.verify()
            previous = sol
        stripped = surrogate is not None and sol.surrogate is surrogate
        if stripped:
            sol.surrogate = None
        out.append({"solution": sol, "start": start, "iterations": iterations, "solve_s": t1 - t0,
                    "verify_s": time.perf_counter() - t1, "stripped": stripped})
        if on_point is not None:
            on_point(k, out[-1])
    return out


@dataclass
class SweepResult:
    """The solved sweep: its axes, points and one record per point (:func:`solve_chain`'s dicts)."""

    axes: list[Axis]
    points: list[SweepPoint]
    records: list[dict]
    timings: dict = field(default_factory=dict)

    @property
    def solutions(self) -> list[Solution]:
        """The points' solutions, in point order."""
        return [r["solution"] for r in self.records]

    @property
    def passed(self) -> bool:
        """Whether every point converged and passed the BEM verification."""
        return all(bool(s.passed) for s in self.solutions)

    def rows(self) -> list[dict]:
        """One row per point: the swept values, then :data:`COLUMNS`."""
        out = []
        for pt, rec in zip(self.points, self.records):
            sol = rec["solution"]
            bem = sol.achieved_bem if sol.achieved_bem is not None else [None] * 3
            errors = sol.errors or {}
            cost = sol.objective if sol.success else math.nan  # a failed solve's value is no optimal cost
            out.append({**pt.values, "cost": cost, "objective": sol.problem.objective, "status": sol.status,
                        "success": sol.success, "start": rec["start"], "iterations": rec["iterations"],
                        "x": bem[0], "y": bem[1], "beta": bem[2], "rotation_error": errors.get("rotation_error"),
                        "displacement_error": errors.get("displacement_error"), "min_clearance": sol.min_clearance,
                        "passed": bool(sol.passed), "folder": point_folder(pt) if sol.success else ""})
        return out

    def line(self, index: int) -> str:
        """The terminal line of point ``index``."""
        pt, rec = self.points[index], self.records[index]
        sol = rec["solution"]
        where = ", ".join(f"{k} = {_fmt(v)}" for k, v in pt.values.items())
        verdict = "PASSED" if sol.passed else f"FAILED: {failed_reason(sol)}"
        return (f"point {index + 1}/{len(self.points)} ({where}): {sol.problem.objective} J = {sol.objective:.8g}, "
                f"{sol.status}, {rec['iterations']} it ({rec['start']}); {verdict}")

    def summary(self) -> str:
        """One line: how many points passed, the time and the workers."""
        n_ok = sum(bool(s.passed) for s in self.solutions)
        t = self.timings
        return (f"{n_ok}/{len(self.points)} points passed; {t.get('chains', 0)} chains on {t.get('where', '1 process')}, "
                f"wall {t.get('wall_s', 0.0):.1f} s")

    def figure(self):
        """Cost against the first swept key, one line per value of the others (:func:`gaitopt.plotting.sweep.sweep_figure`)."""
        rows = self.rows()
        first = self.axes[0].key
        name = self.points[0].problem.name
        objectives = {p.problem.objective for p in self.points}
        cost = f"optimal {objectives.pop()} cost" if len(objectives) == 1 else "optimal cost (each line's objective)"
        return sweep_figure([r[first] for r in rows], [r["cost"] for r in rows], [r["passed"] for r in rows],
                            [", ".join(f"{a.key} = {_fmt(r[a.key])}" for a in self.axes[1:]) for r in rows],
                            xlabel=first, ylabel=cost,
                            title=f"{name}: sweep over {first}")

    def export(self, out_dir) -> Path:
        """Write sweep.csv, sweep.json, sweep.png and ``points/`` (one gait folder per converged point)
        into ``out_dir`` as one output set: always these four entries, so that a rerun replaces the
        previous sweep's point folders with its own (none stale), and sweep.json's ``cost`` is the
        solver's value also where sweep.csv's is NaN (a solve that did not converge)."""
        rows = self.rows()
        png = figure_png(self.figure())
        columns = [a.key for a in self.axes] + list(COLUMNS)
        out = Path(out_dir)
        with output_set(out) as stage:
            (stage / POINTS).mkdir()
            write_csv(stage / "sweep.csv", rows, columns)
            write_with(stage / "sweep.png", lambda tmp: tmp.write_bytes(png))
            bar = Progress(sum(1 for r in rows if r["folder"]), "writing the gait folders")
            try:
                for rec, row in zip(self.records, rows):
                    if row["folder"]:
                        rec["solution"].export(stage / row["folder"])
                        bar.update()
            finally:
                bar.close()
            write_json(stage / "sweep.json", {
                "axes": [{"key": a.key, "values": list(a.values)} for a in self.axes],
                "problem": self.points[0].problem.source,
                "points": [{**row, "cost": rec["solution"].objective, "failed_reason": failed_reason(rec["solution"]), "solve_s": rec["solve_s"],
                            "verify_s": rec["verify_s"]} for row, rec in zip(rows, self.records)],
                "passed": self.passed,
                "timings": self.timings,
            })
        return out


def failed_reason(sol: Solution) -> str | None:
    """Why a point failed, in one line (None when it passed): :meth:`Solution.failed_reason`, or that it did not converge."""
    if sol.passed:
        return None
    return sol.failed_reason() or f"the NLP did not converge: {sol.status}"


#: the folder of a sweep's gait folders
POINTS = "points"


def point_folder(point: SweepPoint) -> str:
    """The gait folder of a point: ``points/point_000`` (its index; sweep.csv lists its values)."""
    return f"{POINTS}/point_{point.index:03d}"


def _fmt(v) -> str:
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def run_chain(job: tuple, on_point: Callable[[int, dict], None] | None = None) -> tuple[list[int], list[dict]]:
    """``(indices, problems, surrogates, starts, warm)`` -> ``(indices, solve_chain(...))``: one task of a sweep;
    ``on_point(index, record)`` as each point is done (``index`` the point's)."""
    indices, *args = job
    report = None if on_point is None else (lambda k, rec: on_point(indices[k], rec))
    return indices, solve_chain(*args, on_point=report)


_QUEUE: dict = {}


def _sweep_init(points) -> None:
    """Local sweep worker (in a :func:`~gaitopt.optimal.pool.worker_pool`): one BLAS thread; points go to the queue ``points``."""
    limit_blas_threads()
    _QUEUE["points"] = points


def _run_queued(job: tuple) -> None:
    """A chain in a local worker, each point put on the parent's queue as soon as it is done."""
    run_chain(job, lambda index, rec: _QUEUE["points"].put((index, rec)))


def _run_local(jobs: list[tuple], workers: int, done: Callable[[int, dict], None]) -> None:
    """The chains on ``workers`` local processes (:func:`~gaitopt.optimal.pool.worker_pool`), ``done(index,
    record)`` per point as it arrives; a worker's error (or Ctrl-C here) terminates the pool and propagates."""
    points = pool_context().Queue()
    left = sum(len(job[0]) for job in jobs)
    with worker_pool(workers, _sweep_init, (points,)) as pool:
        tasks = [pool.apply_async(_run_queued, (job,)) for job in jobs]
        while left:
            try:
                index, rec = points.get(timeout=0.2)
            except queue.Empty:
                for task in tasks:
                    if task.ready():
                        task.get()  # a chain that raised: its error here
                continue
            done(index, rec)
            left -= 1


def body_key(problem: Problem) -> str:
    """The body of a problem as a key (its ``[swimmer]`` section as JSON): points with equal keys share a surrogate.

    Examples
    --------
    >>> body_key(Problem.from_dict({"target": {"beta": 1.0}})) == body_key(Problem.from_dict({"target": {"beta": 0.5}}))
    True
    """
    return json.dumps(problem.as_dict()["swimmer"], sort_keys=True)


def solve_sweep(
    points: Sequence[SweepPoint],
    axes: Sequence[Axis],
    surrogate=None,
    surrogate_of: Callable = surrogate_for,
    starts: int | None = None,
    workers: int = 1,
    executor: Executor | None = None,
    n_chains: int | None = None,
    warm: bool = True,
    min_chain: int = MIN_CHAIN,
    progress: Callable[[str], None] | None = print,
) -> SweepResult:
    """Solve every point of a sweep (module docstring); the :class:`SweepResult`.

    Parameters
    ----------
    points, axes
        From :func:`sweep_points` and :func:`parse_axis`.
    surrogate
        One surrogate for every point solved on the surrogate (their swimmers must agree); default
        ``surrogate_of(swimmer)`` for each distinct swimmer (:func:`gaitopt.surrogate.store.surrogate_for`).
        Points whose problem's model is the BEM (:attr:`Problem.model`) are solved with the direct
        BEM in the loop, warm-started from their neighbours too, and get no surrogate.
    starts
        Multistart starts of each chain's first point (default: the problem's ``solver.starts``).
    workers
        Local worker processes when no ``executor`` is given (1: here).
    executor
        Where the chains run instead (:func:`gaitopt.surrogate.executors.open_executor`: a Dask
        cluster, or any executor); local workers are a process pool of this module, terminated at
        once on Ctrl-C.
    n_chains
        Chains to cut the sweep into, at least one per line (default: ``workers``), none shorter
        than ``min_chain`` points unless its line is (:func:`chains`).
    warm
        False: every point solved cold (multistart), for comparison.
    progress
        Receives one line per point as soon as it is done (on a Dask executor: as its chain is) and
        a summary (None: silent).

    Examples
    --------
    >>> axes = [parse_axis("target.beta=0.3:1.2:4")]
    >>> result = solve_sweep(sweep_points(read_toml("rot.toml"), axes, "rot.toml"), axes)  # doctest: +SKIP
    >>> result.export("results/sweep_rot")  # doctest: +SKIP
    """
    t0 = time.perf_counter()
    say = progress or (lambda line: None)
    swimmers = {body_key(p.problem): p.problem.swimmer for p in points if p.problem.model == "surrogate"}
    if surrogate is not None and len(swimmers) > 1:
        raise ValueError("one surrogate given for points with different swimmers; give surrogate_of instead")
    by_swimmer = {k: surrogate if surrogate is not None else surrogate_of(sw) for k, sw in swimmers.items()}
    surrogates = [by_swimmer.get(body_key(p.problem)) if p.problem.model == "surrogate" else None for p in points]
    groups = chains(len(points), len(axes[0].values), n_chains or max(1, workers), min_chain)
    records: list[dict | None] = [None] * len(points)
    result = SweepResult(list(axes), list(points), records)

    def done(i: int, rec: dict) -> None:
        if rec.pop("stripped", False):
            rec["solution"].surrogate = surrogates[i]
        records[i] = rec
        say(result.line(i))

    def done_chain(chain: list[int], out: list[dict]) -> None:
        for i, rec in zip(chain, out):
            done(i, rec)

    jobs = [(c, [points[i].problem for i in c], [surrogates[i] for i in c], starts, warm) for c in groups]
    if executor is not None:
        with warnings.catch_warnings():  # Dask: each chain carries its surrogate (tens of MB), once per chain
            warnings.filterwarnings("ignore", message="Sending large graph", category=UserWarning)
            futures = {executor.submit(run_chain, job): job[0] for job in jobs}
        for fut in as_completed(futures):
            done_chain(*fut.result())
        where = type(executor).__name__
    elif workers > 1 and len(jobs) > 1:
        where = f"{min(workers, len(jobs))} processes"
        _run_local(jobs, min(workers, len(jobs)), done)
    else:
        for job in jobs:
            run_chain(job, done)
        where = "1 process"
    result.timings = {"wall_s": time.perf_counter() - t0, "chains": len(groups), "where": where}
    say(result.summary())
    return result
