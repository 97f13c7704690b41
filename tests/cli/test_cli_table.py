"""``gaitopt table build|info``: builds, the cache, the listing, one-line errors."""

from __future__ import annotations

import json
import warnings

import pytest

from gaitopt.cli import main


def test_cli_build_and_info(cache, tmp_path, capsys):
    out = tmp_path / "t.npz"
    rc = main(["table", "build", "--links", "3", "--decoupled", "--range", "-2.9", "2.9", "--step", "0.4", "--workers", "1", "--quiet", "--out", str(out)])
    assert rc == 0 and out.is_file()
    assert "table written" in capsys.readouterr().out
    rc = main(["table", "build", "--links", "2", "--decoupled", "--range", "-2.9", "2.9", "--step", "0.4", "--workers", "1", "--quiet", "--check", "6"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "surrogate vs BEM at 6 shapes" in text
    rc = main(["table", "build", "--links", "2", "--decoupled", "--range", "-2.9", "2.9", "--step", "0.4", "--quiet"])
    assert rc == 0 and "up to date" in capsys.readouterr().out
    assert main(["table", "info"]) == 0
    text = capsys.readouterr().out
    assert "cached:" in text and "2 links, decoupled" in text and "accuracy (6 valid shapes" in text
    assert main(["table", "info", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert any(r["kind"] == "cached" and r["status"] == "ok" for r in rows)
    # a corrupt cached file is listed as unusable, not a crash
    next(cache.glob("table-*.npz")).write_bytes(b"junk")
    assert main(["table", "info"]) == 0
    assert "unusable" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["--step", "-0.1"], "step"),
        (["--step", "nan"], "--step"),
        (["--range", "1", "-1"], "theta_range"),
        (["--range", "-4", "4"], "theta_range"),
        (["--workers", "0"], "--workers"),
        (["--workers", "two"], "--workers"),
        (["--out", "table.txt"], ".npz"),
    ],
)
def test_cli_bad_options_one_line(argv, needle, capsys, cache):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rc = main(["table", "build", "--decoupled", "--quiet", *argv])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith("gaitopt: error:") and needle in err
    assert "Traceback" not in err
    assert not cache.exists() or not any(cache.iterdir())


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["table", "check", "--samples", "5"], "--samples"),
        (["table", "check", "--samples", "-3"], "--samples"),
        (["table", "build", "--decoupled", "--check", "-5"], "--check"),
        (["table", "build", "--decoupled", "--check", "3"], "--check"),
        (["table", "build", "--decoupled", "--dask-workers", "0"], "--dask-workers"),
    ],
)
def test_cli_sample_counts_one_line(argv, needle, capsys, cache):
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and err.startswith("gaitopt: error:") and needle in err
    assert "Traceback" not in err and (not cache.exists() or not any(cache.iterdir()))


def test_cli_bad_cache_and_no_build(tmp_path, monkeypatch, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    monkeypatch.setenv("GAITOPT_CACHE", str(f))
    rc = main(["table", "build", "--decoupled", "--range", "-2.9", "2.9", "--step", "0.4", "--quiet", "--workers", "1"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "GAITOPT_CACHE" in err and "building" not in err
    # a body with no shipped table: --no-build refuses in one line before anything is computed
    monkeypatch.setenv("GAITOPT_CACHE", str(tmp_path / "cache"))
    problem = tmp_path / "other_body.toml"
    problem.write_text('name = "other_body"\n[swimmer]\nhinge_gap = 2.5\n[target]\nbeta = "pi/4"\n')
    rc = main(["solve", str(problem), "--no-build", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "no shipped or cached table" in err and "refused" in err
    assert not (tmp_path / "out").exists() and not (tmp_path / "cache").exists()
