"""One progress line on stderr for every step that takes longer than a second.

Counted work uses :meth:`Progress.update`; weighted steps of a longer job (the paper report)
use :meth:`Progress.step`, which returns a tick function for the sub-steps.  Nothing is shown
during the first second, so quick runs stay silent; on a terminal the line redraws in place,
elsewhere (logs, CI) a line is written at each tenth of the work.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable


class Progress:
    """A minimal progress bar on stderr, shown only once a task has run for more than a second.

    Parameters
    ----------
    total
        Amount of work (a count, or a sum of step weights).
    label
        What is in progress; :meth:`step` replaces it.
    enabled
        False: silent.
    stream
        Where to write (default ``sys.stderr``).

    Examples
    --------
    >>> p = Progress(10, "demo", enabled=False)
    >>> p.update(10); p.close()
    >>> tick = Progress(3.0, enabled=False).step("maps", weight=2.0, ticks=4); tick()
    """

    def __init__(self, total: float, label: str = "", enabled: bool = True, stream=None) -> None:
        self.total = max(float(total), 0.0)
        self.label = label
        self.enabled = enabled
        self.stream = stream if stream is not None else sys.stderr
        self.done = 0.0
        self.t0 = time.perf_counter()
        self._last = 0.0
        self._shown = False
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last_decile = -1
        self._step_end = 0.0
        self._weighted = False  # steps of given weights: the count means nothing, only the fraction

    def update(self, n: float = 1) -> None:
        """Add ``n`` to the work done and redraw (at most twice a second)."""
        self.done = min(self.total, self.done + n) if self.total else self.done + n
        self._draw()

    def step(self, label: str, weight: float = 1.0, ticks: int = 1) -> Callable[[], None]:
        """Finish the previous step and start one of ``weight`` split into ``ticks``.

        Returns the function that advances this step by one tick.
        """
        self._weighted = True
        self.done = min(self.total, self._step_end)
        self._step_end = self.done + weight
        self.label = label
        per = weight / max(int(ticks), 1)
        self._draw()

        def tick() -> None:
            self.done = min(self._step_end, self.done + per)
            self._draw()

        return tick

    def _draw(self) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        el = now - self.t0
        if el < 1.0 or (now - self._last < 0.5 and self.done < self.total):
            return
        self._last = now
        frac = min(self.done / self.total, 1.0) if self.total else 1.0
        eta = el * (1.0 - frac) / frac if frac > 0 else float("inf")
        count = "" if self._weighted else f"{self.done:g}/{self.total:g} "
        if self._tty:
            bar = "#" * int(30 * frac)
            self.stream.write(f"\r{self.label}: [{bar:<30}] {count}{100 * frac:5.1f}% {el:6.0f}s elapsed, ~{eta:.0f}s left ")
        else:
            dec = int(10 * frac)
            if dec == self._last_decile:
                return
            self._last_decile = dec
            self.stream.write(f"{self.label}: {count}({100 * frac:.0f}%) {el:.0f}s elapsed, ~{eta:.0f}s left\n")
        self.stream.flush()
        self._shown = True

    def close(self) -> None:
        """Finish: one closing line if anything was shown."""
        if self.enabled and self._shown:
            el = time.perf_counter() - self.t0
            end = "\n" if self._tty else ""
            self.stream.write(f"{end}{self.label}: done in {el:.1f}s\n")
            self.stream.flush()
