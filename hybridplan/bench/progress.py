"""The suite's progress bar (owned by the front end; solvers never print)."""

from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


def _hms(seconds: float) -> str:
    seconds = int(max(0, seconds))
    h, rem = divmod(seconds, 3600)
    m, s = divmod(rem, 60)
    return f"{h:d}:{m:02d}:{s:02d}" if h else f"{m:02d}:{s:02d}"


class Progress:
    """A plain-text progress bar on a stream (stderr by default).

    On a terminal the bar is redrawn in place; otherwise a line is written every 5 % of the runs.

    Parameters
    ----------
    total : int
        Runs to do.
    skipped : int
        Runs already done (resumed), shown in the bar.
    stream : file, optional
    """

    def __init__(self, total: int, skipped: int = 0, stream=None, width: int = 28):
        self.total, self.skipped, self.width = total, skipped, width
        self.stream = stream if stream is not None else sys.stderr
        self.done = self.errors = 0
        self.t0 = time.perf_counter()
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last_pct = -1
        self.draw(force=True)

    def update(self, row: dict) -> None:
        """Count one finished row."""
        self.done += 1
        if row.get("error"):
            self.errors += 1
        self.last = f"{row.get('scenario')}/{row.get('method')}/s{row.get('seed')}"
        self.draw()

    def draw(self, force: bool = False) -> None:
        """Write the bar."""
        n = max(self.total, 1)
        frac = self.done / n
        elapsed = time.perf_counter() - self.t0
        eta = elapsed / self.done * (self.total - self.done) if self.done else float("nan")
        filled = int(round(self.width * frac))
        bar = "#" * filled + "-" * (self.width - filled)
        text = (f"bench [{bar}] {self.done}/{self.total} runs"
                + (f" ({self.skipped} resumed)" if self.skipped else "")
                + (f", {self.errors} errors" if self.errors else "")
                + f"  {_hms(elapsed)} elapsed"
                + (f", ~{_hms(eta)} left" if self.done and self.done < self.total else ""))
        if self.tty:
            self.stream.write("\r" + text.ljust(100)[:120])
        else:
            pct = int(100 * frac) // 5
            if not force and pct == self._last_pct and self.done != self.total:
                return
            self._last_pct = pct
            self.stream.write(text + "\n")
        self.stream.flush()

    def close(self) -> None:
        """End the bar's line."""
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()
