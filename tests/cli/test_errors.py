"""The CLI's error policy (docs/errors.md): output locations checked before any computation, one
line and status 130 on Ctrl-C (start-up included), bounded one-line messages for huge or deeply
nested input, problem names that stay below results/, and a solve killed during its export that
leaves one complete output set."""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import gaitopt.cli.compare
import gaitopt.cli.connection
import gaitopt.cli.inspect
import gaitopt.cli.reproduce
import gaitopt.cli.solve
import gaitopt.cli.sweep
import gaitopt.cli.table
import gaitopt.cli.track
from gaitopt.cli import main
from gaitopt.errors import MAX_MESSAGE

ROOT = Path(__file__).resolve().parents[2]
TINY = """
name = "tiny"
[swimmer]
hydrodynamics = "decoupled"
[gait]
intervals = 16
[target]
beta = "{beta}"
[solver]
starts = 1
[verify]
samples = 33
"""


def run(argv, capsys):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def one_line_error(err: str) -> str:
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err.strip()


# -- item 2: output locations are checked before anything is computed ---------------------------


def never(*args, **kwargs):
    raise AssertionError("computed before the output location was checked")


COMMANDS = {  # argv before --out, the function that would start the computation
    "solve": (["solve", ROOT / "problems/rotate_pi4.toml"], (gaitopt.cli.solve, "surrogate_for")),
    "compare": (["compare", ROOT / "problems/rotate_pi4.toml"], (gaitopt.cli.compare, "compare_problem")),
    "sweep": (["sweep", ROOT / "problems/rotate_pi4.toml", "--set", "target.beta=0.5,0.6"], (gaitopt.cli.sweep, "surrogate_for")),
    "track": (["track", ROOT / "problems/track_circle.toml"], (gaitopt.cli.track, "solve_track")),
    "track --sweep": (["track", ROOT / "problems/track_circle.toml", "--sweep", "1"], (gaitopt.cli.track, "problem_surrogate")),
    "inspect": (["inspect", "rotate", "--beta", "0.5"], (gaitopt.cli.inspect, "surrogate_for")),
    "reproduce": (["reproduce", "--quick"], (gaitopt.cli.reproduce, "run_report")),
    "table check": (["table", "check", "--links", "3"], (gaitopt.cli.table, "get_table")),
}
BAD_OUT = {
    "existing file": (lambda d: d / "file.txt", "an existing file"),
    "below a file": (lambda d: d / "file.txt" / "out", "is a file, so no folder"),
    "proc": (lambda d: "/proc/gaitopt_test_out", "cannot write in '/proc'"),
}


@pytest.mark.parametrize("bad", BAD_OUT)
@pytest.mark.parametrize("command", COMMANDS)
def test_bad_output_location_is_one_line_before_computing(command, bad, tmp_path, monkeypatch, capsys):
    argv, (module, name) = COMMANDS[command]
    monkeypatch.setattr(module, name, never)
    (tmp_path / "file.txt").write_text("x")
    where, fragment = BAD_OUT[bad]
    rc, out, err = run([*argv, "--out", where(tmp_path)], capsys)
    assert rc == 2
    msg = one_line_error(err)
    assert msg.startswith("gaitopt: error: --out ") and fragment in msg
    assert sorted(os.listdir(tmp_path)) == ["file.txt"]


def test_table_build_out_checked_before_building(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(gaitopt.cli.table, "build_table", never)
    (tmp_path / "file.txt").write_text("x")
    rc, _, err = run(["table", "build", "--out", tmp_path / "file.txt" / "t.npz"], capsys)
    assert rc == 2 and "--out" in one_line_error(err)


# -- item 3: Ctrl-C --------------------------------------------------------------------------------

STARTUP = """
import importlib.abc, os, signal, sys
class Interrupt(importlib.abc.MetaPathFinder):  # Ctrl-C while the module sys.argv[1] loads
    def find_spec(self, name, path, target=None):
        if name == sys.argv[1]:
            os.kill(os.getpid(), signal.SIGINT)
        return None
sys.meta_path.insert(0, Interrupt())
from gaitopt.cli import main
sys.exit(main(sys.argv[2:]))
"""


@pytest.mark.parametrize("module, argv", [
    ("gaitopt.physics.swimmer", ["--help"]),  # while gaitopt.cli itself loads (numpy, scipy)
    ("gaitopt.cli.solve", ["solve", "--help"]),  # while a command's module loads (CasADi)
])
def test_ctrl_c_during_start_up_is_one_line_and_130(module, argv):
    res = subprocess.run([sys.executable, "-c", STARTUP, module, *argv], capture_output=True, text=True, timeout=120)
    assert (res.returncode, res.stderr, res.stdout) == (130, "gaitopt: interrupted\n", "")


def interrupted(*args, **kwargs):
    os.kill(os.getpid(), signal.SIGINT)
    time.sleep(30)


def swallowed_then_raised(*args, **kwargs):  # a library that turns the interrupt into its own error
    try:
        interrupted()
    except KeyboardInterrupt:
        raise RuntimeError("solver: user interrupt") from None


def swallowed(*args, **kwargs):  # ... or that swallows it and returns
    try:
        interrupted()
    except KeyboardInterrupt:
        return 0


@pytest.mark.parametrize("run_command", [interrupted, swallowed_then_raised, swallowed])
def test_ctrl_c_during_a_command_is_one_line_and_130(run_command, monkeypatch, capsys):
    monkeypatch.setattr(gaitopt.cli.connection, "run", run_command)
    rc, out, err = run(["connection", "--theta", "0", "0"], capsys)
    assert rc == 130 and err == "gaitopt: interrupted\n"
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored after the command


#: ``gaitopt solve PROBLEM OUT`` with the surrogate of the table file TABLE (the ``tiny`` table)
SOLVE = """
import sys
import gaitopt.cli.solve
from gaitopt.surrogate.table import Table
surrogate = Table.load(sys.argv[3]).surrogate()
gaitopt.cli.solve.surrogate_for = lambda swimmer: surrogate
from gaitopt.cli import main
sys.exit(main(["solve", sys.argv[1], "--out", sys.argv[2], "--workers", "1"]))
"""


@pytest.fixture(scope="module")
def tiny_file(tiny, tmp_path_factory) -> Path:
    """The ``tiny`` table as a file, for the surrogate of solves in subprocesses."""
    return tiny.save(tmp_path_factory.mktemp("table") / "tiny.npz")


def test_ctrl_c_during_a_real_solve(tmp_path, tiny_file):
    f = tmp_path / "p.toml"
    f.write_text(TINY.format(beta="pi/4").replace("starts = 1", "starts = 50"))
    proc = subprocess.Popen([sys.executable, "-c", SOLVE, str(f), str(tmp_path / "out"), str(tiny_file)],
                            stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        first = proc.stdout.readline()  # "tiny: ... table loaded": the solve starts now
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert "table loaded" in first
    assert proc.returncode == 130 and err.endswith("gaitopt: interrupted\n") and "Traceback" not in err, err[-3000:]
    out_dir = tmp_path / "out"
    # interrupted before the swap: nothing; after it (a fast tiny solve): the one complete new set
    assert not out_dir.exists() or {"gait.csv", "gait.json", "gait.npz"} <= {q.name for q in out_dir.iterdir()}
    assert not [q for q in tmp_path.iterdir() if q.name not in {"p.toml", "out"}], "staging folder left behind"


# -- item 8: bounded messages, problem names -------------------------------------------------------


@pytest.mark.parametrize("text, fragment", [
    ("[target]\nbeta = [" + ", ".join(["0"] * 50000) + "]\n", "target.beta = [0, 0, 0, 0, 0, 0, ...] (50000 items)"),
    ("[target]\nbeta = " + "[" * 100000 + "]" * 100000 + "\n", "nested too deeply"),
    ("[target]\nbeta = 1\n[gait]\nperiod = " + "[" * 200 + "1" + "]" * 200 + "\n", "gait.period = [[[[...]]]]"),
    ("x" * 200000 + " = 1\n[target]\nbeta = 1\n", "unknown key"),
])
def test_huge_or_deep_values_give_a_bounded_line(text, fragment, tmp_path, capsys):
    f = tmp_path / "p.toml"
    f.write_text(text)
    rc, _, err = run(["solve", f, "--out", tmp_path / "out"], capsys)
    msg = one_line_error(err)
    assert rc == 2 and fragment in msg and len(msg) <= MAX_MESSAGE + len("gaitopt: error: ")


@pytest.mark.parametrize("name", ["..", ".", "../escape", "/tmp/abs", "a/b", "a\\\\b", ".hidden", "", "x" * 101])
@pytest.mark.parametrize("kind", ["solve", "track"])
def test_problem_name_cannot_leave_results(name, kind, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    if kind == "solve":
        text = f'name = "{name}"\n' + TINY.replace('name = "tiny"\n', "").format(beta="pi/4")
    else:
        text = f'name = "{name}"\n' + "\n".join((ROOT / "problems/track_circle.toml").read_text().splitlines()[4:])
    (tmp_path / "p.toml").write_text(text)
    monkeypatch.setattr(gaitopt.cli.solve, "surrogate_for", never)
    monkeypatch.setattr(gaitopt.cli.track, "solve_track", never)
    rc, _, err = run([kind, "p.toml"], capsys)
    assert rc == 2 and "name = " in one_line_error(err) and "gaitopt-out/<name>" in err
    assert os.listdir(tmp_path) == ["p.toml"]


def test_header_only_csv_is_clear_and_quiet(tmp_path):
    f = tmp_path / "g.csv"
    f.write_text("t,theta1,theta2\n")
    res = subprocess.run([sys.executable, "-W", "default", "-m", "gaitopt", "simulate", str(f)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and res.stderr.count("\n") == 1 and "Warning" not in res.stderr
    assert "no data rows below the header" in res.stderr


# -- item 1: a solve killed during its export leaves one complete set --------------------------------

KILL_DURING_EXPORT = """
import os, signal
import scipy.io
scipy.io.savemat = lambda *a, **k: os.kill(os.getpid(), signal.SIGKILL)  # gait.mat: after csv, json, npz
""" + SOLVE


def digests(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir())}


def test_solve_killed_during_export_leaves_the_previous_set(tmp_path, tiny, tiny_file, monkeypatch, capsys):
    out = tmp_path / "out"
    (tmp_path / "old.toml").write_text(TINY.format(beta="pi/4"))
    (tmp_path / "new.toml").write_text(TINY.format(beta="pi/5"))
    surrogate = tiny.surrogate()
    monkeypatch.setattr(gaitopt.cli.solve, "surrogate_for", lambda swimmer: surrogate)
    assert main(["solve", str(tmp_path / "old.toml"), "--out", str(out), "--workers", "1"]) in (0, 3)
    old = digests(out)
    assert sorted(old) == ["gait.csv", "gait.json", "gait.mat", "gait.npz", "gait.png", "ipopt.log"]
    res = subprocess.run([sys.executable, "-c", KILL_DURING_EXPORT, str(tmp_path / "new.toml"), str(out), str(tiny_file)],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == -signal.SIGKILL, res.stderr[-2000:]
    assert "summary" not in res.stderr and "wrote" not in res.stdout  # killed before the set was complete
    assert digests(out) == old  # exactly the previous complete set, nothing of the new one
    # the next solve replaces it with a complete new set and removes the killed run's staging folder
    assert main(["solve", str(tmp_path / "new.toml"), "--out", str(out), "--workers", "1"]) in (0, 3)
    new = digests(out)
    assert sorted(new) == sorted(old) and new["gait.csv"] != old["gait.csv"]
    assert sorted(os.listdir(tmp_path)) == ["new.toml", "old.toml", "out"]
    capsys.readouterr()
