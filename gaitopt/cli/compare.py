"""``gaitopt compare PROBLEM.toml``: the optimal gait against the curvature-inspection gait for the same target."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from gaitopt.cli.common import add_no_build_arg, default_output, flag_errors, output_folder, positive_int
from gaitopt.inspection.compare import NotConverged, compare_problem
from gaitopt.io.shipped import resolve_problem
from gaitopt.optimal.problem import load_problem

#: the option of each parameter of :func:`~gaitopt.inspection.compare.compare_problem` named by its errors
FLAGS = {"centre": "--centre", "out_dir": "--out"}


def register(sub) -> None:
    """Add ``gaitopt compare PROBLEM.toml [--out DIR] [--starts N] [--workers N] [--centre C1 C2] [--verbose]``."""
    p = sub.add_parser(
        "compare",
        help="optimal gait vs the curvature-inspection gait for the same target (costs, motion, clearance)",
        description="Solve a problem file, design the curvature-inspection gait for the same target and period, "
        "re-simulate both with the direct BEM and tabulate them (comparison.json/md/png). Exit 0 ok, 1 not converged, "
        "2 bad input, 3 the optimum costs more than an inspection gait that meets the same target.",
    )
    p.add_argument("problem", help="problem file (TOML) with a rotation (beta) or sideways (y) target")
    p.add_argument("--out", help="output folder (default gaitopt-out/compare_<problem name>/)")
    p.add_argument("--starts", type=positive_int, help="multistart loops besides the inspection seed (default: solver.starts)")
    p.add_argument("--workers", type=positive_int, help="worker processes (default: min(starts, CPUs))")
    add_no_build_arg(p)
    p.add_argument("--centre", "--center", nargs=2, type=float, default=None, metavar=("TH1", "TH2"),
                   help="centre of the inspection circle for rotations (default -1.5 1.5)")
    p.add_argument("--verbose", action="store_true", help="show IPOPT's raw output")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Compare, print both gaits' poses and costs; exit 1 if not converged, 3 if the optimum costs more."""
    problem = load_problem(resolve_problem(args.problem))
    out = output_folder(args.out, default_output(f"compare_{problem.name}"))
    try:
        with flag_errors(FLAGS):
            res = compare_problem(problem, out, starts=args.starts, workers=args.workers, verbose=args.verbose,
                                  centre=args.centre)
    except NotConverged as err:
        print(f"gaitopt: compare: {err}", file=sys.stderr)
        return 1
    o, i = res["optimal"], res["inspection"]
    obj = res["objective"]
    print(f"optimal:    BEM pose {np.round(o['achieved_bem'], 5).tolist()}, {obj} cost {o['cost'][obj]:.6g}")
    print(f"inspection: BEM pose {np.round(i['achieved_bem'], 5).tolist()}, {obj} cost {i['cost'][obj]:.6g}")
    print(f"wrote comparison.json, comparison.md, comparison.png, optimal/, inspection/ to {out}/")
    if res["cost_check"] == "FAILED":
        print(f"gaitopt: compare: the optimum costs more than the inspection gait under {obj}", file=sys.stderr)
        return 3
    return 0
