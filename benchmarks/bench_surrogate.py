"""Cost of evaluating the table surrogate (numpy and CasADi) against a direct BEM call.

``python benchmarks/bench_surrogate.py [--links 3] [--shapes 20] [--repeats 7] [--out results]``

For the shipped coupled table of the swimmer (``gaitopt.surrogate.store.get_table``), at seeded random
valid shapes: median wall time (of ``--repeats`` runs, each long enough to steady the clock) of

* the direct BEM connection ``Swimmer.connection(theta, check=False)`` and curvature
  ``Swimmer.curvature``;
* the numpy surrogate ``connection``, ``curvature`` and ``distances``, one shape per call and
  vectorised over 1000 shapes (per shape);
* the CasADi Functions ``A``, ``gamma``, ``distance`` called numerically, one shape per call and
  mapped over 1000 shapes (``Function.map``, per shape), and ``A`` with its Jacobian.

Ratios are BEM time / surrogate time.  Writes ``OUT/bench_surrogate.json`` and ``.md``
(atomically) with the machine description.
"""

from __future__ import annotations

import argparse
import os
import sys

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import casadi as ca  # noqa: E402
import numpy as np  # noqa: E402
from _common import ROOT, machine_info, median_time  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

from gaitopt.io.atomic import write_json, write_text  # noqa: E402
from gaitopt.physics.swimmer import Swimmer  # noqa: E402
from gaitopt.surrogate.accuracy import accuracy_shapes  # noqa: E402
from gaitopt.surrogate.store import get_table  # noqa: E402


def run(links: int = 3, n_shapes: int = 20, repeats: int = 7, batch: int = 1000, seed: int = 0) -> dict:
    sw = Swimmer(links=links)
    tab = get_table(sw)
    s = tab.surrogate()
    F = s.casadi()
    th = accuracy_shapes(tab, n_shapes, seed=seed)
    rng = np.random.default_rng(seed + 1)
    big = th[rng.integers(0, len(th), batch)] + rng.normal(scale=1e-3, size=(batch, 2))
    x = ca.MX.sym("theta", 2)
    fAJ = ca.Function("AJ", [x], [F["A"](x), ca.jacobian(ca.vec(F["A"](x)), x)])
    mA, mg, md = (F[k].map(batch) for k in ("A", "gamma", "distance"))
    bigT = big.T.copy()

    def per_shape(fn):
        return lambda: [fn(t) for t in th]

    cases = {
        "bem_connection": per_shape(lambda t: sw.connection(t, check=False)),
        "bem_curvature": per_shape(lambda t: sw.curvature(t, check=False)),
        "numpy_connection": per_shape(s.connection),
        "numpy_curvature": per_shape(s.curvature),
        "numpy_distances": per_shape(s.distances),
        "numpy_connection_vectorised": lambda: s.connection(big),
        "numpy_curvature_vectorised": lambda: s.curvature(big),
        "casadi_A": per_shape(F["A"]),
        "casadi_gamma": per_shape(F["gamma"]),
        "casadi_distance": per_shape(F["distance"]),
        "casadi_A_and_jacobian": per_shape(fAJ),
        "casadi_A_mapped": lambda: mA(bigT),
        "casadi_gamma_mapped": lambda: mg(bigT),
        "casadi_distance_mapped": lambda: md(bigT),
    }
    out = {"swimmer": f"{links} links, coupled", "table": tab.meta.get("path"), "shapes": int(len(th)), "batch": batch, "cases": {}}
    with threadpool_limits(1):
        for name, fn in cases.items():
            n = batch if ("vectorised" in name or "mapped" in name) else len(th)
            t = median_time(fn, repeats=repeats, min_time=0.2)
            out["cases"][name] = {"us_per_shape": 1e6 * t["median_s"] / n, "runs": t["runs"], "calls_per_run": t["calls_per_run"]}
    c = out["cases"]
    bem = c["bem_connection"]["us_per_shape"]
    for name, row in c.items():
        if not name.startswith("bem"):
            ref = c["bem_curvature" if "gamma" in name or "curvature" in name else "bem_connection"]["us_per_shape"]
            row["bem_over_this"] = ref / row["us_per_shape"] if "distance" not in name else None
    out["summary"] = {
        "bem_connection_ms": bem / 1e3,
        "numpy_speedup": bem / c["numpy_connection"]["us_per_shape"],
        "casadi_speedup": bem / c["casadi_A"]["us_per_shape"],
        "casadi_mapped_speedup": bem / c["casadi_A_mapped"]["us_per_shape"],
    }
    return out


def markdown(res: dict, command: str) -> str:
    lines = [
        "# Surrogate evaluation cost",
        "",
        f"Command: `{command}`  ",
        f"Swimmer: {res['swimmer']}; table `{os.path.relpath(res['table'], ROOT) if res['table'] else '?'}`; "
        f"{res['shapes']} seeded random valid shapes (`accuracy_shapes`: two thirds near the clearance), batches of {res['batch']}.  ",
        f"Machine: {res['machine']['cpu']}, {res['machine']['cores_available']} cores available, load "
        f"{', '.join(f'{v:.1f}' for v in res['machine']['load_average_1_5_15'])}, single-threaded BLAS.",
        "",
        "| evaluation | µs per shape | BEM time / this |",
        "|---|---:|---:|",
    ]
    for name, row in res["cases"].items():
        r = row.get("bem_over_this")
        lines.append(f"| {name} | {row['us_per_shape']:.2f} | {'' if r is None else f'{r:.0f}'} |")
    s = res["summary"]
    lines += [
        "",
        f"Direct BEM connection: {s['bem_connection_ms']:.2f} ms per shape.  The numpy surrogate is "
        f"{s['numpy_speedup']:.0f}x faster per call, the CasADi Function {s['casadi_speedup']:.0f}x, "
        f"mapped over a batch {s['casadi_mapped_speedup']:.0f}x.  Medians of repeated runs; the "
        "machine is shared, so absolute times carry its load.",
        "",
    ]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--links", type=int, choices=(2, 3), default=3)
    ap.add_argument("--shapes", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--out", default=str(ROOT / "results"))
    args = ap.parse_args(argv)
    res = run(args.links, args.shapes, args.repeats)
    res["machine"] = machine_info()
    command = "python benchmarks/bench_surrogate.py" + ("" if args.links == 3 else f" --links {args.links}")
    res["command"] = command
    write_json(os.path.join(args.out, "bench_surrogate.json"), res)
    text = markdown(res, command)
    write_text(os.path.join(args.out, "bench_surrogate.md"), text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
