"""``gaitopt reproduce --quick`` (:func:`gaitopt.reproduce.report.run`): the report and every figure file, with their data; bad input."""

import json
import re

import numpy as np
import pytest

from gaitopt.cli import main
from gaitopt.plotting.common import set_fast

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro")
    was = set_fast(False)
    rc = main(["reproduce", "--quick", "--grid", "7", "--out", str(out), "--no-progress"])
    assert set_fast(was) is False  # the quick run's draft figures do not leak into the process
    return rc, out


def test_quick_run_writes_report_and_all_figures(quick_run):
    rc, out = quick_run
    assert rc == 0
    report = (out / "REPORT.md").read_text()
    figs = re.findall(r"!\[[^\]]*\]\((report/[^)]+\.png)\)", report)
    stems = {f.split("/")[-1][:-4] for f in figs}
    for name in ("fig02", "fig04", "fig05", "fig06", "fig07", "fig08", "fig09", "fig12", "fig13", "fig14", "fig15"):
        assert any(s.startswith(name) for s in stems), name
    assert {"magnus_convergence", "controllability"} <= stems
    for f in figs:
        p = out / f
        assert p.read_bytes()[:8] == PNG, f
        beside = [p.with_suffix(".csv"), p.with_suffix(".json")]
        assert any(b.exists() and b.stat().st_size > 0 for b in beside), f"no data beside {f}"
    for data in re.findall(r"`(report/[^`]+\.(?:csv|json))`", report):
        assert (out / data).exists(), data
    # atomic writers leave no temporary files behind
    assert not [p for p in (out / "report").iterdir() if p.name.startswith(".")]


def test_quick_run_claims_table(quick_run):
    _, out = quick_run
    res = json.loads((out / "report" / "results.json").read_text())
    claims = res["claims"]
    assert len(claims) >= 25
    assert {c["verdict"] for c in claims} <= {"agrees", "differs", "n/a"}
    report = (out / "REPORT.md").read_text()
    table = report.split("## Claims")[1].split("\n## ")[0]
    assert sum(1 for line in table.splitlines() if line.startswith("| §")) == len(claims)
    loop = res["results"]["loop46"]
    # Theorem 3.1: the start point does not change the rotation; it does change the translation
    assert loop["beta_spread_over_delta"] < 1e-4
    assert loop["translation_spread_over_delta"] > 1.0
    assert loop["beta_three_link"] == pytest.approx(loop["final_poses"][0]["beta"])
    # every number of the paper appears next to ours
    for num in ("0.7854", "0.79", "0.99", "1.571"):
        assert num in table
    fs = res["results"]["from_straight"]
    assert np.abs(fs["start_shape"]).max() < 1e-9


def test_out_is_a_file_is_a_one_line_error(tmp_path, capsys):
    f = tmp_path / "taken"
    f.write_text("x")
    assert main(["reproduce", "--quick", "--out", str(f), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--out" in err and "Traceback" not in err
    assert f.read_text() == "x"


def test_bad_grid_is_a_one_line_error(tmp_path, capsys):
    assert main(["reproduce", "--quick", "--grid", "3", "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--grid" in err and "[5, 241]" in err and err.count("\n") == 0
    assert not (tmp_path / "o").exists()
