"""results/benchmarks.md from the benchmark results (the dict written to benchmarks.json)."""

from __future__ import annotations

import datetime as _dt


def _f(v, fmt=".3g") -> str:
    """A table cell: None (a non-finite number in the JSON) as 'nan', floats with ``fmt``."""
    if v is None:
        return "nan"
    if isinstance(v, float):
        return format(v, fmt)
    return str(v)


def _table(header: list[str], rows: list[list]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(_f(c) if not isinstance(c, str) else c for c in r) + " |" for r in rows]
    return out


def _machine(m: dict) -> list[str]:
    blas = "; ".join(f"{b['internal_api']} {b['version']} ({b['threading_layer']}, {b['architecture']})" for b in m["blas"])
    bt = m.get("blas_threading", {})
    lines = [
        "## Machine",
        "",
        f"- CPU: {m['cpu']}, {m['cores']} cores ({m['cores_available']} available to this process)",
        f"- load average at start {', '.join(f'{x:.2f}' for x in m['load_average_1_5_15'] or [])}; at end "
        f"{', '.join(f'{x:.2f}' for x in m.get('load_average_end') or [])} (a shared machine: other jobs add noise; "
        "ratios below come from interleaved runs in one process)",
        f"- BLAS: {blas}; all timings with **{bt.get('used', 'single-threaded BLAS')}**",
        f"- Python {m['python']}, numpy {m['numpy']}, scipy {m['scipy']}, casadi {m['casadi']}; {m['platform']}",
    ]
    if bt:
        lines += ["", f"Single- against multi-threaded BLAS (median ms, {bt['cores']} threads): "
                  f"**{bt['faster']} is faster** here.", ""]
        lines += _table(
            ["case", "1 thread [ms]", f"{bt['cores']} threads [ms]"],
            [[c["case"], c["ms_1_threads"], c[f"ms_{bt['cores']}_threads"]] for c in bt["cases"]],
        )
    return lines


def _connection(rows: list[dict], det: dict) -> list[str]:
    names = {
        "bem_tol": "gaitopt spectral BEM, `tol`",
        "bem_terms": "gaitopt spectral BEM, fixed terms/body",
        "source_panels": "source panels (Kanso 2005 / sysplotter), panels/ellipse",
        "nystrom": "Nyström BIE (gaitopt.physics.nystrom), nodes/ellipse",
        "decoupled": "decoupled analytic model (error vs coupled)",
    }
    ref = det["reference"]
    goal = det["goal"]
    best = goal["fastest_ours_meeting_error"]
    lines = [
        "## 1. Connection A(θ) of the coupled three-link body",
        "",
        f"Test shapes (θ1, θ2): {', '.join(f'({a:.3g}, {b:.3g})' for a, b in det['shapes'])}.  Error = "
        "max |A − A_ref| / max |A_ref| per shape, worst and median over the shapes.  Time = median per "
        "connection (`Swimmer.connection(theta, check=False)` for ours: the geometric clearance check is "
        "left out for every method).",
        "",
        f"Reference: {ref['definition']}.  Its self-convergence (1.5× against 2× the terms): "
        f"{ref['self_convergence_1p5x_vs_2x']:.1e}; the independent Nyström discretisation with "
        f"{ref['nystrom_finest']['nodes']} nodes/ellipse agrees to {ref['nystrom_finest']['rel_error']:.1e}; "
        f"first-order Richardson extrapolation of the source panels at {ref['source_panels_richardson']['panels']} "
        f"agrees to {ref['source_panels_richardson']['rel_error']:.1e}.",
        "",
    ]
    lines += _table(
        ["method", "resolution", "unknowns", "ms per A(θ) (median)", "(fastest run)", "CPU ms (median)",
         "rel. error (worst)", "rel. error (median)"],
        [[names[r["method"]], _f(r["resolution"]), _f(r.get("unknowns_median")), r["ms_per_eval"], r["ms_min"],
          r.get("cpu_ms_per_eval"), r["rel_error"], r["rel_error_median"]] for r in rows],
    )
    verdict = "**MET**" if goal["met"] else "**MISSED**"
    if best:
        lines += ["", f"Goal (relative error {goal['target_rel_error']:.0e} in under {goal['target_ms']:g} ms): {verdict} — "
                  f"the fastest `tol` setting reaching it is tol = {best['resolution']:.0e}: "
                  f"{best['ms_per_eval']:.3f} ms at worst-case error {best['rel_error']:.1e}."]
    else:
        lines += ["", f"Goal (relative error {goal['target_rel_error']:.0e} in under {goal['target_ms']:g} ms): {verdict} — "
                  "no `tol` setting reached the error."]
    bc = goal.get("fastest_ours_meeting_error_cpu")
    if bc:
        lines += ["", f"In process CPU time (roughly what the wall time would be on an otherwise idle machine): "
                  f"{bc['cpu_ms_per_eval']:.3f} ms at tol = {bc['resolution']:.0e} — the goal "
                  + ("would be met." if goal["met_cpu_time"] else "would still be missed.")]
    pan = [r for r in rows if r["method"] == "source_panels"]
    if len(pan) >= 2:
        a, b = pan[-2], pan[-1]
        order = _order(a, b)
        lines += [
            "",
            f"The source-panel baseline at its default 10 panels/ellipse is off by {ref['panels_10_rel_error']:.1%} "
            f"(worst shape); its error falls like n^-{order:.2f} (from {a['resolution']} to {b['resolution']} panels), "
            f"so 1e-8 would need about {_panels_for(b, order, 1e-8):.1e} panels per ellipse.",
        ]
    dec = next((r for r in rows if r["method"] == "decoupled"), None)
    if dec:
        lines += ["", f"The decoupled model costs {dec['ms_per_eval']:.3f} ms and differs from the coupled connection by "
                  f"{dec['rel_error']:.0%} of max |A| (worst shape; median {dec['rel_error_median']:.0%})."]
    lines += ["", "![accuracy against time](benchmarks_connection.png)"]
    return lines


def _order(a: dict, b: dict) -> float:
    import math

    return math.log(a["rel_error"] / b["rel_error"]) / math.log(b["resolution"] / a["resolution"])


def _panels_for(b: dict, order: float, err: float) -> float:
    return b["resolution"] * (b["rel_error"] / err) ** (1.0 / max(order, 1e-3))


def _tables(t: dict) -> list[str]:
    lines = ["## 2. Building the shipped three-link table", ""]
    g = t["grid"]
    sm = t.get("shipped_meta") or {}
    lines += [
        f"Grid θ ∈ [{g['lo']:g}, {g['hi']:g}]², step {g['step']:g}"
        + (f" (**quick: the shipped table's step is {g['shipped_step']:g}**)" if g["step"] != g["shipped_step"] else "")
        + f": {g['shape'][0]} × {g['shape'][1]} = {g['points']} nodes, {g['valid']} valid, {g['patches']} refinement "
        f"patch(es), {g['computed_nodes']} nodes with BEM physics (A, its exact shape derivatives for γ, and M_r).",
        "",
        f"**How it was measured**: {t['subset']['how']}",
        "",
    ]
    rows = [
        ["serial (workers=1)", t["serial"]["other_phases_s"], t["serial"]["bem_shapes"],
         t["serial"]["ms_per_valid_shape"], t["serial"]["bem_estimated_s"], t["serial"]["full_table_s"]],
        [f"all cores (workers={t['parallel']['workers']})", t["parallel"]["other_phases_s"],
         t["parallel"]["bem_shapes"], t["parallel"]["ms_per_valid_shape"], t["parallel"]["bem_estimated_s"],
         t["parallel"]["full_table_s"]],
    ]
    lines += _table(["run", "non-BEM phases, measured serially [s]", "BEM shapes", "ms per BEM shape (wall)",
                     "BEM, the rest [s]", "full build [s]"], rows)
    lines += ["", f"(This benchmark's builds took {t['build_wall_s']:.0f} s in all.)"]
    fl = t["floor"]
    lines += [
        "",
        f"Parallel speed-up of the whole build: {t['parallel']['speedup']:.2f}× with {t['parallel']['workers']} workers.",
    ]
    if sm.get("build_seconds"):
        lines += ["", f"For comparison, the shipped file records a build time of {sm['build_seconds']:.0f} s "
                  f"(workers={sm.get('workers')}, built {sm.get('built')}, under whatever load the machine had then)."]
    lines += [
        "",
        f"Floor, averaged over {fl['shapes']} of the subset shapes: one dense LU of the BEM's collocation matrix "
        f"(median size {fl['median_unknowns']:g}, `scipy.linalg.lu_factor` + `lu_solve`, {fl['rhs']} right-hand "
        f"sides) takes {fl['lu_ms']:.3f} ms.  One table entry (A, dA/dθ for γ, and M_r: "
        f"`surrogate.sampling.physics_task`, serial) takes {fl['entry_ms']:.3f} ms = **{fl['ratio']:.1f}× the floor**; one "
        f"connection alone {fl['connection_ms']:.3f} ms = {fl['connection_ratio']:.1f}×.",
    ]
    return lines


def _optimizer(rows: list[dict], det: dict) -> list[str]:
    lines = [
        "## 3. Optimal gaits: IPOPT collocation against Fourier-series SQP",
        "",
        "Same surrogate, same start (the first seeded initial loop; the baseline starts from its "
        "4-harmonic fit).  Ours = build NLP + IPOPT solver + one solve; baseline = one SLSQP run "
        f"(4 harmonics/joint, RK4 forward simulation, finite-difference gradients).  Medians of {det['repeats']} "
        f"interleaved runs.  Target error after re-simulation with the direct BEM (rtol {det['bem_rtol']:g}): "
        "rotation in rad, displacement relative (the larger is shown); 'verified' applies the check of "
        "`Solution.verify` (target within the problem's [verify] tolerances, exact link gap ≥ clearance·(1 − "
        "clearance_tol)).  Model evaluations: IPOPT function/"
        "derivative calls (each evaluates the spline at all N·d collocation points) vs. forward simulations.",
        "",
    ]
    lines += _table(
        ["problem", "ours [s]", "ours solve only [s]", "Fourier-SQP [s]", "speed-up", "speed-up (CPU time)", "ours cost",
         "baseline cost",
         "ours BEM target err", "baseline BEM target err", "ours calls (spline pts)", "baseline sims (spline pts)",
         "status ours / baseline", "verified ours / baseline"],
        [[r["problem"], r["ours_s"], r["ours_solve_only_s"], r["baseline_s"], f"{r['speedup']:.2f}×",
          f"{r['speedup_cpu']:.2f}×",
          _f(r["ours_cost"], ".6g"), _f(r["baseline_cost"], ".6g"), r["ours_target_error"],
          r["baseline_target_error"], f"{r['ours_model_evaluations']} ({r['ours_connection_points']})",
          f"{r['baseline_model_evaluations']} ({r['baseline_connection_points']})",
          f"{r['ours_status']} ({r['ours_iterations']} it) / {'ok' if r['baseline_success'] else r['baseline_status']} "
          f"({r['baseline_iterations']} it)",
          f"{'pass' if r['ours_passed'] else 'FAIL'} / {'pass' if r['baseline_passed'] else 'FAIL'}"] for r in rows],
    )
    ms = [r for r in rows if r.get("multistart")]
    if ms:
        lines += ["", "Multistart: the same seeded initial loops for both (serial; ours builds its solver once), best "
                  "converged start (baseline: SLSQP success, target met on the surrogate, clearance kept within the "
                  "verification tolerance).  One run each.", ""]
        lines += _table(
            ["problem", "starts", "ours [s]", "Fourier-SQP [s]", "speed-up", "ours best cost (converged)",
             "baseline best cost (converged)", "ours BEM target err", "baseline BEM target err"],
            [[r["problem"], r["multistart"]["starts"], r["multistart"]["ours_s"], r["multistart"]["baseline_s"],
              f"{r['multistart']['speedup']:.2f}×",
              f"{_f(r['multistart'].get('ours_best_cost'), '.6g')} ({r['multistart']['ours_converged']})",
              f"{_f(r['multistart'].get('baseline_best_cost'), '.6g')} ({r['multistart']['baseline_converged']})",
              _f(r["multistart"].get("ours_best_target_error")), _f(r["multistart"].get("baseline_best_target_error"))]
             for r in ms],
        )
    lines += ["", "Smallest exact link gap on the fine grid (required: the clearance): "
              + "; ".join(f"{r['problem']}: ours {r['ours_bem']['min_gap']:.4g}, baseline {r['baseline_bem']['min_gap']:.4g} "
                          f"(clearance {r['ours_bem']['clearance']:.4g})" for r in rows) + "."]
    goal = det["goal"]
    lines += ["", f"Goal (≥ {goal['target_speedup']:g}× faster at equal or lower cost on every problem): "
              + ("**MET**" if goal["met"] else "**MISSED**") + " — "
              + "; ".join(f"{g['problem']}: {g['speedup']:.2f}×, cost {'≤' if g['cost_ok'] else '>'} baseline"
                          + ("" if g.get("baseline_passed", True) else " (the baseline failed from this start)")
                          + ("" if g.get("ours_passed", True) else " (ours failed verification)")
                          for g in goal["per_problem"]) + "."]
    return lines


def _scaling(s: dict) -> list[str]:
    lines = ["## 4. Scaling (rotate_pi4)", "", "Against the number of collocation intervals (degree as in the problem file):", ""]
    lines += _table(
        ["intervals N", "variables", "build + solve [s]", "build [s]", "solve [s]", "iterations", "cost", "status"],
        [[r["intervals"], r["variables"], r["total_s"], r["build_s"], r["solve_s"], r["iterations"],
          _f(r["cost"], ".8g"), r["status"]] for r in s["intervals"]],
    )
    lines += ["", "Against the table resolution (the shipped table, then its base grid alone and subsampled: the same "
              "samples, a coarser spline; the same pair-distance functions):", ""]
    lines += _table(
        ["table", "base step", "base grid", "build + solve [s]", "solve [s]", "iterations", "cost", "BEM target error",
         "status"],
        [[r["variant"].replace("2th", "2nd"), r["step"], f"{r['grid'][0]}×{r['grid'][1]}", r["total_s"], r["solve_s"], r["iterations"],
          _f(r["cost"], ".8g"), r["bem_target_error"], r["status"]] for r in s["table_resolution"]],
    )
    return lines


def summary(res: dict) -> list[str]:
    """Headline numbers (also in docs/benchmarks.md), one bullet per part."""
    m = res["machine"]
    took = f"{res['wall_s'] / 60:.0f} min" if res["wall_s"] >= 120 else f"{res['wall_s']:.0f} s"
    out = [f"Measured by `{res['command']}` ({took}) on {m['cpu']} ({m['cores']} cores, "
           f"{m['blas'][0]['internal_api']} BLAS single-threaded), "
           f"Python {m['python']}, numpy {m['numpy']}, scipy {m['scipy']}, casadi {m['casadi']}; load average "
           f"{m['load_average_1_5_15'][0]:.1f} at the start (a shared machine).", ""]
    if "connection" in res:
        rows, det = res["connection"], res["connection_details"]
        best = det["goal"]["fastest_ours_meeting_error"]
        p10 = next(r for r in rows if r["method"] == "source_panels" and r["resolution"] == 10)
        dec = next(r for r in rows if r["method"] == "decoupled")
        txt = ("- **Connection** (three-link, coupled): "
               + (f"gaitopt's BEM at tol = {best['resolution']:.0e} takes {best['ms_per_eval']:.2f} ms for a worst-case "
                  f"relative error of {best['rel_error']:.1e}" if best else "no tol setting reached 1e-8")
               + f"; the source-panel method of Kanso et al. / sysplotter (10 panels per ellipse) takes "
               f"{p10['ms_per_eval']:.2f} ms with {p10['rel_error']:.0%} error; the decoupled model "
               f"{dec['ms_per_eval']:.2f} ms with {dec['rel_error']:.0%} error.  Goal 1e-8 in < 1 ms: "
               + ("**met**" if det["goal"]["met"] else "**missed**") + " in wall time"
               + (f" (in CPU time {det['goal']['fastest_ours_meeting_error_cpu']['cpu_ms_per_eval']:.2f} ms: "
                  + ("met" if det["goal"]["met_cpu_time"] else "missed") + ")."
                  if det["goal"].get("fastest_ours_meeting_error_cpu") else "."))
        out.append(txt)
    if "tables" in res:
        t = res["tables"]
        q = " (quick grid)" if t["grid"]["step"] != t["grid"]["shipped_step"] else ""
        out.append(f"- **Table build**{q}: {t['serial']['full_table_s']:.0f} s serial, {t['parallel']['full_table_s']:.0f} s "
                   f"with {t['parallel']['workers']} workers (real builds from scratch, "
                   f"{t['serial']['bem_shapes']} BEM shapes); one table entry costs {t['floor']['ratio']:.1f}× one dense "
                   f"LU of the BEM's size ({t['floor']['lu_ms']:.2f} ms).")
    if "optimizer" in res:
        g = res["optimizer_details"]["goal"]
        parts = [f"{r['problem']} {_f(r['speedup'], '.1f')}× (cost {_f(r['ours_cost'], '.4g')} vs "
                 f"{_f(r['baseline_cost'], '.4g')}, BEM target error {_f(r['ours_target_error'], '.0e')} vs "
                 f"{_f(r['baseline_target_error'], '.0e')}"
                 + ("" if r.get("baseline_passed", True) else ", baseline failed") + ")" for r in res["optimizer"]]
        out.append("- **Optimal gaits**, IPOPT collocation vs Fourier-series SLSQP on the same surrogate and start, "
                   "speed-up (build + solve against SLSQP): " + "; ".join(parts)
                   + ".  Goal ≥ 10× at equal or lower cost: " + ("**met**." if g["met"] else "**missed**."))
    if "scaling" in res:
        s = res["scaling"]
        out.append("- **Scaling** (rotate_pi4): build + solve " + ", ".join(
            f"{r['total_s']:.2f} s at N = {r['intervals']}" for r in s["intervals"]) + ".")
    return out


def markdown(res: dict) -> str:
    """The report for ``res`` (the benchmarks.json content)."""
    now = res.get("date") or _dt.datetime.now().strftime("%Y-%m-%d %H:%M")
    lines = [
        "# Benchmarks (issue 8)",
        "",
        f"Measured {now} by `{res['command']}` in {res['wall_s']:.0f} s"
        + (" — **--quick run: fewer resolutions, problems and repeats; not the published numbers**" if res["quick"] else "")
        + ".  Raw numbers: benchmarks.json.",
        "",
    ]
    lines += ["## Summary", ""] + summary(res) + [""]
    lines += _machine(res["machine"]) + [""]
    for key, fn in (("connection", lambda: _connection(res["connection"], res["connection_details"])),
                    ("tables", lambda: _tables(res["tables"])),
                    ("optimizer", lambda: _optimizer(res["optimizer"], res["optimizer_details"])),
                    ("scaling", lambda: _scaling(res["scaling"]))):
        lines += (fn() if key in res else [f"## {key}", "", "Not run (`--only`)."]) + [""]
    return "\n".join(lines)
