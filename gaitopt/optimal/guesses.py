"""Initial guesses of the gait NLP: shape loops, the curvature circle, the seeded multistart loops.

A :class:`ShapeGuess` is a shape path ``theta(t)``, ``theta'(t)``.  :func:`loop_guess` makes an
elliptic loop (closed, through a start shape, or added to an open segment);
:func:`curvature_loop` sizes a circle by Stokes' theorem on the curvature (eqs. 4.1-4.3) and
:func:`curvature_loops` places such loops around every extremum (marking mirror images,
:func:`mirrored`);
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
from scipy import fft
from scipy.integrate import cumulative_trapezoid

from gaitopt.io.gaitfile import Gait
from gaitopt.optimal.problem import Problem, Target
from gaitopt.physics import se2
from gaitopt.physics.motion import ShapePath


@dataclass
class ShapeGuess:
    """An initial shape path: ``theta(t)`` and ``theta'(t)`` (vectorised callables).

    ``scaled(f)``, when given, returns the same loop with its radii scaled by ``f`` (used to
    size generated loops to the target).  ``mirror_of``: for a seed that is the mirror image of
    seed ``mirror_of`` under the body's ``symmetry`` (``"negate"`` or ``"swap"``, see
    :func:`curvature_loops`), which the multistart skips.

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
    mirror_of: int | None = None
    symmetry: str | None = None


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
    n = A.shape[-1]  # any number of joint angles
    xi = se2.body_velocity([[A[:, i, k] for k in range(n)] for i in range(3)], [dtheta[:, k] for k in range(n)])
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


def _stokes_disks(problem: Problem, surrogate, step: float = 0.04):
    """The first radius whose disk integral of the driving curvature reaches the target.

    Returns ``(grid, r, score)`` (``score``: :func:`_disk_scores`, the ``|I(c, r)|`` of the valid
    disks), or None when no valid disk reaches it.
    """
    g, target = problem.gait, problem.target
    comp = target.driving_component()
    want = abs(target.vector()[comp])
    lim = g.theta_max
    ax = np.arange(-lim, lim + 1e-9, step)
    grid = np.stack(np.meshgrid(ax, ax, indexing="ij"), -1)
    valid = clearance_margin(surrogate, grid, problem.nlp_clearance) >= 0.0
    gam = np.where(valid, surrogate.curvature(grid)[..., comp], 0.0)
    invalid = np.pad(~valid, 1, constant_values=True).astype(float)  # the box edge counts as invalid
    radii = np.arange(0.1, lim, 0.05)
    if radii.size == 0:
        return None
    disk_sum = _DiskSums([gam, invalid], 2 * (int(np.ceil(radii[-1] / step)) + 1) + 1)
    for r in radii:
        m = int(np.ceil(r / step)) + 1
        u = np.arange(-m, m + 1) * step
        disk = (u[:, None] ** 2 + u[None, :] ** 2 <= r * r).astype(float)
        integral, overlap = disk_sum(disk)
        integral = integral * step * step
        fits = overlap[1:-1, 1:-1] < 0.5
        score = _disk_scores(g.start, r, integral, fits, lim, step)
        if score.max() >= want:
            return grid, float(r), score
    return None


def _disk_scores(start, r: float, integral: NDArray, fits: NDArray, lim: float, step: float) -> NDArray:
    """``|I|`` of the valid disks: at every grid centre, or (with a ``start`` shape) at 72 centres
    on the circle of radius ``r`` around it (angle ``2 pi k / 72``)."""
    if start is None:
        return np.where(fits, np.abs(integral), 0.0)
    phi = np.linspace(0.0, 2.0 * np.pi, 72, endpoint=False)
    c = np.asarray(start) + r * np.c_[np.cos(phi), np.sin(phi)]
    ij = np.clip(np.rint((c + lim) / step).astype(int), 0, fits.shape[0] - 1)
    return np.where(fits[ij[:, 0], ij[:, 1]], np.abs(integral[ij[:, 0], ij[:, 1]]), 0.0)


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
    found = None if not g.closed or target.vector()[target.driving_component()] == 0.0 else _stokes_disks(problem, surrogate, step)
    if found is None:
        return None
    grid, r, score = found
    if g.start is not None:  # the best centre on the circle of radius r around the start shape
        phi = 2.0 * np.pi * int(np.argmax(score)) / score.size
        return loop_guess(None, (r, r), phi + np.pi, g.period, through=g.start, label="curvature circle")
    i, j = np.unravel_index(int(np.argmax(score)), score.shape)
    return loop_guess(grid[i, j], (r, r), 0.0, g.period, label="curvature circle")


def curvature_loops(problem: Problem, surrogate, count: int, step: float = 0.04) -> list[ShapeGuess]:
    """Up to ``count`` loops sized by Stokes' theorem around the extrema of the curvature (eqs. 4.1-4.3).

    The disk integrals of :func:`curvature_loop` at its radius ``r``: each local extremum ``c`` of
    ``|I(c, r)|`` that reaches the target (the largest within ``2 r``; largest first) gives a
    family of seeds (:func:`_seed_family`: ellipses and circles near ``c``); the families are
    taken in turn, seed ``k`` of each before seed ``k + 1``.  When the disk-integral map is
    symmetric under ``theta -> -theta`` or the exchange of the two angles (a symmetric body), a
    seed around the image of an earlier extremum has ``mirror_of`` (the index of its twin) and
    ``symmetry`` set: it leads to the same cost, and the multistart skips it.  With a start shape:
    the one circle through it.  Empty for open segments or a zero target.

    Examples
    --------
    >>> [g.label for g in curvature_loops(problem, surrogate, 3)]  # doctest: +SKIP
    ['curvature loop 1', 'curvature loop 2 = mirror of 1', 'curvature loop 3']
    """
    g, target = problem.gait, problem.target
    want = abs(target.vector()[target.driving_component()])
    if count < 1 or g.start is not None:
        circle = curvature_loop(problem, surrogate, step) if count >= 1 else None
        return [] if circle is None else [circle]
    found = _stokes_disks(problem, surrogate, step) if g.closed and want > 0.0 else None
    if found is None:
        return []
    grid, r, score = found
    lim = g.theta_max
    peak = (score >= want) & (score == _max_filter(score, int(np.ceil(2 * r / step))))
    order = np.argsort(-score[peak], kind="stable")
    ij = np.argwhere(peak)[order]
    tt = np.linspace(0.0, g.period, 65)
    families, twins = [], []
    for i, j in ij:
        twins.append(_mirror_twin(score, (int(i), int(j)), [f[0] for f in families], r / step, target))
        families.append(((int(i), int(j)), _seed_family(grid, (int(i), int(j)), r, g.period, lim, problem, surrogate, tt)))
    out: list[ShapeGuess] = []
    where: dict = {}  # (extremum, variant) -> index in out
    for k in range(max((len(f[1]) for f in families), default=0)):  # round robin over the extrema
        for (ij_f, fam), twin in zip(families, twins):
            if k < len(fam):
                fam[k].mirror_of = None if twin is None else where.get((twin[0], k))
                fam[k].symmetry = None if twin is None else twin[1]
                where[(ij_f, k)] = len(out)
                out.append(fam[k])
    for n, guess in enumerate(out):
        guess.label = f"curvature loop {n + 1}" + ("" if guess.mirror_of is None else f" = mirror of {guess.mirror_of + 1}")
    return out[:count]


#: the body's symmetries as maps of the shape: ``theta -> P theta``
SYMMETRY_MATRIX = {"negate": -np.eye(2), "swap": np.array([[0.0, 1.0], [1.0, 0.0]])}


def mirrored(guess: ShapeGuess, symmetry: str, period: float, label: str = "") -> ShapeGuess:
    """The image of a loop under a symmetry of the body (``"negate"``: ``theta -> -theta``, ``"swap"``:
    the two angles exchanged), to be sized and directed by :func:`fit_loop` (``scaled`` about its mean).

    Examples
    --------
    >>> g = mirrored(loop_guess((1.0, 0.5), (0.2, 0.2), 0.0, 1.0), "negate", 1.0)
    >>> g.theta(np.array([0.0])).round(6).tolist()
    [[-1.2, -0.5]]
    """
    P = SYMMETRY_MATRIX[symmetry]
    centre = guess.theta(np.linspace(0.0, period, 256, endpoint=False)).mean(axis=0) @ P.T

    def make(f: float) -> ShapeGuess:
        return ShapeGuess(lambda t: centre + f * (guess.theta(t) @ P.T - centre), lambda t: f * guess.dtheta(t) @ P.T,
                          label or guess.label, make)

    return make(1.0)


#: the action of the body's symmetries on the net motion (x, y, beta) of a gait: ``theta -> -theta``
#: reflects the body about its axis, ``(x, y, beta) -> (x, -y, -beta)``; exchanging the two angles
#: turns it front to back, ``(x, y, beta) -> (-x, -y, beta)`` (the table's swap symmetry)
SYMMETRY_ACTION = {"negate": np.array([1.0, -1.0, -1.0]), "swap": np.array([-1.0, -1.0, 1.0])}


def target_invariant(target: Target, symmetry: str) -> bool:
    """Whether the image under ``symmetry`` of a gait meeting ``target`` (run forwards, or backwards:
    the inverse motion) meets ``target`` too, on its constrained components, whatever the free ones.

    Only then does the mirror image of a seed lead to an equally good gait for the same target.

    Examples
    --------
    >>> target_invariant(Target(beta=0.8), "negate"), target_invariant(Target(x=1.5, y=2.0), "negate")
    (True, False)
    >>> target_invariant(Target(x=1.5, y=2.0), "swap"), target_invariant(Target(x=0.0, y=2.0, beta=0.3), "swap")
    (False, False)
    >>> target_invariant(Target(x=1.5, y=2.0, beta=0.0), "swap"), target_invariant(Target(y=2.0, beta=0.0), "negate")
    (True, True)
    """
    comps = list(target.components)
    g = np.full(3, np.nan)
    g[comps] = np.asarray(target.vector(), dtype=float)[comps]
    image = SYMMETRY_ACTION[symmetry] * g
    x, y, b = image
    c, s_ = (math.cos(b), math.sin(b)) if np.isfinite(b) else (np.nan, np.nan)

    def lin(p: float, u: float, q: float, v: float) -> float:  # p u + q v, a zero coefficient dropping a free term
        return sum(k * w for k, w in ((p, u), (q, v)) if k != 0.0)

    inverse = np.array([-lin(c, x, s_, y), lin(s_, x, -c, y), -b])  # the inverse motion: -R(-b) (x, y), -b
    for cand in (image, inverse):
        c = cand[comps]
        if np.all(np.isfinite(c)) and np.allclose(c, g[comps], rtol=1e-12, atol=1e-12):
            return True
    return False


def _mirror_twin(score: NDArray, ij, earlier: list, tol: float, target: Target):
    """``(earlier extremum, symmetry)`` when ``ij`` mirrors an earlier extremum under a symmetry of the
    disk-integral map (``"negate"``: ``theta -> -theta``; ``"swap"``: ``(theta1, theta2) -> (theta2, theta1)``)
    that leaves the target invariant (:func:`target_invariant`), or None."""
    n = score.shape[0]
    scale = max(float(score.max()), 1e-300)
    for kind, image, maps in (("negate", score[::-1, ::-1], lambda a: (n - 1 - a[0], n - 1 - a[1])),
                              ("swap", score.T, lambda a: (a[1], a[0]))):
        if np.max(np.abs(image - score)) > 1e-3 * scale or not target_invariant(target, kind):
            continue  # the body lacks this symmetry, or the target is not its own image
        m = maps(ij)
        for e in earlier:
            if math.hypot(m[0] - e[0], m[1] - e[1]) <= max(tol, 2.0):
                return e, kind
    return None


def _seed_family(grid, ij, r, T, lim, problem, surrogate, tt) -> list[ShapeGuess]:
    """The seeds around one curvature extremum ``c``, centred ``r / 2`` towards the origin: ellipses
    ``(r, 0.75 r)`` at 0, 90, 45 and 135 degrees, the circles of radius ``r`` and ``1.25 r``; then the
    circle at ``c`` (valid ones only)."""
    c = grid[ij]
    inward = c - 0.5 * r * c / max(float(np.linalg.norm(c)), 1e-12)
    shapes = [(inward, (r, 0.75 * r), k * np.pi / 4) for k in (0, 2, 1, 3)]
    shapes += [(inward, (r, r), 0.0), (inward, (1.25 * r, 1.25 * r), 0.0), (c, (r, r), 0.0)]
    out = []
    for centre, radii, angle in shapes:
        guess = loop_guess(centre, radii, angle, T)
        th = guess.theta(tt)
        if np.all(np.abs(th) <= lim) and np.all(clearance_margin(surrogate, th, problem.nlp_clearance) >= 0.0):
            out.append(guess)
    return out


def _max_filter(image: NDArray, k: int) -> NDArray:
    """The largest value in the ``(2k+1) x (2k+1)`` square around each pixel (separable; edges padded
    with -inf), like ``scipy.ndimage.maximum_filter`` without its import time.

    Examples
    --------
    >>> _max_filter(np.array([[0.0, 1.0, 0.0, 0.0, 2.0]]), 1).tolist()
    [[1.0, 1.0, 1.0, 2.0, 2.0]]
    """
    from numpy.lib.stride_tricks import sliding_window_view

    out = image
    for axis in (0, 1):
        pad = [(0, 0), (0, 0)]
        pad[axis] = (k, k)
        out = sliding_window_view(np.pad(out, pad, constant_values=-np.inf), 2 * k + 1, axis=axis).max(axis=-1)
    return out


class _DiskSums:
    """``scipy.signal.fftconvolve(image, kernel, mode="same")`` of fixed images with many kernels
    (up to ``size`` wide): each image's transform is computed once (and scipy.signal, slow to
    import, is not needed)."""

    def __init__(self, images: list[NDArray], size: int) -> None:
        self.shapes = [im.shape for im in images]
        self.s = [[fft.next_fast_len(n + size - 1, real=True) for n in im.shape] for im in images]
        self.F = [fft.rfft2(im, s) for im, s in zip(images, self.s)]

    def __call__(self, kernel: NDArray) -> list[NDArray]:
        i0, j0 = ((k - 1) // 2 for k in kernel.shape)
        out = []
        for F, s, (n0, n1) in zip(self.F, self.s, self.shapes):
            full = fft.irfft2(F * fft.rfft2(kernel, s), s)
            out.append(full[i0 : i0 + n0, j0 : j0 + n1])
        return out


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

    The first are the :func:`curvature_loops` (deterministic; possibly marked ``mirror_of``); the
    others, drawn at random: closed loops without a start shape are elliptic loops centred at valid shapes drawn with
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
    out = curvature_loops(problem, surrogate, starts)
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
