"""``gaitopt inspect rotate|sideways``: exported gait files, one-line errors naming the option, sideways tables."""

from __future__ import annotations

import json

import numpy as np
import pytest

import gaitopt.cli.inspect as cli_inspect
from gaitopt.cli import main
from gaitopt.cli.common import flag_errors
from gaitopt.errors import UserError


@pytest.fixture()
def cli_surrogate(body, monkeypatch):
    monkeypatch.setattr(cli_inspect, "surrogate_for", lambda sw: body[1])
    return body


def test_cli_inspect_rotate_writes_gait_files(cli_surrogate, tmp_path, capsys):
    out = tmp_path / "rot"
    rc = main(["inspect", "--decoupled", "rotate", "--beta", "0.785398", "--period", "3", "--samples", "101", "--out", str(out)])
    assert rc == 0
    for ext in ("csv", "json", "npz", "mat"):
        assert (out / f"gait.{ext}").is_file()
    info = json.loads((out / "gait.json").read_text())
    assert info["source"] == "inspection" and info["period"] == 3.0
    assert info["achieved_bem"][2] == pytest.approx(0.785398, abs=5e-3)
    assert info["min_clearance"] >= info["swimmer"]["clearance"]
    assert (out / "gait.png").stat().st_size > 1000
    lines = [line for line in (out / "gait.csv").read_text().splitlines() if not line.startswith("#")]  # metadata
    assert lines[0].split(",")[5:] == ["x_bem", "y_bem", "beta_bem", "x_surrogate", "y_surrogate", "beta_surrogate"]
    data = np.loadtxt(lines[1:], delimiter=",")
    assert data.shape == (101, 11) and data[-1, 0] == pytest.approx(3.0)
    assert np.allclose(data[-1, 5:8], info["achieved_bem"]) and np.allclose(data[-1, 8:], info["achieved_surrogate"], atol=1e-6)
    # the CSV re-simulates (gaitopt simulate) to the pose stored in the JSON
    rc = main(["simulate", str(out / "gait.csv"), "--decoupled", "--json"])
    final = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["final_pose"]
    assert rc == 0 and np.allclose(final, info["achieved_bem"], atol=2e-3)


def test_cli_bad_input_is_one_line_and_writes_nothing(cli_surrogate, tmp_path, capsys):
    out = tmp_path / "bad"
    rc = main(["inspect", "--decoupled", "rotate", "--beta", "5", "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and "--beta" in err and "allowed" in err
    assert not out.exists()
    rc = main(["inspect", "--decoupled", "sideways", "--distance", "0", "--out", str(out)])
    assert rc == 2 and not out.exists()


@pytest.mark.parametrize("argv, needle", [
    (["rotate", "--beta", "0.5", "--samples", "100000000"], "--samples: 100000000: 8 to 100001 samples are allowed"),
    (["rotate", "--beta", "0.5", "--samples", "7"], "--samples: 7"),
    (["sideways", "--distance", "1", "--scaling", "1", "0"], "--scaling: [1.0, 0.0]: non-zero finite"),
])
def test_cli_option_bounds_before_computing(argv, needle, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(cli_inspect, "surrogate_for", lambda sw: pytest.fail("computed"))
    rc = main(["inspect", "--decoupled", *argv, "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and needle in err
    assert not (tmp_path / "out").exists()


def test_cli_inspect_sideways_tables(cli_surrogate, tmp_path):
    out = tmp_path / "side"
    rc = main(["inspect", "sideways", "--decoupled", "--distance", "0.2", "--scaling", "0.2", "0.05", "--all-points",
               "--samples", "65", "--out", str(out)])
    assert rc == 0
    info = json.loads((out / "gait.json").read_text())
    assert info["kind"] == "sideways" and info["achieved_bem"][1] == pytest.approx(0.2, rel=0.05)
    rows = json.loads((out / "scaling.json").read_text())["rows"]
    assert [r["distance"] for r in rows] == [0.2, 0.05] and rows[1]["x_over_y"] < rows[0]["x_over_y"]
    pts = json.loads((out / "points.json").read_text())["rows"]
    chosen = info["params"]["point_index"]
    fitting = [p for p in pts if p["fits"]]
    assert len(fitting) >= 2 and all(abs(p["y"] - 0.2) < 0.05 for p in fitting)
    # the table's row for the chosen crossing is the exported gait
    assert np.allclose([pts[chosen][k] for k in ("x", "y", "beta")], info["achieved_bem"], atol=1e-7)
    assert "| crossing |" in (out / "points.md").read_text()


def test_flag_errors_names_the_option():
    with pytest.raises(UserError, match=r"^--distance: 0: a non-zero"):
        with flag_errors(cli_inspect.FLAGS):
            raise UserError("distance: 0: a non-zero lateral displacement is required")
    with pytest.raises(UserError, match=r"^no valid shape"):  # messages naming no parameter pass unchanged
        with flag_errors(cli_inspect.FLAGS):
            raise UserError("no valid shape where the zero contours cross")
