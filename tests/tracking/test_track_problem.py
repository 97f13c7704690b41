"""Tracking problem files: every bad key is a one-line error naming the file and key; the shipped ones parse."""

from __future__ import annotations

from pathlib import Path

import pytest

from gaitopt.cli import main
from gaitopt.tracking.problem import load_track_problem


@pytest.mark.parametrize(
    "edit, fragment",
    [
        ('[track]\nmethods = ["magic"]', "track.methods = ['magic']"),
        ("[track.optimal]\nweigth = 1.0", "track.optimal.weigth = 1.0: unknown key"),
        ("[track.adiabatic]\namplitude = 3.0", "track.adiabatic.amplitude = 3.0"),
        ("[track.optimal]\nhorizon_cycles = 2\nstep_cycles = 3", "track.optimal.step_cycles = 3"),
        ("[swimmer]\nlinks = 4", "swimmer.links = 4"),
        ("colour = 1", "colour = 1: unknown key"),
        ("[track.optimal.ipopt]\nmu_strateg = 'adaptive'", "track.optimal.ipopt.mu_strateg = 'adaptive': IPOPT rejects it"),
        ("[track.optimal.ipopt]\nacceptable_iter = true", "track.optimal.ipopt.acceptable_iter = True"),
    ],
)
def test_bad_problem_files(tmp_path, capsys, edit, fragment):
    base = 'name = "bad"\n[path]\nkind = "parametric"\nx = "t"\ny = "0*t"\nt_range = [0, 50]\n'
    f = tmp_path / "bad.toml"
    f.write_text(edit + "\n" + base if edit.startswith("colour") else base + edit + "\n")
    out = tmp_path / "out"
    assert main(["track", str(f), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and str(f) in err and fragment in err
    assert not out.exists()


def test_shipped_problems_parse():
    files = sorted(Path(__file__).resolve().parents[2].glob("problems/track_*.toml"))
    assert len(files) >= 3
    for f in files:
        p = load_track_problem(f)
        assert p.path.duration > 0 and p.path.length() > 0


def test_ipopt_pass_through_reaches_the_tracker(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text('[path]\nkind = "parametric"\nx = "t"\ny = "0*t"\nt_range = [0, 50]\n'
                 "[track.optimal.ipopt]\nacceptable_iter = 7\nmu_init = 0.01\n")
    assert load_track_problem(f).optimal.ipopt == {"acceptable_iter": 7, "mu_init": 0.01}
