"""The optimiser's two models on one problem: per-start time and IPOPT iterations, surrogate against direct BEM.

On ``problems/rotate_pi4.toml`` (the paper's 3-link body, coupled) it measures, in this process
(one worker):

* ``surrogate``: one start of :func:`gaitopt.optimal.multistart.solve_problem` on the shipped
  table (exact Hessian; the clearance refinement included);
* ``bem_polish``: :func:`gaitopt.optimal.bem_solve.polish` of that optimum (the direct BEM in the
  loop, L-BFGS Hessian, warm-started from the surrogate optimum);
* ``bem_polish_lbfgs``, ``bem_cold_lbfgs`` (``--lbfgs``): the same with ``hessian_approximation = "limited-memory"``;
* ``bem_cold``: :func:`gaitopt.optimal.bem_solve.solve_bem` from the best travelling-wave loop
  (``--max-iter`` caps it);

each with its wall and CPU time, IPOPT iterations, status, objective, BEM solves, and for the two
warm results the BEM-verified rotation error (:meth:`gaitopt.optimal.solution.Solution.verify`).
The ratio ``bem_polish / surrogate`` of per-start times is measured in the same run.

Run: ``python benchmarks/bench_bem_loop.py [--intervals 20] [--max-iter 300] [--no-cold] [--lbfgs] [--decoupled]`` (prints JSON).
The load average is recorded beside the times: on a shared machine quote CPU times and iterations.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time

from _common import ROOT

from gaitopt.optimal.bem_solve import polish, solve_bem
from gaitopt.optimal.multistart import solve_problem
from gaitopt.optimal.problem import load_problem
from gaitopt.surrogate.store import surrogate_for

PROBLEM = ROOT / "problems" / "rotate_pi4.toml"


def timed(fn):
    """``(result, wall_s, cpu_s)`` of ``fn()``."""
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w0, time.process_time() - c0


def record(sol, wall: float, cpu: float, iterations: int, verify: bool) -> dict:
    """The numbers of one solve (also printed to stderr at once: a long run shows its parts as they finish)."""
    out = {"wall_s": wall, "cpu_s": cpu, "iterations": iterations, "status": sol.status, "objective": sol.objective,
           "bem_calls": sol.timings.get("bem_calls")}
    if verify:
        sol.verify()
        out["bem_rotation_error"] = sol.errors["rotation_error"]
        out["passed"] = sol.passed
    print(json.dumps({sol.label: out}, default=float), file=sys.stderr, flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--intervals", type=int, help="collocation intervals (default: the problem's)")
    ap.add_argument("--max-iter", type=int, default=300, help="IPOPT iteration cap of the cold BEM start")
    ap.add_argument("--no-cold", action="store_true", help="skip the cold BEM start")
    ap.add_argument("--lbfgs", action="store_true", help="also the polish and cold start with the quasi-Newton (L-BFGS) Hessian")
    ap.add_argument("--decoupled", action="store_true", help="the decoupled body (a quick check)")
    args = ap.parse_args()
    problem = load_problem(PROBLEM)
    if args.decoupled:
        problem = dataclasses.replace(problem, swimmer=problem.swimmer.with_(hydrodynamics="decoupled"))
    if args.intervals:
        problem = dataclasses.replace(problem, gait=dataclasses.replace(problem.gait, intervals=args.intervals))
    surrogate = surrogate_for(problem.swimmer)
    out = {"problem": problem.name, "hydrodynamics": problem.swimmer.hydrodynamics, "intervals": problem.gait.intervals, "degree": problem.gait.degree,
           "load_before": os.getloadavg()}
    sur, wall, cpu = timed(lambda: solve_problem(problem, surrogate, starts=1, workers=1, progress=None))
    out["surrogate"] = record(sur, wall, cpu, sur.iterations, verify=True)
    pol, wall, cpu = timed(lambda: polish(sur, progress=None))
    out["bem_polish"] = record(pol, wall, cpu, pol.timings.get("polish_iterations", 0), verify=True)
    out["polish_over_surrogate_wall"] = out["bem_polish"]["wall_s"] / out["surrogate"]["wall_s"]
    if args.lbfgs:  # the same polish with the quasi-Newton Hessian
        lbfgs = dataclasses.replace(sur.problem, solver=dataclasses.replace(
            sur.problem.solver, ipopt={**sur.problem.solver.ipopt, "hessian_approximation": "limited-memory"}))
        sur.problem = lbfgs
        pol, wall, cpu = timed(lambda: polish(sur, progress=None))
        out["bem_polish_lbfgs"] = record(pol, wall, cpu, pol.timings.get("polish_iterations", 0), verify=False)
        sur.problem = problem
    if not args.no_cold:
        hessians = {"bem_cold": {}, **({"bem_cold_lbfgs": {"hessian_approximation": "limited-memory"}} if args.lbfgs else {})}
        for name, ipopt in hessians.items():
            cold_problem = dataclasses.replace(problem, solver=dataclasses.replace(
                problem.solver, max_iter=args.max_iter, ipopt={**problem.solver.ipopt, **ipopt}))
            cold, wall, cpu = timed(lambda p=cold_problem: solve_bem(p, starts=1, progress=None))
            out[name] = record(cold, wall, cpu, cold.iterations, verify=False)
    out["load_after"] = os.getloadavg()
    print(json.dumps(out, indent=2, default=float))


if __name__ == "__main__":
    main()
