"""``gaitopt problems``: the problem files shipped with the package, one line each (or one file's text)."""

from __future__ import annotations

import argparse

from gaitopt.io.shipped import resolve_problem, shipped_problems


def register(sub) -> None:
    """Add ``gaitopt problems [--show NAME] [--paths]`` to the subparsers ``sub``."""
    p = sub.add_parser(
        "problems",
        help="list the shipped problem files (any command taking a problem file accepts their names)",
        description="List the problem files installed with gaitopt, one line each: name, kind (gait: solve/compare; "
        "track: track) and description. 'gaitopt solve NAME' solves one; '--show NAME' prints its text to copy and edit.",
    )
    p.add_argument("--show", metavar="NAME", help="print the text of this problem file instead")
    p.add_argument("--paths", action="store_true", help="add each file's location")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the list (or the file of ``--show``); exit 0."""
    if args.show:
        print(resolve_problem(args.show).read_text(), end="")
        return 0
    problems = shipped_problems()
    width = max(len(p.name) for p in problems)
    for p in problems:
        where = f"  [{p.path}]" if args.paths else ""
        print(f"{p.name:<{width}}  {p.kind:<5}  {p.description}{where}")
    return 0
