"""``gaitopt init NAME``: write a commented template gait problem file ``NAME.toml`` to edit and solve."""

from __future__ import annotations

import argparse
import os
import re
from pathlib import Path

from gaitopt.errors import UserError
from gaitopt.io.atomic import atomic_path

#: the problem name's allowed characters (those of ``name`` in a problem file)
NAME = re.compile(r"^[A-Za-z0-9_.-]+$")

#: the template; every key is documented in docs/problem-files.md, and every commented-out
#: ``key = value`` line may be switched on as it stands (tests/cli/test_cli_problems.py checks it)
TEMPLATE = '''\
# Gait problem "{name}": the closed loop of shape changes that moves the body as [target] says,
# at the least cost.  Solve it with   gaitopt solve {file}
# Every key is documented in docs/problem-files.md; only [target] is required, and the values
# below are the defaults unless a comment says otherwise.  Numbers may be strings with pi:
# "pi/4", "-pi/2", "2*pi".
name = "{name}"                  # output folder gaitopt-out/<name>/ (letters, digits, _ - .)
description = "net rotation pi/6 per cycle, minimum path effort"
objective = "{objective}"                # path (integral of |theta'|^2), energy or torque

[swimmer]                         # the body; the defaults are the paper's
links = 3                         # 2 or 3
semi_major = 20                   # semi-major axis a of each link
aspect_ratio = 10                 # a / b
hinge_gap = 2                     # tip-to-hinge gap
hydrodynamics = "coupled"         # coupled (one BEM for all links) or decoupled
# clearance = 1.0                 # smallest allowed gap between two links (default b / 2)

[gait]
period = "2*pi"                   # period T of the loop
intervals = 40                    # collocation intervals (fewer: faster, coarser)
degree = 3                        # collocation polynomial degree
scheme = "legendre"               # or radau
theta_max = 2.6                   # shape box |theta_i| <= theta_max (rad)
closed = true                     # false: an open segment from start to end
# start = [0.0, 0.0]              # shape at t = 0 (and at T for a closed loop)
# rate_max = 4.0                  # joint-rate bound |theta_i'| <= rate_max (rad per time unit)
# clearance_safety = 0.01         # margin of the clearance at the NLP's points

[target]                          # the middle link's pose after one cycle, in its frame at t = 0
beta = "pi/6"                     # net rotation (rad, counterclockwise)
# x = 0.0                         # displacement along the initial body axis (omitted: free)
# y = 0.0                         # displacement across it (omitted: free)

[solver]
starts = 4                        # multistart initial loops (default 8)
seed = 0                          # start k uses the random generator (seed, k)
# max_iter = 1000                 # IPOPT iterations per start
# tol = 1e-8                      # IPOPT tol

[verify]                          # the re-simulation of the optimum with the direct BEM
samples = 401                     # points of the fine output grid
rotation_tol = 1e-3               # accepted |beta - beta*| (rad)
# displacement_tol = 1e-3         # accepted relative error of x, y

# [solver.ipopt]                  # any IPOPT option, passed through as given
# mu_strategy = "adaptive"
'''

OBJECTIVES = ("path", "energy", "torque")


def register(sub) -> None:
    """Add ``gaitopt init NAME [--objective OBJ]`` to the subparsers ``sub``."""
    p = sub.add_parser(
        "init",
        help="write a commented template problem file NAME.toml",
        description="Write NAME.toml (NAME may include a folder), a gait problem with every key commented, ready to "
        "edit and solve with 'gaitopt solve NAME.toml'. An existing file is never overwritten.",
    )
    p.add_argument("name", help="problem name (letters, digits, _ - .), optionally with a folder")
    p.add_argument("--objective", choices=OBJECTIVES, default="path", help="the cost to minimise (default path)")
    p.set_defaults(func=run)


def template(name: str, objective: str = "path", file: str | None = None) -> str:
    """The template problem file's text for problem ``name``.

    Examples
    --------
    >>> template("my_turn").splitlines()[5]
    'name = "my_turn"                  # output folder gaitopt-out/<name>/ (letters, digits, _ - .)'
    """
    if not NAME.match(name):
        raise UserError(f"init: name {name!r}: letters, digits, '_', '-' and '.' are allowed")
    if objective not in OBJECTIVES:
        raise UserError(f"init: objective {objective!r}: one of {', '.join(OBJECTIVES)} is allowed")
    return TEMPLATE.format(name=name, objective=objective, file=file or f"{name}.toml")


def write_template(name: str | os.PathLike, objective: str = "path") -> Path:
    """Write the template to ``NAME.toml`` atomically; refuse to overwrite. Returns the path."""
    arg = Path(name)
    stem = arg.name[: -len(".toml")] if arg.name.endswith(".toml") else arg.name
    path = arg.with_name(f"{stem}.toml")
    text = template(stem, objective, file=str(path))
    if path.exists():
        raise UserError(f"{path}: already exists; not overwritten (choose another NAME or remove the file)")
    if not path.parent.is_dir():
        raise UserError(f"{path}: folder {path.parent} does not exist")
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return path


def run(args: argparse.Namespace) -> int:
    """Write the template and say how to solve it; exit 0."""
    path = write_template(args.name, args.objective)
    print(f"wrote {path}; edit it, then: gaitopt solve {path}")
    return 0
