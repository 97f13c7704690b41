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

from gaitopt.cli.common import add_swimmer_args, flag_errors, swimmer_from_args
from gaitopt.errors import UserError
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
from gaitopt.physics.swimmer import Swimmer
from gaitopt.surrogate.store import surrogate_for

#: the option of each design parameter named by the library's errors
FLAGS = {name: "--" + name for name in ("beta", "centre", "width", "direction", "distance", "point", "refine", "period")}


def _add_swimmer_args_late(p: argparse.ArgumentParser) -> None:
    """Swimmer options after the sub-subcommand too (they override those given before it)."""
    add_swimmer_args(p, defaults=False)  # absent options keep the values given before


def _add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--period", type=float, default=2.0 * math.pi, help="duration of one cycle (default 2 pi)")
    p.add_argument("--samples", type=int, default=401, help="output samples per cycle (default 401)")
    p.add_argument("--margin", type=float, default=0.0, help="extra clearance kept by the design (default 0)")
    p.add_argument("--out", default=None, help="output folder (default results/inspect_<kind>_<links>link)")


def register(subparsers) -> None:
    """Add ``gaitopt inspect {rotate,sideways,points} ...`` to the subparsers ``subparsers``."""
    p = subparsers.add_parser(
        "inspect",
        help="curvature-inspection gaits (the paper's design by eye, automated), simulated with the direct BEM",
        description="Design a gait from the curvature of the table surrogate, simulate it with the direct BEM and "
        "export it like `gaitopt solve` (gait.csv/json/npz/mat/png).",
    )
    add_swimmer_args(p)
    sub = p.add_subparsers(dest="inspect_command", metavar="{rotate,sideways,points}")
    sub.required = True

    r = sub.add_parser("rotate", help="net rotation BETA per cycle: circle about a centre, or a loop from straight")
    _add_swimmer_args_late(r)
    r.add_argument("--beta", type=float, required=True, help="net rotation per cycle (rad)")
    r.add_argument("--centre", "--center", nargs=2, type=float, default=None, metavar=("TH1", "TH2"),
                   help="circle centre (default -1.5 1.5, the paper's (4.6))")
    r.add_argument("--from-straight", action="store_true", help="loop starting and ending at theta = 0 (Fig. 7)")
    r.add_argument("--width", type=float, default=0.6, help="--from-straight: minor/major axis ratio (default 0.6)")
    r.add_argument("--direction", type=float, default=None,
                   help="--from-straight: angle (rad) of the ray into the C region (default: along theta1 = -theta2)")
    _add_common(r)
    r.set_defaults(func=run_rotate)

    s = sub.add_parser("sideways", help="lateral displacement DISTANCE per cycle (circle about a zero of gamma_omega, gamma_u)")
    _add_swimmer_args_late(s)
    s.add_argument("--distance", type=float, required=True, help="body-frame lateral displacement per cycle")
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


def _setup(args: argparse.Namespace) -> tuple[Swimmer, object]:
    sw = swimmer_from_args(args)
    if getattr(args, "samples", 401) < 8:
        raise UserError(f"--samples: {args.samples}: at least 8 samples are required")
    margin = getattr(args, "margin", 0.0)
    if not (np.isfinite(margin) and margin >= 0):
        raise UserError(f"--margin: {margin!r}: a finite clearance margin >= 0 is required")
    return sw, surrogate_for(sw)


def _finish(args, sw: Swimmer, sur, g: LoopGait, default_name: str,
            tables: Callable[[Path], list[Callable[[], str]]] | None = None) -> int:
    """Simulate, export, report; ``tables`` (computed before anything is written) adds files."""
    out = Path(args.out) if args.out else Path("results") / f"{default_name}_{sw.links}link"
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: not a folder")
    gait = simulate_gait(sw, g, args.samples)
    with flag_errors(FLAGS):
        writers = tables(out) if tables is not None else []
    rep = export_gait(out, sw, g, gait, sur, extra={"command": "gaitopt " + " ".join(sys.argv[1:])})
    names = [w() for w in writers]
    x, y, b = rep["achieved_bem"]
    print(f"{g.kind} gait {g.params}")
    print(f"direct BEM: x = {x:.6g}, y = {y:.6g}, beta = {b:.6g} rad; max |theta| = {rep['max_abs_theta']:.4g}; "
          f"closest links {rep['min_clearance']:.4g} (clearance {sw.clearance:.4g})")
    print(f"wrote {out}/gait.{{csv,json,npz,mat,png}}" + "".join(f", {n}" for n in names))
    return 0


def run_rotate(args: argparse.Namespace) -> int:
    """``gaitopt inspect rotate``: a circle (4.6) or a loop from straight (Fig. 7) turning the body by ``--beta``."""
    sw, sur = _setup(args)
    with flag_errors(FLAGS):
        if args.from_straight:
            if args.centre is not None:
                raise UserError("--centre: not used with --from-straight (the loop passes through theta = 0)")
            g = rotation_gait_from_straight(sur, args.beta, args.direction, args.width, args.period, args.margin, sw)
            name = "inspect_rotate_from_straight"
        else:
            g = circle_rotation_gait(sur, args.beta, args.centre or (-1.5, 1.5), args.period, args.margin, sw)
            name = "inspect_rotate"
    return _finish(args, sw, sur, g, name)


def run_sideways(args: argparse.Namespace) -> int:
    """``gaitopt inspect sideways``: a circle about a zero-curvature crossing moving the body ``--distance`` sideways."""
    sw, sur = _setup(args)
    with flag_errors(FLAGS):
        g = sideways_gait(sur, args.distance, args.point, args.period, args.refine, args.margin, sw)

    def tables(out: Path) -> list[Callable[[], str]]:
        writers = []
        if args.scaling:
            rows = sideways_scaling(sw, sur, args.scaling, point=g.params["point_index"])
            writers.append(lambda: write_scaling(out, rows, sw) or "scaling.{md,json}")
        if args.all_points:
            pts = sideways_points(sw, sur, args.distance, args.period)
            writers.append(lambda: write_points(out, pts, sw, args.distance) or "points.{md,json}")
        return writers

    return _finish(args, sw, sur, g, "inspect_sideways", tables)


def run_points(args: argparse.Namespace) -> int:
    """``gaitopt inspect points``: the valid shapes where ``gamma_omega = gamma_u = 0`` (Fig. 15)."""
    sw, sur = _setup(args)
    pts = zero_curvature_points(sur)
    if args.json:
        print(json.dumps(pts))
        return 0
    print("crossings of gamma_omega = 0 and gamma_u = 0 (valid shapes), by decreasing |gamma_v|:")
    for k, p in enumerate(pts):
        print(f"  {k}: theta = ({p['theta'][0]:.5f}, {p['theta'][1]:.5f}), gamma_v = {p['gamma'][1]:.5g}, "
              f"clearance margin {p['clearance']:.4g}")
    return 0
