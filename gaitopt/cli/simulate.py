"""``gaitopt simulate``: the final pose of a gait CSV, integrated with the direct BEM connection."""

from __future__ import annotations

import argparse
import json

import numpy as np

from gaitopt.cli.common import add_swimmer_args, swimmer_from_args
from gaitopt.io.gaitfile import read_gait_csv
from gaitopt.physics.motion import simulate


def register(sub) -> None:
    """Add the ``simulate`` subcommand to the subparsers ``sub``."""
    p = sub.add_parser("simulate", help="simulate a gait CSV (t,theta1,theta2) with the direct BEM connection")
    p.add_argument("gait", help="CSV file with a header containing t,theta1,theta2")
    add_swimmer_args(p)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Integrate the gait CSV ``args.gait`` with the direct BEM connection; print the final pose (or JSON)."""
    sw = swimmer_from_args(args)
    t, th = read_gait_csv(args.gait)
    for k in range(t.size):
        sw.check_shape(th[k])
    poses = simulate(sw, t, th)
    out = {
        "final_pose": poses[-1].tolist(),
        "swimmer": {"links": sw.links, "hydrodynamics": sw.hydrodynamics},
        "t": [float(t[0]), float(t[-1])],
        "samples": int(t.size),
        "closed": bool(np.allclose(th[0], th[-1], atol=1e-9, rtol=0.0)),
    }
    if args.json:
        print(json.dumps(out))
    else:
        x, y, b = poses[-1]
        print(f"final pose: x = {x:.10g}, y = {y:.10g}, beta = {b:.10g} rad")
    return 0
