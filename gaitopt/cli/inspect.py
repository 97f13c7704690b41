"""``gaitopt inspect rotate|sideways|points``: curvature-inspection gaits (paper secs. 4.1, 4.5), designed,
simulated with the direct BEM and exported like ``gaitopt solve``."""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

from gaitopt.cli.common import (
    add_no_build_arg,
    add_swimmer_args,
    default_output,
    finite_float,
    flag_errors,
    output_folder,
    swimmer_from_args,
)
from gaitopt.errors import UserError, shown
from gaitopt.inspection.design import (
    circle_rotation_gait,
    rotation_gait_from_straight,
    sideways_gait,
    zero_curvature_points,
)
from gaitopt.inspection.loops import LoopGait
from gaitopt.inspection.report import (
    export_gait,
    sideways_points,
    sideways_scaling,
    simulate_gait,
    write_points,
    write_scaling,
)
from gaitopt.io.atomic import output_set
from gaitopt.physics.swimmer import Swimmer
from gaitopt.surrogate.store import surrogate_for

#: output samples per cycle (``--samples``): the range of ``verify.samples`` in problem files
MIN_SAMPLES, MAX_SAMPLES = 8, 100001
#: the option of each design parameter named by the library's errors
FLAGS = {name: "--" + name for name in ("beta", "centre", "width", "direction", "distance", "point", "refine", "period")}


def _add_swimmer_args_late(p: argparse.ArgumentParser) -> None:
    """Swimmer options after the sub-subcommand too (they override those given before it)."""
    add_swimmer_args(p, defaults=False)  # absent options keep the values given before


def _add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--period", type=finite_float, default=2.0 * math.pi, help="duration of one cycle (default 2 pi)")
    p.add_argument("--samples", type=int, default=401, help=f"output samples per cycle, {MIN_SAMPLES} to {MAX_SAMPLES} (default 401)")
    p.add_argument("--margin", type=float, default=0.0, help="extra clearance kept by the design (default 0)")
    p.add_argument("--out", default=None, help="output folder (default gaitopt-out/inspect_<kind>_<links>link)")


def register(subparsers) -> None:
    """Add ``gaitopt inspect {rotate,sideways,points} ...`` to the subparsers ``subparsers``."""
    p = subparsers.add_parser(
        "inspect",
        help="curvature-inspection gaits (the paper's design by eye, automated), simulated with the direct BEM",
        description="Design a gait from the curvature of the table surrogate, simulate it with the direct BEM and "
        "export it like `gaitopt solve` (gait.csv/json/npz/mat/png).",
    )
    add_swimmer_args(p)
    add_no_build_arg(p)
    sub = p.add_subparsers(dest="inspect_command", metavar="{rotate,sideways,points}")
    sub.required = True

    r = sub.add_parser("rotate", help="net rotation BETA per cycle: circle about a centre, or a loop from straight")
    _add_swimmer_args_late(r)
    r.add_argument("--beta", type=finite_float, required=True, help="net rotation per cycle (rad)")
    r.add_argument("--centre", "--center", nargs=2, type=float, default=None, metavar=("TH1", "TH2"),
                   help="circle centre (default -1.5 1.5, the paper's (4.6))")
    r.add_argument("--from-straight", action="store_true", help="loop starting and ending at theta = 0 (Fig. 7)")
    r.add_argument("--width", type=float, default=0.6, help="--from-straight: minor/major axis ratio (default 0.6)")
    r.add_argument("--direction", type=finite_float, default=None,
                   help="--from-straight: angle (rad) of the ray into the C region (default: along theta1 = -theta2)")
    _add_common(r)
    r.set_defaults(func=run_rotate)

    s = sub.add_parser("sideways", help="lateral displacement DISTANCE per cycle (circle about a zero of gamma_omega, gamma_u)")
    _add_swimmer_args_late(s)
    s.add_argument("--distance", type=finite_float, required=True, help="body-frame lateral displacement per cycle")
    s.add_argument("--point", type=int, default=None, help="index of the crossing (see `gaitopt inspect points`)")
    s.add_argument("--refine", action="store_true", help="correct the radius so the surrogate simulation meets DISTANCE")
    s.add_argument("--scaling", nargs="+", type=float, default=None, metavar="D",
                   help="also simulate these distances and tabulate how the parasitic motion shrinks (scaling.md/json)")
    s.add_argument("--all-points", action="store_true",
                   help="also simulate the circle about every crossing and tabulate them (points.md/json)")
    _add_common(s)
    s.set_defaults(func=run_sideways)

    q = sub.add_parser("points", help="list the valid shapes where gamma_omega = gamma_u = 0")
    _add_swimmer_args_late(q)
    q.add_argument("--json", action="store_true", help="print JSON")
    q.set_defaults(func=run_points)


def _setup(args: argparse.Namespace, default_name: str | None = None) -> tuple[Swimmer, object, Path | None]:
    """The swimmer, its surrogate and (for a command that writes, named ``default_name``) the checked output folder."""
    sw = swimmer_from_args(args)
    if not MIN_SAMPLES <= getattr(args, "samples", 401) <= MAX_SAMPLES:
        raise UserError(f"--samples: {args.samples}: {MIN_SAMPLES} to {MAX_SAMPLES} samples are allowed")
    scaling = getattr(args, "scaling", None) or []
    if not all(math.isfinite(d) and d != 0 for d in scaling):
        raise UserError(f"--scaling: {shown(scaling)}: non-zero finite lateral displacements are allowed")
    margin = getattr(args, "margin", 0.0)
    if not (np.isfinite(margin) and margin >= 0):
        raise UserError(f"--margin: {margin!r}: a finite clearance margin >= 0 is required")
    out = None if default_name is None else output_folder(args.out, default_output(f"{default_name}_{sw.links}link"))
    return sw, surrogate_for(sw), out


def _finish(args, sw: Swimmer, sur, g: LoopGait, out: Path,
            tables: Callable[[], list[Callable[[Path], str]]] | None = None) -> int:
    """Simulate, export, report; ``tables`` (computed before anything is written) adds writers of
    further files (each given the folder, returning what it wrote), all in one output set."""
    gait = simulate_gait(sw, g, args.samples)
    with flag_errors(FLAGS):
        writers = tables() if tables is not None else []
    with output_set(out, "--out") as stage:
        rep = export_gait(stage, sw, g, gait, sur, extra={"command": "gaitopt " + " ".join(sys.argv[1:])})
        names = [w(stage) for w in writers]
    x, y, b = rep["achieved_bem"]
    print(f"{g.kind} gait {g.params}")
    print(f"direct BEM: x = {x:.6g}, y = {y:.6g}, beta = {b:.6g} rad; max |theta| = {rep['max_abs_theta']:.4g}; "
          f"closest links {rep['min_clearance']:.4g} (clearance {sw.clearance:.4g})")
    print(f"wrote {out}/gait.{{csv,json,npz,mat,png}}" + "".join(f", {n}" for n in names))
    return 0


def run_rotate(args: argparse.Namespace) -> int:
    """``gaitopt inspect rotate``: a circle (4.6) or a loop from straight (Fig. 7) turning the body by ``--beta``."""
    sw, sur, out = _setup(args, "inspect_rotate_from_straight" if args.from_straight else "inspect_rotate")
    with flag_errors(FLAGS):
        if args.from_straight:
            if args.centre is not None:
                raise UserError("--centre: not used with --from-straight (the loop passes through theta = 0)")
            g = rotation_gait_from_straight(sur, args.beta, args.direction, args.width, args.period, args.margin, sw)
        else:
            g = circle_rotation_gait(sur, args.beta, args.centre or (-1.5, 1.5), args.period, args.margin, sw)
    return _finish(args, sw, sur, g, out)


def run_sideways(args: argparse.Namespace) -> int:
    """``gaitopt inspect sideways``: a circle about a zero-curvature crossing moving the body ``--distance`` sideways."""
    sw, sur, out = _setup(args, "inspect_sideways")
    with flag_errors(FLAGS):
        g = sideways_gait(sur, args.distance, args.point, args.period, args.refine, args.margin, sw)

    def tables() -> list[Callable[[Path], str]]:
        writers = []
        if args.scaling:
            rows = sideways_scaling(sw, sur, args.scaling, point=g.params["point_index"])
            writers.append(lambda folder: write_scaling(folder, rows, sw) or "scaling.{md,json}")
        if args.all_points:
            pts = sideways_points(sw, sur, args.distance, args.period)
            writers.append(lambda folder: write_points(folder, pts, sw, args.distance) or "points.{md,json}")
        return writers

    return _finish(args, sw, sur, g, out, tables)


def run_points(args: argparse.Namespace) -> int:
    """``gaitopt inspect points``: the valid shapes where ``gamma_omega = gamma_u = 0`` (Fig. 15)."""
    sw, sur, _ = _setup(args)
    pts = zero_curvature_points(sur)
    if args.json:
        print(json.dumps(pts))
        return 0
    print("crossings of gamma_omega = 0 and gamma_u = 0 (valid shapes), by decreasing |gamma_v|:")
    for k, p in enumerate(pts):
        print(f"  {k}: theta = ({p['theta'][0]:.5f}, {p['theta'][1]:.5f}), gamma_v = {p['gamma'][1]:.5g}, "
              f"clearance margin {p['clearance']:.4g}")
    return 0
