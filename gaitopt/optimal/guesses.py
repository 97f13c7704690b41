"""Initial guesses of the gait NLP: shape loops, the curvature circle, the seeded multistart loops.

A :class:`ShapeGuess` is a shape path ``theta(t)``, ``theta'(t)``.  :func:`loop_guess` makes an
elliptic loop (closed, through a start shape, or added to an open segment);
:func:`curvature_loop` sizes a circle by Stokes' theorem on the curvature (eqs. 4.1-4.3);
:func:`initial_loops` draws the reproducible multistart loops; :func:`as_shape_guess` turns samples
or a :class:`~gaitopt.io.gaitfile.Gait` into a guess; :func:`fit_loop` picks the direction and size
of a generated loop with the cheap pose :func:`reconstruct`-ion, and :func:`phase_at_max_theta1`
pins its phase.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import cumulative_trapezoid
from scipy.signal import fftconvolve

from gaitopt.io.gaitfile import Gait
from gaitopt.optimal.problem import Problem, Target
from gaitopt.physics import se2
from gaitopt.physics.motion import ShapePath


@dataclass
class ShapeGuess:
    """An initial shape path: ``theta(t)`` and ``theta'(t)`` (vectorised callables).

    ``scaled(f)``, when given, returns the same loop with its radii scaled by ``f`` (used to
    size generated loops to the target).

    Examples
    --------
    >>> g = ShapeGuess(lambda t: np.c_[np.cos(t), np.sin(t)], lambda t: np.c_[-np.sin(t), np.cos(t)], "circle")
    >>> g.theta(np.array([0.0])).tolist()
    [[1.0, 0.0]]
    """

    theta: Callable[[NDArray], NDArray]
    dtheta: Callable[[NDArray], NDArray]
    label: str = ""
    scaled: Callable[[float], ShapeGuess] | None = None


def reconstruct(surrogate, t: NDArray, theta: NDArray, dtheta: NDArray) -> NDArray:
    """Cheap poses along a sampled path: ``beta = int omega``, ``(x, y) = int R(beta) (u, v)``.

    The exact structure of ``s' = s xi``, ``xi = -A theta'`` on SE(2) (eqs. 2.9-2.11,
    :func:`gaitopt.physics.se2.body_velocity` and :func:`~gaitopt.physics.se2.reconstruction`) with
    the trapezoidal rule; used for initial guesses only (the solution is integrated by
    :func:`gaitopt.physics.motion.simulate`).

    Examples
    --------
    >>> class Turning:  # A = (0, 0, -1) for theta_1, so xi = -A theta' turns at the rate theta_1'
    ...     def connection(self, th): return np.broadcast_to([[0.0, 0.0], [0.0, 0.0], [-1.0, 0.0]], th.shape[:-1] + (3, 2))
    >>> t = np.linspace(0.0, 1.0, 5)
    >>> (reconstruct(Turning(), t, np.c_[t, 0 * t], np.c_[1 + 0 * t, 0 * t])[-1] + 0.0).tolist()
    [0.0, 0.0, 1.0]
    """
    A = np.asarray(surrogate.connection(theta))
    xi = se2.body_velocity([[A[:, i, 0], A[:, i, 1]] for i in range(3)], [dtheta[:, 0], dtheta[:, 1]])
    beta = cumulative_trapezoid(xi[2], t, initial=0.0)
    xdot, ydot, _ = se2.reconstruction(beta, xi)
    x = cumulative_trapezoid(xdot, t, initial=0.0)
    y = cumulative_trapezoid(ydot, t, initial=0.0)
    return np.stack([x, y, beta], axis=-1)


def clearance_margin(surrogate, theta: NDArray, clearance: float) -> NDArray:
    """Smallest smooth pair distance minus the clearance, ``surrogate.clearance(theta, clearance)``
    (all ones when the surrogate has no distance functions).

    Examples
    --------
    >>> class TwoPairs:
    ...     def clearance(self, th, required): return np.minimum(th[..., 0], th[..., 1]) - required
    >>> clearance_margin(TwoPairs(), np.array([[2.0, 3.0]]), 1.0).tolist()
    [1.0]
    """
    try:
        return surrogate.clearance(theta, clearance)
    except RuntimeError:
        return np.ones(np.shape(theta)[:-1])


def loop_guess(centre, radii, angle, T, direction=1, through=None, end=None, label="") -> ShapeGuess:
    """An elliptic loop ``c + R(angle) (r1 cos wt, r2 sin wt)`` with ``w = 2 pi direction / T``.

    With ``through`` the loop passes through that shape at ``t = 0`` (and ``T``); with ``end``
    too it is an open path from ``through`` to ``end`` with the loop added (zero at both ends).

    Examples
    --------
    >>> g = loop_guess((0.0, 0.0), (1.0, 0.5), 0.0, 2 * np.pi)
    >>> g.theta(np.array([0.0, np.pi / 2])).round(12).tolist()
    [[1.0, 0.0], [0.0, 0.5]]
    """
    c, s = math.cos(angle), math.sin(angle)
    R = np.array([[c, -s], [s, c]])
    r = np.asarray(radii, dtype=float)
    w = 2.0 * math.pi * direction / T
    centre = np.asarray(centre, dtype=float)
    start = None if through is None else np.asarray(through, dtype=float)
    stop = start if end is None else np.asarray(end, dtype=float)

    def theta(t):
        t = np.asarray(t, dtype=float)[..., None]
        if start is None:
            loc = np.concatenate([r[0] * np.cos(w * t), r[1] * np.sin(w * t)], -1)
            return centre + loc @ R.T
        loc = np.concatenate([r[0] * (np.cos(w * t) - 1.0), r[1] * np.sin(w * t)], -1)
        return start + (stop - start) * (t / T) + loc @ R.T

    def dtheta(t):
        t = np.asarray(t, dtype=float)[..., None]
        loc = np.concatenate([-r[0] * w * np.sin(w * t), r[1] * w * np.cos(w * t)], -1)
        drift = 0.0 if start is None else (stop - start) / T
        return drift + loc @ R.T

    def scaled(f: float) -> ShapeGuess:
        return loop_guess(centre, r * f, angle, T, direction, through, end, label)

    return ShapeGuess(theta, dtheta, label, scaled)


def curvature_loop(problem: Problem, surrogate, step: float = 0.04) -> ShapeGuess | None:
    """The smallest circle whose enclosed curvature reaches the target (Stokes' theorem).

    To first order a closed loop's net motion is the curvature integrated over the area it
    encloses (paper eq. 4.1-4.3): ``beta ~ int int gamma_omega dA``.  For radii growing from 0.1
    rad, the disk integrals ``I(c, r)`` of the driving curvature component are computed for all
    centres ``c`` at once (FFT convolution on a grid); the first radius at which a valid disk
    reaches ``|I| >= |target|`` gives the circle (through the start shape, if there is one).
    Returns None for open segments or a zero target.
    """
    g, target = problem.gait, problem.target
    comp = target.driving_component()
    want = abs(target.vector()[comp])
    if not g.closed or want == 0.0:
        return None
    lim = g.theta_max
    ax = np.arange(-lim, lim + 1e-9, step)
    grid = np.stack(np.meshgrid(ax, ax, indexing="ij"), -1)
    valid = clearance_margin(surrogate, grid, problem.nlp_clearance) >= 0.0
    gam = np.where(valid, surrogate.curvature(grid)[..., comp], 0.0)
    invalid = np.pad(~valid, 1, constant_values=True).astype(float)  # the box edge counts as invalid
    for r in np.arange(0.1, lim, 0.05):
        m = int(np.ceil(r / step)) + 1
        u = np.arange(-m, m + 1) * step
        disk = (u[:, None] ** 2 + u[None, :] ** 2 <= r * r).astype(float)
        integral = fftconvolve(gam, disk, mode="same") * step * step
        fits = fftconvolve(invalid, disk, mode="same")[1:-1, 1:-1] < 0.5
        if g.start is not None:  # centres on the circle of radius r around the start shape
            phi = np.linspace(0.0, 2.0 * np.pi, 72, endpoint=False)
            c = np.asarray(g.start) + r * np.c_[np.cos(phi), np.sin(phi)]
            ij = np.clip(np.rint((c + lim) / step).astype(int), 0, ax.size - 1)
            score = np.where(fits[ij[:, 0], ij[:, 1]], np.abs(integral[ij[:, 0], ij[:, 1]]), 0.0)
            k = int(np.argmax(score))
            if score[k] >= want:
                return loop_guess(None, (r, r), phi[k] + np.pi, g.period, through=g.start, label="curvature circle")
        else:
            score = np.where(fits, np.abs(integral), 0.0)
            i, j = np.unravel_index(int(np.argmax(score)), score.shape)
            if score[i, j] >= want:
                return loop_guess(grid[i, j], (r, r), 0.0, g.period, label="curvature circle")
    return None


def _random_loop(problem: Problem, surrogate, rng, grid: NDArray, weight: NDArray, k: int) -> ShapeGuess:
    """Start ``k``'s loop: centres drawn with ``weight`` until a (possibly shrunk) loop is valid."""
    g = problem.gait
    lim, clearance = g.theta_max, problem.nlp_clearance
    tt = np.linspace(0.0, g.period, 65)
    for _attempt in range(50):
        centre = grid[rng.choice(len(grid), p=weight)] + rng.uniform(-0.05, 0.05, 2)
        radius = rng.uniform(0.2, 0.7)
        radii = (radius, radius * rng.uniform(0.4, 1.0))
        angle = rng.uniform(0.0, math.pi)
        phase_angle = rng.uniform(0.0, 2.0 * math.pi)
        for _shrink in range(4):
            if g.start is None and g.closed:
                guess = loop_guess(centre, radii, angle, g.period, label=f"loop {k}")
            else:
                start = g.start if g.start is not None else tuple(centre)
                # orient the loop from the start point towards a random direction
                guess = loop_guess(None, radii, phase_angle, g.period, through=start, end=g.end, label=f"loop {k}")
            th = guess.theta(tt)
            inside = np.all(np.abs(th) <= lim)
            if inside and np.all(clearance_margin(surrogate, th, clearance) >= 0.0):
                return guess
            radii = (0.7 * radii[0], 0.7 * radii[1])
    return guess


def initial_loops(problem: Problem, surrogate, starts: int, seed: int | None = None) -> list[ShapeGuess]:
    """Seeded, reproducible initial loops for the multistart (start ``k`` uses ``rng(seed, k)``).

    Start 0 is the :func:`curvature_loop` circle when there is one.  The others: closed loops
    without a start shape are elliptic loops centred at valid shapes drawn with
    probability proportional to the square root of the curvature component that drives the
    target, random radii (0.2-0.7 rad), axis ratio and orientation; a loop that leaves the valid
    region is shrunk (at most three times by 0.7), else another centre is drawn.
    With a start shape the loop passes through it; open segments add the loop to the straight
    line from start to end.  The traversal direction is chosen later (:func:`fit_loop`).

    Examples
    --------
    >>> loops = initial_loops(problem, surrogate, 8)  # doctest: +SKIP
    """
    g = problem.gait
    seed = problem.solver.seed if seed is None else seed
    lim = g.theta_max
    comp = problem.target.driving_component()
    # candidate centres on a grid, weighted by |gamma_comp|
    ax = np.linspace(-lim, lim, 41)
    grid = np.stack(np.meshgrid(ax, ax, indexing="ij"), -1).reshape(-1, 2)
    ok = clearance_margin(surrogate, grid, problem.nlp_clearance) > 0
    weight = np.sqrt(np.abs(surrogate.curvature(grid)[:, comp])) * ok
    weight = weight / weight.sum() if weight.sum() > 0 else ok / max(ok.sum(), 1)
    out = []
    first = curvature_loop(problem, surrogate) if starts > 0 else None
    if first is not None:
        out.append(first)
    for k in range(len(out), starts):
        out.append(_random_loop(problem, surrogate, np.random.default_rng([seed, k]), grid, weight, k))
    return out


def as_shape_guess(initial_guess, period: float, closed: bool, pin_phase: bool) -> ShapeGuess:
    """A :class:`ShapeGuess` from a guess, a :class:`~gaitopt.io.gaitfile.Gait` or ``(t, theta)`` samples.

    Samples of a closed gait are closed (a copy of the first appended when needed), resampled
    at 513 points, started at the largest ``theta_1`` when ``pin_phase``; all samples are
    rescaled in time to ``period``.

    Examples
    --------
    >>> t = np.linspace(0.0, 1.0, 41)
    >>> g = as_shape_guess((t, np.c_[np.cos(2 * np.pi * t), np.sin(2 * np.pi * t)]), 2 * np.pi, True, False)
    >>> g.label, g.theta(np.array([0.0, np.pi])).round(6).tolist()
    ('samples', [[1.0, 0.0], [-1.0, 0.0]])
    """
    if isinstance(initial_guess, Gait):
        initial_guess = (initial_guess.t, initial_guess.theta)
    if isinstance(initial_guess, tuple) and len(initial_guess) == 2 and not callable(initial_guess[0]):
        t_s, th_s = (np.asarray(v, dtype=float) for v in initial_guess)
        if closed:
            if not np.allclose(th_s[0], th_s[-1], rtol=0.0, atol=1e-9):  # close the loop
                t_s = np.append(t_s, t_s[-1] + (t_s[-1] - t_s[-2]))
                th_s = np.vstack([th_s, th_s[:1]])
            path = ShapePath.from_samples(t_s, th_s, periodic=True)
            t_s = np.linspace(t_s[0], t_s[-1], 513)
            th_s = path.theta(t_s)
            if pin_phase:  # start at the largest theta_1
                i = int(np.argmax(th_s[:-1, 0]))
                th_s = np.concatenate([th_s[i:-1], th_s[:i], th_s[i : i + 1]])
        t_s = (t_s - t_s[0]) * (period / (t_s[-1] - t_s[0]))  # rescale to this period
        path = ShapePath.from_samples(t_s, th_s, periodic=closed or None)
        initial_guess = ShapeGuess(path.theta, path.dtheta, "samples")
    if not isinstance(initial_guess, ShapeGuess):
        raise TypeError(f"cannot use {type(initial_guess).__name__} as an initial guess")
    return initial_guess


def fit_loop(guess: ShapeGuess, problem: Problem, surrogate, target: Target) -> ShapeGuess:
    """The traversal direction and radius scale of a generated loop that bring its (cheaply
    reconstructed) final pose closest to the ``target``, keeping the loop valid.

    Examples
    --------
    >>> g = fit_loop(loop_guess((-1.0, 1.0), (0.3, 0.3), 0.0, problem.gait.period), problem, surrogate,
    ...              problem.target)  # doctest: +SKIP
    """
    T = problem.gait.period
    tt = np.linspace(0.0, T, 257)
    idx = list(target.components)
    want = np.array(target.vector())[idx]
    lim, clearance = problem.gait.theta_max, problem.nlp_clearance
    best, best_err = guess, math.inf
    for f in (0.5, 0.7, 1.0, 1.4, 2.0, 2.8, 4.0):
        g = guess.scaled(f)
        th = g.theta(tt)
        if np.any(np.abs(th) > lim) or np.any(clearance_margin(surrogate, th, clearance) < 0):
            continue
        for direction in (1.0, -1.0):
            if direction > 0:
                cand = g
            else:
                cand = ShapeGuess(lambda t, g=g: g.theta(T - np.asarray(t)),
                                  lambda t, g=g: -g.dtheta(T - np.asarray(t)), g.label)
            err = float(np.linalg.norm(reconstruct(surrogate, tt, cand.theta(tt), cand.dtheta(tt))[-1, idx] - want))
            if err < best_err:
                best, best_err = cand, err
    return best


def phase_at_max_theta1(guess: ShapeGuess, period: float) -> ShapeGuess:
    """The same closed loop started where ``theta_1`` is largest (the phase pin of the NLP).

    Examples
    --------
    >>> g = phase_at_max_theta1(loop_guess((0.0, 0.0), (1.0, 1.0), 0.0, 1.0), 1.0)
    >>> g.theta(np.array([0.25])).round(3).tolist()  # a quarter turn later than the original loop's start
    [[0.0, 1.0]]
    """
    ts = np.linspace(0.0, period, 2001)
    t0 = ts[int(np.argmax(guess.theta(ts)[:, 0]))]
    return ShapeGuess(lambda t: guess.theta(np.asarray(t) + t0), lambda t: guess.dtheta(np.asarray(t) + t0), guess.label)
