"""``gaitopt --help`` and ``gaitopt <command> --help`` work for every command of the table, exit 0."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest

from gaitopt.cli import COMMANDS, main


def help_text(argv, capsys) -> str:
    with pytest.raises(SystemExit) as stop:
        main(argv)
    assert stop.value.code == 0
    out, err = capsys.readouterr()
    assert err == ""
    return out


def command_names(capsys) -> list[str]:
    text = help_text(["--help"], capsys)
    return re.search(r"\{([a-z,]+)\}", text).group(1).split(",")


def test_top_level_help_lists_every_command(capsys):
    names = command_names(capsys)
    assert len(names) == len(COMMANDS) == len(set(names))
    assert {"solve", "compare", "inspect", "track", "reproduce", "table", "connection", "simulate"} <= set(names)


def test_every_command_help(capsys):
    for name in command_names(capsys):
        text = help_text([name, "--help"], capsys)
        assert text.startswith(f"usage: gaitopt {name}"), (name, text[:200])
        assert "--help" in text


def test_console_entry_point_is_headless():
    env = {k: v for k, v in os.environ.items() if k not in ("MPLBACKEND", "DISPLAY", "WAYLAND_DISPLAY")}
    res = subprocess.run([sys.executable, "-m", "gaitopt", "--help"], env=env, capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith("usage: gaitopt")


def test_each_command_registers_the_help_line_of_the_commands_table():
    """The lazy listing (COMMANDS) and each command's own parser show the same one-line help."""
    from gaitopt.cli import COMMANDS, build_parser

    full = build_parser(None)  # every command module registered
    sub = next(a for a in full._actions if a.dest == "command")
    shown = {a.dest: a.help for a in sub._choices_actions}
    assert shown == dict(COMMANDS)
