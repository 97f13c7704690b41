"""Multistart: reproducible parallel starts, distinct minima, and an infeasible target fails cleanly."""

from __future__ import annotations

import math
import os
import pickle
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import gaitopt.cli.solve
from gaitopt.cli import main
from gaitopt.optimal.multistart import solve_problem


def test_rotate_pi4_multistart_meets_target_with_bem(coarse_surrogate, shipped, swimmer):
    p = shipped("rotate_pi4")
    lines = []
    sol = solve_problem(p, coarse_surrogate, starts=4, workers=2, progress=lines.append)
    assert sol.success, sol.status
    # 4 seeds: two curvature loops and their mirror images (skipped: the body is symmetric); then
    # the mirror image of the best start
    assert len(sol.starts) == 3 and len(lines) == 4  # one line per solved start + summary
    assert all("it, J =" in line for line in lines[:3])
    assert sol.starts[2]["label"].startswith("mirror image of start")
    assert "2 seeds skipped as mirror images" in lines[3]
    assert 1 <= len(sol.local_minima) <= 2 and sol.local_minima[0]["objective"] == pytest.approx(sol.objective)
    assert sol.achieved_nlp[2] == pytest.approx(math.pi / 4, abs=1e-8)
    assert sol.achieved_surrogate[2] == pytest.approx(math.pi / 4, abs=1e-4)
    sol.verify()
    assert sol.errors["rotation_error"] < 1e-3 and sol.passed
    # the collocation constraints hold on the surrogate at every point of the NLP
    tr = sol.trajectory
    th = tr.Z[:, :, 0:2].reshape(-1, 2)
    assert np.min(coarse_surrogate.distances(th)) >= swimmer.clearance - 1e-6
    assert np.max(np.abs(th)) <= p.gait.theta_max + 1e-9
    # closed loop and the path objective agrees with the fine-grid evaluation of the same gait
    assert np.allclose(tr.theta(np.array([0.0])), tr.theta(np.array([tr.T])), atol=1e-8)
    assert sol.costs["path"] == pytest.approx(sol.objective, rel=2e-3)


def test_infeasible_target_fails_cleanly(coarse_surrogate, tmp_path, monkeypatch, capsys):
    path = tmp_path / "far.toml"
    path.write_text(
        '[swimmer]\nhydrodynamics = "decoupled"\n[gait]\nintervals = 20\ntheta_max = 0.1\n[target]\nbeta = 1.0\n'
        "[solver]\nstarts = 1\nmax_iter = 150\n"
    )
    monkeypatch.setattr(gaitopt.cli.solve, "surrogate_for", lambda swimmer: coarse_surrogate)
    out = tmp_path / "out"
    code = main(["solve", str(path), "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1
    assert len(err) == 1 and err[0].startswith("gaitopt: far: no start converged: ")
    status = err[0].split(": ")[3]
    assert status in ("Infeasible_Problem_Detected", "Maximum_Iterations_Exceeded", "Restoration_Failed")
    assert not out.exists()



# -- the worker pool: Ctrl-C and a killed parent ---------------------------------------------------
_SCRIPT = """
import pickle, sys
from gaitopt.optimal.multistart import solve_problem
problem, surrogate = pickle.load(open(sys.argv[1], "rb"))
try:
    solve_problem(problem, surrogate, starts=400, workers=2, progress=lambda line: print(line, flush=True))
except KeyboardInterrupt:
    print("interrupted", flush=True)
    sys.exit(130)
"""


def _children(pid: int) -> list[int]:
    with open(f"/proc/{pid}/task/{pid}/children") as f:
        return [int(c) for c in f.read().split()]


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(") ")[-1][0] != "Z"  # a zombie has finished
    except FileNotFoundError:
        return False


@pytest.fixture
def multistart_process(shipped, coarse_surrogate, tmp_path):
    """A subprocess (own session) running a long multistart on 2 workers, once its first start is reported."""
    if not os.path.exists(f"/proc/{os.getpid()}/task/{os.getpid()}/children"):
        pytest.skip("needs Linux /proc to find the worker processes")
    data = tmp_path / "job.pkl"
    data.write_bytes(pickle.dumps((shipped("rotate_pi4"), coarse_surrogate)))
    proc = subprocess.Popen([sys.executable, "-c", _SCRIPT, str(data)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    first = proc.stdout.readline()
    assert first.startswith("start "), first + proc.stderr.read()
    workers = _children(proc.pid)
    yield proc, workers
    if proc.poll() is None:
        proc.kill()
    proc.wait()


def test_workers_die_with_a_killed_parent(multistart_process):
    proc, workers = multistart_process
    assert len(workers) == 2 and all(_alive(w) for w in workers)
    proc.kill()  # SIGKILL: the parent cannot clean up
    proc.wait()
    deadline = time.monotonic() + 10.0
    while any(_alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(_alive(w) for w in workers)


def test_ctrl_c_stops_cleanly_without_worker_tracebacks(multistart_process):
    proc, workers = multistart_process
    os.killpg(proc.pid, signal.SIGINT)  # as Ctrl-C in a terminal: the whole process group
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 130 and out.rstrip().endswith("interrupted")
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert not any(_alive(w) for w in workers)


def _ellipse(centre, radii, n=160, phase=0.0, direction=1.0):
    t = phase + direction * np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    return np.c_[centre[0] + radii[0] * np.cos(t), centre[1] + radii[1] * np.sin(t)]


def test_same_loop_shifted_reversed_or_mirrored_is_one_minimum_and_another_loop_is_not():
    from gaitopt.optimal.multistart import group_loops, same_loop

    a = _ellipse((1.0, -0.4), (0.5, 0.25))
    shifted = _ellipse((1.0, -0.4), (0.5, 0.25), phase=0.37)  # a phase between the samples
    reversed_ = _ellipse((1.0, -0.4), (0.5, 0.25), phase=1.1, direction=-1.0)
    negated = -_ellipse((1.0, -0.4), (0.5, 0.25), phase=2.0)
    swapped = _ellipse((1.0, -0.4), (0.5, 0.25), phase=0.9)[:, ::-1]
    other = _ellipse((1.0, -0.4), (0.5, 0.28))  # 0.03 rad fatter: another loop
    assert same_loop(a, shifted, 1e-2) == "same" and same_loop(a, reversed_, 1e-2) == "same"
    assert same_loop(a, negated, 1e-2) == "negate" and same_loop(a, swapped, 1e-2) == "swap"
    assert same_loop(a, other, 1e-2) is None
    cost = 0.2288
    loops = [(cost, a), (cost * (1 + 3e-8), shifted), (cost, reversed_), (cost * (1 - 3e-8), negated),
             (cost, swapped), (cost, other), (1.5 * cost, a.copy())]
    assert group_loops(loops) == [[0, 1, 2, 3, 4], [5], [6]]  # equal loops of another cost are another minimum
