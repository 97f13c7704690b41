"""The progress line: silent when disabled and for quick work, one line per tenth in logs, redrawn on a terminal."""

from __future__ import annotations

import io

from gaitopt.io.progress import Progress


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_silent_when_disabled():
    out = io.StringIO()
    p = Progress(10, "demo", enabled=False, stream=out)
    p.t0 -= 100.0  # long past the first second
    for _ in range(10):
        p.update()
    assert p.done == 10
    tick = p.step("more", weight=1.0, ticks=2)
    tick()
    p.close()
    assert out.getvalue() == ""


def test_silent_for_quick_work():
    out = io.StringIO()
    p = Progress(5, "quick", stream=out)
    for _ in range(5):
        p.update()
    p.close()
    assert out.getvalue() == ""


def test_log_lines_at_each_tenth_after_a_second():
    out = io.StringIO()
    p = Progress(100, "work", stream=out)
    p.t0 -= 5.0
    for _ in range(100):
        p.update()
    p.close()
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("work: 1/100 (1%)")
    assert lines[-2].startswith("work: 100/100 (100%)")
    assert lines[-1].startswith("work: done in ")
    assert "\r" not in out.getvalue()
    assert len(lines) <= 12  # at most one line per tenth, plus the closing line


def test_terminal_redraws_in_place():
    out = Terminal()
    p = Progress(4, "tty", stream=out)
    p.t0 -= 5.0
    p.update(4)
    p.close()
    text = out.getvalue()
    assert text.startswith("\rtty: [") and "4/4" in text and "100.0%" in text
    assert text.splitlines()[-1].startswith("tty: done in ")


def test_steps_are_weighted():
    p = Progress(3.0, enabled=False)
    tick = p.step("maps", weight=2.0, ticks=4)
    assert p.label == "maps" and p.done == 0.0
    for _ in range(6):  # more ticks than announced stay inside the step
        tick()
    assert p.done == 2.0
    p.step("report", weight=1.0)
    assert p.label == "report" and p.done == 2.0
    p.close()
