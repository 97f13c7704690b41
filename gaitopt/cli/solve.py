"""``gaitopt solve``: an optimal gait for a problem file, verified with the BEM and exported.

Exit statuses: 0 solved and verified; 1 no start converged (IPOPT's status explained in one
line, nothing written); 2 bad input; 3 solved but the BEM re-simulation misses the target or
the clearance (files written, marked failed in gait.json).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from gaitopt.cli.common import positive_int
from gaitopt.errors import UserError
from gaitopt.optimal.multistart import solve_problem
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
    p.add_argument("problem", help="problem file (TOML), e.g. problems/rotate_pi4.toml")
    p.add_argument("--out", help="output folder (default results/<problem name>/)")
    p.add_argument("--verbose", action="store_true", help="show IPOPT's raw output")
    p.add_argument("--starts", type=positive_int, help="number of multistart loops (default: solver.starts)")
    p.add_argument("--workers", type=positive_int, help="worker processes (default: min(starts, CPUs))")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Solve, verify, print the summary, export; the exit status (see the module docstring)."""
    problem = load_problem(args.problem)
    out = Path(args.out) if args.out else Path("results") / problem.name
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {args.out}: not a folder")
    t0 = time.perf_counter()
    surrogate = surrogate_for(problem.swimmer)
    t_table = time.perf_counter() - t0
    print(f"{problem.name}: {problem.swimmer.links}-link {problem.swimmer.hydrodynamics} table loaded ({t_table:.1f} s)")
    sol = solve_problem(problem, surrogate, starts=args.starts, workers=args.workers, verbose=args.verbose)
    if not sol.success:
        print(f"gaitopt: {problem.name}: no start converged: {sol.status}: {sol.explanation}", file=sys.stderr)
        return 1
    sol.timings["table_s"] = t_table
    sol.verify()
    print(sol.summary())
    paths = sol.export(out)
    print(f"wrote {', '.join(p.name for p in paths.values())} to {out}/")
    if not sol.passed:
        print(f"gaitopt: {problem.name}: the BEM re-simulation misses the target or the clearance (see {out}/gait.json)",
              file=sys.stderr)
        return 3
    return 0
