"""``gaitopt table build|check|info``: build (or confirm) a swimmer's connection table, check the shipped ones, list them."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from gaitopt.cli.common import add_swimmer_args, finite_float, output_folder, positive_int, swimmer_from_args
from gaitopt.errors import UserError
from gaitopt.io.atomic import check_output_file, output_set, write_json, write_text
from gaitopt.physics.swimmer import Swimmer
from gaitopt.surrogate.accuracy import MIN_SAMPLES, accuracy_markdown, accuracy_report, check_accuracy
from gaitopt.surrogate.build import build_table, estimate_build_seconds
from gaitopt.surrogate.executors import open_executor
from gaitopt.surrogate.store import builds_allowed, cache_dir, cache_path, get_table, list_tables, shipped_table_path
from gaitopt.surrogate.table import DEFAULT_RANGE, DEFAULT_STEP, Table, TableFileError, table_key


def register(sub) -> None:
    """Add ``gaitopt table build``, ``gaitopt table check`` and ``gaitopt table info`` to the subparsers ``sub``."""
    p = sub.add_parser("table", help="build and list connection tables")
    tsub = p.add_subparsers(dest="table_command", parser_class=type(p))
    tsub.required = True
    b = tsub.add_parser("build", help="build (or confirm) the table of a swimmer")
    add_swimmer_args(b)
    b.add_argument("--range", nargs=2, type=finite_float, metavar=("LO", "HI"), help=f"angle range (default {DEFAULT_RANGE[0]} {DEFAULT_RANGE[1]})")
    b.add_argument("--step", type=finite_float, help=f"base grid step in radians (default {DEFAULT_STEP})")
    b.add_argument("--workers", type=positive_int, help="worker processes (default: all cores)")
    b.add_argument("--scheduler", metavar="ADDRESS", help="run the BEM tasks on an existing Dask cluster, e.g. tcp://HOST:8786 (pip install 'gaitopt[dask]')")
    b.add_argument("--dask-workers", type=positive_int, metavar="N", help="run them on a local Dask cluster of N worker processes")
    b.add_argument("--check", type=check_count, default=0, metavar="N",
                   help=f"measure accuracy at N >= {MIN_SAMPLES} random valid shapes and record it (0: no check)")
    b.add_argument("--out", help="write here instead of the cache (.npz)")
    b.add_argument("--force", action="store_true", help="rebuild even if a shipped or cached table exists")
    b.add_argument("--quiet", action="store_true", help="no progress bar")
    b.set_defaults(func=run_build)
    c = tsub.add_parser("check", help="surrogate of the shipped tables against the direct BEM (accuracy report)")
    c.add_argument("--links", type=int, choices=(2, 3), help="only this swimmer (default: both shipped tables)")
    c.add_argument("--samples", type=sample_count, default=400, help=f"random valid shapes, at least {MIN_SAMPLES} (default 400)")
    c.add_argument("--seed", type=int, default=0)
    c.add_argument("--workers", type=positive_int, help="worker processes (default: all cores)")
    c.add_argument("--out", help="folder for surrogate_accuracy.md and .json")
    c.add_argument("--quiet", action="store_true", help="no progress bar")
    c.add_argument("--no-build", action="store_true", help="refuse (one line, exit 2) instead of building a missing table")
    c.set_defaults(func=run_check)
    i = tsub.add_parser("info", help="list shipped and cached tables")
    i.add_argument("--json", action="store_true", help="print JSON")
    i.set_defaults(func=run_info)


def sample_count(text: str) -> int:
    """argparse type: a number of accuracy test shapes, at least :data:`MIN_SAMPLES`.

    Examples
    --------
    >>> sample_count("400")
    400
    """
    v = positive_int(text)
    if v < MIN_SAMPLES:
        raise argparse.ArgumentTypeError(f"{text!r}: at least {MIN_SAMPLES} shapes are allowed (a third uniform, a third near each contact)")
    return v


def check_count(text: str) -> int:
    """argparse type: 0 (no accuracy check) or a :func:`sample_count`.

    Examples
    --------
    >>> check_count("0"), check_count("12")
    (0, 12)
    """
    if text.strip() == "0":
        return 0
    try:
        return sample_count(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"{text!r}: 0 (no check) or an integer >= {MIN_SAMPLES} is allowed") from None


def _existing_table(sw: Swimmer, rng: tuple, step: float, key: str) -> Path | None:
    """The shipped or cached file of this table if it loads (a broken one: a warning, rebuilt)."""
    for path in (shipped_table_path(sw, rng, step), cache_path(key)):
        if path is None or not path.is_file():
            continue
        try:
            Table.load(path, key)
            return path
        except TableFileError as err:
            print(f"gaitopt: warning: rebuilding: {err}", file=sys.stderr)
    return None


def _print_built(tab: Table, path: Path) -> None:
    """The summary of a new table."""
    m = tab.meta
    print(f"table written: {path}")
    print(f"  grid {m['grid']['shape'][0]}x{m['grid']['shape'][1]}, {len(tab.patches)} patch(es), valid fraction {m['valid_fraction']:.3f}, "
          f"{m['computed_nodes']} nodes with BEM physics, built in {m['build_seconds']:.0f} s")
    if "accuracy" in m:
        a = m["accuracy"]
        print(f"  surrogate vs BEM at {a['samples']} shapes: max |dA| / max|A| = {a['A']['max']:.2e} (RMS {a['A']['rms']:.2e}), "
              f"max |dgamma| / max|gamma| = {a['gamma']['max']:.2e}")


def run_build(args: argparse.Namespace) -> int:
    """``gaitopt table build``: build the swimmer's table into the cache (or ``--out``), unless one exists."""
    sw = swimmer_from_args(args)
    rng = tuple(args.range) if args.range else DEFAULT_RANGE
    step = DEFAULT_STEP if args.step is None else args.step
    key = table_key(sw, rng, step)  # validates the grid options
    out = Path(args.out) if args.out else None
    if out is not None and out.suffix != ".npz":
        raise UserError(f"--out {args.out}: table files must end in .npz")
    if out is not None:
        check_output_file(out, "--out")  # before the build, not after it
    if out is None and not args.force:
        existing = _existing_table(sw, rng, step, key)
        if existing is not None:
            print(f"table up to date: {existing} (use --force to rebuild)")
            return 0
    if out is None:
        cache_dir(writable=True)  # before the build, not after it
    dask = args.scheduler is not None or args.dask_workers is not None
    if not dask:
        print(f"gaitopt: building the table: about {estimate_build_seconds(sw, rng, step, args.workers):.0f} s", file=sys.stderr, flush=True)
    with open_executor(scheduler=args.scheduler, dask_workers=args.dask_workers) if dask else _no_executor() as ex:
        tab = build_table(sw, rng, step, workers=args.workers, executor=ex, progress=not args.quiet)
        tab.meta["command"] = "gaitopt " + " ".join(sys.argv[1:]) if sys.argv[1:2] == ["table"] else None
        if args.check:
            check_accuracy(tab, samples=args.check, workers=args.workers, executor=ex, progress=not args.quiet)
    _print_built(tab, tab.save(out if out is not None else cache_path(key)))
    return 0


@contextmanager
def _no_executor() -> Iterator[None]:
    """No executor: the build starts its own worker processes (``--workers``)."""
    yield None


def run_check(args: argparse.Namespace) -> int:
    """``gaitopt table check``: the accuracy report of the shipped tables (markdown on stdout, and ``--out``)."""
    if args.out:
        output_folder(args.out, args.out)  # before the check, not after it
    links = [args.links] if args.links else [3, 2]
    reports = []
    for n in links:
        sw = Swimmer(links=n)
        with builds_allowed(not args.no_build):
            tab = get_table(sw, workers=args.workers, progress=not args.quiet)
        reports.append(accuracy_report(tab, samples=args.samples, seed=args.seed, workers=args.workers, progress=not args.quiet))
    command = "gaitopt table check" + (f" --links {args.links}" if args.links else "") + (
        f" --samples {args.samples}" if args.samples != 400 else "") + (f" --seed {args.seed}" if args.seed else "")
    text = accuracy_markdown(reports, command + (f" --out {args.out}" if args.out else ""))
    if args.out:
        with output_set(args.out, "--out") as out:  # the two files as one set
            write_json(out / "surrogate_accuracy.json", {"command": command, "reports": reports})
            write_text(out / "surrogate_accuracy.md", text)
    print(text)
    return 0


def run_info(args: argparse.Namespace) -> int:
    """``gaitopt table info``: the shipped and cached tables, with their grids and accuracy."""
    rows = list_tables()
    if args.json:
        print(json.dumps(rows, indent=2, default=str))
        return 0
    print(f"cache folder: {cache_dir()}")
    if not rows:
        print("no tables (build one with: gaitopt table build --links 3)")
    for r in rows:
        print(f"{r['kind']}: {r['path']} ({r['size_mb']} MB)")
        if r["status"] != "ok":
            print(f"  {r['status']}")
            continue
        print(f"  swimmer: {r['swimmer']}")
        print(f"  grid: {r['grid']}; valid fraction {r['valid_fraction']}; built in {r['build_seconds']} s"
              + ("" if r["up_to_date"] else "; OUT OF DATE (key differs from this gaitopt's)"))
        a = r.get("accuracy")
        if a:
            print(f"  accuracy ({a['samples']} valid shapes, {a['near_boundary']} near the clearance): max |dA|/max|A| = {a['A']['max']:.2e}, "
                  f"RMS {a['A']['rms']:.2e}; max |dgamma|/max|gamma| = {a['gamma']['max']:.2e}")
        else:
            print("  accuracy: not recorded")
    return 0
