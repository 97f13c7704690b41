"""Gait files: CSV, JSON, NPZ and MAT hold the same samples; read_gait_csv reads them back or says what is wrong."""

from __future__ import annotations

import json
import os
import warnings

import numpy as np
import pytest
from scipy.io import loadmat

from gaitopt.errors import UserError
from gaitopt.io.atomic import MANIFEST, output_set
from gaitopt.io.gaitfile import CSV_COLUMNS, Gait, read_gait_csv, read_gait_npz, write_gait


@pytest.fixture
def gait():
    t = np.linspace(0.0, 2.0, 41)
    w = np.pi * t
    theta = np.c_[-1.5 + 0.46 * np.cos(w), 1.5 + 0.46 * np.sin(w)]
    dtheta = np.c_[-0.46 * np.pi * np.sin(w), 0.46 * np.pi * np.cos(w)]
    poses = np.c_[np.sin(t) / 3, t**2 / 7, -t / 11]
    return Gait(t, theta, dtheta, poses)


def test_round_trip_every_format(tmp_path, gait):
    paths = write_gait(tmp_path / "out", gait, {"source": "test", "cost": 1.25})
    assert {k: p.name for k, p in paths.items()} == {
        "csv": "gait.csv", "json": "gait.json", "npz": "gait.npz", "mat": "gait.mat"
    }
    assert sorted(os.listdir(tmp_path / "out")) == ["gait.csv", "gait.json", "gait.mat", "gait.npz"]  # no temporaries
    # CSV: header and full precision
    lines = paths["csv"].read_text().splitlines()
    assert lines[0] == ",".join(CSV_COLUMNS)
    np.testing.assert_array_equal(np.loadtxt(paths["csv"], delimiter=",", skiprows=1), gait.table())
    t, th = read_gait_csv(paths["csv"])
    np.testing.assert_array_equal(t, gait.t)
    np.testing.assert_array_equal(th, gait.theta)
    # JSON: the caller's info beside the samples
    d = json.loads(paths["json"].read_text())
    assert d["source"] == "test" and d["cost"] == 1.25
    for name in ("t", "theta", "dtheta", "poses"):
        np.testing.assert_array_equal(d["samples"][name], getattr(gait, name))
    # NPZ
    g = read_gait_npz(paths["npz"])
    for name in ("t", "theta", "dtheta", "poses"):
        np.testing.assert_array_equal(getattr(g, name), getattr(gait, name))
    # MAT: column vectors named as MATLAB gait tools expect
    m = loadmat(paths["mat"])
    for key, col in (("t", gait.t), ("alpha1", gait.theta[:, 0]), ("alpha2", gait.theta[:, 1]),
                     ("dalpha1", gait.dtheta[:, 0]), ("dalpha2", gait.dtheta[:, 1]), ("x", gait.poses[:, 0]),
                     ("y", gait.poses[:, 1]), ("beta", gait.poses[:, 2])):
        assert m[key].shape == (gait.t.size, 1)
        np.testing.assert_array_equal(m[key][:, 0], col)


def test_stem(tmp_path, gait):
    paths = write_gait(tmp_path, gait, {}, stem="segment1")
    assert sorted(p.name for p in paths.values()) == ["segment1.csv", "segment1.json", "segment1.mat", "segment1.npz"]


def test_gait_checks_shapes():
    with pytest.raises(ValueError, match=r"Gait\.theta must have shape \(3, 2\)"):
        Gait(np.zeros(3), np.zeros((2, 2)), np.zeros((3, 2)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"Gait\.dtheta must have shape \(3, 3\)"):  # k angles: theta's
        Gait(np.zeros(3), np.zeros((3, 3)), np.zeros((3, 2)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"Gait\.poses"):
        Gait(np.zeros(3), np.zeros((3, 2)), np.zeros((3, 2)), np.zeros((2, 3)))


def test_read_gait_csv_other_columns_and_order(tmp_path):
    f = tmp_path / "g.csv"
    f.write_text("theta2, t ,extra,theta1\n0.5,0,9,0.1\n0.6,1,9,0.2\n0.7,2,9,0.3\n0.8,3,9,0.4\n")
    t, th = read_gait_csv(str(f))
    assert t.tolist() == [0.0, 1.0, 2.0, 3.0]
    assert th.tolist() == [[0.1, 0.5], [0.2, 0.6], [0.3, 0.7], [0.4, 0.8]]


@pytest.mark.parametrize(
    "text,needles",
    [
        ("t,theta1,phi\n0,0,0\n1,0,0\n2,0,0\n3,0,0\n", ["lacks column(s) theta2", "required: t,theta1,theta2"]),
        ("t,theta1,theta2\n0,0,0\n1,abc,0\n2,0,0\n3,0,0\n", ["cannot read numeric CSV data"]),
        ("t,theta1,theta2\n0,0,0,1\n1,0,0,1\n2,0,0,1\n3,0,0,1\n", ["rows have 4 values", "names 3 columns"]),
        ("t,theta1,theta2\n0,0,0\n1,0,0\n2,0,0\n", ["3 samples", "at least 4"]),
        ("t,theta1,theta2\n0,0,0\n1,nan,0\n2,0,0\n3,0,0\n", ["non-finite"]),
        ("t,theta1,theta2\n0,0,0\n1,0.1,0\n0.5,0.2,0\n3,0,0\n", ["not strictly increasing at sample 3", "t = 0.5"]),
        ("t,theta1,theta2\n", ["no data rows below the header", "at least 4"]),
        ("t,theta1,theta2\n\n\n", ["no data rows below the header"]),
    ],
    ids=["missing-column", "non-numeric", "column-count", "too-short", "non-finite", "t-not-increasing", "header-only",
         "blank-rows"],
)
def test_read_gait_csv_errors(tmp_path, text, needles):
    f = tmp_path / "g.csv"
    f.write_text(text)
    with pytest.raises(UserError) as err, warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy's own warnings do not leak
        read_gait_csv(f)
    msg = str(err.value)
    assert msg.startswith(f"{f}: ") and "\n" not in msg
    for n in needles:
        assert n in msg, (n, msg)


def test_read_gait_csv_missing_file(tmp_path):
    with pytest.raises(UserError, match="no such file"):
        read_gait_csv(tmp_path / "nope.csv")


def test_readers_refuse_a_file_of_an_incomplete_set(tmp_path, gait):
    (tmp_path / "notes.txt").write_text("the user's")  # a shared folder: the set comes with a manifest
    with output_set(tmp_path) as stage:
        write_gait(stage, gait, {})
    assert read_gait_npz(tmp_path / "gait.npz").t.size == gait.t.size
    manifest = json.loads((tmp_path / MANIFEST).read_text())
    (tmp_path / MANIFEST).write_text(json.dumps({**manifest, "complete": False}))  # as during a merge
    for read in (read_gait_csv, read_gait_npz):
        with pytest.raises(UserError, match="incomplete"):
            read(tmp_path / f"gait.{'csv' if read is read_gait_csv else 'npz'}")
