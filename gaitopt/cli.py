"""Command-line interface: ``gaitopt <command> ...``.

Each feature module registers its own subcommand through ``register_cli(subparsers)``;
this module holds the physics commands (``connection``, ``simulate``), the dispatch and the
error policy: a user mistake is one line on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from pathlib import Path

import numpy as np

from .connection import InvalidShapeError, Swimmer
from .errors import UserError

#: modules that contribute subcommands (each defines ``register_cli(subparsers)``)
PLUGINS = [
    "gaitopt.tables",  # table build / table info
    "gaitopt.solution",  # solve
    "gaitopt.gaits",  # inspect
    "gaitopt.compare",  # compare
    "gaitopt.reproduce",  # reproduce
    "gaitopt.track",  # track
]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        raise UserError(f"{self.prog}: {message}")


def add_swimmer_args(p: argparse.ArgumentParser) -> None:
    """The swimmer options shared by the commands."""
    p.add_argument("--links", type=int, choices=(2, 3), default=3, help="number of links (default 3)")
    p.add_argument("--decoupled", action="store_true", help="hydrodynamically decoupled links")
    p.add_argument("--semi-major", type=float, default=20.0, help="semi-major axis a (default 20)")
    p.add_argument("--aspect-ratio", type=float, default=10.0, help="a / b (default 10)")
    p.add_argument("--hinge-gap", type=float, default=2.0, help="tip-to-hinge gap (default 2)")


def swimmer_from_args(args: argparse.Namespace) -> Swimmer:
    try:
        return Swimmer(
            links=args.links,
            semi_major=args.semi_major,
            aspect_ratio=args.aspect_ratio,
            hinge_gap=args.hinge_gap,
            hydrodynamics="decoupled" if args.decoupled else "coupled",
        )
    except ValueError as err:
        raise UserError(str(err)) from None


def _cmd_connection(args: argparse.Namespace) -> int:
    sw = swimmer_from_args(args)
    th = np.array(args.theta, dtype=float)
    if not np.all(np.isfinite(th)):
        raise UserError(f"--theta: {args.theta!r}: two finite angles in radians are allowed")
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


def read_gait_csv(path: str) -> tuple[np.ndarray, np.ndarray]:
    """Read ``t, theta1, theta2`` columns from a CSV with a header (other columns ignored)."""
    p = Path(path)
    if not p.is_file():
        raise UserError(f"{path}: no such file")
    try:
        with p.open() as f:
            header = f.readline().strip()
        names = [h.strip() for h in header.split(",")]
        missing = [c for c in ("t", "theta1", "theta2") if c not in names]
        if missing:
            raise UserError(f"{path}: header {header!r} lacks column(s) {', '.join(missing)}; required: t,theta1,theta2")
        data = np.loadtxt(p, delimiter=",", skiprows=1, ndmin=2)
    except UserError:
        raise
    except (ValueError, OSError) as err:
        raise UserError(f"{path}: cannot read numeric CSV data ({err})") from None
    if data.shape[1] != len(names):
        raise UserError(f"{path}: rows have {data.shape[1]} values but the header names {len(names)} columns")
    t = data[:, names.index("t")]
    th = data[:, [names.index("theta1"), names.index("theta2")]]
    if t.size < 4:
        raise UserError(f"{path}: t has {t.size} rows; at least 4 samples are required")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(th))):
        raise UserError(f"{path}: non-finite values in t, theta1 or theta2; finite numbers are required")
    bad = np.nonzero(np.diff(t) <= 0)[0]
    if bad.size:
        i = int(bad[0]) + 2
        raise UserError(f"{path}: column t is not strictly increasing at data row {i} (t = {t[i - 1]!r}); t must increase")
    return t, th


def _cmd_simulate(args: argparse.Namespace) -> int:
    from .simulate import simulate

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


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="gaitopt", description="Optimal swimming gaits in a perfect planar fluid.")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    sub.required = True
    p = sub.add_parser("connection", help="connection A(theta) and curvature at one shape (direct BEM)")
    add_swimmer_args(p)
    p.add_argument("--theta", nargs=2, type=float, required=True, metavar=("TH1", "TH2"))
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_cmd_connection)
    p = sub.add_parser("simulate", help="simulate a gait CSV (t,theta1,theta2) with the direct BEM connection")
    p.add_argument("gait", help="CSV file with a header containing t,theta1,theta2")
    add_swimmer_args(p)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_cmd_simulate)
    for name in PLUGINS:
        try:
            mod = importlib.import_module(name)
        except ModuleNotFoundError as err:
            if err.name == name:
                continue
            raise
        if hasattr(mod, "register_cli"):
            mod.register_cli(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``gaitopt`` console script."""
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        return int(args.func(args) or 0)
    except (UserError, InvalidShapeError) as err:
        print(f"gaitopt: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("gaitopt: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
