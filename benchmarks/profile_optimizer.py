"""Where the optimiser's time goes: build and per-start CPU time, iterations and IPOPT's function times.

Runs the problem's seeded starts one after another in this process (CPU time, so that the
numbers are comparable under load) and prints, per transcription, the build time, the median
and largest per-start time, the CPU time per iteration and the split between the NLP functions
(``f``, ``g``, gradient, Jacobian, Lagrangian Hessian: IPOPT's wall-clock function timings) and
IPOPT itself.  ``--before FILE`` also runs another version of :mod:`gaitopt.optimal.nlp` (e.g.
``git show HEAD:gaitopt/optimal/nlp.py > /tmp/old_nlp.py``) on the same starts, first;
``--before-guesses FILE`` instead runs this transcription on another version's seeded loops
(:mod:`gaitopt.optimal.guesses`) first.  The seeds that the multistart skips as mirror images
(:func:`gaitopt.optimal.guesses.curvature_loops`) are skipped here too.

Usage::

    python benchmarks/profile_optimizer.py [problems/rotate_pi4.toml] [--before /tmp/old_nlp.py]
    python benchmarks/profile_optimizer.py --before-guesses /tmp/old_guesses.py
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import sys
import time

from gaitopt.optimal.guesses import ShapeGuess, initial_loops
from gaitopt.optimal.nlp import GaitOCP
from gaitopt.optimal.problem import load_problem
from gaitopt.surrogate.store import surrogate_for


def profile(cls, problem, surrogate, guesses) -> dict:
    """Build ``cls(problem, surrogate)`` and solve every guess; CPU times, iterations and function times."""
    c0 = time.process_time()
    ocp = cls(problem, surrogate)
    ocp.build()
    build = time.process_time() - c0
    p = ocp.parameters()
    cpu, its, objectives, functions = [], [], [], {}
    for g in guesses:
        w0 = ocp.guess(g)[0]
        c0 = time.process_time()
        raw = ocp.solve_raw(w0, p)
        cpu.append(time.process_time() - c0)
        its.append(raw["iterations"])
        objectives.append(raw["objective"] if raw["success"] else None)
        for k, v in raw["function_s"].items():
            functions[k] = functions.get(k, 0.0) + v
    return {"build_cpu_s": build, "start_cpu_s": cpu, "iterations": its, "objectives": objectives,
            "function_s": functions}


def report(name: str, r: dict) -> None:
    cpu, its = r["start_cpu_s"], r["iterations"]
    fun = sum(r["function_s"].values())
    print(f"{name}: build {r['build_cpu_s']:.2f} s CPU; per start median {statistics.median(cpu):.3f} s, "
          f"max {max(cpu):.3f} s, all {sum(cpu):.2f} s CPU; {1e3 * sum(cpu) / max(1, sum(its)):.1f} ms CPU per "
          f"iteration; iterations {its}")
    print("   objectives " + ", ".join("failed" if j is None else f"{j:.8f}" for j in r["objectives"]))
    print(f"   functions {fun:.2f} s wall: " + ", ".join(f"{k} {v:.2f}" for k, v in r["function_s"].items() if v > 0.0005))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("problem", nargs="?", default="problems/rotate_pi4.toml")
    ap.add_argument("--before", help="another nlp.py to profile first, on the same starts")
    ap.add_argument("--before-guesses", help="another guesses.py whose seeded loops to profile first")
    args = ap.parse_args()
    problem = load_problem(args.problem)
    surrogate = surrogate_for(problem.swimmer)
    guesses = [g for g in initial_loops(problem, surrogate, problem.solver.starts) if g.mirror_of is None]
    if args.before:
        report("before", profile(_module("nlp_before", args.before).GaitOCP, problem, surrogate, guesses))
    if args.before_guesses:
        old = _module("guesses_before", args.before_guesses).initial_loops(problem, surrogate, problem.solver.starts)
        report("before", profile(GaitOCP, problem, surrogate, [ShapeGuess(g.theta, g.dtheta, g.label, g.scaled) for g in old]))
    after = "after" if args.before or args.before_guesses else "this version"
    report(after, profile(GaitOCP, problem, surrogate, guesses))


def _module(name: str, path: str):
    """Import a module from a file (another version of one of the package's modules)."""
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


if __name__ == "__main__":
    main()
