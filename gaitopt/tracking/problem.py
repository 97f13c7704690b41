"""Tracking problem files (``problems/track_*.toml``): the parsed :class:`TrackProblem` and its reader."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from gaitopt.io.toml import SectionReader, read_toml
from gaitopt.optimal.ipopt import check_ipopt_options
from gaitopt.optimal.problem import parse_swimmer
from gaitopt.physics.swimmer import Swimmer
from gaitopt.tracking.optimal_family import OptimalFamilySettings
from gaitopt.tracking.paths import DesiredPath, path_from_config
from gaitopt.tracking.tracker import TrackerOptions

#: the tracking methods, in the order they run
METHODS = ("adiabatic", "optimal")
#: the gait families (``[family] kind``): the paper's circles (5.1) or the optimal gaits
FAMILIES = ("circle", "optimal")


@dataclass
class TrackProblem:
    """A parsed ``problems/track_*.toml``: swimmer, desired path and method options."""

    name: str
    file: str
    swimmer: Swimmer
    path: DesiredPath
    methods: tuple[str, ...] = METHODS
    samples_per_cycle: int = 48
    rtol: float = 1e-8
    animate: bool = True
    gif_frames: int = 120
    gif_dpi: int = 90
    surrogate: str = "table"
    amplitude: float = 0.5
    fit_points: int = 15
    fit_degree: int = 7
    max_offset: float | None = None
    min_delta_ratio: float = 0.5
    optimal: TrackerOptions = field(default_factory=TrackerOptions)
    family: str = "circle"
    optimal_family: OptimalFamilySettings = field(default_factory=OptimalFamilySettings)
    description: str = ""


def load_track_problem(file: str | Path) -> TrackProblem:
    """Read and validate a tracking problem file (format: docs/problem-files.md).

    Every key is checked (:class:`gaitopt.io.toml.SectionReader`): an unknown key, a wrong
    type or an out-of-range value is a one-line :class:`UserError` naming the file and key.

    Examples
    --------
    >>> p = load_track_problem("problems/track_circle.toml")  # doctest: +SKIP
    """
    fname = str(file)
    doc = read_toml(file)
    top = SectionReader(doc, fname)
    name = top.output_name("name", Path(file).stem)  # one folder below results/, never a path
    desc = top.string("description", "")
    sw_reader = top.section("swimmer")
    swimmer = parse_swimmer(sw_reader.table, fname)
    if not isinstance(swimmer, Swimmer):  # an N-link chain (issue 12): tracking supports the paper's bodies
        raise sw_reader.error("links", sw_reader.table.get("links", 3),
                              "tracking supports the paper's bodies: links 2 or 3, numbers only, the default frame")
    path = path_from_config(top.section("path", required=True), fname, Path(file).parent)
    tr = top.section("track")
    fam = top.section("family")
    top.done()
    prob = TrackProblem(name=name, file=fname, swimmer=swimmer, path=path, description=desc)
    prob.family, prob.optimal_family = _family(fam)
    methods = tr.raw("methods", list(METHODS))
    if not (isinstance(methods, list) and methods and all(m in METHODS for m in methods) and len(set(methods)) == len(methods)):
        raise tr.error("methods", methods, f"a non-empty list of distinct methods from {list(METHODS)} is allowed")
    prob.methods = tuple(methods)
    prob.samples_per_cycle = tr.integer("samples_per_cycle", prob.samples_per_cycle, 8, 1000)
    prob.rtol = tr.number("rtol", prob.rtol, 1e-13, 1e-3)
    prob.animate = tr.boolean("animate", prob.animate)
    prob.gif_frames = tr.integer("gif_frames", prob.gif_frames, 2, 2000)
    prob.gif_dpi = tr.integer("gif_dpi", prob.gif_dpi, 20, 300)
    prob.surrogate = tr.choice("surrogate", prob.surrogate, ("table", "sampled"))
    ad = tr.section("adiabatic")
    op = tr.section("optimal")
    tr.done()
    prob.amplitude = ad.number("amplitude", prob.amplitude, 0.0, 1.5, lo_open=True)
    prob.fit_points = ad.integer("fit_points", prob.fit_points, 5, 201)
    prob.fit_degree = ad.integer("fit_degree", prob.fit_degree, 1, 11)
    if prob.fit_degree >= prob.fit_points:
        raise ad.error("fit_degree", prob.fit_degree, f"less than fit_points ({prob.fit_points}) is allowed")
    prob.max_offset = ad.number("max_offset", None, 0.0, 2.9, lo_open=True)
    prob.min_delta_ratio = ad.number("min_delta_ratio", prob.min_delta_ratio, 0.0, 1.0, hi_open=True)
    ad.done()
    o = TrackerOptions()
    o.horizon_cycles = op.number("horizon_cycles", o.horizon_cycles, lo=0.0)
    o.step_cycles = op.number("step_cycles", o.step_cycles, lo=0.0, lo_open=True)
    o.intervals_per_cycle = op.integer("intervals_per_cycle", o.intervals_per_cycle, 4, 200)
    o.degree = op.integer("degree", o.degree, 1, 9)
    o.weight = op.number("weight", o.weight, lo=0.0)
    o.smooth = op.number("smooth", o.smooth, lo=0.0)
    o.box = op.number("box", o.box, 0.0, 2.8, lo_open=True)
    o.margin = op.number("margin", o.margin, lo=0.0)
    o.feedback = op.boolean("feedback", o.feedback)
    o.max_iter = op.integer("max_iter", o.max_iter, 1, 100000)
    o.tol = op.number("tol", o.tol, 0.0, 1.0, lo_open=True, hi_open=True)
    o.mu_strategy = op.choice("mu_strategy", o.mu_strategy, ("monotone", "adaptive"))
    o.check_points = op.integer("check_points", o.check_points, 0, 50)
    o.ipopt = op.section("ipopt").scalars()
    op.done()
    check_ipopt_options(o.ipopt, op.file, op.key("ipopt"))
    if o.horizon_cycles > 0 and o.step_cycles > o.horizon_cycles:
        raise op.error("step_cycles", o.step_cycles, f"at most horizon_cycles ({o.horizon_cycles:g}) is allowed")
    prob.optimal = o
    return prob


def _family(r) -> tuple[str, OptimalFamilySettings]:
    """The ``[family]`` section: ``kind`` and the optimal family's settings (read with either kind, so that
    ``gaitopt track --family optimal`` uses them)."""
    kind = r.choice("kind", "circle", FAMILIES)
    d = OptimalFamilySettings()
    st = OptimalFamilySettings(
        members=r.integer("members", d.members, 3, 101),
        displacement=r.number("displacement", None, lo=0.0, lo_open=True),
        beta_max=r.number("beta_max", None, 0.0, 3.0, lo_open=True),
        intervals=r.integer("intervals", d.intervals, 8, 400),
        harmonics=r.integer("harmonics", d.harmonics, 2, 40),
    )
    r.done()
    return kind, st
