"""The direct-BEM verification and ``gaitopt simulate``: time, BEM calls and error against a reference.

Solves ``problems/rotate_pi4.toml`` in-process (not timed), writes its gait.csv, then measures

* ``verify``: :meth:`gaitopt.optimal.solution.Solution.verify` (wall and CPU time, its
  ``timings.verify_s``) and, apart, its integration (:func:`gaitopt.physics.reconstruct.reconstruct`
  with :data:`~gaitopt.optimal.solution.SIMULATION` and the BEM at
  :func:`~gaitopt.physics.reconstruct.bem_tolerance`): BEM calls, segments, steps;
* ``baseline``: the same path and BEM through ``scipy.integrate.solve_ivp`` (RK45 at the same rtol,
  one BEM call per right-hand side), the integrator the verification used before issue 13;
* ``simulate``: ``gaitopt simulate gait.csv --json`` as a subprocess (wall, imports included) and
  ``gaitopt simulate --help`` (the imports alone);
* errors of the final poses against the reference: DOP853 at rtol 1e-12 with BEM tol 1e-12 on the
  same spline (about 200 s; computed once and cached in ``--reference``, keyed by the CSV's sha256).

With ``--sweep`` also the integration's BEM calls and errors for other refinement settings
(:data:`GRID`) and tolerances (:data:`RTOLS`).

Run: ``python benchmarks/bench_verify.py --reference /tmp/r2/reference.json --sweep`` (prints JSON).
The load average is recorded beside the times: on a shared machine quote CPU times and call counts.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _common import ROOT

from gaitopt.io.sysplotter import read_shape_samples
from gaitopt.optimal.multistart import solve_problem
from gaitopt.optimal.problem import load_problem
from gaitopt.optimal.solution import SIMULATION, _Unchecked
from gaitopt.physics import reconstruct as rec
from gaitopt.physics.motion import ShapePath, simulate
from gaitopt.physics.reconstruct import bem_tolerance, reconstruct
from gaitopt.surrogate.store import surrogate_for

PROBLEM = ROOT / "problems" / "rotate_pi4.toml"


class Counted:
    """A connection model that counts the shapes it is asked for."""

    def __init__(self, model) -> None:
        self.model, self.calls = model, 0

    def connection(self, theta):
        self.calls += int(np.asarray(theta).size // 2)
        return self.model.connection(theta)


def timed(fn) -> tuple[object, float, float]:
    c0, t0 = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0, time.process_time() - c0


def reference(csv: Path, cache: Path | None, swimmer) -> list[float]:
    """DOP853 (rtol 1e-12, BEM tol 1e-12) final pose along the CSV's spline, cached by the CSV's sha256."""
    sha = hashlib.sha256(csv.read_bytes()).hexdigest()
    if cache is not None and cache.exists():
        d = json.loads(cache.read_text())
        if d.get("sha256") == sha:
            return d["final"]
    t, th = read_shape_samples(csv)
    (poses, wall, cpu) = timed(lambda: simulate(_Unchecked(swimmer.with_(tol=1e-12)), t, th, rtol=1e-12, atol=1e-14,
                                                method="DOP853"))
    d = {"final": poses[-1].tolist(), "sha256": sha, "wall_s": wall, "cpu_s": cpu, "method": "DOP853 rtol 1e-12 BEM tol 1e-12"}
    if cache is not None:
        cache.parent.mkdir(parents=True, exist_ok=True)
        cache.write_text(json.dumps(d))
    return d["final"]


#: refinement settings compared by ``--sweep``: (start degree, degree cap, start segments); the first
#: is the former default
GRID = [(8, 32, 8), (8, 64, 8), (4, 64, 16), (8, 128, 16)]
#: tolerances compared by ``--sweep`` at the default settings
RTOLS = [1e-5, 1e-6, 1e-7, 1e-8]


def sweep(swimmer, t, theta, ref: np.ndarray) -> list[dict]:
    """BEM calls, CPU time and error of the integration for :data:`GRID` (rtol 1e-6) and :data:`RTOLS`."""
    saved = rec.DEGREE, rec.MAX_DEGREE, rec.SEGMENTS
    rows = []
    try:
        for settings, rtol in [(g, 1e-6) for g in GRID] + [(saved, r) for r in RTOLS]:
            rec.DEGREE, rec.MAX_DEGREE, rec.SEGMENTS = settings
            bem = Counted(_Unchecked(swimmer.with_(tol=bem_tolerance(rtol))))
            (poses, info), _, cpu = timed(lambda bem=bem, rtol=rtol: reconstruct(
                bem, ShapePath.from_samples(t, theta), t, rtol=rtol, atol=SIMULATION["atol"]))
            rows.append({"degree_start_cap_segments": list(settings), "rtol": rtol, "bem_calls": bem.calls,
                         "cpu_s": cpu, "error": np.abs(poses[-1] - ref).tolist()})
    finally:
        rec.DEGREE, rec.MAX_DEGREE, rec.SEGMENTS = saved
    return rows


def run(reference_file: Path | None = None, baseline: bool = True, do_sweep: bool = False) -> dict:
    problem = load_problem(PROBLEM)
    sol = solve_problem(problem, surrogate_for(problem.swimmer), progress=None)
    work = Path(tempfile.mkdtemp(prefix="bench_verify_"))
    csv = sol.export(work)["csv"]
    sol.gait  # noqa: B018 - the surrogate's samples and poses, made before the verification is timed
    _, wall, cpu = timed(sol.verify)
    out: dict = {"load_before": os.getloadavg()[0], "verify": {"wall_s": wall, "cpu_s": cpu,
                                                               "verify_s": sol.timings["verify_s"], "passed": sol.passed}}
    g, rtol = sol.gait, SIMULATION["rtol"]
    bem = Counted(_Unchecked(problem.swimmer.with_(tol=bem_tolerance(rtol))))
    path = ShapePath.from_samples(g.t, g.theta)
    (poses, info), wall, cpu = timed(lambda: reconstruct(bem, path, g.t, rtol=rtol, atol=SIMULATION["atol"]))
    out["integration"] = {"wall_s": wall, "cpu_s": cpu, "bem_calls": bem.calls, "segments": info["segments"],
                          "steps": info["steps"], "final": poses[-1].tolist(), "budget_xy": rtol * info["scales"][0]}
    if baseline:
        bem.calls = 0
        p, wall, cpu = timed(lambda: simulate(bem, g.t, g.theta, method="RK45", rtol=rtol, atol=SIMULATION["atol"]))
        out["baseline_rk45"] = {"wall_s": wall, "cpu_s": cpu, "bem_calls": bem.calls, "final": p[-1].tolist()}
        out["speedup_cpu"] = out["baseline_rk45"]["cpu_s"] / out["integration"]["cpu_s"]
    cli = [str(Path(sys.executable).with_name("gaitopt"))]  # the console script, as a user runs it
    for name, args in (("simulate", [str(csv), "--json"]), ("imports", ["--help"])):
        t0 = time.perf_counter()
        res = subprocess.run([*cli, "simulate", *args], capture_output=True, text=True, check=True)
        out[f"cli_{name}_wall_s"] = time.perf_counter() - t0
        if name == "simulate":
            out["cli_final"] = json.loads(res.stdout)["final_pose"]
    ref = np.array(reference(csv, reference_file, problem.swimmer))
    out["reference_final"] = ref.tolist()
    for key in ("integration", "baseline_rk45"):
        if key in out:
            out[key]["error"] = np.abs(np.array(out[key]["final"]) - ref).tolist()
    if do_sweep:
        out["sweep"] = sweep(problem.swimmer, g.t, g.theta, ref)
    out["verify_vs_cli"] = np.abs(np.array(out["cli_final"]) - sol.achieved_bem).tolist()
    out["load_after"] = os.getloadavg()[0]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reference", type=Path, default=None, help="JSON cache of the DOP853 reference (computed if stale)")
    ap.add_argument("--no-baseline", action="store_true", help="skip the RK45 baseline (about 10 s)")
    ap.add_argument("--sweep", action="store_true", help="also the refinement settings and rtol sweep (about 15 s)")
    a = ap.parse_args()
    print(json.dumps(run(a.reference, baseline=not a.no_baseline, do_sweep=a.sweep), indent=1))


if __name__ == "__main__":
    main()
