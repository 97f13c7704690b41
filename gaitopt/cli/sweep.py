"""``gaitopt sweep``: the optimal gaits of a problem file over a grid of problem-file values, warm-started from neighbours.

``gaitopt sweep PROBLEM.toml --set target.beta=0.1:1.2:12 [--set KEY=VALUES ...]``: every
point of the product grid is the problem with those keys set, validated as the file would be,
solved warm-started from its neighbour, verified with the direct BEM and exported
(:mod:`gaitopt.optimal.sweep`).  Writes sweep.csv, sweep.json, sweep.png and one gait folder per
converged point (in points/).  Chains of neighbouring points are cut so that idle workers get
work, none shorter than three points (:data:`gaitopt.optimal.sweep.MIN_CHAIN`), so most points
are warm-started.  Exit statuses: 0 every point passed; 2 bad input (a key, value or range,
named in one line; nothing computed); 3 some point did not converge or failed the BEM
verification (its row says which; the files are written).
"""

from __future__ import annotations

import argparse
import os
import sys

from gaitopt.cli.common import add_no_build_arg, default_output, output_folder, positive_int
from gaitopt.io.shipped import resolve_problem
from gaitopt.io.toml import read_toml
from gaitopt.optimal.sweep import parse_axis, solve_sweep, sweep_points
from gaitopt.surrogate.executors import open_executor
from gaitopt.surrogate.store import surrogate_for

HELP = "optimal gaits over a grid of problem-file values (--set KEY=START:STOP:COUNT), warm-started from neighbours"


def register(sub) -> None:
    """Add ``gaitopt sweep PROBLEM --set KEY=VALUES [...]`` to the subparsers ``sub``."""
    p = sub.add_parser(
        "sweep", help=HELP,
        description="Solve a gait problem at every point of a grid of problem-file values, each warm-started from its "
        "neighbour, verify each with the direct BEM, and write sweep.csv, sweep.json, sweep.png and one gait folder "
        "per point. Exit 0 all passed, 2 bad input, 3 some point failed.",
    )
    p.add_argument("problem", help="problem file (TOML) or a shipped name (gaitopt problems)")
    p.add_argument("--set", dest="sets", action="append", required=True, metavar="KEY=VALUES",
                   help="a problem-file key and its values: START:STOP:COUNT (evenly spaced), A,B,C or one value, "
                   "numbers as in problem files (pi/8); repeat for a product grid, the first is the plot's axis")
    p.add_argument("--out", help="output folder (default gaitopt-out/sweep_<problem name>/)")
    p.add_argument("--starts", type=positive_int, help="multistart loops of each chain's first point (default: solver.starts)")
    p.add_argument("--workers", type=positive_int,
                   help="chains solved at once: local worker processes (default: all cores); with Dask, the chains to cut the sweep into")
    p.add_argument("--scheduler", metavar="ADDRESS", help="solve the chains on an existing Dask cluster, e.g. tcp://HOST:8786 (pip install 'gaitopt[dask]')")
    p.add_argument("--dask-workers", type=positive_int, metavar="N", help="solve them on a local Dask cluster of N worker processes")
    add_no_build_arg(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Validate every point, solve the sweep, print a line per point, export; the exit status (module docstring)."""
    path = resolve_problem(args.problem)
    data = read_toml(path)
    axes = [parse_axis(text, data) for text in args.sets]  # values read as the keys' types
    points = sweep_points(data, axes, source=str(path))  # every point validated before any solve
    name = points[0].problem.name
    out = output_folder(args.out, default_output(f"sweep_{name}"))  # checked before any computation
    dask = args.scheduler is not None or args.dask_workers is not None
    cores = os.cpu_count() or 1
    chains = args.workers or (args.dask_workers if args.dask_workers else cores)
    print(f"{name}: sweep of {len(points)} points over {' x '.join(a.key for a in axes)}")
    if dask:
        with open_executor(scheduler=args.scheduler, dask_workers=args.dask_workers) as ex:
            result = solve_sweep(points, axes, surrogate_of=surrogate_for, starts=args.starts, executor=ex, n_chains=chains)
    else:
        result = solve_sweep(points, axes, surrogate_of=surrogate_for, starts=args.starts, workers=min(chains, len(points)))
    result.export(out)
    print(f"wrote sweep.csv, sweep.json, sweep.png and {sum(1 for s in result.solutions if s.success)} gait folders "
          f"(points/) to {out}/")
    if result.passed:
        return 0
    failed = [str(i + 1) for i, s in enumerate(result.solutions) if not s.passed]
    print(f"gaitopt: {name}: {len(failed)} of {len(points)} points failed (point{'s' if len(failed) > 1 else ''} "
          f"{', '.join(failed)}: their rows in {out}/sweep.csv, reasons in sweep.json)", file=sys.stderr)
    return 3
