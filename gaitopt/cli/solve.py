"""``gaitopt solve``: an optimal gait for a problem file, verified with the BEM and exported.

Writes into ``--out`` or ``gaitopt-out/<problem name>/`` of the working directory (git-ignored;
never the repository's results/, which results/regenerate.sh writes with ``--out``): gait.csv/json/
npz/mat (:mod:`gaitopt.optimal.export`: the body, units, BEM and surrogate poses, every link's
pose), gait.png, ipopt.log and, with ``--sysplotter``, gait_sysplotter.mat.

Exit statuses: 0 solved and verified; 1 no start converged (IPOPT's status explained in one
line, nothing written); 2 bad input; 3 solved but the BEM re-simulation misses the target or
the clearance (files written, marked failed in gait.json: ``verification.passed`` false and its
``failed_reason``; a clearance dip left after the refinement names the change that fixes it),
or the target is not reachable within the bounds: links still overlap with the clearance
enforced (:mod:`gaitopt.optimal.feasibility`; the largest reachable target found and the
limiting bounds are named in one line, nothing written).
"""

from __future__ import annotations

import argparse
import sys
import time

from gaitopt.cli.common import add_no_build_arg, default_output, output_folder, positive_int
from gaitopt.errors import UserError
from gaitopt.io.shipped import resolve_problem
from gaitopt.optimal import bem_solve
from gaitopt.optimal.feasibility import REACH_STEPS, clearance_hint, reachable, unreachable_message
from gaitopt.optimal.multistart import solution_from_raw
from gaitopt.optimal.problem import load_problem
from gaitopt.surrogate.store import surrogate_for


def register(sub) -> None:
    """Add ``gaitopt solve PROBLEM.toml [--out DIR] [--verbose] [--starts N] [--workers N]`` to the subparsers ``sub``."""
    p = sub.add_parser(
        "solve",
        help="optimal gait of a problem file (direct collocation + IPOPT, verified with the BEM)",
        description="Solve a gait problem (problems/*.toml), re-simulate it with the direct BEM connection and "
        "write gait.csv/json/npz/mat/png and ipopt.log. Exit 0 ok, 1 not converged, 2 bad input, 3 verification failed.",
    )
    p.add_argument("problem", help="problem file (TOML), e.g. problems/rotate_pi4.toml, or a shipped name (gaitopt problems)")
    p.add_argument("--out", help="output folder (default gaitopt-out/<problem name>/ in the working directory)")
    p.add_argument("--sysplotter", action="store_true",
                   help="also write gait_sysplotter.mat, the shape change as sysplotter's optimiser saves it (alpha1, alpha2, t)")
    p.add_argument("--verbose", action="store_true", help="show IPOPT's raw output")
    p.add_argument("--starts", type=positive_int, help="number of multistart loops (default: solver.starts)")
    p.add_argument("--workers", type=positive_int, help="worker processes (default: min(starts, CPUs))")
    add_no_build_arg(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Solve, verify, print the summary, export; the exit status (see the module docstring)."""
    problem = load_problem(resolve_problem(args.problem))
    out = output_folder(args.out, default_output(problem.name))  # checked before any computation
    if args.sysplotter and getattr(problem.swimmer, "n_shape", 2) != 2:
        raise UserError(f"--sysplotter: {problem.name} has {problem.swimmer.n_shape} shape angles; "
                        "sysplotter shape-change files (alpha1, alpha2, t) hold 2")
    t0 = time.perf_counter()
    surrogate = surrogate_for(problem.swimmer) if problem.model == "surrogate" else None  # "bem": no table
    t_table = time.perf_counter() - t0
    if surrogate is not None:
        print(f"{problem.name}: {problem.swimmer.links}-link {problem.swimmer.hydrodynamics} table loaded ({t_table:.1f} s)")
    sol = bem_solve.solve(problem, surrogate, starts=args.starts, workers=args.workers, verbose=args.verbose)  # [solver] model, polish
    if not sol.success:
        print(f"gaitopt: {problem.name}: no start converged: {sol.status}: {sol.explanation}", file=sys.stderr)
        return 1
    if sol.feasibility["exact_gap"] < 0.0:  # links still overlap with the clearance enforced (solve_problem)
        print(f"{problem.name}: links still overlap with the clearance enforced: searching the largest reachable "
              f"fraction of the target (bisection, {REACH_STEPS} warm-started steps)")
        fraction, best = reachable(sol, solution_from_raw)
        print(f"gaitopt: {unreachable_message(sol, fraction, best)}; nothing written", file=sys.stderr)
        return 3
    sol.timings["table_s"] = t_table
    sol.verify()
    print(sol.summary())
    paths = sol.export(out, sysplotter=args.sysplotter)
    print(f"wrote {', '.join(p.name for p in paths.values())} to {out}/")
    if not sol.passed:
        hint = "" if sol.feasibility["held"] else f"; {clearance_hint(sol)}"  # which problem-file change fixes it
        print(f"gaitopt: {problem.name}: verification failed: {sol.failed_reason()}{hint} (the files are marked "
              f"failed in {out}/gait.json)", file=sys.stderr)
        return 3
    return 0
