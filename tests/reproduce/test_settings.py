"""Run settings and the library's own errors: they name the parameter, not a command-line flag."""

import pytest

from gaitopt.errors import UserError
from gaitopt.reproduce.report import run
from gaitopt.reproduce.settings import Settings


def test_settings_and_parameter_errors(tmp_path):
    assert Settings.make(True).grid == 13 and Settings.make(False).grid == 59
    assert Settings.make(True, grid=7).r.size == 6
    with pytest.raises(UserError, match=r"^grid: 3: .*\[5, 241\]"):
        Settings.make(True, 3)
    f = tmp_path / "taken"
    f.write_text("x")
    with pytest.raises(UserError, match=r"^out '.*an existing file"):
        run(f, quick=True, progress=False)
    assert f.read_text() == "x"
