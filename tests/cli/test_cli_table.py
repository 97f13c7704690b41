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
        (["--step", "nan"], "finite"),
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
