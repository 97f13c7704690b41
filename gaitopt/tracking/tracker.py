"""The optimal-control tracker: receding-horizon direct collocation on the surrogate.

Direct collocation of ``(theta, theta', x, y, beta)`` with control ``theta''``, minimising effort
plus the squared distance of the body's centroid to the desired point at the same time, with
clearance and box constraints, over receding-horizon windows of a few gait cycles (or the whole
path), open loop on the surrogate or closed loop on the BEM (``feedback``); warm-started from the
adiabatic plan (:mod:`gaitopt.tracking.family`).
"""

from __future__ import annotations

import shutil
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from gaitopt.optimal.collocation import Constraints, DirectCollocation, reconstruction_rhs
from gaitopt.physics import se2
from gaitopt.physics.motion import ShapePath
from gaitopt.physics.swimmer import Swimmer
from gaitopt.tracking.family import DEFAULT_BOX, AdiabaticPlan
from gaitopt.tracking.metrics import simulate_piecewise
from gaitopt.tracking.paths import DesiredPath


@dataclass
class TrackerOptions:
    """Options of the optimal tracker (problem file ``[track.optimal]``)."""

    horizon_cycles: float = 3.0
    """Window length in (mean) gait periods of the plan; 0: the whole path in one problem."""
    step_cycles: float = 1.0
    """Periods committed per window (the next window starts there)."""
    intervals_per_cycle: int = 12
    """Collocation intervals per gait period."""
    degree: int = 3
    """Degree of the collocation polynomials (Legendre points)."""
    weight: float = 0.3
    """Weight of the tracking term ``int |c(t) - r(t)|^2 dt`` against the effort ``int |theta'|^2 dt``."""
    smooth: float = 0.0
    """Weight of ``int |theta''|^2 dt`` (smoother shape changes)."""
    box: float = DEFAULT_BOX
    """Shape box ``|theta_i| <= box`` (radians)."""
    feedback: bool = False
    """Start each window from the pose simulated with the BEM (closed loop) instead of the surrogate's."""
    max_iter: int = 1000
    """IPOPT's iteration limit per window."""
    tol: float = 1e-6
    """IPOPT's convergence tolerance ``tol``."""
    margin: float = 0.1
    """Extra gap above the swimmer's clearance that the tracker keeps between links."""
    mu_strategy: str = "monotone"
    """IPOPT's barrier strategy of the first try (a failed window is retried with the other)."""
    check_points: int = 8
    """Extra shapes inside each interval where the clearance is imposed too."""
    ipopt: dict[str, str | int | float] = field(default_factory=dict)
    """Any further IPOPT options (table ``[track.optimal.ipopt]``), passed through as given and applied
    last, so they override the options above (checked when the file is loaded)."""


class CollocationTracker(DirectCollocation):
    """One window of the receding-horizon tracker: a built IPOPT solver, reused for every window.

    Direct collocation on :class:`gaitopt.optimal.collocation.DirectCollocation` (as in CasADi's
    direct_collocation.py): on each of ``n`` intervals of length ``h`` the state
    ``x = (theta1, theta2, theta1', theta2', x, y, beta)`` is the Lagrange polynomial through
    its values at ``tau_0 = 0`` and ``degree`` Legendre points, with one control ``u =
    theta''`` per interval, so the shape path is C1 and piecewise quadratic (a rate-controlled,
    C0 transcription let the shape polynomials swing into colliding shapes between the
    collocation points).  Dynamics ``theta'' = u`` and ``s' = s xi``, ``xi = -A(theta)
    theta'`` (eq. 2.11, se2 conventions), with the integrands, are one function
    (:meth:`dynamics`).  Cost (Gauss quadrature)

        J = int |theta'|^2 dt + weight int |c(t) - r(t)|^2 dt + smooth int |theta''|^2 dt

    with ``c`` the centroid and ``r`` the desired path; constraints: the box at every
    collocation point and interval end, and clearance + margin for every link pair there and at
    ``check_points`` more shapes inside each interval (the exact quadratic).  Parameters: the
    initial state (with ``free_rate`` its shape and pose only) and the desired positions at the
    collocation points.
    """

    def __init__(self, surrogate, swimmer: Swimmer, n: int, h: float, opts: TrackerOptions, log_file: str | None = None,
                 free_rate: bool = False):
        super().__init__(n, opts.degree, "legendre", h)
        self.opts = opts
        fns = surrogate.casadi()
        if "distance" not in fns:
            raise RuntimeError("the optimal tracker needs a surrogate with distance functions (from a table)")
        n, d, h = self.n, self.d, self.h
        F = self.dynamics(fns["A"], swimmer)
        Xs = ca.MX.sym("Xs", 7, n + 1)  # interval starts
        Xc = ca.MX.sym("Xc", 7, n * d)  # collocation points
        U = ca.MX.sym("U", 2, n)
        x0 = ca.MX.sym("x0", 7)
        R = ca.MX.sym("R", 2, n * d)
        Urep = ca.horzcat(*[ca.repmat(U[:, k], 1, d) for k in range(n)])  # the control holds over its interval
        fx, L = F.map(n * d)(Xc, Urep, R)
        fixed = [0, 1, 4, 5, 6] if free_rate else list(range(7))
        X = ca.horzcat(*[ca.horzcat(Xs[:, k], Xc[:, k * d : (k + 1) * d]) for k in range(n)])
        slopes, ends = self.slopes(X), self.ends(X)
        cons = Constraints()
        cons.add(Xs[fixed, 0] - x0[fixed], 0.0, 0.0)
        for k in range(n):
            cons.add(slopes[:, k * d : (k + 1) * d] - h * fx[:, k * d : (k + 1) * d], 0.0, 0.0)
            cons.add(Xs[:, k + 1] - ends[:, k], 0.0, 0.0)
        self.n_eq = len(cons)
        cons.add(self._clearance(fns["distance"], Xs, Xc, U), swimmer.clearance + opts.margin, np.inf)
        wq = ca.DM(self.quadrature_weights()).T  # B[j] h
        J = ca.dot(wq, L[0, :]) + opts.weight * ca.dot(wq, L[1, :]) + opts.smooth * h * ca.sumsqr(U)
        w = ca.vertcat(ca.reshape(Xs, -1, 1), ca.reshape(Xc, -1, 1), ca.reshape(U, -1, 1))
        p = ca.vertcat(x0, ca.reshape(R, -1, 1))
        ipopt = {"print_level": 0, "max_iter": int(opts.max_iter), "tol": float(opts.tol), "mu_strategy": opts.mu_strategy,
                 "acceptable_tol": 1e-4, "acceptable_iter": 15}
        if log_file:
            ipopt.update({"output_file": log_file, "file_print_level": 5})
        self.build_solver("tracker", {"x": w, "p": p, "f": J, "g": cons.expr()}, ipopt, opts.ipopt)
        self.lbg, self.ubg = cons.bounds()
        box = np.array([opts.box, opts.box, *[np.inf] * 5])
        lo, hi = self.state_bounds(-box, box, (n + 1) + n * d)  # interval starts, then collocation points
        self.lbx, self.ubx = np.append(lo, np.full(2 * n, -np.inf)), np.append(hi, np.full(2 * n, np.inf))

    @staticmethod
    def dynamics(fA: ca.Function, swimmer: Swimmer) -> ca.Function:
        """``F(x, u, ref) -> (xdot, L)`` at one point: the state rate and the integrands ``(|theta'|^2, |c - ref|^2)``.

        ``c`` is the body's centroid (:meth:`gaitopt.physics.swimmer.Swimmer.centroid_in_body`,
        rotated by :func:`gaitopt.physics.se2.rotate`), ``fA`` the surrogate's connection spline.
        """
        x = ca.MX.sym("x", 7)
        u = ca.MX.sym("u", 2)
        ref = ca.MX.sym("ref", 2)
        th, dth, beta = x[0:2], x[2:4], x[6]
        sdot = reconstruction_rhs(ca.vec(fA(th)), dth, beta)
        rx, ry = se2.rotate(beta, *swimmer.centroid_in_body(th[0], th[1]))  # the centroid's offset in the plane
        err = ca.vertcat(x[4] + rx, x[5] + ry) - ref
        return ca.Function("F", [x, u, ref], [ca.vertcat(dth, u, sdot), ca.vertcat(ca.sumsqr(dth), ca.sumsqr(err))],
                           ["x", "u", "ref"], ["xdot", "L"])

    def _clearance(self, fdist: ca.Function, Xs, Xc, U):
        """Pair distances at the interval ends, the collocation points and ``check_points`` shapes inside
        each interval (theta is exactly quadratic there), as one column."""
        sub = (np.arange(self.opts.check_points) + 0.5) / self.opts.check_points * self.h
        extra = [Xs[0:2, k] + Xs[2:4, k] * si + 0.5 * U[:, k] * si**2 for k in range(self.n) for si in sub]
        shapes = ca.horzcat(Xs[0:2, 1:], Xc[0:2, :], *extra)
        return ca.reshape(fdist.map(shapes.shape[1])(shapes), -1, 1)

    def pack(self, Xs: NDArray, Xc: NDArray, U: NDArray) -> NDArray:
        """The NLP vector of interval starts (7, n+1), collocation points (7, n d) and controls (2, n)."""
        return np.concatenate([Xs.ravel(order="F"), Xc.ravel(order="F"), U.ravel(order="F")])

    def unpack(self, w: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        """Inverse of :meth:`pack`."""
        a = 7 * (self.n + 1)
        b = a + 7 * self.n * self.d
        return (w[:a].reshape((7, self.n + 1), order="F"), w[a:b].reshape((7, self.n * self.d), order="F"),
                w[b:].reshape((2, self.n), order="F"))

    def solve(self, x0: NDArray, ref: NDArray, guess: tuple[NDArray, NDArray, NDArray]) -> dict:
        """Solve one window from state ``x0`` with desired centroid ``ref`` (2, n d)."""
        p = np.concatenate([x0, ref.ravel(order="F")])
        t0 = time.perf_counter()
        res = self.solve_nlp({"x0": self.pack(*guess), "p": p, "lbx": self.lbx, "ubx": self.ubx, "lbg": self.lbg,
                              "ubg": self.ubg}, capture=False)
        Xs, Xc, U = self.unpack(res["x"])
        g, ne = res["g"], self.n_eq
        viol = float(max(np.max(np.abs(g[:ne])), np.max(np.maximum(self.lbg[ne:] - g[ne:], 0.0), initial=0.0)))
        return {"Xs": Xs, "Xc": Xc, "U": U, "f": res["f"], "status": res["status"], "success": res["stats_success"],
                "iterations": res["iterations"], "violation": viol, "seconds": time.perf_counter() - t0}


@dataclass
class PiecewiseQuadraticShape:
    """The tracker's shape path: ``theta = th_k + th'_k s + u_k s^2 / 2`` on interval k (C1)."""

    t0: NDArray  # interval start times (n,)
    h: float
    th: NDArray  # (n, 2)
    dth: NDArray  # (n, 2)
    u: NDArray  # (n, 2)

    def _k(self, t):
        t = np.asarray(t, dtype=float)
        k = np.clip(np.floor((t - self.t0[0]) / self.h + 1e-12).astype(int), 0, self.t0.size - 1)
        return k, (t - self.t0[k])[..., None]

    def theta(self, t: ArrayLike) -> NDArray:
        k, s = self._k(t)
        return self.th[k] + self.dth[k] * s + 0.5 * self.u[k] * s**2

    def dtheta(self, t: ArrayLike) -> NDArray:
        k, s = self._k(t)
        return self.dth[k] + self.u[k] * s

    def shape_path(self) -> ShapePath:
        """The path for the integrators: vectorised, ``theta''`` jumping at the interval starts."""
        return ShapePath(self.theta, self.dtheta, vectorized=True, breaks=np.asarray(self.t0, dtype=float))


def _extended_position(path: DesiredPath, t: NDArray) -> NDArray:
    """``r(t)``, continued past the end along the final tangent at the final speed."""
    t = np.asarray(t, dtype=float)
    T = path.duration
    out = path.position(np.minimum(t, T))
    late = t > T
    if np.any(late):
        out[late] = path.position(T) + (t[late] - T)[:, None] * path.velocity(T)
    return out


def _schedule(duration: float, plan: AdiabaticPlan, opts: TrackerOptions) -> tuple[int, float, int, int, list[int]]:
    """The grid and the windows: ``N`` intervals of length ``h``, ``nw`` per window, ``nc`` committed, window starts."""
    period = duration / max(plan.cycles(), 1e-9)
    h0 = period / opts.intervals_per_cycle
    N = max(1, int(round(duration / h0)))
    h = duration / N
    nw = N if opts.horizon_cycles <= 0 else max(1, min(N, int(round(opts.horizon_cycles * opts.intervals_per_cycle))))
    nc = max(1, min(nw, int(round(opts.step_cycles * opts.intervals_per_cycle))))
    starts = [0]
    while starts[-1] + nw < N:
        starts.append(starts[-1] + nc)
    return N, h, nw, nc, starts


class _Horizon:
    """The receding-horizon state: the built window solvers, IPOPT's log file, and the stored shape,
    rate and theta'' per interval (the plan's, then replaced window by window by the solutions)."""

    def __init__(self, path: DesiredPath, surrogate, swimmer: Swimmer, plan: AdiabaticPlan, opts: TrackerOptions,
                 h: float, nw: int, n_pad: int, ipopt_log: bool) -> None:
        self.surrogate, self.swimmer, self.opts, self.h, self.nw = surrogate, swimmer, opts, h, nw
        self.d = int(opts.degree)
        self.tmpdir = tempfile.mkdtemp(prefix="gaitopt-track-") if ipopt_log else None
        self.tmp = Path(self.tmpdir) / "ipopt.log" if self.tmpdir else None
        self.solvers: dict[tuple[bool, str], CollocationTracker] = {}
        self.log_pos, self.log_text = 0, []
        tau = self.solver(True, opts.mu_strategy).colloc.tau
        self.tk = h * np.arange(n_pad + 1)
        self.tc = (self.tk[:-1, None] + h * tau[None, 1:]).ravel()
        self.ref_all = _extended_position(path, self.tc).T
        # each window's guess is the stored shape path simulated with the surrogate from the window's
        # start state, so the guess follows the dynamics (moving the adiabatic poses onto the desired
        # path instead converged to far worse local minima)
        self.Gth, self.Gdth = plan.theta(self.tk), plan.dtheta(self.tk)
        self.GU = np.diff(self.Gdth, axis=0) / h

    def solver(self, free_rate: bool, mu: str) -> CollocationTracker:
        """Built on first use: the first window leaves the initial rate free; a retry switches mu."""
        if (free_rate, mu) not in self.solvers:
            o = TrackerOptions(**{**self.opts.__dict__, "mu_strategy": mu})
            self.solvers[(free_rate, mu)] = CollocationTracker(self.surrogate, self.swimmer, self.nw, self.h, o,
                                                               log_file=None if self.tmp is None else str(self.tmp),
                                                               free_rate=free_rate)
            self.log_pos = 0
        return self.solvers[(free_rate, mu)]

    def segment(self, k0: int, k1: int) -> PiecewiseQuadraticShape:
        """The stored shape path on intervals ``k0 .. k1 - 1``."""
        return PiecewiseQuadraticShape(self.tk[k0:k1], self.h, self.Gth[k0:k1], self.Gdth[k0:k1], self.GU[k0:k1])

    def guess(self, x0: NDArray, k0: int) -> tuple[NDArray, NDArray, NDArray]:
        """The window's start guess (Xs, Xc, U) from state ``x0``."""
        nw, d, tk, h = self.nw, self.d, self.tk, self.h
        th, dth, U = self.Gth[k0 : k0 + nw].copy(), self.Gdth[k0 : k0 + nw].copy(), self.GU[k0 : k0 + nw].copy()
        th[0], dth[0] = x0[0:2], x0[2:4]
        seg = PiecewiseQuadraticShape(tk[k0 : k0 + nw], h, th, dth, U)
        tw, tcw = tk[k0 : k0 + nw + 1], self.tc[k0 * d : (k0 + nw) * d]
        tt = np.unique(np.concatenate([tw, tcw]))
        # the initial guess on the cheap surrogate: scipy's DOP853 (the Magnus quadrature saves
        # connection evaluations, which cost nothing here, and stalls on the spline's kinks)
        poses = simulate_piecewise(self.surrogate, tt, seg.shape_path(), tw[1:-1], x0[4:7], rtol=1e-8, method="DOP853")
        at = poses[np.searchsorted(tt, tw)], poses[np.searchsorted(tt, tcw)]
        Xs = np.vstack([seg.theta(tw).T, seg.dtheta(tw).T, at[0].T])
        Xc = np.vstack([seg.theta(tcw).T, seg.dtheta(tcw).T, at[1].T])
        return Xs, Xc, U.T

    def solve(self, w_i: int, n_windows: int, k0: int, x0: NDArray) -> tuple[dict, list[dict]]:
        """Solve window ``w_i`` (a failed window is retried with IPOPT's other barrier strategy) and
        store its solution; the kept result and all tries."""
        guess = self.guess(x0, k0)
        tries = []
        for mu in dict.fromkeys([self.opts.mu_strategy, "adaptive", "monotone"]):
            res = self.solver(w_i == 0, mu).solve(x0, self.ref_all[:, k0 * self.d : (k0 + self.nw) * self.d], guess)
            res["mu_strategy"] = mu
            tries.append(res)
            if self.tmp is not None and self.tmp.exists():  # IPOPT appends to (or rewrites) its file on each solve
                text = self.tmp.read_text()
                new = text[self.log_pos:] if len(text) >= self.log_pos else text
                self.log_pos = len(text)
                self.log_text.append(f"===== window {w_i + 1}/{n_windows} (intervals {k0}..{k0 + self.nw}), "
                                     f"mu_strategy {mu} =====\n" + new)
            if res["success"]:
                break
        ok = [r for r in tries if r["success"]]
        res = min(ok, key=lambda r: r["f"]) if ok else min(tries, key=lambda r: (r["violation"], r["f"]))
        Xs, nw = res["Xs"], self.nw
        self.Gth[k0 : k0 + nw + 1], self.Gdth[k0 : k0 + nw + 1], self.GU[k0 : k0 + nw] = Xs[0:2].T, Xs[2:4].T, res["U"].T
        return res, tries

    def close(self) -> None:
        if self.tmpdir:
            shutil.rmtree(self.tmpdir, ignore_errors=True)


def _window_line(w_i: int, n_windows: int, res: dict, tries: list[dict]) -> str:
    return (f"  optimal window {w_i + 1}/{n_windows}: {res['status']}, {res['iterations']} it, "
            f"f = {res['f']:.6g}, violation {res['violation']:.1e}, {sum(r['seconds'] for r in tries):.2f} s"
            + (f" ({len(tries)} tries, kept mu_strategy {res['mu_strategy']})" if len(tries) > 1 else ""))


def track_optimal(
    path: DesiredPath, surrogate, swimmer: Swimmer, plan: AdiabaticPlan, opts: TrackerOptions, bem=None,
    rtol: float = 1e-8, log: Callable[[str], None] | None = None, ipopt_log: bool = False,
) -> dict:
    """Receding-horizon collocation tracker (:class:`CollocationTracker`), warm-started from the
    adiabatic plan.

    The grid has ``intervals_per_cycle`` intervals per (mean) gait period of the plan.  Windows
    of ``horizon_cycles`` periods (0: the whole path in one problem) start every
    ``step_cycles`` periods and commit that much; the last commits the rest (the desired path
    is continued along its final tangent past the end).  The first window starts from the
    adiabatic method's pose and shape (``plan.start``, ``theta(0)``; the rate is free); each
    next one from the committed state (shape and rate continuous): its pose predicted by the
    surrogate, or with ``opts.feedback`` simulated with ``bem`` (closed loop).  Each window's guess is the stored shape path (the plan, then the
    previous windows' solutions) simulated with the surrogate from the window's start; a window
    that fails is retried with IPOPT's other barrier strategy.  Returns the committed shape
    path and the per-window solver reports.
    """
    N, h, nw, nc, starts = _schedule(path.duration, plan, opts)
    hz = _Horizon(path, surrogate, swimmer, plan, opts, h, nw, starts[-1] + nw, ipopt_log)
    x0 = np.concatenate([hz.Gth[0], hz.Gdth[0], plan.start])
    try:
        windows = []
        s_actual = np.asarray(plan.start, dtype=float)
        done = 0
        for w_i, k0 in enumerate(starts):
            last = w_i == len(starts) - 1
            res, tries = hz.solve(w_i, len(starts), k0, x0)
            commit = (N - k0) if last else nc
            windows.append({k: res[k] for k in ("status", "success", "iterations", "f", "violation", "seconds", "mu_strategy")}
                           | {"start": k0, "committed": commit, "tries": len(tries),
                              "iterations_all_tries": sum(r["iterations"] for r in tries)})
            if log:
                log(_window_line(w_i, len(starts), res, tries))
            k1 = k0 + commit
            x0 = res["Xs"][:, commit].copy()
            if opts.feedback and not last and bem is not None:
                tt = np.linspace(hz.tk[k0], hz.tk[k1], 8 * commit + 1)
                s_actual = simulate_piecewise(bem, tt, hz.segment(k0, k1).shape_path(), hz.tk[k0 + 1 : k1], s_actual, rtol=rtol)[-1]
                x0[4:7] = s_actual
            done = k1
            if last:
                break
    finally:
        hz.close()
    if done != N:  # the last window commits the rest
        raise RuntimeError(f"tracker committed {done} of {N} intervals")
    shape = PiecewiseQuadraticShape(hz.tk[:N], h, hz.Gth[:N].copy(), hz.Gdth[:N].copy(), hz.GU[:N].copy())
    return {"shape": shape, "windows": windows, "intervals": N, "h": h, "window_intervals": nw, "step_intervals": nc,
            "ipopt_log": "".join(hz.log_text)}
