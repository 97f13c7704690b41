"""A family of *optimal* gaits over the turning rate: the optimal counterpart of the adiabatic family (5.1).

Each member is the minimum-effort closed gait (``int |theta'|^2 dt`` over one period ``2 pi``)
with a given net rotation ``beta`` per cycle and a fixed displacement ``delta = X`` per cycle of
the *cycle-mean centroid* (the tracker's ``delta``, :func:`~gaitopt.tracking.family.period_motion`),
cf. Choi, Deng, Justus, Cowan and Hatton 2025, "The geometry of optimal gait families for steering
kinematic locomoting systems".  The NLP (:class:`~gaitopt.optimal.nlp.GaitOCP`, built once, the
targets are its parameters) targets ``beta`` and the middle link's forward displacement ``x``
(sideways ``y`` free); ``x`` is adjusted by secant steps until the member's ``delta`` is ``X``.
The members are solved for a grid of ``beta`` outward from ``beta = 0``, each warm-started from
its neighbour (:func:`~gaitopt.optimal.multistart.solve_once`).  With ``delta`` fixed,
``kappa = 2 sin(beta/2) / X`` (5.2) is monotone over the family and the phase rate
``omega = 2 pi v / X`` (5.4) does not change along a path of constant speed.

Each member's loop ``theta(phi)`` is stored as its Fourier coefficients; a cubic spline of the
coefficients in ``beta`` blends them smoothly (:class:`FourierLoops`), so the family is a smooth
one-parameter family ``theta(phi, beta)`` like (5.1) with ``beta`` in the place of ``B``.  Its
per-period motion (``delta``, ``beta``, the chord direction, the cycle-mean centroid and
``kappa = 2 sin(beta/2) / delta``, eq. 5.2) is measured exactly as the circle family's
(:func:`~gaitopt.tracking.family.period_motion`) and fitted by the same class
(:class:`OptimalFamilyFit` is a :class:`~gaitopt.tracking.family.FamilyFit`), so
:func:`~gaitopt.tracking.family.plan_adiabatic` (eqs. 5.3-5.5), the optimal tracker and the
runner take either family.

The solved coefficients are cached per body, surrogate and settings in the table cache folder
(:func:`gaitopt.surrogate.store.cache_dir`), written atomically, so a second run is fast.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline

from gaitopt.errors import UserError
from gaitopt.io.atomic import write_with
from gaitopt.optimal.guesses import ShapeGuess
from gaitopt.optimal.multistart import solve_once
from gaitopt.optimal.nlp import GaitOCP
from gaitopt.optimal.problem import Problem
from gaitopt.physics.swimmer import Swimmer
from gaitopt.surrogate.store import cache_dir
from gaitopt.tracking.family import DEFAULT_BOX, FamilyFit, period_motion

#: bump when the members' computation changes (invalidates cached families)
FAMILY_VERSION = 2


@dataclass(frozen=True)
class OptimalFamilySettings:
    """How the optimal family is computed (problem file ``[family]``)."""

    members: int = 17
    """Number of members (odd: ``beta = 0`` is one), evenly spread over ``[-beta_max, beta_max]`` (with 9,
    the blended loops' curvature strayed up to 8% from the fit between the paper body's members; with 17, 1%)."""
    displacement: float | None = None
    """Displacement ``X`` per cycle of the cycle-mean centroid, every member's; default the circle family's ``delta(0)``."""
    beta_max: float | None = None
    """Largest net rotation per cycle; default the rotation that gives the circle family's largest
    ``|kappa|`` at displacement ``X``: ``2 arcsin(kappa_max X / 2)``."""
    intervals: int = 24
    """Collocation intervals of each member's NLP (degree 3, Legendre)."""
    harmonics: int = 10
    """Fourier harmonics kept of each member's loop."""
    delta_tol: float = 1e-4
    """Relative tolerance of each member's displacement per cycle."""
    delta_iterations: int = 8
    """Most solves per member while its target ``x`` is moved to give the displacement."""


class FourierLoops:
    """``theta(phi, beta)``: members' Fourier coefficients blended by a cubic spline in ``beta``.

    ``coefficients`` (m, 2K+1, 2): per member, ``a_0, a_1, b_1, ..., a_K, b_K`` of
    ``theta_j(phi) = a_0 + sum_k a_k cos(k phi) + b_k sin(k phi)``; ``params`` (m,) increasing.
    The same calls as :class:`~gaitopt.tracking.family.GaitFamily` (the offset is ``beta``).

    Examples
    --------
    >>> c = np.zeros((3, 3, 2)); c[:, 1, 0] = c[:, 2, 1] = 0.5; c[:, 0, 0] = [-0.1, 0.0, 0.1]
    >>> loops = FourierLoops(np.array([-1.0, 0.0, 1.0]), c)
    >>> loops.theta(0.0, 0.5).round(6).tolist()
    [0.55, 0.0]
    """

    def __init__(self, params: NDArray, coefficients: NDArray) -> None:
        self.params = np.asarray(params, dtype=float)
        self.coefficients = np.asarray(coefficients, dtype=float)
        self.K = (self.coefficients.shape[1] - 1) // 2
        self.spline = CubicSpline(self.params, self.coefficients, axis=0)
        self.dspline = self.spline.derivative()

    @classmethod
    def single(cls, coefficients: NDArray) -> FourierLoops:
        """One loop (any offset gives it)."""
        return cls(np.array([0.0, 1.0]), np.array([coefficients, coefficients]))

    def _basis(self, phase: NDArray) -> tuple[NDArray, NDArray]:
        """``[1, cos phi, sin phi, ...]`` and its derivative in ``phi``, shape (..., 2K+1)."""
        k = np.arange(1, self.K + 1)
        kp = phase[..., None] * k
        c, s = np.cos(kp), np.sin(kp)
        one = np.ones(phase.shape + (1,))
        basis = np.concatenate([one, np.stack([c, s], axis=-1).reshape(phase.shape + (2 * self.K,))], axis=-1)
        dbasis = np.concatenate([0.0 * one, np.stack([-k * s, k * c], axis=-1).reshape(phase.shape + (2 * self.K,))], axis=-1)
        return basis, dbasis

    def _coef(self, offset: NDArray, spline: Callable) -> NDArray:
        return spline(np.clip(offset, self.params[0], self.params[-1]))

    def theta(self, phase: ArrayLike, offset: ArrayLike) -> NDArray:
        ph, b = np.broadcast_arrays(np.asarray(phase, dtype=float), np.asarray(offset, dtype=float))
        return np.einsum("...k,...kj->...j", self._basis(ph)[0], self._coef(b, self.spline))

    def dtheta(self, phase: ArrayLike, offset: ArrayLike, dphase: ArrayLike = 1.0, doffset: ArrayLike = 0.0) -> NDArray:
        """Time derivative for phase rate ``dphase`` and parameter rate ``doffset``."""
        ph, b, w, db = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (phase, offset, dphase, doffset)))
        basis, dbasis = self._basis(ph)
        return (np.einsum("...k,...kj->...j", dbasis, self._coef(b, self.spline)) * w[..., None]
                + np.einsum("...k,...kj->...j", basis, self._coef(b, self.dspline)) * db[..., None])

    def effort(self, offset: ArrayLike) -> NDArray:
        """``int_0^{2 pi} |d theta / d phi|^2 d phi`` of the blended loop (Parseval)."""
        c = self._coef(np.asarray(offset, dtype=float), self.spline)
        k2 = np.repeat(np.arange(1, self.K + 1) ** 2, 2)
        return np.pi * np.einsum("k,...kj->...", k2, c[..., 1:, :] ** 2)

    def loop_is_valid(self, swimmer: Swimmer, offset: float, box: float = DEFAULT_BOX, samples: int = 72) -> bool:
        """True if every shape of the loop at ``offset`` keeps the clearance and lies in the box."""
        th = self.theta(np.linspace(0.0, 2.0 * np.pi, samples, endpoint=False), offset)
        return bool(np.all(np.abs(th) <= box)) and all(swimmer.is_valid(x) for x in th)


def fourier_coefficients(theta: NDArray, harmonics: int) -> NDArray:
    """``a_0, a_1, b_1, ..., a_K, b_K`` (2K+1, 2) of samples ``theta`` (M, 2) at ``phi = 2 pi j / M``.

    Examples
    --------
    >>> ph = np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False)
    >>> (fourier_coefficients(np.c_[1 + np.cos(ph), np.sin(2 * ph)], 2).round(12) + 0.0).tolist()
    [[1.0, 0.0], [1.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 1.0]]
    """
    M = theta.shape[0]
    c = np.fft.rfft(theta, axis=0) / M
    out = np.zeros((2 * harmonics + 1, 2))
    out[0] = c[0].real
    k = np.arange(1, harmonics + 1)
    out[1::2], out[2::2] = 2.0 * c[k].real, -2.0 * c[k].imag
    return out


def align_phases(coefficients: NDArray, middle: int, samples: int = 4096) -> NDArray:
    """The loops started at the phase where each is closest (L2 over the loop) to its neighbour towards ``middle``.

    Each NLP starts its loop where the target ``x`` (in the start frame) is cheapest, which moves
    between members; blending coefficients of loops started at different phases would shrink the
    loops in between.  A phase shift ``phi -> phi + s`` multiplies harmonic ``k`` by ``e^{i k s}``
    and changes neither ``beta`` nor the cycle-mean centroid's ``delta`` per cycle.

    Examples
    --------
    >>> c = np.zeros((2, 3, 2)); c[:, 1, 0] = c[:, 2, 1] = 1.0  # theta = (cos phi, sin phi)
    >>> c[1, 1:, :] = [[0.0, 1.0], [-1.0, 0.0]]  # the same circle, a quarter turn later
    >>> bool(np.allclose(align_phases(c, 0)[1], c[0]))
    True
    """
    out = np.array(coefficients, dtype=float)
    K = (out.shape[1] - 1) // 2
    k = np.arange(1, K + 1)
    z = out[:, 1::2, :] - 1j * out[:, 2::2, :]  # theta_j = a_0 + Re sum_k z_k e^{i k phi}
    s = np.linspace(0.0, 2.0 * np.pi, samples, endpoint=False)
    rot = np.exp(1j * np.outer(s, k))  # (samples, K)
    order = list(range(middle + 1, out.shape[0])) + list(range(middle - 1, -1, -1))
    for j in order:
        ref = j - 1 if j > middle else j + 1
        dist = np.sum(np.abs(rot[:, :, None] * z[j][None] - z[ref][None]) ** 2, axis=(1, 2))
        z[j] = z[j] * rot[int(np.argmin(dist))][:, None]
    out[:, 1::2, :], out[:, 2::2, :] = z.real, -z.imag
    return out


@dataclass
class OptimalFamilyFit(FamilyFit):
    """:class:`~gaitopt.tracking.family.FamilyFit` of the optimal family: the parameter ``B`` is the
    members' net rotation ``beta``, the loops are :class:`FourierLoops`.

    ``amplitude`` is the circle family's (the default displacement comes from it); ``members``
    holds each member's NLP report (target, status, objective, iterations).
    """

    loops: FourierLoops | None = None
    displacement: float = math.nan
    members: list = field(default_factory=list)
    settings: dict = field(default_factory=dict)

    @property
    def family(self) -> FourierLoops:
        """The blended members ``theta(phi, beta)``."""
        return self.loops

    @property
    def label(self) -> str:
        """A few words naming the family."""
        return f"optimal family, displacement {self.displacement:.4g} per cycle"

    def loop_effort(self, B: ArrayLike) -> NDArray:
        """``int |d theta / d phi|^2 d phi`` of the blended loop (:meth:`FourierLoops.effort`)."""
        return self.loops.effort(B)

    def as_dict(self) -> dict:
        d = super().as_dict()
        d.update({"kind": "optimal", "displacement": self.displacement, "settings": self.settings,
                  "members": self.members, "effort_per_cycle": self.loop_effort(self.offsets),
                  "effort_per_length": self.effort_per_length(self.offsets)})
        return d


def _member_problem(swimmer: Swimmer, settings: OptimalFamilySettings, x: float) -> Problem:
    """The gait problem of one member: closed loop of period 2 pi, target (x, beta), path objective."""
    p = Problem.from_dict({"name": "optimal_family", "gait": {"intervals": settings.intervals, "theta_max": DEFAULT_BOX},
                           "target": {"x": x, "beta": 0.0}, "solver": {"starts": 1, "print_level": 0}},
                          source="optimal gait family")
    return dataclasses.replace(p, swimmer=swimmer)


def _solve_member(ocp: GaitOCP, surrogate, swimmer: Swimmer, settings: OptimalFamilySettings, beta: float, x: float,
                  delta: float, guess, ref: NDArray | None = None) -> tuple | None:
    """One member: solve for the target ``(x, beta)``, measure the cycle-mean centroid's displacement of
    its Fourier loop (:func:`period_motion`) and move ``x`` by secant steps (the first through the
    origin), solving again, until the displacement is ``delta`` (to ``settings.delta_tol``).  With ``ref``
    (the neighbour's coefficients) the loop is first started at the phase closest to it
    (:func:`align_phases`: the cycle-mean's ``delta`` depends slightly on the phase once it turns).  None if a solve fails, the loop's
    Fourier series misses its effort by more than 1% (a kinked loop) or the iterations run out."""
    phase = np.linspace(0.0, 2.0 * np.pi, 128, endpoint=False)
    seen: list[tuple[float, float]] = []
    for it in range(settings.delta_iterations):
        sol = solve_once(ocp, target={"x": x, "beta": beta}, initial_guess=guess)
        if not sol.success:
            return None
        coef = fourier_coefficients(sol.trajectory.theta(phase), settings.harmonics)
        if ref is not None:
            coef = align_phases(np.array([ref, coef]), 0)[1]
        loops = FourierLoops.single(coef)
        if abs(loops.effort(0.0) - sol.objective) > 0.01 * sol.objective:
            return None
        d = period_motion(surrogate, swimmer, loops, 0.0)["delta"]
        guess = sol
        if abs(d - delta) <= settings.delta_tol * delta:
            report = {"beta": beta, "x": x, "delta": d, "status": sol.status, "objective": float(sol.objective),
                      "iterations": int(sol.iterations), "solves": it + 1, "violation": float(sol.constraint_violation)}
            return sol, coef, report
        seen.append((x, d))
        (x0, d0), (x1, d1) = seen[-2] if len(seen) > 1 else (0.0, 0.0), seen[-1]
        x = x1 + (delta - d1) * (x1 - x0) / (d1 - d0) if d1 != d0 else x1 * delta / d1  # secant (first: through 0)
    return None


def solve_members(surrogate, swimmer: Swimmer, settings: OptimalFamilySettings, x: float, delta: float, betas: NDArray,
                  start: ShapeGuess, log: Callable[[str], None] | None = None, retries: int = 2) -> tuple[NDArray, NDArray, list]:
    """Solve the members at ``betas`` (sorted, containing 0) outward from ``beta = 0``, each from its
    neighbour (:func:`_solve_member`; ``x`` is the first target of the middle one, ``delta`` the
    cycle-mean centroid's displacement every member keeps).  Where a member fails, up to
    ``retries`` members halfway from the last solved one are tried instead; then that side ends.
    Returns the solved betas (increasing), their Fourier coefficients (m, 2K+1, 2) and the reports."""
    ocp = GaitOCP(_member_problem(swimmer, settings, x), surrogate)
    i0 = int(np.argmin(np.abs(betas)))
    middle = _solve_member(ocp, surrogate, swimmer, settings, 0.0, x, delta, start)
    if middle is None:
        raise UserError(f"the optimal gait family: its straight member (displacement {delta:.4g} per cycle) did not "
                        "converge; set another family.displacement")
    done: dict[float, tuple] = {0.0: middle}
    for side in (betas[i0 + 1 :], betas[:i0][::-1]):
        last, before, tries = middle, None, 0
        targets = [float(b) for b in side]
        while targets:
            b = targets[0]
            # the first x: extrapolated linearly in beta from the last two members
            xi = last[2]["x"] if before is None else last[2]["x"] + (b - last[2]["beta"]) * (
                last[2]["x"] - before[2]["x"]) / (last[2]["beta"] - before[2]["beta"])
            got = _solve_member(ocp, surrogate, swimmer, settings, b, xi, delta, last[0], last[1])
            if log:
                log(f"  optimal family member beta = {b:+.4f}: " + ("failed" if got is None else
                    f"effort {got[2]['objective']:.6g}, x = {got[2]['x']:.5g}, {got[2]['solves']} solves"))
            if got is None:
                if tries >= retries:
                    break
                tries += 1
                targets[0] = 0.5 * (b + last[2]["beta"])
                continue
            done[b], before, last = got, last, got
            targets.pop(0)
    keep = sorted(done)
    if len(keep) < 3:
        raise UserError(f"the optimal gait family: only {len(keep)} members converged (displacement {delta:.4g} per "
                        f"cycle, |beta| up to {betas.max():.4g}); set a smaller family.beta_max or family.displacement")
    return np.array(keep), np.array([done[b][1] for b in keep]), [done[b][2] for b in keep]


def _cache_file(cache_key: str, payload: dict):
    """The cache file of a family: ``family-<hash of the key and everything the members depend on>.npz``."""
    digest = hashlib.sha256(json.dumps({"key": cache_key, **payload}, sort_keys=True).encode()).hexdigest()
    return cache_dir() / f"family-{digest[:20]}.npz"


def _load_cached(file) -> tuple[NDArray, NDArray, list] | None:
    """The cached members, None if the file cannot be read (then they are solved again)."""
    try:
        with np.load(file, allow_pickle=False) as z:
            return z["params"], z["coefficients"], json.loads(str(z["members"]))
    except Exception:
        return None


def _save_cached(file, params: NDArray, coefficients: NDArray, members: list) -> None:
    """Write the members atomically (:func:`gaitopt.io.atomic.write_with`); an unwritable folder is skipped."""
    try:
        file.parent.mkdir(parents=True, exist_ok=True)

        def write(tmp) -> None:
            with open(tmp, "wb") as f:  # a file object: np.savez would append .npz to a name
                np.savez(f, params=params, coefficients=coefficients, members=np.array(json.dumps(members)))

        write_with(file, write)
    except OSError:  # an unwritable cache only costs the next run the solves
        pass


def fit_optimal_family(
    surrogate, swimmer: Swimmer, circle: FamilyFit, settings: OptimalFamilySettings | None = None,
    cache_key: str | None = None, log: Callable[[str], None] | None = None, model_name: str = "surrogate",
) -> OptimalFamilyFit:
    """Solve (or load from the cache) the optimal family's members and fit their motion (eq. 5.2).

    ``circle`` is the circle family's fit: its ``delta(0)`` is the default displacement per cycle,
    its largest ``|kappa|`` sets the default ``beta_max``, its direction of travel (forwards or
    backwards along the middle link's axis) the sign of the target ``x``, and its loop at
    ``B = 0`` the first member's start.  ``surrogate`` solves the members and simulates their
    periods; ``cache_key`` (e.g. the table's key) enables the cache; without it nothing is cached.

    Examples
    --------
    >>> fam = fit_optimal_family(surrogate, swimmer, circle_fit)  # doctest: +SKIP
    >>> fam.offset_for(0.02)[0]  # the member's beta for the curvature 0.02  # doctest: +SKIP
    """
    st = settings or OptimalFamilySettings()
    i0 = int(np.nonzero(circle.offsets == 0.0)[0][0])
    X = float(st.displacement if st.displacement is not None else circle.delta[i0])
    x = math.copysign(X, math.cos(circle.forward_direction))  # the circle family's sense of travel
    kmax = max(abs(k) for k in circle.kappa_range)
    bmax = float(st.beta_max if st.beta_max is not None else 2.0 * math.asin(min(1.0, 0.5 * kmax * X)))
    betas = np.linspace(-bmax, bmax, int(st.members) | 1)
    betas[betas.size // 2] = 0.0
    payload = {"version": FAMILY_VERSION, "swimmer": swimmer.as_dict(), "settings": dataclasses.asdict(st), "x": x,
               "betas": betas.tolist(), "box": DEFAULT_BOX, "amplitude": circle.amplitude}
    file = _cache_file(cache_key, payload) if cache_key else None
    cached = _load_cached(file) if file is not None and file.is_file() else None
    if cached is not None:
        params, coefs, reports = cached
        if log:
            log(f"optimal family: {params.size} members from the cache ({file})")
    else:
        fam0 = circle.family
        start = ShapeGuess(lambda t: fam0.theta(t, 0.0), lambda t: fam0.dtheta(t, 0.0), "circle family at B = 0")
        params, coefs, reports = solve_members(surrogate, swimmer, st, x, X, betas, start, log)
        if file is not None:
            _save_cached(file, params, coefs, reports)
    loops = FourierLoops(params, align_phases(coefs, int(np.argmin(np.abs(params)))))
    rows = [period_motion(surrogate, swimmer, loops, float(b)) for b in params]
    return OptimalFamilyFit(
        circle.amplitude, params, *(np.array([r[k] for r in rows]) for k in ("delta", "beta", "direction", "mean", "kappa")),
        degree=int(min(7, params.size - 1)), model=model_name, min_delta_ratio=0.0, loops=loops, displacement=X,
        members=reports, settings=dataclasses.asdict(st) | {"x_target": x, "beta_max": bmax},
    )
