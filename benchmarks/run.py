"""Benchmarks of issue 8: ``python benchmarks/run.py [--quick] [--out DIR] [--only SECTIONS]``.

Writes ``DIR/benchmarks.json``, ``DIR/benchmarks.md`` and ``DIR/benchmarks_connection.png``
(default DIR: results/), each atomically, after every section has run.  Sections:

* ``connection``  time and error of one coupled three-link connection per method/resolution;
* ``tables``      building the shipped three-link table: serial and all cores, against the
  dense-LU floor (a representative subset of the grid, extrapolated; stated in the report);
* ``optimizer``   our IPOPT collocation against the Fourier-SQP baseline, and the scaling study.

All timings run with single-threaded BLAS (threadpoolctl; ``OMP_NUM_THREADS`` /
``OPENBLAS_NUM_THREADS`` default to 1 for libraries loaded later, e.g. IPOPT's); one side-by-side
measurement of single- against multi-threaded BLAS is recorded under ``machine.blas_threading``.
Times are medians of several runs; ratios come from runs interleaved in the same process.
``--quick`` runs every code path on fewer resolutions, problems and repeats (the smoke test);
its numbers are not the published ones.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numpy as np  # noqa: E402
from _common import ROOT, machine_info, median_time  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

SECTIONS = ("connection", "tables", "optimizer")


def blas_threading(quick: bool) -> dict:
    """Single- against multi-threaded BLAS on the BEM connection and on a dense LU, side by side."""
    import scipy.linalg as sla

    from gaitopt.physics.swimmer import Swimmer

    cores = os.cpu_count() or 1
    sw = Swimmer()
    shapes = [(0.0, 0.0), (-1.5, 1.5), (2.3, 0.3)]
    rng = np.random.default_rng(0)
    mats = {n: rng.standard_normal((n, n)) for n in (150, 1000)}

    def lu(n):
        return lambda: sla.lu_solve(sla.lu_factor(mats[n]), np.ones((n, 9)))

    out = {"cores": cores, "cases": []}
    for name, fn in (
        ("connection (default tol)", lambda: [sw.connection(s, check=False) for s in shapes]),
        ("lu_factor+lu_solve n=150, 9 rhs", lu(150)),
        ("lu_factor+lu_solve n=1000, 9 rhs", lu(1000)),
    ):
        row = {"case": name}
        for threads in (1, cores):  # alternate: 1, cores, 1, cores
            with threadpool_limits(threads):
                row[f"ms_{threads}_threads"] = 1e3 * median_time(fn, repeats=3 if quick else 7, min_time=0.05)["median_s"]
        out["cases"].append(row)
    single = sum(c["ms_1_threads"] for c in out["cases"])
    multi = sum(c[f"ms_{cores}_threads"] for c in out["cases"])
    out["faster"] = "single-threaded" if single <= multi else "multi-threaded"
    out["used"] = "single-threaded (threadpoolctl limits=1)"
    return out


def run_sections(sections, quick: bool, log=print) -> dict:
    result: dict = {"quick": quick, "command": "python benchmarks/run.py" + (" --quick" if quick else ""),
                    "date": time.strftime("%Y-%m-%d %H:%M")}
    t_all = time.perf_counter()
    result["machine"] = machine_info()
    log("BLAS threading check ...")
    result["machine"]["blas_threading"] = blas_threading(quick)
    with threadpool_limits(1):
        if "connection" in sections:
            import bench_connection

            log("connection ...")
            t0 = time.perf_counter()
            conn = bench_connection.run(quick, log=log)
            result["connection"] = conn.pop("rows")
            result["connection_details"] = conn
            result["timings_s"] = {"connection": time.perf_counter() - t0}
        if "tables" in sections:
            import bench_tables

            log("tables ...")
            t0 = time.perf_counter()
            result["tables"] = bench_tables.run(quick, log=log)
            result.setdefault("timings_s", {})["tables"] = time.perf_counter() - t0
        if "optimizer" in sections:
            import bench_optimizer

            log("optimizer ...")
            t0 = time.perf_counter()
            opt = bench_optimizer.run(quick, log=log)
            result["optimizer"] = opt.pop("rows")
            result["optimizer_details"] = {k: opt[k] for k in ("goal", "repeats", "bem_rtol")}
            result["scaling"] = opt["scaling"]
            result.setdefault("timings_s", {})["optimizer"] = time.perf_counter() - t0
    result["machine"]["load_average_end"] = list(os.getloadavg()) if hasattr(os, "getloadavg") else None
    result["wall_s"] = time.perf_counter() - t_all
    return result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], prog="benchmarks/run.py")
    ap.add_argument("--quick", action="store_true", help="every code path, fewer resolutions and repeats (smoke test)")
    ap.add_argument("--out", default=str(ROOT / "results"), help="output folder (default: results/)")
    ap.add_argument("--only", default=",".join(SECTIONS), help=f"comma-separated sections (default: all of {','.join(SECTIONS)})")
    ap.add_argument("--report-only", action="store_true",
                    help="only rewrite DIR/benchmarks.md and the plot from an existing DIR/benchmarks.json")
    args = ap.parse_args(argv)
    import json
    from pathlib import Path

    from gaitopt.io.atomic import write_json, write_text

    if args.report_only:
        import bench_connection
        import report

        out = Path(args.out)
        try:
            result = json.loads((out / "benchmarks.json").read_text())
            # results written before the date was recorded: the file's time
            result.setdefault("date", time.strftime("%Y-%m-%d %H:%M", time.localtime((out / "benchmarks.json").stat().st_mtime)))
        except (OSError, ValueError) as err:
            print(f"benchmarks/run.py: --report-only: cannot read {out / 'benchmarks.json'}: {err}", file=sys.stderr)
            return 2
        if "connection" in result:
            bench_connection.plot({"rows": result["connection"]}, out / "benchmarks_connection.png")
        write_text(out / "benchmarks.md", report.markdown(result))
        print(f"wrote {out / 'benchmarks.md'} from {out / 'benchmarks.json'}")
        return 0

    sections = [s.strip() for s in args.only.split(",") if s.strip()]
    bad = [s for s in sections if s not in SECTIONS]
    if bad:
        print(f"benchmarks/run.py: --only {args.only}: unknown section(s) {', '.join(bad)}; allowed: {', '.join(SECTIONS)}",
              file=sys.stderr)
        return 2
    out = Path(args.out)
    try:
        result = run_sections(sections, args.quick, log=lambda s: print(s, flush=True))
    except RuntimeError as err:  # e.g. no shipped table: nothing is written
        print(f"benchmarks/run.py: {err}", file=sys.stderr)
        return 1
    import report

    # every section has run: only now write the outputs (each atomically)
    if "connection" in result:
        import bench_connection

        bench_connection.plot({"rows": result["connection"]}, out / "benchmarks_connection.png")
    write_json(out / "benchmarks.json", result)
    write_text(out / "benchmarks.md", report.markdown(result))
    print(f"wrote {out / 'benchmarks.json'}, {out / 'benchmarks.md'} in {result['wall_s']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
