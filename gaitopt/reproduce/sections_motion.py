"""The report's sections on net motions other than rotation and on small-amplitude theory: Fig. 15
(sideways gait), the Magnus expansion and the Lie algebra rank condition (sec. 4.5), forward motion (sec. 5).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import root

from gaitopt.inspection.design import zero_curvature_points
from gaitopt.io.atomic import write_csv, write_json
from gaitopt.physics.motion import loop46
from gaitopt.physics.swimmer import InvalidShapeError
from gaitopt.plotting import paper
from gaitopt.reproduce.loops import simulate_bem
from gaitopt.reproduce.settings import Context
from gaitopt.theory.controllability import controllability_map
from gaitopt.theory.convergence import circle, convergence_study
from gaitopt.theory.magnus import net_twist


# -- Fig. 15 -------------------------------------------------------------------------------------------
def _crossings(sur) -> list[dict]:
    """The surrogate's crossings of gamma_omega = 0 and gamma_u = 0, transversal ones first, then large |gamma_v|."""
    pts = zero_curvature_points(sur)
    for p in pts:
        th = np.asarray(p["theta"])
        g1, g2 = sur.curvature_derivative(th, 0), sur.curvature_derivative(th, 1)
        gw, gu = np.array([g1[2], g2[2]]), np.array([g1[0], g2[0]])
        p["crossing_sine"] = float(abs(gw[0] * gu[1] - gw[1] * gu[0]) / max(np.linalg.norm(gw) * np.linalg.norm(gu), 1e-300))
    pts.sort(key=lambda p: (-round(p["crossing_sine"], 2), -abs(p["gamma"][1])))
    return pts


def _choose_crossing(ctx: Context, pts: list[dict]) -> dict | None:
    """The first crossing whose ring of the largest radius is valid, refined on the direct BEM curvature so that
    the loop is centred on the physical zero of (gamma_omega, gamma_u), not on the interpolated one."""
    s, sw3 = ctx.s, ctx.maps["c3"].swimmer

    def ring_valid(c):
        ang = np.linspace(0, 2 * np.pi, 73)
        return all(sw3.is_valid(x) for x in c + max(s.sideways_radii) * np.c_[np.cos(ang), np.sin(ang)])

    unrefined = None
    for p in pts:
        c0 = np.asarray(p["theta"])
        if unrefined is None and ring_valid(c0):
            unrefined = dict(p, theta_surrogate=c0.tolist(), refined_on="not refined (root finding on the direct BEM failed)")
        try:
            sol = root(lambda x: sw3.curvature(x, check=False)[[2, 0]], c0, options={"xtol": 1e-10})
        except InvalidShapeError:  # the iteration wandered into overlapping links
            continue
        if sol.success and np.linalg.norm(sol.x - c0) < 0.5 and sw3.is_valid(sol.x) and ring_valid(sol.x):
            return dict(p, theta_surrogate=c0.tolist(), theta=sol.x.tolist(), gamma=sw3.curvature(sol.x).tolist(), refined_on="direct BEM")
    return unrefined


def _sideways_runs(ctx: Context, chosen: dict) -> list[dict]:
    """Counter-clockwise circles about the chosen crossing, direct BEM, one row per radius."""
    s, sw3 = ctx.s, ctx.maps["c3"].swimmer
    c = np.asarray(chosen["theta"])
    runs = []
    for r in s.sideways_radii:
        poses = simulate_bem(sw3, np.linspace(0.0, 1.0, s.n_t), circle(c, r), min(s.rtol, 1e-8))
        runs.append({"radius": r, "x": poses[-1, 0], "y": poses[-1, 1], "beta": poses[-1, 2],
                     "forward_over_lateral": abs(poses[-1, 0] / poses[-1, 1]),
                     "rotation_l_over_lateral": abs(poses[-1, 2] * sw3.l / poses[-1, 1]),
                     "predicted_y_first_term": -np.pi * r**2 * chosen["gamma"][1], "log_twist": net_twist(poses).tolist()})
    return runs


def sideways_section(ctx: Context) -> None:
    """Fig. 15: a small loop about a zero of (gamma_omega, gamma_u) moves the body sideways (sec. 4.5)."""
    s, c3 = ctx.s, ctx.maps["c3"]
    ctx.bar.step("Fig. 15: sideways gait (BEM)", 3)
    pts = _crossings(c3.surrogate)
    chosen = _choose_crossing(ctx, pts)
    runs = [] if chosen is None else _sideways_runs(ctx, chosen)
    loop = None if chosen is None else circle(np.asarray(chosen["theta"]), max(s.sideways_radii)).theta(np.linspace(0, 1, 200))
    paper.sideways_figure(ctx.path("fig15_sideways.png"), c3.theta1, c3.theta2, c3.gamma, c3.valid, loop,
                            None if chosen is None else chosen["theta"],
                            "Fig. 15: γ_v; γ_ω = 0 (blue), γ_u = 0 (magenta);\nsideways gait (black)")
    write_csv(ctx.path("fig15_sideways.csv"), runs)
    write_json(ctx.path("fig15_sideways.json"), {"crossings": pts, "chosen": chosen, "runs": runs})
    ctx.results["sideways"] = {"crossings": len(pts), "chosen": chosen, "runs": runs}
    if not runs:
        ctx.claim("§4.5 / Fig. 15", "sideways gait at the crossing of the zero contours", "exists", "no valid crossing found on this map", False)
        return
    fol = [r["forward_over_lateral"] for r in runs]
    rol = [r["rotation_l_over_lateral"] for r in runs]
    pure = max(fol[-1], rol[-1]) < 0.1
    ctx.claim("§4.5 / Fig. 15", "a loop about the crossing of the zero contours of γ_ω and γ_u moves the body nearly sideways",
              "nearly pure lateral", f"radius {runs[-1]['radius']}: |x/y| = {fol[-1]:.3g}, |β l / y| = {rol[-1]:.3g}", pure,
              "agree: both ratios < 0.1")
    shrink = all(v[-1] < 0.25 * v[0] or v[-1] < 1e-6 for v in (fol, rol))  # below 1e-6: zero (e.g. by symmetry)
    ctx.claim("§4.5", "the motion approaches pure lateral as the enclosed area → 0", "→ pure lateral",
              f"|x/y| = {np.round(fol, 4).tolist()}, |β l/y| = {np.round(rol, 4).tolist()} for radii {list(s.sideways_radii)}", shrink,
              "agree: each ratio at the smallest radius below 1/4 of its value at the largest, or below 1e-6 (the Magnus expansion predicts "
              "ratios ∝ radius; they need not decrease monotonically at finite radius)")


# -- Magnus (sec. 4.5) ------------------------------------------------------------------------------
def magnus_section(ctx: Context) -> None:
    """Sec. 4.5, eq. (4.7): convergence of the Magnus expansion against simulation of the same surrogate."""
    s, c3 = ctx.s, ctx.maps["c3"]
    sur, L = c3.surrogate, c3.swimmer.l
    n = len(s.magnus_bases) * len(s.magnus_eps)
    tick = ctx.bar.step("§4.5: Magnus expansion", 4, 3 * n)
    samples = 1024 if s.quick else 4096
    st_c = convergence_study(sur, s.magnus_bases, s.magnus_eps, L, "circle", "center", samples, tick)
    st_s = convergence_study(sur, s.magnus_bases, s.magnus_eps, L, "circle", "start", samples, tick)
    st_l = convergence_study(sur, s.magnus_bases, s.magnus_eps, L, "lissajous", "center", samples, tick)
    paper.magnus_figure(ctx.path("magnus_convergence.png"), [st_c, st_s, st_l],
                          "Magnus expansion (4.7) vs simulation, same model (three-link coupled surrogate)")
    write_csv(ctx.path("magnus_convergence.csv"), st_c.rows() + st_s.rows() + st_l.rows())
    res = {}
    for key, st in (("circle_center", st_c), ("circle_start", st_s), ("lissajous", st_l)):
        s2, s3 = st.slopes()
        res[key] = {"slope_order2": s2.tolist(), "slope_order3": s3.tolist()}
    res["lissajous_relative_error_order3"] = (st_l.err3[:, -1] / st_l.net[:, -1]).tolist()
    res["lissajous_net_slope"] = [float(np.polyfit(np.log(st_l.eps), np.log(nn), 1)[0]) for nn in st_l.net]
    write_json(ctx.path("magnus_convergence.json"), res)
    ctx.results["magnus"] = res
    s2 = np.array(res["circle_center"]["slope_order2"] + res["circle_start"]["slope_order2"])
    s3 = np.array(res["circle_center"]["slope_order3"] + res["circle_start"]["slope_order3"])
    ctx.claim("§4.5 (4.7)", "second-order term: error of -area·γ shrinks like ε³", "O(ε³)",
              f"log-log slopes {np.round(s2, 2).tolist()}", bool(np.all(s2 > 2.5)), "agree: every slope > 2.5")
    ctx.claim("§4.5 (4.7)", "third-order term improves the prediction (error O(ε⁴))", "O(ε⁴)",
              f"log-log slopes {np.round(s3, 2).tolist()}", bool(np.all(s3 > 3.5)), "agree: every slope > 3.5")
    rel = np.array(res["lissajous_relative_error_order3"])
    ctx.claim("§4.5", "the third-order term is nonzero for 2:1 Lissajous paths and gives their net motion", "nonzero",
              f"net motion ∝ ε^{np.round(res['lissajous_net_slope'], 2).tolist()}; third-order relative error at ε = {s.magnus_eps[-1]}: "
              f"{np.round(rel, 4).tolist()}", bool(np.all(rel < 0.1)), "agree: relative error < 10% at the smallest ε")
    ctx.claim("§4.5 (4.7)", "sign of the [A_i, F_jk] term", "−1/3 [A_i, F_jk]",
              "+1/3 [A_i, F_jk] for s' = s ξ, ξ = −Aθ' with Chen-ordered integrals (derivation in gaitopt/theory/magnus.py; "
              "tests/theory/test_magnus.py shows the printed sign leaves an O(ε³) error)", False,
              "convention: the paper's iterated-integral and bracket conventions are not stated")


# -- controllability (sec. 4.5) --------------------------------------------------------------------------
def controllability_section(ctx: Context) -> None:
    """Sec. 4.5: the Lie algebra rank condition on the decoupled map's grid, with the coupled surrogate."""
    c3 = ctx.maps["c3"]
    ctx.bar.step("§4.5: Lie algebra rank condition", 2)
    d3 = ctx.maps["d3"]
    cm = controllability_map(c3.surrogate, d3.theta1, d3.theta2, valid=d3.valid, length=c3.swimmer.l)
    paper.controllability_figure(ctx.path("controllability.png"), cm,
                                   "Lie algebra rank condition, three-link coupled body (surrogate)")
    write_csv(ctx.path("controllability.csv"), [
        {"theta1": a, "theta2": b, "valid": int(cm.valid[i, j]), "det1": cm.det1[i, j], "span1": cm.span1[i, j], "span2": cm.span2[i, j],
         "level": int(cm.level[i, j]), "gait_span2": cm.gait_span2[i, j], "gait_span3": cm.gait_span3[i, j], "gait_level": int(cm.gait_level[i, j])}
        for i, a in enumerate(cm.theta1) for j, b in enumerate(cm.theta2)])
    summ = cm.summary()
    write_json(ctx.path("controllability.json"), summ)
    ctx.results["controllability"] = summ
    ctx.claim("§4.5", "first Lie bracket suffices at most shapes", "most points",
              f"span{{A1, A2, γ}} >= {cm.tol} at {100 * summ['fibre_first_bracket_fraction']:.1f}% of valid grid shapes; "
              f"rank drops on a curve ({summ['fibre_degenerate_points']} contour points)", summ["fibre_first_bracket_fraction"] > 0.5)
    m2 = summ["fibre_min_span2_at_degenerate"]
    ctx.claim("§4.5", "second-order brackets span se(2) at the degenerate points", "span",
              f"min span of {{A1, A2, γ, D1γ, D2γ}} on the degenerate curve: {m2 if m2 is None else round(m2, 3)}",
              None if m2 is None else m2 >= cm.tol)


# -- sec. 5 ------------------------------------------------------------------------------------------
def forward_section(ctx: Context) -> None:
    """Sec. 5: a circle about the straight shape gives pure net translation."""
    s, sw3 = ctx.s, ctx.maps["c3"].swimmer
    ctx.bar.step("§5: circle about the origin (BEM)", 1)
    t = np.linspace(0.0, 2 * np.pi, s.n_t)
    runs = []
    for delta, where in ((0.0, "(0.5, 0)"), (0.25 * np.pi, "(0.354, -0.354), on θ1 = −θ2")):
        p = simulate_bem(sw3, t, loop46(delta, center=(0.0, 0.0), radius=0.5), s.rtol)[-1]
        runs.append({"delta": delta, "start": where, "x": p[0], "y": p[1], "beta": p[2],
                     "direction_deg": float(np.degrees(np.arctan2(p[1], p[0]))),
                     "rotation_l_over_distance": float(abs(p[2]) * sw3.l / np.hypot(p[0], p[1]))})
    ctx.results["forward"] = {"radius": 0.5, "runs": runs}
    worst = max(r["rotation_l_over_distance"] for r in runs)
    ctx.claim("§5", "a circle about the origin gives pure net forward motion (no rotation; 'forward' is defined as its direction)",
              "pure translation", "; ".join(f"start {r['start']}: β = {r['beta']:.1e} rad, direction {r['direction_deg']:.2f}° from the body axis"
                                            for r in runs),
              worst < 1e-3, "agree: |β| l / distance < 1e-3; the direction depends on the start point")
