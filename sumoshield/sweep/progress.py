"""A progress bar on stderr: runs done, failures, rate and ETA.

On a terminal it redraws one line; otherwise (a log file, CI) it prints a line
at most every ``interval_s`` seconds and at the end.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO


def _clock(seconds: float) -> str:
    s = round(seconds)
    h, rem = divmod(s, 3600)
    m, s = divmod(rem, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m:02d}:{s:02d}"


class Progress:
    """Counts finished runs of a sweep and draws a bar.

    Args:
        total: Runs to do in this invocation (not counting skipped ones).
        skipped: Runs already done by an earlier invocation.
        stream: Where to draw (stderr).
        enabled: Draw at all.
        interval_s: Least time between two lines when not on a terminal.
    """

    WIDTH = 28

    def __init__(
        self,
        total: int,
        skipped: int = 0,
        stream: TextIO | None = None,
        enabled: bool = True,
        interval_s: float = 10.0,
    ) -> None:
        self.total = total
        self.skipped = skipped
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.interval_s = interval_s
        self.done = 0
        self.failed = 0
        self.start = time.monotonic()
        self._last = -float("inf")
        self._tty = self.stream.isatty()

    def line(self) -> str:
        """The bar as text."""
        elapsed = time.monotonic() - self.start
        frac = self.done / self.total if self.total else 1.0
        filled = int(frac * self.WIDTH)
        bar = "#" * filled + "." * (self.WIDTH - filled)
        rate = self.done / elapsed if elapsed > 0 else 0.0
        eta = "--:--" if self.done == 0 else _clock((self.total - self.done) / rate)
        skipped = f", {self.skipped} skipped" if self.skipped else ""
        return (
            f"sweep [{bar}] {self.done}/{self.total} runs, {self.failed} failed{skipped}, "
            f"{rate:.2f} runs/s, elapsed {_clock(elapsed)}, ETA {eta}"
        )

    def update(self, failed: bool) -> None:
        """Count one finished run (and draw)."""
        self.done += 1
        self.failed += failed
        self.draw()

    def draw(self, final: bool = False) -> None:
        """Draw the bar (on a terminal always, else at most every ``interval_s``)."""
        if not self.enabled:
            return
        now = time.monotonic()
        if self._tty:
            self.stream.write("\r" + self.line() + ("\n" if final else ""))
        elif final or now - self._last >= self.interval_s:
            self.stream.write(self.line() + "\n")
            self._last = now
        self.stream.flush()

    def close(self) -> None:
        """Draw the final state."""
        self.draw(final=True)
