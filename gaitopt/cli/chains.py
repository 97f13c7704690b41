"""``gaitopt chains``: the cost of a net rotation for 2- to 6-link chains of one total length, with curvature maps on 2-D slices."""

from __future__ import annotations

import argparse
import json
import math

from gaitopt.cli.common import default_output, output_folder, positive_int
from gaitopt.errors import UserError
from gaitopt.io.atomic import output_set
from gaitopt.plotting.chains import slices_figure
from gaitopt.plotting.common import figure_png
from gaitopt.theory.chains import curvature_grid, equal_length_body, solve_chains, table_markdown

DEFAULT_LINKS = "2,3,4,5"


def register(sub) -> None:
    """Add ``gaitopt chains [--links 2,3,4,5] [--intervals N] [--starts N] [--out DIR]`` to the subparsers ``sub``."""
    p = sub.add_parser(
        "chains",
        help="cost of a pi/4 turn for 2- to 6-link chains of the paper body's length (direct BEM), curvature slices",
        description="Solve the least-path-effort closed gait turning by pi/4 per cycle for chains of 2..6 links with the "
        "tip-to-tip length of the paper's three-link body (direct BEM in the loop), verify each on the direct BEM and "
        "write chains.md, chains.json, one gait folder per body and chains_curvature.png (gamma_omega on 2-D slices).",
    )
    p.add_argument("--links", default=DEFAULT_LINKS, help=f"comma-separated link counts in 2..6 (default {DEFAULT_LINKS})")
    p.add_argument("--intervals", type=positive_int, default=16, help="collocation intervals (default 16)")
    p.add_argument("--starts", type=positive_int, default=2, help="travelling-wave starts per body (default 2)")
    p.add_argument("--grid", type=positive_int, default=41, help="points per axis of the curvature slices (default 41)")
    p.add_argument("--out", help="output folder (default gaitopt-out/chains/)")
    p.set_defaults(func=run)


def parse_links(text: str) -> tuple[int, ...]:
    """``"2,3,4"`` -> ``(2, 3, 4)``; a one-line error naming ``--links`` otherwise.

    Examples
    --------
    >>> parse_links("2, 4")
    (2, 4)
    """
    try:
        out = tuple(int(v) for v in text.split(","))
    except ValueError:
        out = ()
    if not out or any(not 2 <= n <= 6 for n in out) or len(set(out)) != len(out):
        raise UserError(f"--links {text!r}: distinct link counts in 2..6, comma-separated (e.g. 2,3,4,5) are allowed")
    return out


def run(args: argparse.Namespace) -> int:
    """Solve, verify and write the study; exit 0 when every body passed, else 3."""
    links = parse_links(args.links)
    if args.intervals < 4:
        raise UserError(f"--intervals {args.intervals}: at least 4 is allowed")
    out = output_folder(args.out, default_output("chains"))
    command = "gaitopt chains " + " ".join(f"--{k} {getattr(args, k)}" for k in ("links", "intervals", "starts", "grid"))
    results = solve_chains(links, math.pi / 4, args.intervals, args.starts)
    rows = [r.row() for r in results]
    maps = [(f"{n} links", pair, m) for n in links if n >= 4 for pair, m in curvature_grid(equal_length_body(n), n=args.grid)]
    with output_set(out) as stage:
        (stage / "chains.md").write_text("# Turning by pi/4: 2 to 6 links of one length\n\n" + table_markdown(rows, command))
        (stage / "chains.json").write_text(json.dumps({"command": command, "rows": rows}, indent=2))
        for r in results:
            r.solution.export(stage / f"links_{r.links}")
        if maps:
            (stage / "chains_curvature.png").write_bytes(figure_png(slices_figure(maps)))
    print(table_markdown(rows, command))
    print(f"wrote chains.md, chains.json, {len(results)} gait folders{', chains_curvature.png' if maps else ''} to {out}/")
    return 0 if all(r["passed"] for r in rows) else 3
