"""The report's sections on the body geometry, by the direct BEM along the C-shape line: Fig. 8 (hinge
gap and aspect ratio, sec. 4.2) and Fig. 14 (three- against two-link body, sec. 4.3-4.4).
"""

from __future__ import annotations

import numpy as np

from gaitopt.io.atomic import write_csv, write_json
from gaitopt.plotting import paper
from gaitopt.reproduce.settings import Context
from gaitopt.theory.studies import DiagonalStudy, aspect_study, gap_study, link_study


def geometry_section(ctx: Context) -> None:
    """Figs. 8 and 14."""
    _gap_aspect(ctx)
    _links(ctx)


def _ranges(o: dict) -> str:
    return ", ".join(f"[{a:.2f}, {b:.2f}]" for a, b in o.get("increasing_ranges", [])) or "none"


def _gap_aspect(ctx: Context) -> None:
    """Fig. 8: gamma_omega along the C line for several hinge gaps and aspect ratios; the claims of sec. 4.2."""
    s = ctx.s
    n = s.r.size
    tick = ctx.bar.step("Fig. 8a: hinge gaps (BEM)", 3, n * len(s.gaps))
    gs = gap_study(s.gaps, s.r, progress=tick)
    tick = ctx.bar.step("Fig. 8b: aspect ratios (BEM)", 3, n * len(s.aspects))
    asp = aspect_study(s.aspects, s.r, progress=tick)
    paper.diagonal_figure(
        ctx.path("fig08_geometry.png"),
        [
            {"r": gs.r, "curves": [(f"gap c = {c:g}", v) for c, v in zip(gs.params, gs.values)], "title": "(a) hinge gap c, aspect ratio 10, a = 20"},
            {"r": asp.r, "curves": [(f"a/b = {x:g}", v) for x, v in zip(asp.params, asp.values)],
             "title": "(b) aspect ratio, gap c = 2, overall length 6a + 4c = 128"},
        ],
        "Fig. 8: γ_ω along θ1 = −θ2 (three-link coupled, direct BEM; curves end at the first shape closer than 0.5 b)",
    )
    write_csv(ctx.path("fig08_geometry.csv"), gs.rows() + asp.rows())
    og, oa = gs.ordering(r_min=0.2), asp.ordering(r_min=0.2)
    gains = gs.gains([1.0, 1.5, 2.0])
    sat = {r: (g[-1] / max(g) if max(g) > 0 else None) for r, g in gains.items()}
    ctx.results["geometry"] = {"gap": og, "aspect": oa, "gap_gain_per_unit_gap": gains, "gap_saturation_last_over_peak": sat}
    write_json(ctx.path("fig08_geometry.json"), ctx.results["geometry"])
    ctx.claim("§4.2 / Fig. 8b", "larger aspect ratio → larger curvature along the C line", "increases",
              f"γ_ω increasing in a/b at {100 * (oa['increasing_fraction'] or 0):.0f}% of the r in {oa.get('r_range')} where all bodies are valid "
              f"(r ranges: {_ranges(oa)}); means {np.round(oa['mean'], 3).tolist()}",
              (oa["increasing_fraction"] or 0) >= 0.9, "agree: increasing at >= 90% of the r where all bodies are valid (r > 0.2)")
    ctx.claim("§4.2 / Fig. 8a", "larger hinge gap → larger curvature", "increases",
              f"γ_ω increasing in c at {100 * (og['increasing_fraction'] or 0):.0f}% of the r in {og.get('r_range')} (r ranges: {_ranges(og)}); "
              f"means {np.round(og['mean'], 3).tolist()}",
              (og["increasing_fraction"] or 0) >= 0.9,
              "agree: increasing at >= 90% of the r where all bodies are valid (r > 0.2); γ_ω depends on c/a only, so fixing a "
              "or the overall length gives the same family")
    sat_ok = bool(sat) and all(v is not None and v < 0.5 for v in sat.values())
    ctx.claim("§4.2 / Fig. 8a", "the gap effect saturates for larger gaps", "saturates",
              "gain of γ_ω per unit gap between successive gaps " + "; ".join(f"at r = {r}: {np.round(g, 4).tolist()}" for r, g in gains.items())
              + f" (gaps {list(s.gaps)})", sat_ok,
              "agree: at each r the gain between the two largest gaps is below half of the largest gain")


def _links(ctx: Context) -> None:
    """Fig. 14: three- against two-link body, coupled and decoupled, along the C line."""
    s = ctx.s
    tick = ctx.bar.step("Fig. 14: three- vs two-link (BEM)", 3, 4 * s.r.size)
    ls = link_study(s.r, progress=tick)
    lsd = link_study(s.r, hydrodynamics="decoupled", progress=tick)
    b = ctx.results["loop46"]
    paper.diagonal_figure(
        ctx.path("fig14_three_vs_two_link.png"),
        [
            {"r": ls.r, "curves": [("three-link", ls.values[0]), ("two-link", ls.values[1])],
             "title": f"(a) coupled; loop (4.6): β = {b['beta_three_link']:.3f} (3-link), {b['beta_two_link']:.3f} (2-link) rad"},
            {"r": ls.r, "curves": [("three-link coupled", ls.values[0]), ("three-link decoupled", lsd.values[0]),
                                   ("two-link coupled", ls.values[1]), ("two-link decoupled", lsd.values[1])],
             "title": "(b) coupled vs decoupled"},
        ],
        "Fig. 14: γ_ω along θ1 = −θ2, three-link vs two-link body (direct BEM)",
    )
    write_csv(ctx.path("fig14_three_vs_two_link.csv"),
              [dict(rw, hydrodynamics="coupled") for rw in ls.rows()] + [dict(rw, hydrodynamics="decoupled") for rw in lsd.rows()])
    _link_claims(ctx, ls)
    _maximum_claims(ctx, ls, lsd)


def _link_claims(ctx: Context, ls: DiagonalStudy) -> None:
    """Sec. 4.4: three links preferred for small deformations, two links possibly for large ones."""
    both = ls.valid.all(axis=0)
    r_ok, v3, v2 = ls.r[both], ls.values[0, both], ls.values[1, both]
    small = r_ok <= 0.5 * r_ok.max() if r_ok.size else r_ok
    cross = r_ok[np.nonzero(np.diff(np.sign(v3 - v2)))[0] + 1] if r_ok.size > 1 else np.array([])
    ctx.results["links"] = {"r": r_ok.tolist(), "three": v3.tolist(), "two": v2.tolist(), "crossings_r": cross.tolist()}
    ok_small = bool(small.any() and np.all(v3[small & (r_ok > 0)] > v2[small & (r_ok > 0)]))
    ctx.claim("§4.4 / Fig. 14", "small deformations: three-link curvature larger than two-link", "3-link preferred",
              f"γ_ω(3-link) > γ_ω(2-link) for all 0 < r <= {r_ok.max() / 2 if r_ok.size else 0:.2f}: {ok_small}; sign changes of the difference at r = {np.round(cross, 2).tolist()}",
              ok_small)
    big = r_ok > 0.5 * r_ok.max() if r_ok.size else r_ok
    where2 = r_ok[big & (v2 > v3)]
    ok_large = bool(where2.size)
    ctx.claim("§4.4 / Fig. 14", "larger deformations: the two-link curvature can exceed the three-link one", "2-link preferred for some gaits",
              (f"γ_ω(2-link) > γ_ω(3-link) for r in [{where2.min():.2f}, {where2.max():.2f}] (valid up to r = {r_ok.max():.2f})" if ok_large
               else f"γ_ω(2-link) <= γ_ω(3-link) for all r up to the valid limit {r_ok.max() if r_ok.size else 0:.2f}"),
              ok_large)


def _interior_maxima(v: np.ndarray) -> list[int]:
    return [k for k in range(1, v.size - 1) if v[k] >= v[k - 1] and v[k] >= v[k + 1]]


def _maximum_claims(ctx: Context, ls: DiagonalStudy, lsd: DiagonalStudy) -> None:
    """Sec. 4.3: the decoupled maximum near joints at ±π/2; sec. 4.4: the two-link local maximum."""
    okd = lsd.valid[0]
    vd = lsd.values[0, okd]
    rd = lsd.r[okd]
    interior = _interior_maxima(vd)
    if interior:
        k = interior[int(np.argmax(vd[interior]))]
        ctx.claim("§4.3", "decoupled body has a curvature maximum when the joints are at about ±π/2", "max near |θ_i| ≈ π/2",
                  f"decoupled γ_ω along the C line peaks at |θ_i| = {rd[k] / np.sqrt(2):.2f} rad", abs(rd[k] / np.sqrt(2) - np.pi / 2) < 0.3,
                  "agree: peak within 0.3 rad of π/2")
    else:
        ctx.claim("§4.3", "decoupled body has a curvature maximum when the joints are at about ±π/2", "max near |θ_i| ≈ π/2",
                  "no interior maximum of the decoupled γ_ω along the C line within the valid range", False)
    ok2 = ls.valid[1]
    interior2 = _interior_maxima(ls.values[1, ok2])
    ctx.claim("§4.4 / Fig. 12", "two-link γ_ω has a local maximum in the high-curvature (C) region", "local max",
              (f"interior maximum along the C line at |θ_i| = {ls.r[ok2][interior2[0]] / np.sqrt(2):.2f} rad" if interior2
               else f"monotone along the C line up to the valid limit r = {ls.r[ok2].max():.2f}"), bool(interior2))
