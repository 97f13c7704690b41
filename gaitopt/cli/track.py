"""``gaitopt track PROBLEM.toml``: follow a planar path with the paper's adiabatic gaits and the optimal tracker."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from gaitopt.cli.common import add_no_build_arg, default_output, output_folder
from gaitopt.errors import UserError
from gaitopt.io.shipped import resolve_problem
from gaitopt.physics.swimmer import InvalidShapeError
from gaitopt.tracking.problem import TrackProblem, load_track_problem
from gaitopt.tracking.runner import problem_surrogate, solve_track, sweep_limits, write_limits, write_outputs


def register(sub) -> None:
    """Add ``gaitopt track PROBLEM.toml [--out DIR]`` to the subparsers ``sub``."""
    p = sub.add_parser("track", help="follow a planar path: the paper's adiabatic gaits and an optimal tracker")
    p.add_argument("problem", help="tracking problem file (problems/track_*.toml)")
    p.add_argument("--out", help="output folder (default gaitopt-out/<problem name>/)")
    p.add_argument("--no-animation", action="store_true", help="skip the GIFs")
    p.add_argument("--weight", type=float, help="override track.optimal.weight (the tracking term's weight)")
    p.add_argument("--family", choices=("circle", "optimal"), help="override [family] kind: the paper's circle family "
                   "(5.1) or the family of minimum-effort gaits over the turning rate")
    p.add_argument("--summary-only", action="store_true", help="write tracking.json only")
    p.add_argument("--quiet", action="store_true", help="only the summary lines")
    add_no_build_arg(p)
    p.add_argument("--sweep", metavar="SCALES", help="instead: the adiabatic method's error on the path scaled by "
                   "each factor (comma-separated), written to limits.csv/json/png")
    p.add_argument("--sweep-model", choices=("surrogate", "bem"), default="surrogate",
                   help="what simulates the sweep's runs (default: the surrogate the fit uses)")
    p.set_defaults(func=run)


def parse_scales(text: str) -> list[float]:
    """The ``--sweep`` value: comma-separated positive scale factors.

    Examples
    --------
    >>> parse_scales("0.5, 1,2")
    [0.5, 1.0, 2.0]
    """
    try:
        vals = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        vals = []
    if not vals or not all(math.isfinite(v) and v > 0 for v in vals):
        raise UserError(f"--sweep {text!r}: a comma-separated list of positive scale factors (e.g. 0.25,0.5,1,2) is allowed")
    return vals


def run_sweep(args: argparse.Namespace, problem: TrackProblem, out_dir: Path, say) -> int:
    """``--sweep``: the adiabatic method on scaled copies of the path, written to limits.csv/json/png."""
    scales = parse_scales(args.sweep)
    surrogate, src = problem_surrogate(problem)
    model = problem.swimmer if args.sweep_model == "bem" else surrogate
    say(f"sweep of the path's scale {scales} (adiabatic method, simulated with the {args.sweep_model})")
    rows = sweep_limits(problem, scales, surrogate, model=model, log=say)
    write_limits(problem, rows, out_dir, args.sweep_model, src)
    say(f"wrote {out_dir / 'limits.csv'}, limits.json, limits.png")
    return 0


def run(args: argparse.Namespace) -> int:
    """Run ``gaitopt track``: solve the problem's methods and write the outputs (or the ``--sweep``)."""
    problem = load_track_problem(resolve_problem(args.problem))
    out_dir = output_folder(args.out, default_output(problem.name))
    if args.no_animation:
        problem.animate = False
    if args.family is not None:
        problem.family = args.family
    if args.weight is not None:
        if not (math.isfinite(args.weight) and args.weight >= 0):
            raise UserError(f"--weight {args.weight!r}: a number >= 0 is allowed")
        problem.optimal.weight = float(args.weight)

    def say(s: str) -> None:
        if not args.quiet:
            print(s, flush=True)

    if args.sweep:
        return run_sweep(args, problem, out_dir, say)

    say(f"gaitopt track {problem.file}: {problem.name} ({', '.join(problem.methods)}), output {out_dir}")
    try:
        out = solve_track(problem, log=say, ipopt_log=True)
    except InvalidShapeError as err:
        raise UserError(f"{problem.file}: the planned shapes leave the valid region ({err})") from None
    summary = write_outputs(problem, out, out_dir, log=say, summary_only=args.summary_only)
    for name, m in summary["methods"].items():
        print(f"{name:10s} max error {m['max_error']:9.4g}  rms {m['rms_error']:9.4g}  heading rms {m['rms_heading_error']:.3g} rad  "
              f"effort {m['effort']:9.4g}")
    say(f"wrote {out_dir / 'tracking.json'}")
    return 0
