"""``gaitopt connection``: the connection A(theta) and curvature at one shape, from the direct BEM."""

from __future__ import annotations

import argparse
import json

import numpy as np

from gaitopt.cli.common import add_swimmer_args, swimmer_from_args
from gaitopt.errors import UserError


def register(sub) -> None:
    """Add the ``connection`` subcommand to the subparsers ``sub``."""
    p = sub.add_parser("connection", help="connection A(theta) and curvature at one shape (direct BEM)")
    add_swimmer_args(p)
    p.add_argument("--theta", nargs=2, type=float, required=True, metavar=("TH1", "TH2"))
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print ``A(theta)`` (eq. 2.9) and the curvature (eq. 4.2) at ``args.theta`` (or JSON)."""
    sw = swimmer_from_args(args)
    th = np.array(args.theta, dtype=float)
    if not np.all(np.abs(th) <= np.pi):  # also rejects nan
        raise UserError(f"--theta: {args.theta!r}: two angles in [-pi, pi] radians are allowed")
    A = sw.connection(th)
    gamma = sw.curvature(th)
    out = {"theta": th.tolist(), "A": A.tolist(), "curvature": gamma.tolist()}
    if args.json:
        print(json.dumps(out))
    else:
        np.set_printoptions(precision=10, suppress=True)
        print(f"A(theta = {th.tolist()}) (rows u, v, omega; columns theta1, theta2):\n{A}")
        print(f"curvature (u, v, omega): {gamma}")
    return 0
