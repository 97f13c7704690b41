"""Gait problem files (``problems/*.toml``): settings dataclasses and strict validation.

A problem file names the swimmer, the gait's transcription (period, intervals, collocation
degree and scheme, shape bounds, closed loop or open segment), the target motion, the
objective, the solver settings and the verification tolerances.  Every key is checked: an
unknown key, a wrong type or an out-of-range value raises :class:`~gaitopt.errors.UserError`
with one line ``FILE: KEY = VALUE: what is allowed``, which the CLI prints and turns into exit
status 2.  The format is documented key by key in docs/problem-files.md.

Numbers may be written as TOML numbers or as short strings with ``pi``: ``"pi/4"``,
``"-pi/2"``, ``"2*pi"``, ``"0.5pi"`` (:func:`gaitopt.io.toml.parse_number`).  A
``[solver.ipopt]`` table passes any IPOPT option through to the solver.

The generic reading and validation (:func:`~gaitopt.io.toml.read_toml`,
:class:`~gaitopt.io.toml.SectionReader`) live in :mod:`gaitopt.io.toml`;
:func:`swimmer_from_section` and :func:`parse_swimmer` are public so that other problem formats
(``gaitopt track``) validate their ``[swimmer]`` section the same way.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from gaitopt.errors import config_error
from gaitopt.io.toml import SectionReader, parse_number, read_toml
from gaitopt.optimal.efficiency import EfficiencySettings, parse_efficiency
from gaitopt.optimal.ipopt import check_ipopt_options
from gaitopt.physics.chain import Chain, Link
from gaitopt.physics.linkage import LINKS as CHAIN_LINKS
from gaitopt.physics.swimmer import HYDRODYNAMICS, Swimmer, SwimmerParameterError

OBJECTIVES = ("path", "energy", "torque", "efficiency")
SCHEMES = ("legendre", "radau")
#: the optimiser's models ([solver] model) and polishes ([solver] polish)
MODELS = ("surrogate", "bem")
POLISH = ("none", "bem")
#: the objectives the direct BEM model (and its polish) solves (torque would need the metric's second derivatives)
BEM_OBJECTIVES = ("path", "energy")
#: default shape box |theta_i| <= THETA_MAX (radians), inside the shipped tables' |theta| <= 2.9
THETA_MAX = 2.6


def swimmer_from_section(reader: SectionReader) -> Swimmer | Chain:
    """The body described by a ``[swimmer]`` section (defaults: the paper's body).

    Keys: ``links`` (2 to 6; 2 is the paper's two-link body with its virtual middle link),
    ``semi_major`` (a), ``aspect_ratio`` (a/b), ``hinge_gap`` (each a number for all links, or a
    list: one per link, ``hinge_gap`` one per hinge), ``virtual`` (a list of booleans, one per
    link), ``frame`` (``"link:K"``, ``"centroid"`` or ``"min-perturbation"``), ``hydrodynamics``
    ("coupled" or "decoupled"), ``clearance`` (smallest allowed gap between any two links,
    default 0.5 b).  The paper's bodies (2 or 3 links, numbers only, the default frame) give a
    :class:`~gaitopt.Swimmer`; other bodies a :class:`~gaitopt.physics.chain.Chain`
    (docs/problem-files.md).  Calls ``reader.done()``.

    Examples
    --------
    >>> sw = swimmer_from_section(SectionReader({"links": 2}, "p.toml", "swimmer"))
    >>> sw.links, sw.hydrodynamics
    (2, 'coupled')
    >>> ch = swimmer_from_section(SectionReader({"links": 4, "semi_major": [20, 20, 15, 10]}, "p.toml", "swimmer"))
    >>> ch.n_shape, ch.frame
    (3, 'centroid')
    """
    links = reader.integer("links", 3, *CHAIN_LINKS)
    sizes = {name: _per_link(reader, name, default, links - (name == "hinge_gap"), lo)
             for name, default, lo in (("semi_major", 20.0, 0.0), ("aspect_ratio", 10.0, 1.0), ("hinge_gap", 2.0, 0.0))}
    virtual = reader.raw("virtual", None)
    if virtual is not None and not (isinstance(virtual, list) and len(virtual) == links
                                    and all(isinstance(v, bool) for v in virtual)):
        raise reader.error("virtual", virtual, f"a list of {links} booleans (one per link) is allowed")
    frame = reader.string("frame", None, allowed='"link:K" (K = 1..links), "centroid" or "min-perturbation" is allowed')
    box = reader.number("frame_box", None, lo=0.1, hi=math.pi)
    hyd = reader.choice("hydrodynamics", "coupled", HYDRODYNAMICS)
    clearance = reader.number("clearance", None, lo=0.0)
    reader.done()
    paper = links in (2, 3) and all(np.ndim(v) == 0 for v in sizes.values()) and not any(virtual or [])
    try:
        if paper and frame in (None, "link:2") and box is None:
            return Swimmer(links=links, hydrodynamics=hyd, clearance=clearance, **sizes)
        if links == 2:
            raise SwimmerParameterError("links", links, "2 means the paper's two-link body (numbers only, its default "
                                        "frame); write links = 3 and virtual = [false, true, false] for other two-link bodies")
        a, r, g = (np.broadcast_to(np.asarray(sizes[k], dtype=float), (n,)) for k, n in
                   (("semi_major", links), ("aspect_ratio", links), ("hinge_gap", links - 1)))
        body = [Link(float(a[k]), float(a[k] / r[k]), float(g[k]) if k < links - 1 else 0.0, bool(virtual and virtual[k]))
                for k in range(links)]
        return Chain(links=tuple(body), hydrodynamics=hyd, clearance=clearance, frame=frame,
                     **({} if box is None else {"frame_box": box}))
    except SwimmerParameterError as err:
        name = err.name.replace("semi_minor", "aspect_ratio")
        if np.ndim(sizes.get(name.split("[")[0], [])) == 0:
            name = name.split("[")[0]  # the key was one number for all links
        if name.startswith("aspect_ratio"):  # the chain checks semi_minor = semi_major / aspect_ratio
            r = sizes["aspect_ratio"]
            value, allowed = (r if np.ndim(r) == 0 else r[int(name[13:-1]) - 1]), "a finite number in [1, 100] is allowed"
        else:
            value, allowed = err.value, err.allowed
        raise reader.error(name, value, allowed) from None


def _per_link(reader: SectionReader, name: str, default: float, n: int, lo: float):
    """Key ``name``: a number (every link) or a list of ``n`` numbers, each above ``lo`` (``> 0`` for ``lo = 0``
    on sizes); the list's bad item is named ``name[k]`` (1-based)."""
    if not isinstance(reader.table.get(name), list):
        return reader.number(name, default, lo=lo, lo_open=name == "semi_major")
    values = reader.raw(name)
    if len(values) != n:
        raise reader.error(name, values, f"a number or a list of {n} numbers (one per {'hinge' if name == 'hinge_gap' else 'link'}) is allowed")
    out = []
    for k, v in enumerate(values, start=1):
        x = parse_number(v)
        if x is None or not math.isfinite(x) or x < lo or (x == lo and name == "semi_major"):
            raise reader.error(f"{name}[{k}]", v, f"a finite number {'>' if name == 'semi_major' else '>='} {lo:g} is allowed")
        out.append(x)
    return out


def parse_swimmer(table: dict, file: str, section: str = "swimmer") -> Swimmer:
    """:func:`swimmer_from_section` of a raw ``[swimmer]`` table (for other problem formats).

    Examples
    --------
    >>> parse_swimmer({"hydrodynamics": "decoupled"}, "track.toml").hydrodynamics
    'decoupled'
    """
    return swimmer_from_section(SectionReader(table, file, section))


@dataclass(frozen=True)
class GaitSettings:
    """How the gait is parametrised and transcribed (section ``[gait]``)."""

    period: float = 2.0 * math.pi
    """Fixed period (closed loop) or duration (open segment) ``T`` of the gait."""
    intervals: int = 40
    """Number ``N`` of collocation intervals of equal length ``T / N``."""
    degree: int = 3
    """Degree ``d`` of the collocation polynomials (3 to 9)."""
    scheme: str = "legendre"
    """Collocation points: ``"legendre"`` (Gauss) or ``"radau"``."""
    theta_max: float = THETA_MAX
    """Shape box ``|theta_k| <= theta_max`` (radians); must lie inside the table.  The problem file
    may give one bound per joint (a list): then this is their largest and :attr:`joint_max` holds them."""
    closed: bool = True
    """``true``: a closed loop ``theta(T) = theta(0)`` (a periodic gait, target per cycle);
    ``false``: an open segment (a trajectory piece, target at time ``T``)."""
    start: tuple[float, float] | None = None
    """Optional shape at ``t = 0`` (for a closed loop also at ``t = T``), e.g. straight ``[0, 0]``."""
    end: tuple[float, float] | None = None
    """Optional shape at ``t = T`` (open segments only)."""
    rate_max: float | None = None
    """Optional joint-rate bound ``|theta_i'| <= rate_max`` (rad per unit time)."""
    joint_max: tuple[float, ...] | None = None
    """Per-joint bounds ``|theta_k| <= joint_max[k]`` (``gait.theta_max`` given as a list), or None."""
    clearance_safety: float = 0.01
    """The NLP imposes ``d_pq >= clearance (1 + clearance_safety)`` at its points, so that the
    exact gap between them (and the distance spline's error) stays above the clearance."""


@dataclass(frozen=True)
class Target:
    """Wanted pose ``s(T) = (x, y, beta)`` of the middle link, in the frame it has at ``t = 0``
    (section ``[target]``).  Components left out are free; at least one must be given."""

    x: float | None = None
    """Displacement along the initial body axis (length units of the swimmer)."""
    y: float | None = None
    """Sideways displacement (length units)."""
    beta: float | None = None
    """Net rotation (radians, counterclockwise)."""

    @property
    def components(self) -> tuple[int, ...]:
        """Indices (0 = x, 1 = y, 2 = beta) of the constrained components."""
        return tuple(i for i, v in enumerate((self.x, self.y, self.beta)) if v is not None)

    def vector(self) -> list[float]:
        """(x, y, beta) with free components as 0."""
        return [0.0 if v is None else float(v) for v in (self.x, self.y, self.beta)]

    def as_dict(self) -> dict:
        """The given components by name, e.g. ``{"beta": 0.785...}``."""
        return {k: v for k, v in zip(("x", "y", "beta"), (self.x, self.y, self.beta)) if v is not None}

    def driving_component(self) -> int:
        """Curvature component (0 u, 1 v, 2 omega) that drives the target most directly.

        The first nonzero of beta, y, x; a target of all zeros counts as a rotation.

        Examples
        --------
        >>> Target(y=1.5).driving_component(), Target(x=0.0, beta=0.3).driving_component()
        (1, 2)
        """
        if self.beta is not None and self.beta != 0:
            return 2
        if self.y is not None and self.y != 0:
            return 1
        if self.x is not None and self.x != 0:
            return 0
        return 2


@dataclass(frozen=True)
class SolverSettings:
    """IPOPT and multistart settings (section ``[solver]``)."""

    starts: int = 8
    """Number of multistart initial loops."""
    seed: int = 0
    """Seed of the initial loops (start ``k`` uses the generator ``(seed, k)``)."""
    tol: float = 1e-8
    """IPOPT's overall convergence tolerance ``tol``."""
    constr_viol_tol: float = 1e-9
    """IPOPT's ``constr_viol_tol`` (absolute violation of the constraints, targets included)."""
    max_iter: int = 1000
    """IPOPT's iteration limit per start."""
    print_level: int = 5
    """IPOPT's ``print_level`` for the log file (0 to 12)."""
    verbose: bool = False
    """Show IPOPT's raw output on the terminal (``gaitopt solve --verbose`` does the same)."""
    ipopt: dict[str, str | int | float] = field(default_factory=dict)
    """Any further IPOPT options (table ``[solver.ipopt]``), passed through as given and applied
    last, e.g. ``mu_strategy = "monotone"``; an option IPOPT rejects is an error naming its key."""
    model: str | None = None
    """The optimiser's model: ``"surrogate"`` (spline tables) or ``"bem"`` (the direct BEM in the
    loop, :mod:`gaitopt.optimal.bem_nlp`); default (None): the surrogate for bodies with two shape
    angles (a table is shipped or built), the BEM otherwise (:attr:`Problem.model`)."""
    polish: str = "none"
    """``"bem"``: after a surrogate solve, re-solve with the direct BEM from its optimum (removes
    the surrogate error); ``"none"``: keep the surrogate optimum."""


@dataclass(frozen=True)
class VerifySettings:
    """Re-simulation with the direct BEM connection (section ``[verify]``)."""

    samples: int = 401
    """Points of the fine uniform output grid (exported, re-simulated, clearance-checked)."""
    rotation_tol: float = 1e-3
    """Largest accepted error of the achieved net rotation (radians)."""
    displacement_tol: float = 1e-3
    """Largest accepted error of the achieved displacement, relative to the target's
    displacement norm (or to the hinge distance ``l`` when the target displacement is zero)."""
    clearance_tol: float = 0.0
    """Largest accepted dip of the exact link gap below the clearance on the fine grid, as a
    fraction of the clearance (0: the exact gap must reach the clearance everywhere)."""


@dataclass
class Problem:
    """A gait optimisation problem (one problem file).

    Examples
    --------
    >>> p = Problem.from_dict({"target": {"beta": "pi/4"}})
    >>> p.objective, p.gait.closed, round(p.target.beta, 6)
    ('path', True, 0.785398)
    """

    name: str
    """Name of the problem (default: the file's stem); names the default output folder ``gaitopt-out/<name>``."""
    swimmer: Swimmer
    """The body (section ``[swimmer]``; default the paper's three-link body)."""
    gait: GaitSettings = field(default_factory=GaitSettings)
    """Parametrisation and transcription of the gait (section ``[gait]``)."""
    target: Target = field(default_factory=Target)
    """The wanted net motion (section ``[target]``, required)."""
    objective: str = "path"
    """``"path"`` (int |theta'|^2), ``"energy"`` (int theta'^T M_r theta') or ``"torque"`` (int |tau|^2)."""
    solver: SolverSettings = field(default_factory=SolverSettings)
    """Multistart and IPOPT settings (section ``[solver]``, with ``[solver.ipopt]``)."""
    verify: VerifySettings = field(default_factory=VerifySettings)
    """Tolerances of the BEM re-simulation (section ``[verify]``)."""
    description: str = ""
    """Free text."""
    source: str = "<dict>"
    """Where the problem came from (the file), for error messages."""
    efficiency: EfficiencySettings | None = None
    """With ``objective = "efficiency"``: the direction and effort (section ``[efficiency]``,
    :mod:`gaitopt.optimal.efficiency`); the target is then the other two components at 0."""

    @property
    def effort(self) -> str:
        """The cost integrated along the gait: the objective, or the efficiency's effort."""
        return self.efficiency.effort if self.objective == "efficiency" and self.efficiency else self.objective

    @classmethod
    def from_dict(cls, d: dict, source: str = "<dict>") -> Problem:
        """Validate a parsed problem file; ``source`` names it in error messages."""
        top = SectionReader(d, source)
        default_name = Path(source).stem if source != "<dict>" else "problem"
        name = top.output_name("name", default_name)  # one folder below results/, never a path
        description = top.string("description", "")
        objective = top.choice("objective", "path", OBJECTIVES)
        swimmer = swimmer_from_section(top.section("swimmer"))
        gait = _gait(top.section("gait"), getattr(swimmer, "n_shape", 2))
        efficiency = parse_efficiency(top.section("efficiency")) if objective == "efficiency" else None
        if efficiency is not None and top.has("target"):
            raise top.error("target", top.raw("target"), "not allowed with objective = 'efficiency' (the target is "
                            "the efficiency.direction maximised, the other components 0)")
        if efficiency is None and top.has("efficiency"):
            raise top.error("efficiency", top.raw("efficiency"), "only allowed with objective = 'efficiency'")
        target = Target(**efficiency.target_components()) if efficiency else _target(top.section("target", required=True))
        solver = _solver(top.section("solver"))
        if not isinstance(swimmer, Swimmer) and (solver.model == "surrogate" or solver.polish == "bem"):
            key = "model" if solver.model == "surrogate" else "polish"
            allowed = 'solver.model = "bem" is allowed' if key == "model" else '"none" is allowed (the model is already the BEM)'
            raise top.error(f"solver.{key}", getattr(solver, key), "tables (the surrogate) exist for the paper's bodies "
                            f"(links 2 or 3, one size, the default frame) only; {allowed}")
        model = solver.model or ("surrogate" if isinstance(swimmer, Swimmer) else "bem")
        if (model == "bem" or solver.polish == "bem") and objective not in BEM_OBJECTIVES:
            key = "solver.model" if model == "bem" else "solver.polish"
            raise top.error(key, solver.polish if key == "solver.polish" else model,
                            f"the direct BEM model solves objective = {' or '.join(map(repr, BEM_OBJECTIVES))} only "
                            f"(this problem's objective is {objective!r})")
        if model == "bem" and not float(swimmer.clearance) > 0.0:
            raise top.error("swimmer.clearance", swimmer.clearance, "a clearance > 0 is allowed with the direct BEM model "
                            "(its finite-difference steps must keep the links apart)")
        if getattr(swimmer, "frame", None) == "min-perturbation" and swimmer.frame_box < gait.theta_max:
            raise top.error("swimmer.frame_box", swimmer.frame_box, f"at least gait.theta_max = {gait.theta_max:g} is "
                            "allowed (the min-perturbation frame is defined inside its box only)")
        verify = _verify(top.section("verify"))
        top.done()
        _check_clearance(swimmer, gait, source)
        return cls(name, swimmer, gait, target, objective, solver, verify, description, source, efficiency)

    @property
    def model(self) -> str:
        """The optimiser's model: ``solver.model``, by default ``"surrogate"`` for the paper's bodies (they have
        tables), else ``"bem"``."""
        return self.solver.model or ("surrogate" if isinstance(self.swimmer, Swimmer) else "bem")

    @property
    def nlp_clearance(self) -> float:
        """The gap the NLP imposes: the swimmer's clearance times ``1 + gait.clearance_safety``."""
        return float(self.swimmer.clearance) * (1.0 + self.gait.clearance_safety)

    def as_dict(self) -> dict:
        """The resolved settings (defaults filled in), JSON-serialisable."""
        sw = self.swimmer
        return {
            "name": self.name,
            "description": self.description,
            "source": self.source,
            "objective": self.objective,
            "swimmer": swimmer_section(sw),
            "gait": gait_section(self.gait),
            "target": self.target.as_dict(),
            "solver": _solver_dict(self.solver),
            "verify": asdict(self.verify),
            **({"efficiency": asdict(self.efficiency)} if self.efficiency else {}),
        }


def swimmer_section(sw: Swimmer | Chain) -> dict:
    """A body as a ``[swimmer]`` section (problem-file keys), which :func:`swimmer_from_section` reads back.

    A :class:`~gaitopt.physics.chain.Chain` gives per-link lists (from its ``as_dict()``) with
    ``virtual``, ``frame`` and ``frame_box``.

    Examples
    --------
    >>> ch = Chain.equal(4, hydrodynamics="decoupled", frame="centroid", frame_box=2.0)
    >>> swimmer_from_section(SectionReader(swimmer_section(ch), "p.toml", "swimmer")) == ch
    True
    """
    if not isinstance(sw, Chain):
        return {"links": sw.links, "semi_major": sw.semi_major, "aspect_ratio": sw.aspect_ratio,
                "hinge_gap": sw.hinge_gap, "hydrodynamics": sw.hydrodynamics, "clearance": sw.clearance}
    d = sw.as_dict()
    return {"links": len(d["links"]), "semi_major": [lk["semi_major"] for lk in d["links"]],
            "aspect_ratio": [lk["semi_major"] / lk["semi_minor"] for lk in d["links"]],
            "hinge_gap": [lk["hinge_gap"] for lk in d["links"][:-1]], "virtual": [lk["virtual"] for lk in d["links"]],
            "frame": d["frame"], "frame_box": d["frame_box"], "hydrodynamics": d["hydrodynamics"],
            "clearance": d["clearance"]}


def gait_section(g: GaitSettings) -> dict:
    """The ``[gait]`` settings as a problem file writes them (per-joint bounds as the list ``theta_max``).

    Examples
    --------
    >>> gait_section(GaitSettings(theta_max=2.0, joint_max=(2.0, 1.5)))["theta_max"]
    [2.0, 1.5]
    """
    d = asdict(g)
    per_joint = d.pop("joint_max")
    if per_joint is not None:
        d["theta_max"] = list(per_joint)
    return d


def _theta_max(r: SectionReader, n: int) -> tuple[float, tuple[float, ...] | None]:
    """``gait.theta_max``: one bound for every joint, or a list of ``n`` (one per joint); ``(box, per-joint or None)``."""
    if not isinstance(r.table.get("theta_max"), list):
        return r.number("theta_max", THETA_MAX, lo=0.0, hi=math.pi, lo_open=True, hi_open=True), None
    values = r.raw("theta_max")
    if len(values) != n:
        raise r.error("theta_max", values, f"a number or a list of {n} numbers (one per joint) is allowed")
    out = []
    for k, v in enumerate(values, start=1):
        x = parse_number(v)
        if x is None or not 0.0 < x < math.pi:
            raise r.error(f"theta_max[{k}]", v, "a number in (0, pi) is allowed")
        out.append(x)
    return max(out), tuple(out)


def joint_bounds(g: GaitSettings, n: int) -> NDArray:
    """The bound of each of the ``n`` joints: ``g.joint_max`` or ``g.theta_max`` for every joint.

    Examples
    --------
    >>> joint_bounds(GaitSettings(theta_max=2.0), 3).tolist()
    [2.0, 2.0, 2.0]
    """
    return np.array(g.joint_max if g.joint_max is not None else [g.theta_max] * n, dtype=float)


def _gait(r: SectionReader, n: int = 2) -> GaitSettings:
    box, per_joint = _theta_max(r, n)
    g = GaitSettings(
        period=r.number("period", GaitSettings.period, lo=0.0, lo_open=True),
        intervals=r.integer("intervals", GaitSettings.intervals, 4, 2000),
        degree=r.integer("degree", GaitSettings.degree, 3, 9),
        scheme=r.choice("scheme", GaitSettings.scheme, SCHEMES),
        theta_max=box,
        joint_max=per_joint,
        closed=r.boolean("closed", True),
        start=r.pair("start", -math.pi, math.pi),
        end=r.pair("end", -math.pi, math.pi),
        rate_max=r.number("rate_max", None, lo=0.0, lo_open=True),
        clearance_safety=r.number("clearance_safety", GaitSettings.clearance_safety, lo=0.0, hi=1.0),
    )
    r.done()
    for key in ("start", "end"):
        v = getattr(g, key)
        if v is not None and max(abs(v[0]), abs(v[1])) > g.theta_max:
            raise r.error(key, list(v), f"shapes inside the box |theta_i| <= gait.theta_max = {g.theta_max:g} are allowed")
    if g.closed and g.end is not None:
        raise r.error("end", list(g.end), "not allowed for a closed loop (closed = true); use start, or set closed = false")
    return g


def _check_clearance(sw: Swimmer, g: GaitSettings, file: str) -> None:
    """The NLP's clearance (with ``gait.clearance_safety``) below the largest any shape allows, and valid start/end shapes."""
    need = float(sw.clearance) * (1.0 + g.clearance_safety)
    if not need < sw.max_clearance:
        raise config_error(file, "gait.clearance_safety", g.clearance_safety,
                           f"swimmer.clearance {sw.clearance:g} times (1 + clearance_safety) must stay below the largest gap "
                           f"any shape allows, {sw.max_clearance:.4g} (at the straight shape)")
    for key in ("start", "end"):
        v = getattr(g, key)
        if v is not None and not sw.min_distance(v) >= need:
            raise config_error(file, f"gait.{key}", list(v), f"a shape whose links are at least {need:.4g} apart is allowed "
                               f"(here {sw.min_distance(v):.4g}: swimmer.clearance times 1 + gait.clearance_safety)")


def _target(r: SectionReader) -> Target:
    t = Target(x=r.number("x", None), y=r.number("y", None), beta=r.number("beta", None))
    r.done()
    if not t.components:
        raise config_error(r.file, r.prefix, r.table, "at least one of x, y, beta is required")
    return t


def _solver(r: SectionReader) -> SolverSettings:
    s = SolverSettings(
        starts=r.integer("starts", SolverSettings.starts, 1, 1000),
        seed=r.integer("seed", SolverSettings.seed, 0, 2**63 - 1),
        tol=r.number("tol", SolverSettings.tol, lo=0.0, hi=1e-2, lo_open=True),
        constr_viol_tol=r.number("constr_viol_tol", SolverSettings.constr_viol_tol, lo=0.0, hi=1e-2, lo_open=True),
        max_iter=r.integer("max_iter", SolverSettings.max_iter, 1, 100000),
        print_level=r.integer("print_level", SolverSettings.print_level, 0, 12),
        verbose=r.boolean("verbose", False),
        ipopt=r.section("ipopt").scalars(),
        model=r.choice("model", None, MODELS),
        polish=r.choice("polish", "none", POLISH),
    )
    r.done()
    if s.model == "bem" and s.polish == "bem":
        raise r.error("polish", s.polish, '"none" is allowed with solver.model = "bem" (the polish re-solves a surrogate '
                      "optimum with the BEM)")
    check_ipopt_options(s.ipopt, r.file, r.key("ipopt"))
    return s


def _solver_dict(s: SolverSettings) -> dict:
    """The ``[solver]`` settings as a dict; the ``ipopt`` pass-through table only when it is not empty."""
    d = asdict(s)
    if not d["ipopt"]:
        del d["ipopt"]
    return d


def _verify(r: SectionReader) -> VerifySettings:
    v = VerifySettings(
        samples=r.integer("samples", VerifySettings.samples, 17, 100001),
        rotation_tol=r.number("rotation_tol", VerifySettings.rotation_tol, lo=0.0, lo_open=True),
        displacement_tol=r.number("displacement_tol", VerifySettings.displacement_tol, lo=0.0, lo_open=True),
        clearance_tol=r.number("clearance_tol", VerifySettings.clearance_tol, lo=0.0, hi=1.0),
    )
    r.done()
    return v


def load_problem(path: str | Path) -> Problem:
    """Read and validate a problem file.

    Examples
    --------
    >>> p = load_problem("problems/rotate_pi4.toml")  # doctest: +SKIP
    >>> p.name  # doctest: +SKIP
    'rotate_pi4'
    """
    return Problem.from_dict(read_toml(path), source=str(path))
