"""The benchmark harness (issue 8): ``benchmarks/run.py --quick`` end to end, and its two baselines.

The benchmarks themselves never run in the test suite; this only keeps the harness working
(schema, finite values) and checks that the baselines compute what they claim.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gaitopt import Ellipse, Swimmer, isolated_added_mass
from gaitopt.physics.motion import simulate

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from fourier_sqp import FourierGait, FourierSQP  # noqa: E402
from source_panels import PanelSwimmer, panel_added_mass  # noqa: E402


def test_source_panels_converge_to_the_analytic_isolated_ellipse():
    e = Ellipse(20.0, 2.0, (3.0, 1.0), 0.7)
    Mi = isolated_added_mass(e)
    errs = [np.max(np.abs(panel_added_mass([e], n) - Mi)) / np.max(np.abs(Mi)) for n in (80, 160, 320)]
    assert errs[-1] < 5e-3
    # (about) first-order convergence: each doubling at least 1.5x more accurate
    assert errs[0] / errs[1] > 1.5 and errs[1] / errs[2] > 1.5


def test_source_panel_connection_approaches_the_spectral_bem():
    sw = Swimmer()
    th = (-1.5, 1.5)
    A = sw.connection(th)
    err = {n: np.max(np.abs(PanelSwimmer(sw, n).connection(th) - A)) / np.max(np.abs(A)) for n in (10, 40)}
    assert err[40] < 0.6 * err[10] and err[40] < 0.05


def test_fourier_gait_fit_effort_and_rk4_motion():
    T = 2.0 * math.pi
    t = np.linspace(0.0, T, 64, endpoint=False)
    th = np.c_[-1.5 + 0.46 * np.cos(t), 1.5 - 0.46 * np.sin(t)]
    g = FourierGait.fit(t, th, T)
    assert np.allclose(g.theta(t), th, atol=1e-12)
    tt = np.linspace(0.0, T, 20001)
    assert g.path_effort() == pytest.approx(np.trapezoid(np.sum(g.dtheta(tt) ** 2, axis=1), tt), rel=1e-8)
    sw = Swimmer(hydrodynamics="decoupled")
    sqp = FourierSQP(sw, T, {2: 0.0}, steps=128)
    motion = sqp.motion(g.coeffs.ravel())
    ref = simulate(sw, np.linspace(0.0, T, 33), (g.theta, g.dtheta))[-1]
    assert np.allclose(motion, ref, atol=1e-6)
    assert motion[2] == pytest.approx(0.773, abs=2e-3)  # the loop (4.6), decoupled: 0.773 rad


def test_quick_benchmark_run_writes_finite_results(tmp_path):
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", PYTHONPATH=str(ROOT))
    proc = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "run.py"), "--quick", "--out", str(tmp_path)],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    res = json.loads((tmp_path / "benchmarks.json").read_text())
    assert (tmp_path / "benchmarks_connection.png").stat().st_size > 1000
    md = (tmp_path / "benchmarks.md").read_text()
    for head in ("## Machine", "## 1. Connection", "## 2. Building", "## 3. Optimal gaits", "## 4. Scaling"):
        assert head in md

    m = res["machine"]
    for key in ("cpu", "cores", "blas", "python", "numpy", "scipy", "casadi", "blas_threading"):
        assert m[key], key
    assert m["blas_threading"]["faster"] in ("single-threaded", "multi-threaded")

    conn = res["connection"]
    assert {r["method"] for r in conn} >= {"bem_tol", "source_panels", "decoupled"}
    for r in conn:
        assert set(r) >= {"method", "resolution", "ms_per_eval", "rel_error"}
        assert math.isfinite(r["ms_per_eval"]) and r["ms_per_eval"] > 0
        assert math.isfinite(r["rel_error"]) and r["rel_error"] >= 0
    panels = [r["rel_error"] for r in conn if r["method"] == "source_panels"]
    assert panels == sorted(panels, reverse=True)  # more panels, smaller error

    tab = res["tables"]
    for key in ("serial", "parallel"):
        assert tab[key]["full_table_s"] > 0 and math.isfinite(tab[key]["full_table_s"])
    assert tab["floor"]["lu_ms"] > 0 and tab["floor"]["ratio"] > 0

    opt = res["optimizer"]
    assert opt
    keys = ("ours_s", "baseline_s", "speedup", "ours_cost", "baseline_cost", "ours_target_error", "baseline_target_error")
    for r in opt:
        assert isinstance(r["problem"], str)
        for k in keys:
            assert math.isfinite(r[k]), (r["problem"], k, r[k])
        assert r["ours_s"] > 0 and r["baseline_s"] > 0 and r["ours_cost"] > 0 and r["baseline_cost"] > 0
    sc = res["scaling"]
    assert sc["intervals"] and sc["table_resolution"]
    assert all(math.isfinite(r["total_s"]) for r in sc["intervals"] + sc["table_resolution"])

    # the report can be rebuilt from the JSON alone
    (tmp_path / "benchmarks.md").unlink()
    proc = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "run.py"), "--report-only", "--out", str(tmp_path)],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (tmp_path / "benchmarks.md").read_text() == md
