"""The report's sections on the curvature maps and the rotations they predict: Figs. 2, 4, 12 (maps),
5, 6 (loop 4.6), 7 (the pi/2 gait from straight), 9, 13 (coupled vs decoupled).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from gaitopt.io.atomic import write_csv, write_json
from gaitopt.physics.motion import loop46
from gaitopt.physics.swimmer import Swimmer
from gaitopt.plotting import paper
from gaitopt.reproduce.loops import detour_paths, enclosed_rotation, gait_from_straight, reparametrised, simulate_bem
from gaitopt.reproduce.maps import Maps, map_rows, sampled_maps, tabled_maps
from gaitopt.reproduce.settings import PAPER, THETA_MAX, Context


# -- Fig. 2, 4, 12 -----------------------------------------------------------------------------
def maps_section(ctx: Context) -> None:
    """Figs. 2, 4, 12: the curvature maps (sets ``ctx.maps``) and the corner claims of sec. 4.1 / 4.3."""
    s = ctx.s
    axis_q = np.linspace(-THETA_MAX, THETA_MAX, s.grid)
    sws = {
        "c3": Swimmer(),
        "d3": Swimmer(hydrodynamics="decoupled"),
        "c2": Swimmer(links=2),
        "d2": Swimmer(links=2, hydrodynamics="decoupled"),
    }
    maps = {}
    for key, label in (("c3", "three-link coupled"), ("c2", "two-link coupled")):
        tick = ctx.bar.step(f"maps: {label}", 4, s.grid**2 if s.quick else 1)
        maps[key] = sampled_maps(key, sws[key], axis_q, tick) if s.quick else tabled_maps(key, sws[key], axis_q, tick)
    for key, label in (("d3", "three-link decoupled"), ("d2", "two-link decoupled")):
        tick = ctx.bar.step(f"maps: {label}", 4, s.grid**2)
        maps[key] = sampled_maps(key, sws[key], axis_q, tick)
    ctx.maps = maps
    c3, c2 = maps["c3"], maps["c2"]
    ctx.bar.step("figures 2, 4, 12", 1)
    paper.curvature_maps(ctx.path("fig02_curvature_three_link.png"), c3.theta1, c3.theta2, c3.gamma, c3.valid,
                           title=f"Fig. 2: curvature of the three-link coupled body ({c3.source})")
    write_csv(ctx.path("fig02_curvature_three_link.csv"), map_rows(c3))
    loop = loop46().theta(np.linspace(0, 2 * np.pi, 361))
    colors = {0.0: "C0", 0.5 * np.pi: "C1", np.pi: "C2", 1.5 * np.pi: "C3"}
    pts = [(loop46(d).theta(0.0), {"color": c, "label": f"start, δ = {d / np.pi:.1f}π"}) for d, c in colors.items()]
    paper.curvature_maps(ctx.path("fig04_loop46_on_gamma_omega.png"), c3.theta1, c3.theta2, c3.gamma, c3.valid,
                           components=("omega",), title="Fig. 4: loop (4.6) on γ_ω (clockwise)",
                           loops=[(loop, {"color": "k", "label": "loop (4.6)"})], points=pts)
    write_csv(ctx.path("fig04_loop46_on_gamma_omega.csv"),
              [{"t": t, "theta1": p[0], "theta2": p[1]} for t, p in zip(np.linspace(0, 2 * np.pi, 361), loop)])
    paper.curvature_maps(ctx.path("fig12_curvature_two_link.png"), c2.theta1, c2.theta2, c2.gamma, c2.valid,
                           title=f"Fig. 12: curvature of the two-link coupled body ({c2.source})")
    write_csv(ctx.path("fig12_curvature_two_link.csv"), map_rows(c2))
    ctx.results["maps"] = {k: {"source": m.source, "grid": [int(m.theta1.size), int(m.theta2.size)], "valid_shapes": int(m.valid.sum())}
                           for k, m in maps.items()}
    # qualitative claims of sec. 4.1 on the coupled three-link map
    for key, who in (("c3", "three-link coupled"), ("d3", "three-link decoupled")):
        info = corner_info(maps[key])
        ctx.results.setdefault("corners", {})[key] = info
        where = "§4.1 / Fig. 4" if key == "c3" else "§4.3 / Fig. 9"
        ctx.claim(where, f"largest |γ_ω| in two opposite corners, at C-shapes θ1 ≈ −θ2 ({who})",
                  "C-shape corners", f"max |γ_ω| = {info['max_abs']:.3g} 1/rad at θ = ({info['argmax'][0]:.2f}, {info['argmax'][1]:.2f})",
                  info["argmax_is_C"], "C-shape: θ1·θ2 < 0 and |θ1 + θ2| < 0.3 |θ|")
        ctx.claim(where, f"small curvature at S-shapes θ1 ≈ θ2 ({who})", "small",
                  f"mean |γ_ω|: S-line {info['mean_S']:.3g}, C-line {info['mean_C']:.3g} 1/rad",
                  info["mean_S"] < 0.5 * info["mean_C"], "agrees when the S-line mean is below half the C-line mean")


def _line_values(m: Maps, sign: float) -> NDArray:
    """|gamma_omega| on the grid diagonal theta2 = sign * theta1 (valid shapes), by the surrogate."""
    r = np.linspace(-THETA_MAX, THETA_MAX, 117)
    P = np.stack([r, sign * r], -1)
    ok = m.surrogate.clearance(P) >= 0 if hasattr(m.surrogate, "clearance") else np.ones(r.size, bool)
    return np.abs(m.surrogate.curvature(P)[ok, 2])


def corner_info(m: Maps) -> dict:
    """Where ``|gamma_omega|`` peaks on the map, whether that is a C-shape, and its mean along the S and C lines."""
    gw = np.where(m.valid, np.abs(m.gamma[..., 2]), -np.inf)
    i, j = np.unravel_index(np.argmax(gw), gw.shape)
    th = np.array([m.theta1[i], m.theta2[j]])
    is_c = bool(th[0] * th[1] < 0 and abs(th[0] + th[1]) < 0.3 * np.linalg.norm(th))
    return {
        "argmax": th.tolist(),
        "max_abs": float(gw[i, j]),
        "argmax_is_C": is_c,
        "mean_S": float(np.mean(_line_values(m, 1.0))),
        "mean_C": float(np.mean(_line_values(m, -1.0))),
    }


# -- Fig. 5, 6 (loop 4.6) ----------------------------------------------------------------------------
def _start_point_runs(ctx: Context, t: NDArray) -> tuple[list[dict], NDArray]:
    """Loop (4.6) from four start points (Figs. 5, 6, their CSV); returns the final-pose rows and the δ = 0 poses."""
    s, c3 = ctx.s, ctx.maps["c3"]
    sw3 = c3.swimmer
    runs, rows, traj = [], [], []
    for k, d in enumerate([0.0, 0.5 * np.pi, np.pi, 1.5 * np.pi]):
        ctx.bar.step(f"loop (4.6), δ = {d / np.pi:.1f}π (BEM)", 1.5)
        p = simulate_bem(sw3, t, loop46(d), s.rtol)
        runs.append({"label": f"δ = {d / np.pi:.1f}π", "color": f"C{k}", "t": t, "poses": p})
        rows.append({"delta": d, "delta_over_pi": d / np.pi, "x": p[-1, 0], "y": p[-1, 1], "beta": p[-1, 2]})
        traj += [{"delta": d, "t": tt, "x": q[0], "y": q[1], "beta": q[2]} for tt, q in zip(t, p)]
    p0 = runs[0]["poses"]
    th0 = loop46().theta(t)
    paper.rotation_figure(ctx.path("fig05_loop46_turn.png"), sw3, (c3.theta1, c3.theta2, c3.gamma[..., 2], c3.valid), t, th0, p0,
                        "Fig. 5: loop (4.6), three-link coupled body (direct BEM)")
    write_csv(ctx.path("fig05_loop46_turn.csv"),
              [{"t": tt, "theta1": a[0], "theta2": a[1], "x": q[0], "y": q[1], "beta": q[2]} for tt, a, q in zip(t, th0, p0)])
    paper.group_motion_figure(ctx.path("fig06_start_point.png"), runs,
                                "Fig. 6: loop (4.6) started at δ = 0, π/2, π, 3π/2 (direct BEM)")
    write_csv(ctx.path("fig06_start_point.csv"), rows)
    write_csv(ctx.path("fig06_start_point_trajectories.csv"), traj)
    return rows, p0


def _loop_variants(ctx: Context, t: NDArray, p0: NDArray) -> dict:
    """Loop (4.6) on the other bodies, at another speed, after a detour from straight, with other hinge gaps."""
    s, c3 = ctx.s, ctx.maps["c3"]
    sw3 = c3.swimmer
    ctx.bar.step("loop (4.6): other bodies, speed", 3)
    out = {"beta_three_link_enclosed_table": enclosed_rotation(c3.surrogate, loop46().theta(np.linspace(0, 2 * np.pi, 2001)))}
    out["beta_two_link"] = float(simulate_bem(ctx.maps["c2"].swimmer, t, loop46(), s.rtol)[-1, 2])
    out["beta_three_link_decoupled"] = float(simulate_bem(ctx.maps["d3"].swimmer, t, loop46(), s.rtol)[-1, 2])
    out["beta_two_link_decoupled"] = float(simulate_bem(ctx.maps["d2"].swimmer, t, loop46(), s.rtol)[-1, 2])
    p_speed = simulate_bem(sw3, t, reparametrised(loop46()), s.rtol)[-1]
    out["reparametrised_final_pose"] = p_speed.tolist()
    out["reparametrised_difference"] = float(np.max(np.abs(p_speed - p0[-1])))
    # Fig. 3: the initial shape need not be on the loop -- straight out to the loop, around it, back
    seg, back = detour_paths(loop46().theta(0.0))
    q = simulate_bem(sw3, np.array([0.0, 1.0]), seg, s.rtol)[-1]
    q = simulate_bem(sw3, t, loop46(), s.rtol, s0=q)[-1]
    q = simulate_bem(sw3, np.array([0.0, 1.0]), back, s.rtol, s0=q)[-1]
    out["beta_from_straight_shape_detour"] = float(q[2])
    # sensitivity of the rotation to how the paper's dimensions are read (c: tip-to-hinge or tip-to-tip)
    out["hinge_gap_sensitivity"] = [{"hinge_gap": c, "beta": float(simulate_bem(Swimmer(hinge_gap=c, clearance=0.0), t, loop46(), s.rtol)[-1, 2])}
                                    for c in (1.0, 4.0)]
    return out


def loop_section(ctx: Context) -> None:
    """Figs. 5, 6 and sec. 4.4: the net motion of loop (4.6), its start-point, speed and body dependence."""
    s = ctx.s
    t = np.linspace(0.0, 2 * np.pi, s.n_t)
    rows, p0 = _start_point_runs(ctx, t)
    betas = np.array([r["beta"] for r in rows])
    xy = np.array([[r["x"], r["y"]] for r in rows])
    spread_xy = float(np.max(np.linalg.norm(xy[:, None] - xy[None], axis=-1)))
    beta3 = float(p0[-1, 2])
    v = _loop_variants(ctx, t, p0)
    L = ctx.results["loop46"] = {
        "final_poses": rows,
        "beta_three_link": beta3,
        "beta_three_link_enclosed_table": v["beta_three_link_enclosed_table"],
        "beta_two_link": v["beta_two_link"],
        "beta_three_link_decoupled": v["beta_three_link_decoupled"],
        "beta_two_link_decoupled": v["beta_two_link_decoupled"],
        "beta_spread_over_delta": float(np.ptp(betas)),
        "translation_spread_over_delta": spread_xy,
        "reparametrised_final_pose": v["reparametrised_final_pose"],
        "reparametrised_difference": v["reparametrised_difference"],
        "hinge_gap_sensitivity": v["hinge_gap_sensitivity"],
        "beta_from_straight_shape_detour": v["beta_from_straight_shape_detour"],
        "rtol": s.rtol,
    }
    _loop_claims(ctx, L)


def _loop_claims(ctx: Context, L: dict) -> None:
    beta3, beta2, sens = L["beta_three_link"], L["beta_two_link"], L["hinge_gap_sensitivity"]
    spread_b, spread_xy, detour = L["beta_spread_over_delta"], L["translation_spread_over_delta"], L["beta_from_straight_shape_detour"]
    reason = (f"cause not known: our value equals the table's enclosed curvature -iint γ_ω = {L['beta_three_link_enclosed_table']:.4f} "
              "(Theorem 3.1) and is "
              "converged in the BEM and integrator tolerances (benchmarks/paper_rotations.py, which also finds that an under-resolved "
              "source-panel BEM gives larger, not smaller, values); reading the hinge dimension differently does not explain it "
              f"(c = 1: {sens[0]['beta']:.3f}, c = 4: {sens[1]['beta']:.3f}); the hydrodynamically decoupled body gives "
              f"{L['beta_three_link_decoupled']:.3f}")
    ctx.number_claim("§4.1 / Fig. 4-5", "loop (4.6) turns the three-link body by π/4 (design value)", PAPER["beta_46_design"], beta3, reason)
    ctx.number_claim("§4.4", "loop (4.6): net rotation of the three-link body", PAPER["beta_46_three_link"], beta3, reason)
    ctx.number_claim("§4.4", "loop (4.6): net rotation of the two-link body", PAPER["beta_46_two_link"], beta2, "")
    ctx.claim("§4.1 / Fig. 5", "the middle link turns counter-clockwise (clockwise loop in the C corner)", "β > 0",
              f"β = {beta3:.4f} rad", beta3 > 0)
    ctx.claim("§4.1 / Fig. 6", "start point δ does not change the net rotation", "identical rotation",
              f"spread of β over δ: {spread_b:.2e} rad", spread_b < 1e-4, "agree: spread < 1e-4 rad")
    ctx.claim("§4.1 / Fig. 6", "start point δ changes the net translation", "different translations",
              f"largest distance between final positions: {spread_xy:.3g} length units", spread_xy > 0.1, "agree: > 0.1 length units")
    ctx.claim("§4.1", "the holonomy does not depend on the speed along the path", "speed independent",
              f"max |Δ pose| with τ = t + 0.6 sin t: {L['reparametrised_difference']:.2e}",
              L["reparametrised_difference"] < 1e-3, "agree: < 1e-3 (simulation tolerance)")
    ctx.claim("§4.1 / Fig. 3", "the initial shape need not lie on the loop (out from straight, loop (4.6), back)", "same rotation",
              f"β = {detour:.6f} vs {beta3:.6f} rad", abs(detour - beta3) < 1e-4, "agree: difference < 1e-4 rad")
    ctx.claim("§4.4", "two-link body turns more than the three-link body for loop (4.6)", "0.99 > 0.79",
              f"{beta2:.4f} > {beta3:.4f}", beta2 > beta3)


# -- Fig. 7 -------------------------------------------------------------------------------------------
def from_straight_section(ctx: Context) -> None:
    """Fig. 7: a gait from the straight shape designed for π/2 on the surrogate, simulated by the direct BEM."""
    s, c3 = ctx.s, ctx.maps["c3"]
    sw3 = c3.swimmer
    ctx.bar.step("π/2 gait from straight (design + BEM)", 2)
    path, period, info = gait_from_straight(c3.surrogate, sw3, PAPER["beta_from_straight"])
    t = np.linspace(0.0, period, s.n_t)
    th = path.theta(t)
    dmin, _ = sw3.min_gap(th[:: max(1, s.n_t // 100)])
    p = simulate_bem(sw3, t, path, s.rtol)
    paper.rotation_figure(ctx.path("fig07_pi2_from_straight.png"), sw3, (c3.theta1, c3.theta2, c3.gamma[..., 2], c3.valid), t, th, p,
                        "Fig. 7: π/2 gait from the straight shape, three-link coupled body (direct BEM)")
    write_csv(ctx.path("fig07_pi2_from_straight.csv"),
              [{"t": tt, "theta1": a[0], "theta2": a[1], "x": q[0], "y": q[1], "beta": q[2]} for tt, a, q in zip(t, th, p)])
    beta = float(p[-1, 2])
    info.update({"beta_simulated": beta, "start_shape": th[0].tolist(), "min_link_distance": float(dmin), "clearance": sw3.clearance,
                 "final_pose": p[-1].tolist()})
    write_json(ctx.path("fig07_pi2_from_straight.json"), info)
    ctx.results["from_straight"] = info
    pred = info.get("predicted_beta")
    ctx.number_claim("§4.1 / Fig. 7", "gait from the straight shape turns the body by π/2 (BEM simulation of the design)",
                     PAPER["beta_from_straight"], beta,
                     f"designed on the {c3.source} surrogate (predicted {pred:.4f}); the simulation uses the direct BEM" if pred else "")
    ctx.claim("§4.1 / Fig. 7", "the π/2 gait starts and ends straight", "θ = 0", f"θ(0) = ({th[0][0]:.1e}, {th[0][1]:.1e})",
              bool(np.abs(th[0]).max() < 1e-9 and np.abs(th[-1]).max() < 1e-6))


# -- Fig. 9, 13 ------------------------------------------------------------------------------------
def coupling_section(ctx: Context) -> None:
    """Figs. 9, 13: coupled against decoupled curvature, three- and two-link bodies."""
    ctx.bar.step("Fig. 9, 13: coupled vs decoupled", 2)
    out = {}
    for cpl, dec, fig, name in (("c3", "d3", "fig09_coupled_vs_decoupled_three_link", "three-link"),
                                 ("c2", "d2", "fig13_coupled_vs_decoupled_two_link", "two-link")):
        m_c, m_d = ctx.maps[cpl], ctx.maps[dec]
        gc = m_c.gamma if m_c.gamma.shape == m_d.gamma.shape and np.allclose(m_c.theta1, m_d.theta1) else m_c.on(m_d.theta1, m_d.theta2)
        v = m_d.valid & np.isfinite(gc[..., 2]) & np.isfinite(m_d.gamma[..., 2])
        paper.comparison_maps(ctx.path(f"{fig}.png"), m_d.theta1, m_d.theta2, gc[..., 2], m_d.gamma[..., 2], v,
                                ("coupled γ_ω", "decoupled γ_ω"), f"{name} body: hydrodynamically coupled vs decoupled")
        write_csv(ctx.path(f"{fig}.csv"), [
            {"theta1": a, "theta2": b, "valid": int(v[i, j]), "gamma_omega_coupled": gc[i, j, 2], "gamma_omega_decoupled": m_d.gamma[i, j, 2]}
            for i, a in enumerate(m_d.theta1) for j, b in enumerate(m_d.theta2)])
        dc, dd = gc[v, 2], m_d.gamma[v, 2]
        rel_rms = float(np.sqrt(np.mean((dc - dd) ** 2)) / np.sqrt(np.mean(dc**2)))
        out[name] = {"relative_rms_difference": rel_rms, "max_coupled": float(np.max(np.abs(dc))), "max_decoupled": float(np.max(np.abs(dd))),
                     "correlation": float(np.corrcoef(dc, dd)[0, 1])}
    ctx.results["coupling"] = out
    t3, t2 = out["three-link"], out["two-link"]
    ctx.claim("§4.3 / Fig. 9", "decoupled underpredicts the curvature in the highest-curvature region", "underpredicts",
              f"max |γ_ω|: coupled {t3['max_coupled']:.3g}, decoupled {t3['max_decoupled']:.3g} 1/rad", t3["max_decoupled"] < t3["max_coupled"])
    ctx.claim("§4.3 / Fig. 9", "decoupled assumption surprisingly accurate overall", "qualitatively similar",
              f"relative RMS difference {100 * t3['relative_rms_difference']:.1f}%, correlation {t3['correlation']:.3f}; loop (4.6): "
              f"{ctx.results['loop46']['beta_three_link_decoupled']:.3f} vs {ctx.results['loop46']['beta_three_link']:.3f} rad",
              t3["correlation"] > 0.9, "agree: correlation of the maps > 0.9")
    ctx.claim("§4.4 / Fig. 13", "two-link coupled and decoupled very similar (closer than for three links)", "very similar",
              f"relative RMS difference {100 * t2['relative_rms_difference']:.1f}% (three-link: {100 * t3['relative_rms_difference']:.1f}%)",
              t2["relative_rms_difference"] < t3["relative_rms_difference"])
