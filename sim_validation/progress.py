"""A small progress bar with ETA on stderr (no dependency); quiet when asked."""
from __future__ import annotations

import sys
import time


class Progress:
    """Progress of `total` steps of long work, with elapsed time and ETA in seconds."""

    def __init__(self, label: str, quiet: bool = False, stream=None) -> None:
        # sys.stderr looked up now, not at import: test runners swap it
        self.label, self.quiet, self.stream = label, quiet, stream or sys.stderr
        self.t0 = time.perf_counter()
        self._last = 0.0
        self._stage: str | None = None

    def update(self, done: int, total: int, note: str = "") -> None:
        """Show `done` of `total` steps (redrawn on a terminal, a line every 5 s in a log)."""
        if self.quiet:
            return
        now = time.perf_counter()
        tty = self.stream.isatty()
        # a terminal gets a bar redrawn in place; a log gets a line every few seconds
        if done < total and now - self._last < (0.2 if tty else 5.0):
            return
        self._last = now
        el = now - self.t0
        eta = el / done * (total - done) if done else float("nan")
        width = 28
        fill = int(width * done / max(total, 1))
        end = "" if tty else "\n"
        self.stream.write(f"{chr(13) if tty else ''}{self.label} [{'#' * fill}{'.' * (width - fill)}] {done}/{total} "
                          f"{el:5.1f}s ETA {eta:5.1f}s {note}" + end)
        self.stream.flush()

    def stage(self, note: str):
        """A `progress(done, total)` callback for one stage of the work (e.g. "averaging
        wavelengths"): its first call ends the previous stage's line and restarts the clock, so
        each stage's ETA is its own; `note` is shown beside the bar."""
        def update(done: int, total: int) -> None:
            if self._stage != note:
                if self._stage is not None:
                    self.done()
                self._stage, self.t0, self._last = note, time.perf_counter(), 0.0
            self.update(done, total, note)
        return update

    def done(self) -> None:
        """End the bar's line on a terminal."""
        if not self.quiet and self.stream.isatty():
            self.stream.write("\n")
