"""``gaitopt reproduce [--quick] [--out DIR]``: regenerate the paper's results side by side with its claims.

Writes ``DIR/REPORT.md`` and, under ``DIR/report/``, one PNG per paper figure with the numbers
behind it (CSV / JSON of the same name).  Sources:

* curvature maps of the coupled bodies: the shipped tables (:func:`gaitopt.surrogate.tables.get_table`);
  decoupled maps sampled on demand (:func:`gaitopt.theory.studies.sample_maps`, cheap); with
  ``--quick`` every map is sampled on the fly on a coarse grid;
* net motions: direct BEM simulation (:func:`gaitopt.physics.motion.simulate`);
* Fig. 8 / 14: direct BEM along the C-shape line (:mod:`gaitopt.theory.studies`);
* small-amplitude theory: :mod:`gaitopt.theory.magnus`, :mod:`gaitopt.theory.controllability` on the
  coupled surrogate;
* gait design: :mod:`gaitopt.inspection.gaits` (``rotation_gait_from_straight``, ``zero_curvature_points``).

Nothing is tuned to the paper's numbers: each verdict in the claims table compares a computed
value with the paper's by the rule stated beside it.
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from gaitopt.errors import UserError
from gaitopt.io.atomic import write_json, write_text
from gaitopt.io.progress import Progress
from gaitopt.physics.motion import ShapePath, simulate
from gaitopt.physics.swimmer import Swimmer
from gaitopt.plotting import figures
from gaitopt.theory.studies import aspect_study, gap_study, link_study, sample_maps

#: what the paper states (numbers quoted from the text)
PAPER = {
    "beta_46_design": math.pi / 4,  # sec. 4.1: (4.6) encloses -pi/4 -> net rotation pi/4
    "beta_46_three_link": 0.79,  # sec. 4.4
    "beta_46_two_link": 0.99,  # sec. 4.4
    "beta_from_straight": math.pi / 2,  # sec. 4.1, Fig. 7
}
#: relative difference below which a number "agrees"
AGREE_REL = 0.05
THETA_MAX = 2.9
#: largest number of grid points per axis drawn and written to CSV
MAX_PLOT_POINTS = 121


# ---------------------------------------------------------------------------------------------
# settings and progress
# ---------------------------------------------------------------------------------------------
@dataclass
class Settings:
    """Resolution of one run (``quick`` for tests and first-time users)."""

    quick: bool
    grid: int  # points per axis of maps sampled on the fly (quick: all maps; full: decoupled)
    n_t: int  # output samples of a simulated cycle
    rtol: float  # direct-BEM simulation tolerance
    r: NDArray  # distances along the C-shape line
    gaps: tuple
    aspects: tuple
    magnus_bases: tuple
    magnus_eps: tuple
    sideways_radii: tuple

    @classmethod
    def make(cls, quick: bool, grid: int | None = None) -> Settings:
        if grid is not None and not (5 <= int(grid) <= 241):
            raise UserError(f"--grid: {grid!r}: an integer number of points per axis in [5, 241] is allowed")
        if quick:
            return cls(
                quick=True,
                grid=int(grid or 13),
                n_t=97,
                rtol=1e-6,
                r=np.linspace(0.0, 3.0, 9 if grid is None or grid >= 9 else 6),
                gaps=(1.0, 2.0, 4.0),
                aspects=(5.0, 10.0, 20.0),
                magnus_bases=((-1.5, 1.5), (0.8, 0.4)),
                magnus_eps=(0.2, 0.1, 0.05),
                sideways_radii=(0.2, 0.1),
            )
        return cls(
            quick=False,
            grid=int(grid or 59),
            n_t=401,
            rtol=1e-9,
            r=np.round(np.arange(0.0, 3.2001, 0.05), 10),
            gaps=(1.0, 2.0, 3.0, 4.0, 6.0, 8.0),
            aspects=(4.0, 5.0, 7.5, 10.0, 15.0, 20.0),
            magnus_bases=((-1.5, 1.5), (0.8, 0.4), (0.0, -1.2)),
            magnus_eps=(0.2, 0.1, 0.05, 0.025, 0.0125),
            sideways_radii=(0.2, 0.1, 0.05, 0.025),
        )


# ---------------------------------------------------------------------------------------------
# maps
# ---------------------------------------------------------------------------------------------
@dataclass
class Maps:
    """A curvature map and its surrogate, whatever its source."""

    name: str
    swimmer: Swimmer
    theta1: NDArray
    theta2: NDArray
    gamma: NDArray
    valid: NDArray
    source: str
    _table: object = field(repr=False, default=None)
    _surrogate: object = field(repr=False, default=None)

    @property
    def surrogate(self):
        if self._surrogate is None:
            self._surrogate = self._table.surrogate()
        return self._surrogate

    def on(self, theta1: NDArray, theta2: NDArray) -> NDArray:
        """``gamma`` on another grid (the surrogate's spline)."""
        P = np.stack(np.meshgrid(theta1, theta2, indexing="ij"), -1)
        return self.surrogate.curvature(P)


def _sampled(name: str, sw: Swimmer, axis: NDArray, tick) -> Maps:
    m = sample_maps(sw, axis, progress=tick)
    return Maps(name, sw, m.theta1, m.theta2, m.gamma, m.valid, f"sampled directly on a {axis.size}x{axis.size} grid", m)


def _tabled(name: str, sw: Swimmer, fallback_axis: NDArray, tick) -> Maps:
    try:
        from gaitopt.surrogate.tables import cache_path, get_table, shipped_table_path, table_key
    except ImportError:
        m = _sampled(name, sw, fallback_axis, tick)
        m.source += " (gaitopt.surrogate.tables not available)"
        return m
    if shipped_table_path(sw) is None and not cache_path(table_key(sw)).exists():
        # never start a table build (minutes on all cores) from here
        m = _sampled(name, sw, fallback_axis, tick)
        m.source += " (no shipped or cached table; `gaitopt table build` makes one)"
        return m
    tab = get_table(sw, progress=False)
    tick()
    t1, t2 = np.asarray(tab.theta1), np.asarray(tab.theta2)
    k = max(1, int(np.ceil(max(t1.size, t2.size) / MAX_PLOT_POINTS)))  # plots and CSV: at most ~121 points per axis
    src = f"shipped table ({t1.size}x{t2.size} grid" + (f", every {k}th node plotted)" if k > 1 else ")")
    return Maps(name, sw, t1[::k], t2[::k], np.asarray(tab.gamma)[::k, ::k], np.asarray(tab.valid, bool)[::k, ::k], src, tab)


def _map_rows(m: Maps, gamma: NDArray | None = None, extra: dict | None = None) -> list[dict]:
    g = m.gamma if gamma is None else gamma
    rows = []
    for i, a in enumerate(m.theta1):
        for j, b in enumerate(m.theta2):
            r = {"theta1": a, "theta2": b, "valid": int(m.valid[i, j]), "gamma_u": g[i, j, 0], "gamma_v": g[i, j, 1], "gamma_omega": g[i, j, 2]}
            if extra:
                r.update({k: v[i, j] for k, v in extra.items()})
            rows.append(r)
    return rows


def write_csv(path: Path, rows: list[dict]) -> None:
    """Atomic CSV of a list of flat dicts (None -> empty)."""
    if not rows:
        write_text(path, "")
        return
    keys = list(rows[0].keys())

    def fmt(v):
        if v is None:
            return ""
        if isinstance(v, (bool, np.bool_)):
            return str(int(v))
        if isinstance(v, (int, np.integer)):
            return str(int(v))
        if isinstance(v, (float, np.floating)):
            return "" if not np.isfinite(v) else f"{float(v):.10g}"
        return str(v)

    lines = [",".join(keys)] + [",".join(fmt(r.get(k)) for k in keys) for r in rows]
    write_text(path, "\n".join(lines) + "\n")


# ---------------------------------------------------------------------------------------------
# loops and simulation
# ---------------------------------------------------------------------------------------------
def loop46(delta: float = 0.0, center=(-1.5, 1.5), radius: float = 0.46) -> ShapePath:
    """Paper loop (4.6): ``theta1 = -1.5 + .46 cos(t + delta)``, ``theta2 = 1.5 - .46 sin(t + delta)``, t in [0, 2 pi]."""
    c1, c2 = center

    def th(t):
        a = np.asarray(t, dtype=float) + delta
        return np.stack([c1 + radius * np.cos(a), c2 - radius * np.sin(a)], axis=-1)

    def dth(t):
        a = np.asarray(t, dtype=float) + delta
        return np.stack([-radius * np.sin(a), -radius * np.cos(a)], axis=-1)

    return ShapePath(th, dth)


def reparametrised(path: ShapePath, amp: float = 0.6) -> ShapePath:
    """The same loop traversed at a non-uniform speed: ``tau(t) = t + amp sin t`` (monotone for amp < 1)."""

    def th(t):
        return path.theta(np.asarray(t) + amp * np.sin(t))

    def dth(t):
        return path.dtheta(np.asarray(t) + amp * np.sin(t)) * (1.0 + amp * np.cos(t))

    return ShapePath(th, dth)


def enclosed_rotation(model, points: NDArray) -> float:
    """Net rotation of Theorem 3.1 (eq. 3.2/3.5) from the connection: ``beta = -oint A_omega . dtheta``
    (trapezoid rule over the closed polyline ``points``)."""
    p = np.asarray(points, dtype=float)
    if not np.allclose(p[0], p[-1]):
        p = np.vstack([p, p[:1]])
    A = np.asarray(model.connection(p))[..., 2, :]
    d = np.diff(p, axis=0)
    return float(-np.sum(0.5 * (A[1:] + A[:-1]) * d))


def _sim(sw, t, path, rtol, s0=(0.0, 0.0, 0.0)):
    return simulate(sw, t, path, s0=s0, rtol=rtol, atol=1e-10)


# ---------------------------------------------------------------------------------------------
# gaits from gaitopt.inspection.gaits (with minimal local fallbacks)
# ---------------------------------------------------------------------------------------------
def _gait_from_straight(surrogate, swimmer, beta: float) -> tuple[ShapePath, float, dict]:
    """The pi/2 gait from straight: ``gaitopt.inspection.gaits.rotation_gait_from_straight`` if present."""
    try:
        from gaitopt.inspection.gaits import rotation_gait_from_straight
    except ImportError:
        return _local_from_straight(surrogate, swimmer, beta)
    last = None
    for margin_factor in (0.0, 0.1, 0.25):
        try:
            g = rotation_gait_from_straight(surrogate, beta, swimmer=swimmer, margin=margin_factor * swimmer.clearance)
            info = {"designer": "gaitopt.inspection.gaits.rotation_gait_from_straight", "params": g.params, "margin": margin_factor * swimmer.clearance}
            info["predicted_beta"] = g.design.get("predicted", {}).get("beta")
            return ShapePath(g.theta, g.dtheta), float(g.period), info
        except UserError as err:
            last = err
    raise last


def _local_from_straight(surrogate, swimmer, beta: float) -> tuple[ShapePath, float, dict]:
    """Minimal fallback: a clockwise circle through the straight shape, centred on the C ray
    ``theta1 = -theta2`` (theta1 < 0), radius by brentq on ``-oint A_omega dtheta = beta``."""
    from scipy.optimize import brentq

    e = np.array([-1.0, 1.0]) / math.sqrt(2.0)
    nrm = np.array([-e[1], e[0]])

    def make(rho):
        # centre rho e; at t = 0 the point is at -e from the centre (the origin); clockwise
        def th(t):
            a = np.asarray(t, dtype=float)[..., None]
            return rho * e + rho * (-np.cos(a) * e + np.sin(a) * nrm)

        def dth(t):
            a = np.asarray(t, dtype=float)[..., None]
            return rho * (np.sin(a) * e + np.cos(a) * nrm)

        return ShapePath(th, dth)

    ts = np.linspace(0, 2 * np.pi, 721)

    def f(rho):
        return enclosed_rotation(surrogate, make(rho).theta(ts)) - beta

    rhos = np.linspace(0.05, 1.45, 57)
    if hasattr(surrogate, "clearance"):  # only circles that keep the clearance
        ok = [float(np.min(surrogate.clearance(make(r).theta(ts)))) >= 0 for r in rhos]
        rhos = rhos[: next((i for i, v in enumerate(ok) if not v), len(rhos))]
    if rhos.size < 2:
        raise UserError("no valid circle through the straight shape on this table")
    vals = [f(r) for r in rhos]
    k = next((i for i in range(1, len(vals)) if np.sign(vals[i]) != np.sign(vals[0])), None)
    if k is None:
        raise UserError(f"no circle through the straight shape turns the body by {beta:.4g} rad on this table")
    rho = brentq(f, rhos[k - 1], rhos[k], xtol=1e-10)
    return make(rho), 2 * np.pi, {"designer": "local fallback (circle through the straight shape)", "radius": rho, "predicted_beta": beta}


def _zero_points(surrogate) -> list[dict]:
    """Crossings of the zero contours of gamma_omega and gamma_u (``gaitopt.inspection.gaits.zero_curvature_points``)."""
    try:
        from gaitopt.inspection.gaits import zero_curvature_points
    except ImportError:
        return _local_zero_points(surrogate)
    return zero_curvature_points(surrogate)


def _local_zero_points(surrogate, n: int = 161) -> list[dict]:
    """Minimal fallback: sign changes of (gamma_omega, gamma_u) on a grid, refined by scipy root."""
    from scipy.optimize import root

    g1 = np.linspace(surrogate.theta1[0], surrogate.theta1[-1], n)
    g2 = np.linspace(surrogate.theta2[0], surrogate.theta2[-1], n)
    P = np.stack(np.meshgrid(g1, g2, indexing="ij"), -1)
    G = surrogate.curvature(P)
    ok = surrogate.clearance(P) >= 0
    sw_, su = np.sign(G[..., 2]), np.sign(G[..., 0])
    cand = (sw_[:-1, :-1] != sw_[1:, 1:]) & (su[:-1, :-1] != su[1:, 1:]) & ok[:-1, :-1]
    out = []
    for i, j in zip(*np.nonzero(cand)):
        sol = root(lambda x: surrogate.curvature(x)[[2, 0]], P[i, j])
        if sol.success and surrogate.clearance(sol.x) >= 0 and not any(np.linalg.norm(sol.x - p["theta"]) < 1e-6 for p in out):
            out.append({"theta": sol.x.tolist(), "gamma": surrogate.curvature(sol.x).tolist()})
    out.sort(key=lambda p: -abs(p["gamma"][1]))
    return out


# ---------------------------------------------------------------------------------------------
# the run
# ---------------------------------------------------------------------------------------------
@dataclass
class Context:
    out: Path
    fig_dir: Path
    s: Settings
    bar: Progress
    results: dict = field(default_factory=dict)
    claims: list = field(default_factory=list)
    sections: list = field(default_factory=list)

    def path(self, name: str) -> Path:
        return self.fig_dir / name

    def claim(self, where: str, claim: str, paper: str, ours: str, agrees: bool | None, note: str = "") -> None:
        verdict = {True: "agrees", False: "differs", None: "n/a"}[agrees]
        self.claims.append({"where": where, "claim": claim, "paper": paper, "reproduced": ours, "verdict": verdict, "note": note})


def _rel(a: float, b: float) -> float:
    return abs(a - b) / abs(b)


def _num_claim(ctx: Context, where: str, claim: str, paper: float, ours: float, reason: str) -> None:
    rel = _rel(ours, paper)
    ok = rel <= AGREE_REL
    note = f"relative difference {100 * rel:.1f}% (agree: <= {100 * AGREE_REL:.0f}%)"
    if not ok and reason:
        note += "; " + reason
    ctx.claim(where, claim, f"{paper:.4g}", f"{ours:.4g}", ok, note)


def run(out: str | Path = "results", quick: bool = False, grid: int | None = None, progress: bool = True) -> dict:
    """Regenerate the report; returns the computed results (also written as JSON).

    Examples
    --------
    >>> run("/tmp/repro", quick=True, grid=7, progress=False)  # doctest: +SKIP
    """
    s = Settings.make(quick, grid)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise UserError(f"--out: {str(out)!r} is an existing file; a directory (created if missing) is required")
    fig_dir = out / "report"
    try:
        fig_dir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise UserError(f"--out: {str(out)!r}: cannot create the directory ({err.strerror})") from None
    n_maps = 4
    bar = Progress(total=n_maps * 4 + 33, enabled=progress)
    ctx = Context(out, fig_dir, s, bar)
    t0 = time.monotonic()
    figures.set_fast(s.quick)
    _maps_section(ctx)
    _loop_section(ctx)
    _from_straight_section(ctx)
    _geometry_section(ctx)
    _coupling_section(ctx)
    _sideways_section(ctx)
    _magnus_section(ctx)
    _controllability_section(ctx)
    _forward_section(ctx)
    ctx.results["runtime_s"] = time.monotonic() - t0
    write_json(ctx.path("results.json"), {"settings": _settings_json(s), "results": ctx.results, "claims": ctx.claims})
    _write_report(ctx)
    bar.close()
    return ctx.results


def _settings_json(s: Settings) -> dict:
    return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in s.__dict__.items()}


# -- Fig. 2, 4, 12 -----------------------------------------------------------------------------
def _maps_section(ctx: Context) -> None:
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
        maps[key] = _sampled(key, sws[key], axis_q, tick) if s.quick else _tabled(key, sws[key], axis_q, tick)
    for key, label in (("d3", "three-link decoupled"), ("d2", "two-link decoupled")):
        tick = ctx.bar.step(f"maps: {label}", 4, s.grid**2)
        maps[key] = _sampled(key, sws[key], axis_q, tick)
    ctx.maps = maps
    c3, c2 = maps["c3"], maps["c2"]
    ctx.bar.step("figures 2, 4, 12", 1)
    figures.curvature_maps(ctx.path("fig02_curvature_three_link.png"), c3.theta1, c3.theta2, c3.gamma, c3.valid,
                           title=f"Fig. 2: curvature of the three-link coupled body ({c3.source})")
    write_csv(ctx.path("fig02_curvature_three_link.csv"), _map_rows(c3))
    loop = loop46().theta(np.linspace(0, 2 * np.pi, 361))
    colors = {0.0: "C0", 0.5 * np.pi: "C1", np.pi: "C2", 1.5 * np.pi: "C3"}
    pts = [(loop46(d).theta(0.0), {"color": c, "label": f"start, δ = {d / np.pi:.1f}π"}) for d, c in colors.items()]
    figures.curvature_maps(ctx.path("fig04_loop46_on_gamma_omega.png"), c3.theta1, c3.theta2, c3.gamma, c3.valid,
                           components=("omega",), title="Fig. 4: loop (4.6) on γ_ω (clockwise)",
                           loops=[(loop, {"color": "k", "label": "loop (4.6)"})], points=pts)
    write_csv(ctx.path("fig04_loop46_on_gamma_omega.csv"),
              [{"t": t, "theta1": p[0], "theta2": p[1]} for t, p in zip(np.linspace(0, 2 * np.pi, 361), loop)])
    figures.curvature_maps(ctx.path("fig12_curvature_two_link.png"), c2.theta1, c2.theta2, c2.gamma, c2.valid,
                           title=f"Fig. 12: curvature of the two-link coupled body ({c2.source})")
    write_csv(ctx.path("fig12_curvature_two_link.csv"), _map_rows(c2))
    ctx.results["maps"] = {k: {"source": m.source, "grid": [int(m.theta1.size), int(m.theta2.size)], "valid_shapes": int(m.valid.sum())}
                           for k, m in maps.items()}
    # qualitative claims of sec. 4.1 on the coupled three-link map
    for key, who in (("c3", "three-link coupled"), ("d3", "three-link decoupled")):
        m = maps[key]
        info = _corner_info(m)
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


def _corner_info(m: Maps) -> dict:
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


# -- Fig. 5, 6, 14 (rotations) ---------------------------------------------------------------------
def _loop_section(ctx: Context) -> None:
    s, c3 = ctx.s, ctx.maps["c3"]
    sw3, sw2 = c3.swimmer, ctx.maps["c2"].swimmer
    t = np.linspace(0.0, 2 * np.pi, s.n_t)
    runs, rows, traj = [], [], []
    deltas = [0.0, 0.5 * np.pi, np.pi, 1.5 * np.pi]
    for k, d in enumerate(deltas):
        ctx.bar.step(f"loop (4.6), δ = {d / np.pi:.1f}π (BEM)", 1.5)
        p = _sim(sw3, t, loop46(d), s.rtol)
        runs.append({"label": f"δ = {d / np.pi:.1f}π", "color": f"C{k}", "t": t, "poses": p})
        rows.append({"delta": d, "delta_over_pi": d / np.pi, "x": p[-1, 0], "y": p[-1, 1], "beta": p[-1, 2]})
        traj += [{"delta": d, "t": tt, "x": q[0], "y": q[1], "beta": q[2]} for tt, q in zip(t, p)]
    p0 = runs[0]["poses"]
    th0 = loop46().theta(t)
    figures.gait_figure(ctx.path("fig05_loop46_turn.png"), sw3, (c3.theta1, c3.theta2, c3.gamma[..., 2], c3.valid), t, th0, p0,
                        "Fig. 5: loop (4.6), three-link coupled body (direct BEM)")
    write_csv(ctx.path("fig05_loop46_turn.csv"),
              [{"t": tt, "theta1": a[0], "theta2": a[1], "x": q[0], "y": q[1], "beta": q[2]} for tt, a, q in zip(t, th0, p0)])
    figures.group_motion_figure(ctx.path("fig06_start_point.png"), runs,
                                "Fig. 6: loop (4.6) started at δ = 0, π/2, π, 3π/2 (direct BEM)")
    write_csv(ctx.path("fig06_start_point.csv"), rows)
    write_csv(ctx.path("fig06_start_point_trajectories.csv"), traj)
    betas = np.array([r["beta"] for r in rows])
    xy = np.array([[r["x"], r["y"]] for r in rows])
    spread_xy = float(np.max(np.linalg.norm(xy[:, None] - xy[None], axis=-1)))
    beta3 = float(p0[-1, 2])
    ctx.bar.step("loop (4.6): other bodies, speed", 3)
    beta_enclosed = enclosed_rotation(c3.surrogate, loop46().theta(np.linspace(0, 2 * np.pi, 2001)))
    beta2 = float(_sim(sw2, t, loop46(), s.rtol)[-1, 2])
    beta3d = float(_sim(ctx.maps["d3"].swimmer, t, loop46(), s.rtol)[-1, 2])
    beta2d = float(_sim(ctx.maps["d2"].swimmer, t, loop46(), s.rtol)[-1, 2])
    p_speed = _sim(sw3, t, reparametrised(loop46()), s.rtol)[-1]
    # Fig. 3: the initial shape need not be on the loop -- straight out to the loop, around it, back
    start = loop46().theta(0.0)
    seg = ShapePath(lambda u: np.outer(3 * np.asarray(u) ** 2 - 2 * np.asarray(u) ** 3, start).reshape(np.shape(u) + (2,)),
                    lambda u: np.outer(6 * np.asarray(u) - 6 * np.asarray(u) ** 2, start).reshape(np.shape(u) + (2,)))
    back = ShapePath(lambda u: seg.theta(1.0 - np.asarray(u)), lambda u: -seg.dtheta(1.0 - np.asarray(u)))
    q = _sim(sw3, np.array([0.0, 1.0]), seg, s.rtol)[-1]
    q = _sim(sw3, t, loop46(), s.rtol, s0=q)[-1]
    q = _sim(sw3, np.array([0.0, 1.0]), back, s.rtol, s0=q)[-1]
    beta_detour = float(q[2])
    # sensitivity of the rotation to how the paper's dimensions are read (c: tip-to-hinge or tip-to-tip)
    sens = [{"hinge_gap": c, "beta": float(_sim(Swimmer(hinge_gap=c, clearance=0.0), t, loop46(), s.rtol)[-1, 2])} for c in (1.0, 4.0)]
    ctx.results["loop46"] = {
        "final_poses": rows,
        "beta_three_link": beta3,
        "beta_three_link_enclosed_table": beta_enclosed,
        "beta_two_link": beta2,
        "beta_three_link_decoupled": beta3d,
        "beta_two_link_decoupled": beta2d,
        "beta_spread_over_delta": float(np.ptp(betas)),
        "translation_spread_over_delta": spread_xy,
        "reparametrised_final_pose": p_speed.tolist(),
        "reparametrised_difference": float(np.max(np.abs(p_speed - p0[-1]))),
        "hinge_gap_sensitivity": sens,
        "beta_from_straight_shape_detour": beta_detour,
        "rtol": s.rtol,
    }
    reason = (f"cause not known: our value equals the table's enclosed curvature -iint γ_ω = {beta_enclosed:.4f} (Theorem 3.1) and is "
              "converged in the BEM and integrator tolerances (benchmarks/paper_rotations.py, which also finds that an under-resolved "
              "source-panel BEM gives larger, not smaller, values); reading the hinge dimension differently does not explain it "
              f"(c = 1: {sens[0]['beta']:.3f}, c = 4: {sens[1]['beta']:.3f}); the hydrodynamically decoupled body gives {beta3d:.3f}")
    _num_claim(ctx, "§4.1 / Fig. 4-5", "loop (4.6) turns the three-link body by π/4 (design value)", PAPER["beta_46_design"], beta3, reason)
    _num_claim(ctx, "§4.4", "loop (4.6): net rotation of the three-link body", PAPER["beta_46_three_link"], beta3, reason)
    _num_claim(ctx, "§4.4", "loop (4.6): net rotation of the two-link body", PAPER["beta_46_two_link"], beta2, "")
    ctx.claim("§4.1 / Fig. 5", "the middle link turns counter-clockwise (clockwise loop in the C corner)", "β > 0",
              f"β = {beta3:.4f} rad", beta3 > 0)
    ctx.claim("§4.1 / Fig. 6", "start point δ does not change the net rotation", "identical rotation",
              f"spread of β over δ: {np.ptp(betas):.2e} rad", float(np.ptp(betas)) < 1e-4, "agree: spread < 1e-4 rad")
    ctx.claim("§4.1 / Fig. 6", "start point δ changes the net translation", "different translations",
              f"largest distance between final positions: {spread_xy:.3g} length units", spread_xy > 0.1, "agree: > 0.1 length units")
    ctx.claim("§4.1", "the holonomy does not depend on the speed along the path", "speed independent",
              f"max |Δ pose| with τ = t + 0.6 sin t: {ctx.results['loop46']['reparametrised_difference']:.2e}",
              ctx.results["loop46"]["reparametrised_difference"] < 1e-3, "agree: < 1e-3 (simulation tolerance)")
    ctx.claim("§4.1 / Fig. 3", "the initial shape need not lie on the loop (out from straight, loop (4.6), back)", "same rotation",
              f"β = {beta_detour:.6f} vs {beta3:.6f} rad", abs(beta_detour - beta3) < 1e-4, "agree: difference < 1e-4 rad")
    ctx.claim("§4.4", "two-link body turns more than the three-link body for loop (4.6)", "0.99 > 0.79",
              f"{beta2:.4f} > {beta3:.4f}", beta2 > beta3)


def _from_straight_section(ctx: Context) -> None:
    s, c3 = ctx.s, ctx.maps["c3"]
    sw3 = c3.swimmer
    ctx.bar.step("π/2 gait from straight (design + BEM)", 2)
    path, period, info = _gait_from_straight(c3.surrogate, sw3, PAPER["beta_from_straight"])
    t = np.linspace(0.0, period, s.n_t)
    th = path.theta(t)
    dmin = min(sw3.min_distance(x) for x in th[:: max(1, s.n_t // 100)])
    p = _sim(sw3, t, path, s.rtol)
    figures.gait_figure(ctx.path("fig07_pi2_from_straight.png"), sw3, (c3.theta1, c3.theta2, c3.gamma[..., 2], c3.valid), t, th, p,
                        "Fig. 7: π/2 gait from the straight shape, three-link coupled body (direct BEM)")
    write_csv(ctx.path("fig07_pi2_from_straight.csv"),
              [{"t": tt, "theta1": a[0], "theta2": a[1], "x": q[0], "y": q[1], "beta": q[2]} for tt, a, q in zip(t, th, p)])
    beta = float(p[-1, 2])
    info.update({"beta_simulated": beta, "start_shape": th[0].tolist(), "min_link_distance": float(dmin), "clearance": sw3.clearance,
                 "final_pose": p[-1].tolist()})
    write_json(ctx.path("fig07_pi2_from_straight.json"), info)
    ctx.results["from_straight"] = info
    pred = info.get("predicted_beta")
    _num_claim(ctx, "§4.1 / Fig. 7", "gait from the straight shape turns the body by π/2 (BEM simulation of the design)",
               PAPER["beta_from_straight"], beta,
               f"designed on the {c3.source} surrogate (predicted {pred:.4f}); the simulation uses the direct BEM" if pred else "")
    ctx.claim("§4.1 / Fig. 7", "the π/2 gait starts and ends straight", "θ = 0", f"θ(0) = ({th[0][0]:.1e}, {th[0][1]:.1e})",
              bool(np.abs(th[0]).max() < 1e-9 and np.abs(th[-1]).max() < 1e-6))


# -- Fig. 8, 14 --------------------------------------------------------------------------------------
def _geometry_section(ctx: Context) -> None:
    s = ctx.s
    n = s.r.size
    tick = ctx.bar.step("Fig. 8a: hinge gaps (BEM)", 3, n * len(s.gaps))
    gs = gap_study(s.gaps, s.r, progress=tick)
    tick = ctx.bar.step("Fig. 8b: aspect ratios (BEM)", 3, n * len(s.aspects))
    asp = aspect_study(s.aspects, s.r, progress=tick)
    figures.diagonal_figure(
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

    def ranges(o):
        return ", ".join(f"[{a:.2f}, {b:.2f}]" for a, b in o.get("increasing_ranges", [])) or "none"

    ctx.claim("§4.2 / Fig. 8b", "larger aspect ratio → larger curvature along the C line", "increases",
              f"γ_ω increasing in a/b at {100 * (oa['increasing_fraction'] or 0):.0f}% of the r in {oa.get('r_range')} where all bodies are valid "
              f"(r ranges: {ranges(oa)}); means {np.round(oa['mean'], 3).tolist()}",
              (oa["increasing_fraction"] or 0) >= 0.9, "agree: increasing at >= 90% of the r where all bodies are valid (r > 0.2)")
    ctx.claim("§4.2 / Fig. 8a", "larger hinge gap → larger curvature", "increases",
              f"γ_ω increasing in c at {100 * (og['increasing_fraction'] or 0):.0f}% of the r in {og.get('r_range')} (r ranges: {ranges(og)}); "
              f"means {np.round(og['mean'], 3).tolist()}",
              (og["increasing_fraction"] or 0) >= 0.9,
              "agree: increasing at >= 90% of the r where all bodies are valid (r > 0.2); γ_ω depends on c/a only, so fixing a "
              "or the overall length gives the same family")
    sat_ok = bool(sat) and all(v is not None and v < 0.5 for v in sat.values())
    ctx.claim("§4.2 / Fig. 8a", "the gap effect saturates for larger gaps", "saturates",
              "gain of γ_ω per unit gap between successive gaps " + "; ".join(f"at r = {r}: {np.round(g, 4).tolist()}" for r, g in gains.items())
              + f" (gaps {list(s.gaps)})", sat_ok,
              "agree: at each r the gain between the two largest gaps is below half of the largest gain")

    tick = ctx.bar.step("Fig. 14: three- vs two-link (BEM)", 3, 4 * n)
    ls = link_study(s.r, progress=tick)
    lsd = link_study(s.r, hydrodynamics="decoupled", progress=tick)
    b = ctx.results["loop46"]
    figures.diagonal_figure(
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
    # decoupled three-link: maximum near joints at +-pi/2 (sec. 4.3)
    okd = lsd.valid[0]
    vd = lsd.values[0, okd]
    rd = lsd.r[okd]
    interior = [k for k in range(1, vd.size - 1) if vd[k] >= vd[k - 1] and vd[k] >= vd[k + 1]]
    if interior:
        k = interior[int(np.argmax(vd[interior]))]
        ctx.claim("§4.3", "decoupled body has a curvature maximum when the joints are at about ±π/2", "max near |θ_i| ≈ π/2",
                  f"decoupled γ_ω along the C line peaks at |θ_i| = {rd[k] / np.sqrt(2):.2f} rad", abs(rd[k] / np.sqrt(2) - np.pi / 2) < 0.3,
                  "agree: peak within 0.3 rad of π/2")
    else:
        ctx.claim("§4.3", "decoupled body has a curvature maximum when the joints are at about ±π/2", "max near |θ_i| ≈ π/2",
                  "no interior maximum of the decoupled γ_ω along the C line within the valid range", False)
    # two-link: local maximum in the high-curvature region (sec. 4.4)
    ok2 = ls.valid[1]
    v2c = ls.values[1, ok2]
    interior2 = [k for k in range(1, v2c.size - 1) if v2c[k] >= v2c[k - 1] and v2c[k] >= v2c[k + 1]]
    ctx.claim("§4.4 / Fig. 12", "two-link γ_ω has a local maximum in the high-curvature (C) region", "local max",
              (f"interior maximum along the C line at |θ_i| = {ls.r[ok2][interior2[0]] / np.sqrt(2):.2f} rad" if interior2
               else f"monotone along the C line up to the valid limit r = {ls.r[ok2].max():.2f}"), bool(interior2))


# -- Fig. 9, 13 ------------------------------------------------------------------------------------
def _coupling_section(ctx: Context) -> None:
    ctx.bar.step("Fig. 9, 13: coupled vs decoupled", 2)
    out = {}
    for cpl, dec, fig, name in (("c3", "d3", "fig09_coupled_vs_decoupled_three_link", "three-link"),
                                 ("c2", "d2", "fig13_coupled_vs_decoupled_two_link", "two-link")):
        m_c, m_d = ctx.maps[cpl], ctx.maps[dec]
        gc = m_c.gamma if m_c.gamma.shape == m_d.gamma.shape and np.allclose(m_c.theta1, m_d.theta1) else m_c.on(m_d.theta1, m_d.theta2)
        v = m_d.valid & np.isfinite(gc[..., 2]) & np.isfinite(m_d.gamma[..., 2])
        figures.comparison_maps(ctx.path(f"{fig}.png"), m_d.theta1, m_d.theta2, gc[..., 2], m_d.gamma[..., 2], v,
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


# -- Fig. 15 -------------------------------------------------------------------------------------------
def _sideways_section(ctx: Context) -> None:
    s, c3 = ctx.s, ctx.maps["c3"]
    sw3, sur = c3.swimmer, c3.surrogate
    ctx.bar.step("Fig. 15: sideways gait (BEM)", 3)
    from scipy.optimize import root

    from gaitopt.physics.swimmer import InvalidShapeError
    from gaitopt.theory.magnus import circle, net_twist

    pts = _zero_points(sur)
    # prefer transversal crossings (robust to interpolation error), then large |gamma_v|
    for p in pts:
        th = np.asarray(p["theta"])
        g1, g2 = sur.curvature_derivative(th, 0), sur.curvature_derivative(th, 1)
        gw, gu = np.array([g1[2], g2[2]]), np.array([g1[0], g2[0]])
        p["crossing_sine"] = float(abs(gw[0] * gu[1] - gw[1] * gu[0]) / max(np.linalg.norm(gw) * np.linalg.norm(gu), 1e-300))
    pts.sort(key=lambda p: (-round(p["crossing_sine"], 2), -abs(p["gamma"][1])))

    def ring_valid(c):
        ang = np.linspace(0, 2 * np.pi, 73)
        return all(sw3.is_valid(x) for x in c + max(s.sideways_radii) * np.c_[np.cos(ang), np.sin(ang)])

    # the surrogate's crossings, refined on the direct BEM curvature so that the loop is centred on
    # the physical zero of (gamma_omega, gamma_u), not on the interpolated one
    chosen, runs, unrefined = None, [], None
    for p in pts:
        c0 = np.asarray(p["theta"])
        if unrefined is None and ring_valid(c0):
            unrefined = dict(p, theta_surrogate=c0.tolist(), refined_on="not refined (root finding on the direct BEM failed)")
        try:
            sol = root(lambda x: sw3.curvature(x, check=False)[[2, 0]], c0, options={"xtol": 1e-10})
        except InvalidShapeError:  # the iteration wandered into overlapping links
            continue
        if sol.success and np.linalg.norm(sol.x - c0) < 0.5 and sw3.is_valid(sol.x) and ring_valid(sol.x):
            chosen = dict(p, theta_surrogate=c0.tolist(), theta=sol.x.tolist(), gamma=sw3.curvature(sol.x).tolist(), refined_on="direct BEM")
            break
    if chosen is None:
        chosen = unrefined
    if chosen is not None:
        c = np.asarray(chosen["theta"])
        for r in s.sideways_radii:
            path = circle(c, r)
            tt = np.linspace(0.0, 1.0, s.n_t)
            poses = _sim(sw3, tt, path, min(s.rtol, 1e-8))
            tw = net_twist(poses)
            runs.append({"radius": r, "x": poses[-1, 0], "y": poses[-1, 1], "beta": poses[-1, 2],
                         "forward_over_lateral": abs(poses[-1, 0] / poses[-1, 1]),
                         "rotation_l_over_lateral": abs(poses[-1, 2] * sw3.l / poses[-1, 1]),
                         "predicted_y_first_term": -np.pi * r**2 * chosen["gamma"][1], "log_twist": tw.tolist()})
        loop = circle(c, max(s.sideways_radii)).theta(np.linspace(0, 1, 200))
    else:
        loop = None
    figures.sideways_figure(ctx.path("fig15_sideways.png"), c3.theta1, c3.theta2, c3.gamma, c3.valid, loop,
                            None if chosen is None else chosen["theta"],
                            "Fig. 15: γ_v; γ_ω = 0 (blue), γ_u = 0 (magenta);\nsideways gait (black)")
    write_csv(ctx.path("fig15_sideways.csv"), runs)
    write_json(ctx.path("fig15_sideways.json"), {"crossings": pts, "chosen": chosen, "runs": runs})
    ctx.results["sideways"] = {"crossings": len(pts), "chosen": chosen, "runs": runs}
    if runs:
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
    else:
        ctx.claim("§4.5 / Fig. 15", "sideways gait at the crossing of the zero contours", "exists", "no valid crossing found on this map", False)


# -- Magnus (sec. 4.5) ------------------------------------------------------------------------------
def _magnus_section(ctx: Context) -> None:
    from gaitopt.theory.magnus import convergence_study

    s, c3 = ctx.s, ctx.maps["c3"]
    sur, L = c3.surrogate, c3.swimmer.l
    n = len(s.magnus_bases) * len(s.magnus_eps)
    tick = ctx.bar.step("§4.5: Magnus expansion", 4, 3 * n)
    samples = 1024 if s.quick else 4096
    st_c = convergence_study(sur, s.magnus_bases, s.magnus_eps, L, "circle", "center", samples, tick)
    st_s = convergence_study(sur, s.magnus_bases, s.magnus_eps, L, "circle", "start", samples, tick)
    st_l = convergence_study(sur, s.magnus_bases, s.magnus_eps, L, "lissajous", "center", samples, tick)
    figures.magnus_figure(ctx.path("magnus_convergence.png"), [st_c, st_s, st_l],
                          "Magnus expansion (4.7) vs simulation, same model (three-link coupled surrogate)")
    rows = st_c.rows() + st_s.rows() + st_l.rows()
    write_csv(ctx.path("magnus_convergence.csv"), rows)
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
              "+1/3 [A_i, F_jk] for s' = s ξ, ξ = −Aθ' with Chen-ordered integrals (derivation in gaitopt/magnus.py; "
              "tests/test_magnus.py shows the printed sign leaves an O(ε³) error)", False,
              "convention: the paper's iterated-integral and bracket conventions are not stated")


# -- controllability ------------------------------------------------------------------------------------
def _controllability_section(ctx: Context) -> None:
    from gaitopt.theory.controllability import controllability_map

    c3 = ctx.maps["c3"]
    ctx.bar.step("§4.5: Lie algebra rank condition", 2)
    d3 = ctx.maps["d3"]
    cm = controllability_map(c3.surrogate, d3.theta1, d3.theta2, valid=d3.valid, length=c3.swimmer.l)
    figures.controllability_figure(ctx.path("controllability.png"), cm,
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


def _forward_section(ctx: Context) -> None:
    s, sw3 = ctx.s, ctx.maps["c3"].swimmer
    ctx.bar.step("§5: circle about the origin (BEM)", 1)
    t = np.linspace(0.0, 2 * np.pi, s.n_t)
    runs = []
    for delta, where in ((0.0, "(0.5, 0)"), (0.25 * np.pi, "(0.354, -0.354), on θ1 = −θ2")):
        p = _sim(sw3, t, loop46(delta, center=(0.0, 0.0), radius=0.5), s.rtol)[-1]
        runs.append({"delta": delta, "start": where, "x": p[0], "y": p[1], "beta": p[2],
                     "direction_deg": float(np.degrees(np.arctan2(p[1], p[0]))),
                     "rotation_l_over_distance": float(abs(p[2]) * sw3.l / np.hypot(p[0], p[1]))})
    ctx.results["forward"] = {"radius": 0.5, "runs": runs}
    worst = max(r["rotation_l_over_distance"] for r in runs)
    ctx.claim("§5", "a circle about the origin gives pure net forward motion (no rotation; 'forward' is defined as its direction)",
              "pure translation", "; ".join(f"start {r['start']}: β = {r['beta']:.1e} rad, direction {r['direction_deg']:.2f}° from the body axis"
                                            for r in runs),
              worst < 1e-3, "agree: |β| l / distance < 1e-3; the direction depends on the start point")


# ---------------------------------------------------------------------------------------------
# the report
# ---------------------------------------------------------------------------------------------
def _md_table(rows: list[dict], keys: list[str], fmt: dict | None = None) -> str:
    fmt = fmt or {}
    head = "| " + " | ".join(keys) + " |\n|" + "---|" * len(keys) + "\n"

    def f(k, v):
        if k in fmt and v is not None:
            return fmt[k].format(v)
        return "" if v is None else str(v).replace("|", "\\|")

    return head + "".join("| " + " | ".join(f(k, r.get(k)) for k in keys) + " |\n" for r in rows)


def _fmt(v, spec: str) -> str:
    return "n/a" if v is None else format(v, spec)


def _write_report(ctx: Context) -> None:
    s, R = ctx.s, ctx.results
    cmd = "gaitopt reproduce" + (" --quick" if s.quick else "") + (f" --grid {s.grid}" if s.quick and s.grid != 13 else "")
    maps = R["maps"]
    L = R["loop46"]
    fs = R["from_straight"]
    geo = R["geometry"]
    mag = R["magnus"]
    cs = R["controllability"]
    side = R["sideways"]
    md = ["# Reproduction of Melli, Rowley & Rufat (2006)\n",
          f"Generated by `{cmd}` (runtime {R['runtime_s']:.0f} s). Every number on this page comes from that command; "
          "the numbers behind each figure are in the CSV/JSON file of the same name in `report/`, and all of them in "
          "`report/results.json`." + (" **Quick mode: coarse grids, loose tolerances; for orientation only.**" if s.quick else ""),
          "\nBodies: three equal ellipses a = 20, a/b = 10, hinge gap c = 2 (paper §4), neutrally buoyant, ρ = 1; "
          "shapes closer than 0.5 b between links are inadmissible (shaded). Units: angles in rad, lengths in the paper's "
          "units, γ_u, γ_v in length/rad², γ_ω in 1/rad. Conventions: s' = s ξ, ξ = −A(θ)θ', γ = ∂A₂/∂θ₁ − ∂A₁/∂θ₂ − [A₁, A₂] "
          "(eq. 4.2–4.3); a small counter-clockwise loop of area σ moves the body by ≈ exp(−σγ).\n",
          "Map sources: " + "; ".join(f"{k}: {v['source']}" for k, v in maps.items()) + ". Simulations: direct BEM, "
          f"rtol {s.rtol:g}.\n",
          "## Claims of the paper and what we find\n",
          _md_table(ctx.claims, ["where", "claim", "paper", "reproduced", "verdict", "note"]),
          "\n## Fig. 2 / 4 — curvature of the three-link body and loop (4.6)\n",
          "![Fig. 2](report/fig02_curvature_three_link.png)\n\nData: `report/fig02_curvature_three_link.csv`.\n",
          "![Fig. 4](report/fig04_loop46_on_gamma_omega.png)\n\nData: `report/fig04_loop46_on_gamma_omega.csv`.\n",
          "\n## Fig. 5 / 7 — turning gaits\n",
          f"Loop (4.6): net rotation {L['beta_three_link']:.4f} rad (direct BEM); the table's enclosed curvature "
          f"−∬γ_ω = {L['beta_three_link_enclosed_table']:.4f} rad (Theorem 3.1). Paper: π/4 = 0.785 (design), 0.79 (§4.4). "
          "Sensitivity to the hinge gap (clearance check off): " + ", ".join(f"c = {x['hinge_gap']:g}: {x['beta']:.4f} rad" for x in L["hinge_gap_sensitivity"]) + ".\n",
          "![Fig. 5](report/fig05_loop46_turn.png)\n\nData: `report/fig05_loop46_turn.csv`.\n",
          f"π/2 gait from the straight shape ({fs['designer']}): simulated β = {fs['beta_simulated']:.4f} rad "
          f"(target π/2 = {np.pi / 2:.4f}); closest links {fs['min_link_distance']:.3g} (clearance {fs['clearance']:.3g}).\n",
          "![Fig. 7](report/fig07_pi2_from_straight.png)\n\nData: `report/fig07_pi2_from_straight.csv`, `.json`.\n",
          "\n## Fig. 6 — start point of loop (4.6)\n",
          "Same rotation, different translation (direct BEM):\n\n",
          _md_table(L["final_poses"], ["delta_over_pi", "x", "y", "beta"], {"delta_over_pi": "{:.1f}", "x": "{:.5f}", "y": "{:.5f}", "beta": "{:.6f}"}),
          "\n![Fig. 6](report/fig06_start_point.png)\n\nData: `report/fig06_start_point.csv`, `report/fig06_start_point_trajectories.csv`.\n",
          "\n## Fig. 8 — body geometry\n",
          f"Gap study: γ_ω increases with the gap at {100 * (geo['gap']['increasing_fraction'] or 0):.0f}% of the common r "
          f"(ranges {geo['gap'].get('increasing_ranges')}); mean γ_ω per gap {np.round(geo['gap']['mean'], 4).tolist()} for gaps "
          f"{list(s.gaps)}; gain of γ_ω per unit gap between successive gaps: "
          + "; ".join(f"r = {r}: {np.round(g, 4).tolist()}" for r, g in geo["gap_gain_per_unit_gap"].items()) + ". Aspect-ratio study: increasing at "
          f"{100 * (geo['aspect']['increasing_fraction'] or 0):.0f}% of the common r; means {np.round(geo['aspect']['mean'], 4).tolist()} "
          f"for a/b = {list(s.aspects)}.\n",
          "![Fig. 8](report/fig08_geometry.png)\n\nData: `report/fig08_geometry.csv`, `.json`.\n",
          "\n## Fig. 9 / 12 / 13 — coupled vs decoupled, three-link and two-link\n",
          "![Fig. 9](report/fig09_coupled_vs_decoupled_three_link.png)\n\nData: `report/fig09_coupled_vs_decoupled_three_link.csv`.\n",
          "![Fig. 12](report/fig12_curvature_two_link.png)\n\nData: `report/fig12_curvature_two_link.csv`.\n",
          "![Fig. 13](report/fig13_coupled_vs_decoupled_two_link.png)\n\nData: `report/fig13_coupled_vs_decoupled_two_link.csv`.\n",
          "\n## Fig. 14 — three-link vs two-link\n",
          f"Loop (4.6): three-link {L['beta_three_link']:.4f} rad, two-link {L['beta_two_link']:.4f} rad (paper 0.79, 0.99); "
          f"decoupled: {L['beta_three_link_decoupled']:.4f}, {L['beta_two_link_decoupled']:.4f} rad.\n",
          "![Fig. 14](report/fig14_three_vs_two_link.png)\n\nData: `report/fig14_three_vs_two_link.csv`.\n",
          "\n## Fig. 15 — sideways gait\n",
          (f"{side['crossings']} crossings of γ_ω = 0 and γ_u = 0 on the surrogate (all in `report/fig15_sideways.json`); the most "
           f"transversal one with a valid loop (refinement of the crossing: {side['chosen'].get('refined_on', '')}) is at "
           f"θ = ({side['chosen']['theta'][0]:.4f}, {side['chosen']['theta'][1]:.4f}) "
           f"(γ_v = {side['chosen']['gamma'][1]:.4g}); counter-clockwise circles about it, direct BEM:\n\n"
           + _md_table(side["runs"], ["radius", "x", "y", "beta", "forward_over_lateral", "rotation_l_over_lateral", "predicted_y_first_term"],
                       {"x": "{:.3e}", "y": "{:.4e}", "beta": "{:.3e}", "forward_over_lateral": "{:.4f}", "rotation_l_over_lateral": "{:.4f}",
                        "predicted_y_first_term": "{:.4e}"})
           if side["chosen"] else "No valid crossing found.\n"),
          "\n![Fig. 15](report/fig15_sideways.png)\n\nData: `report/fig15_sideways.csv`, `.json`.\n",
          "\n## §4.5 — small-amplitude theory (Magnus expansion)\n",
          "For s' = s ξ, ξ = −A θ', the expansion about a base shape θ₀ (derived in `gaitopt/magnus.py`) is "
          "log(s(0)⁻¹s(T)) ≈ −σγ − M^k ∂_kγ + N^k [A_k, γ], with σ the signed area, M and N the first moments of the enclosed "
          "area about θ₀ and about the start point. In the notation of (4.7)–(4.8): −½F_ij∫dθⁱdθʲ − ½a^k F_ij,k ∫dθⁱdθʲ + "
          "⅓(F_ij,k + [A_i, F_jk])∫dθⁱdθʲdθᵏ (a = start − θ₀; Chen order). The sign of the bracket term is opposite to the printed "
          "(4.7). Prediction and simulation use the same model (the coupled surrogate), so the errors are those of the truncation.\n\n"
          f"Log-log slopes — circles, base at the centre: order 2 {np.round(mag['circle_center']['slope_order2'], 2).tolist()}, "
          f"order 3 {np.round(mag['circle_center']['slope_order3'], 2).tolist()}; base at the start point: order 2 "
          f"{np.round(mag['circle_start']['slope_order2'], 2).tolist()}, order 3 {np.round(mag['circle_start']['slope_order3'], 2).tolist()}; "
          f"2:1 Lissajous: net motion slope {np.round(mag['lissajous_net_slope'], 2).tolist()}, third-order relative error at the "
          f"smallest ε {np.round(mag['lissajous_relative_error_order3'], 4).tolist()}. Bases: {list(s.magnus_bases)}.\n",
          "![Magnus](report/magnus_convergence.png)\n\nData: `report/magnus_convergence.csv`, `.json`.\n",
          "\n## §4.5 — controllability (Lie algebra rank condition)\n",
          "Vector fields X_i = ∂/∂θ_i − (A_i)^L on shape × SE(2) (Kelly & Murray 1995; Radford & Burdick 1998); "
          "[X₁, X₂] = −γ^L, [X_k, [X₁, X₂]] = −(D_kγ)^L with D_kγ = ∂_kγ − [A_k, γ]. *Fibre condition* (the paper's): "
          "{A₁, A₂, γ} span se(2), else add {D₁γ, D₂γ}. *Gait condition* (shape returned, full 5-D LARC): {γ, D₁γ, D₂γ} "
          "(+ third order) span se(2). Spans are the smallest singular value of unit-normalised columns (translation rows "
          f"divided by l = {ctx.maps['c3'].swimmer.l:g}); threshold {cs['tolerance']}.\n\n"
          f"Fibre: first bracket suffices at {100 * cs['fibre_first_bracket_fraction']:.1f}% of valid grid shapes, second order needed "
          f"at {100 * cs['fibre_second_order_fraction']:.1f}%, not spanned at {100 * cs['fibre_not_spanned_fraction']:.1f}%; on the "
          f"degenerate curve the second-order span is ≥ {_fmt(cs['fibre_min_span2_at_degenerate'], '.3f')}. Gait: second order suffices at "
          f"{100 * cs['gait_second_order_fraction']:.1f}%, third order needed at {100 * cs['gait_third_order_fraction']:.1f}%, "
          f"not spanned at {100 * cs['gait_not_spanned_fraction']:.1f}%.\n",
          "![LARC](report/controllability.png)\n\nData: `report/controllability.csv`, `.json`.\n"]
    write_text(ctx.out / "REPORT.md", "\n".join(md))


# ---------------------------------------------------------------------------------------------
# CLI
# ---------------------------------------------------------------------------------------------
def _cmd_reproduce(args: argparse.Namespace) -> int:
    res = run(args.out, quick=args.quick, grid=args.grid, progress=not args.no_progress)
    print(f"wrote {Path(args.out) / 'REPORT.md'} and {Path(args.out) / 'report'}/ ({res['runtime_s']:.0f} s)")
    return 0


def register_cli(subparsers) -> None:
    """Add ``gaitopt reproduce``."""
    p = subparsers.add_parser("reproduce", help="regenerate the paper's figures and claims (results/REPORT.md)")
    p.add_argument("--quick", action="store_true", help="coarse grids built on the fly (well under two minutes)")
    p.add_argument("--out", default="results", help="output directory (default results/)")
    p.add_argument("--grid", type=int, default=None,
                   help="points per axis of maps sampled on the fly (default 13 with --quick, 59 for the decoupled maps)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_reproduce)
