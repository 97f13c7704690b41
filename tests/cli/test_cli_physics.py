"""The physics commands `gaitopt connection` and `gaitopt simulate`: output schema, agreement with
the API, and one-line errors (exit 2, no traceback) for bad input."""

import json

import numpy as np
import pytest

from gaitopt import Swimmer
from gaitopt.cli import main
from gaitopt.physics.motion import simulate


def run(argv, capsys):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def write_loop_csv(path, n=33, columns=("t", "theta1", "theta2")):
    """Samples of the paper's loop (4.6), first and last shape equal (closed)."""
    t = np.linspace(0.0, 2.0 * np.pi, n)
    data = {"t": t, "theta1": -1.5 + 0.46 * np.cos(t), "theta2": 1.5 - 0.46 * np.sin(t), "speed": np.ones(n)}
    rows = [",".join(columns)] + [",".join(repr(float(data[c][k])) for c in columns) for k in range(n)]
    path.write_text("\n".join(rows) + "\n")
    return t, np.c_[data["theta1"], data["theta2"]]


# -- connection -------------------------------------------------------------------------------


@pytest.mark.parametrize("links,decoupled", [(3, False), (3, True), (2, False)])
def test_connection_json_schema_and_values(links, decoupled, capsys):
    argv = ["connection", "--links", links, "--theta", "-1.5", "1.5", "--json"] + (["--decoupled"] if decoupled else [])
    rc, out, err = run(argv, capsys)
    assert rc == 0 and err == ""
    d = json.loads(out)
    assert {"A", "curvature"} <= set(d)
    A, g = np.array(d["A"]), np.array(d["curvature"])
    assert A.shape == (3, 2) and g.shape == (3,)
    assert all(isinstance(v, float) for row in d["A"] for v in row)
    sw = Swimmer(links=links, hydrodynamics="decoupled" if decoupled else "coupled")
    np.testing.assert_allclose(A, sw.connection((-1.5, 1.5)), rtol=1e-12)
    np.testing.assert_allclose(g, sw.curvature((-1.5, 1.5)), rtol=1e-12)


def test_connection_text_output(capsys):
    rc, out, err = run(["connection", "--theta", "0.2", "-0.3", "--decoupled"], capsys)
    assert rc == 0 and "curvature" in out and err == ""


# -- simulate ---------------------------------------------------------------------------------


def test_simulate_json_matches_api(tmp_path, capsys):
    f = tmp_path / "gait.csv"
    # columns in another order plus an ignored one
    t, th = write_loop_csv(f, columns=("theta2", "speed", "t", "theta1"))
    rc, out, err = run(["simulate", f, "--json", "--decoupled", "--rtol", "1e-10"], capsys)
    assert rc == 0 and err == ""
    d = json.loads(out)
    pose = np.array(d["final_pose"])
    assert pose.shape == (3,)
    sw = Swimmer(hydrodynamics="decoupled")
    np.testing.assert_allclose(pose, simulate(sw, t, th)[-1], rtol=1e-9, atol=1e-9)
    assert d["closed"] is True
    assert 0.5 < pose[2] < 1.2  # loop (4.6) turns the body counterclockwise by most of a radian


def test_simulate_coupled_open_path(tmp_path, capsys):
    # the default (coupled, direct BEM) on a short open piece of the loop, to keep it quick
    f = tmp_path / "piece.csv"
    t = np.linspace(0.0, 1.0, 5)
    th = np.c_[-1.5 + 0.46 * np.cos(t), 1.5 - 0.46 * np.sin(t)]
    f.write_text("t,theta1,theta2\n" + "\n".join(",".join(repr(float(v)) for v in row) for row in np.c_[t, th]) + "\n")
    rc, out, err = run(["simulate", f, "--json", "--rtol", "1e-10", "--links", "3"], capsys)  # no gait.json: the body is given
    assert rc == 0 and err == ""
    d = json.loads(out)
    assert d["closed"] is False and d["swimmer"]["hydrodynamics"] == "coupled"
    np.testing.assert_allclose(d["final_pose"], simulate(Swimmer(), t, th)[-1], rtol=1e-9, atol=1e-9)


def test_simulate_two_links_option(tmp_path, capsys):
    f = tmp_path / "gait.csv"
    t, th = write_loop_csv(f, n=17)
    rc, out, _ = run(["simulate", f, "--links", "2", "--decoupled", "--json", "--rtol", "1e-10"], capsys)
    assert rc == 0
    sw = Swimmer(links=2, hydrodynamics="decoupled")
    np.testing.assert_allclose(json.loads(out)["final_pose"], simulate(sw, t, th)[-1], rtol=1e-9, atol=1e-9)


# -- bad input: one line on stderr, exit 2, no traceback, nothing on stdout --------------------


def assert_one_line_error(rc, out, err, *needles):
    assert rc == 2
    assert out == ""
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("gaitopt")
    for n in needles:
        assert n in lines[0], (n, lines[0])


def test_missing_columns(tmp_path, capsys):
    f = tmp_path / "g.csv"
    f.write_text("t,theta1,phi\n0,0,0\n1,0,0\n2,0,0\n3,0,0\n")
    assert_one_line_error(*run(["simulate", f, "--decoupled"], capsys), str(f), "theta2")


def test_non_monotonic_t(tmp_path, capsys):
    f = tmp_path / "g.csv"
    f.write_text("t,theta1,theta2\n0,0,0\n1,0.1,0\n0.5,0.2,0\n3,0,0\n4,0,0.1\n")
    assert_one_line_error(*run(["simulate", f, "--decoupled"], capsys), str(f), "t", "increasing")


def test_invalid_shape_in_gait(tmp_path, capsys):
    f = tmp_path / "g.csv"
    t = np.linspace(0, 1, 6)
    rows = ["t,theta1,theta2"] + [f"{tk},{2.3 * tk},{-2.3 * tk}" for tk in t]  # ends in an overlap of links 1, 2
    f.write_text("\n".join(rows) + "\n")
    assert_one_line_error(*run(["simulate", f, "--decoupled"], capsys), "links 1 and 2", "2.3")


def test_invalid_shape_in_connection(capsys):
    assert_one_line_error(*run(["connection", "--theta", "2.45", "0"], capsys), "links 1 and 3", "2.45")


def test_non_numeric_csv(tmp_path, capsys):
    f = tmp_path / "g.csv"
    f.write_text("t,theta1,theta2\n0,0,0\n1,abc,0\n2,0,0\n3,0,0\n")
    assert_one_line_error(*run(["simulate", f], capsys), str(f))


def test_missing_file(tmp_path, capsys):
    f = tmp_path / "nope.csv"
    assert_one_line_error(*run(["simulate", f], capsys), str(f))


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["connection", "--theta", "0", "0", "--bogus"], "--bogus"),
        (["connection", "--theta", "0", "abc"], "abc"),
        (["connection", "--theta", "0", "0", "--links", "4"], "4"),
        (["connection"], "--theta"),
        (["connection", "--theta", "nan", "0"], "nan"),
        (["connection", "--theta", "1e300", "0"], "[-pi, pi]"),
        (["frobnicate"], "frobnicate"),
    ],
)
def test_bad_options(argv, needle, capsys):
    assert_one_line_error(*run(argv, capsys), needle)
