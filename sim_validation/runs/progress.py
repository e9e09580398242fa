"""Progress on stderr (no dependency), quiet when asked: a bar with ETA for counted work, a stage
line for uncounted work, a status line for a run of many jobs, and the stage files through which
a job in another process says where it is."""
from __future__ import annotations

import json
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from aircraft.fileio import write_atomic

TTY_REDRAW_S = 0.2      # a terminal's line is redrawn at most this often
LOG_LINE_S = 5.0        # a log (not a terminal) gets a line at most this often
STAGE_WRITE_S = 0.5     # a job rewrites its stage file at most this often (the driver looks every 0.5 s)


class Progress:
    """Progress of long work on `stream` (stderr by default), with elapsed time and ETA in seconds."""

    def __init__(self, label: str, quiet: bool = False, stream=None) -> None:
        # sys.stderr looked up now, not at import: test runners swap it
        self.label, self.quiet, self.stream = label, quiet, stream or sys.stderr
        self.t0 = self.start = time.perf_counter()
        self._last = 0.0
        self._stage: str | None = None
        self._shown = ""

    def _write(self, text: str, force: bool) -> None:
        """Redraw the line on a terminal (at most every TTY_REDRAW_S), or print it to a log (at
        most every LOG_LINE_S unless `force`)."""
        now = time.perf_counter()
        tty = self.stream.isatty()
        if not force and now - self._last < (TTY_REDRAW_S if tty else LOG_LINE_S):
            return
        self._last = now
        if tty:   # clipped to the terminal's width: a wrapped line cannot be redrawn in place
            width = shutil.get_terminal_size((120, 24)).columns - 1
            self.stream.write("\r" + text[:width].ljust(min(width, len(self._shown))))
        else:
            self.stream.write(text + "\n")
        self._shown = text
        self.stream.flush()

    def update(self, done: int, total: int, note: str = "") -> None:
        """Show `done` of `total` steps as a bar; the ETA once a step is done."""
        if self.quiet:
            return
        el = time.perf_counter() - self.t0
        eta = f"{el / done * (total - done):5.1f}s" if done else "   - "
        width = 28
        fill = int(width * done / max(total, 1))
        self._write(f"{self.label} [{'#' * fill}{'.' * (width - fill)}] {done}/{total} {el:5.1f}s ETA {eta} {note}",
                    force=done >= total)

    def stage(self, note: str):
        """A `progress(done, total)` callback for one counted stage of the work (e.g. "averaging
        wavelengths"): its first call ends the previous stage's line and restarts the clock, so
        each stage's ETA is its own; `note` is shown beside the bar."""
        def update(done: int, total: int) -> None:
            self._enter(note)
            self.update(done, total, note)
        return update

    def begin(self, note: str) -> None:
        """An uncounted stage starts (e.g. "steady state and chattering"): its own line, with the
        time since the work began."""
        if self.quiet:
            return
        self._enter(note)
        self._write(f"{self.label}: {note} (at {time.perf_counter() - self.start:.1f}s)", force=True)

    def _enter(self, note: str) -> None:
        if self._stage != note:
            if self._stage is not None:
                self.done()
            self._stage, self.t0, self._last = note, time.perf_counter(), 0.0

    def status(self, text: str, force: bool = False) -> None:
        """A run's status line (`text`, after the label and the elapsed time)."""
        if not self.quiet:
            self._write(f"{self.label} {time.perf_counter() - self.start:5.1f}s {text}", force)

    def done(self) -> None:
        """End the current line on a terminal."""
        if not self.quiet and self.stream.isatty() and self._shown:
            self.stream.write("\n")
            self._shown = ""


@dataclass(frozen=True)
class StageFile:
    """Where a job running in another process (a pool's worker, a Dask worker on a shared file
    system) says which stage it is in: one small JSON file, rewritten atomically, that the
    driver reads (`read_stages`). Picklable: only its path travels."""

    path: str

    def stage(self, name: str) -> None:
        """An uncounted stage starts."""
        self._write({"stage": name})

    def counter(self, name: str):
        """A `progress(done, total)` callback for a counted stage, written at most every
        STAGE_WRITE_S (and always at its start and end)."""
        last = [0.0]

        def update(done: int, total: int) -> None:
            now = time.monotonic()
            if done in (0, total) or now - last[0] >= STAGE_WRITE_S:
                last[0] = now
                self._write({"stage": name, "done": done, "total": total})
        return update

    def _write(self, state: dict) -> None:
        try:
            write_atomic(Path(self.path), json.dumps(state))
        except OSError:
            pass   # a progress display is not worth failing a plan for


def read_stages(folder: Path) -> dict[str, dict]:
    """{job name: its latest state} of the stage files in `folder` (a file being replaced, or
    gone, is skipped)."""
    out = {}
    for p in sorted(Path(folder).glob("*.json")):
        try:
            out[p.stem] = json.loads(p.read_text())
        except (OSError, ValueError):
            continue
    return out
