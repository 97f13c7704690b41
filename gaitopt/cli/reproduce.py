"""``gaitopt reproduce [--quick] [--out DIR] [--grid N] [--no-progress]``: the paper's report (results/REPORT.md)."""

from __future__ import annotations

import argparse
from pathlib import Path

from gaitopt.cli.common import add_no_build_arg, default_output, output_folder
from gaitopt.errors import UserError
from gaitopt.reproduce.report import run as run_report
from gaitopt.reproduce.settings import GRID_RANGE


def register(sub) -> None:
    """Add the ``reproduce`` subcommand to the subparsers ``sub``."""
    p = sub.add_parser("reproduce", help="regenerate the paper's figures and claims (results/REPORT.md)")
    p.add_argument("--quick", action="store_true", help="coarse grids built on the fly (well under two minutes)")
    p.add_argument("--out", default=str(default_output("reproduce")),
                   help="output directory (default gaitopt-out/reproduce/; results/regenerate.sh: --out results)")
    p.add_argument("--grid", type=int, default=None,
                   help="points per axis of maps sampled on the fly (default 13 with --quick, 59 for the decoupled maps)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_no_build_arg(p)
    p.set_defaults(func=run)


def _check_args(args: argparse.Namespace) -> None:
    """The flags' errors, before anything is computed: ``--grid`` out of range, ``--out`` not a usable folder."""
    lo, hi = GRID_RANGE
    if args.grid is not None and not (lo <= args.grid <= hi):
        raise UserError(f"--grid: {args.grid!r}: an integer number of points per axis in [{lo}, {hi}] is allowed")
    output_folder(args.out, default_output("reproduce"))


def run(args: argparse.Namespace) -> int:
    """Run ``gaitopt reproduce``: write the report and say where."""
    _check_args(args)
    res = run_report(args.out, quick=args.quick, grid=args.grid, progress=not args.no_progress)
    print(f"wrote {Path(args.out) / 'REPORT.md'} and {Path(args.out) / 'report'}/ ({res['runtime_s']:.0f} s)")
    return 0
