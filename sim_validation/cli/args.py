"""Argument checks shared by the commands: each turns bad input into one UsageError line."""
from __future__ import annotations

import os
import re
import shlex
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from aircraft import catalog, tables
from aircraft.model import AircraftModel
from aircraft.registry import AIRCRAFT_NAMES, DEFAULT_ENERGY_RANGE_M, UnknownAircraftError
from planner.plan import METHODS
from planner.profile_check import check_against
from planner.profiles.profile import Profile, ProfileError
from planner.theta import parse_theta
from sim_validation.flight.simulators import SIMULATORS
from sim_validation.runs.folder_lock import FolderBusy, folder_lock

from .errors import UsageError

# "6,17": the default energy range as the command line writes it (km)
DEFAULT_ENERGY_RANGE_KM = ",".join(f"{e / 1e3:g}" for e in DEFAULT_ENERGY_RANGE_M)


def name_choice(text: str, option: str, allowed: tuple[str, ...], what: str) -> str:
    """The one of `allowed` that `text` names, matched without regard to case where that is
    unambiguous (an exact match first); else one UsageError line naming the choices."""
    t = str(text).strip()
    if t in allowed:
        return t
    hits = [a for a in allowed if a.casefold() == t.casefold()]
    if len(hits) == 1:
        return hits[0]
    why = f"ambiguous {what} (it names {', '.join(hits)} without regard to case)" if hits else f"unknown {what}"
    raise UsageError(f"{option} {text!r}: {why}; allowed: {', '.join(allowed)} (in any case)")


def aircraft_name(text: str, option: str = "--aircraft") -> str:
    """The aircraft `text` names: a registered one in any case where that is unambiguous, else a
    JSBSim aircraft or an aircraft folder's path (`aircraft.catalog.resolve`); one UsageError
    line saying what is wrong and what is allowed otherwise."""
    t = str(text).strip()
    hits = [a for a in AIRCRAFT_NAMES if a.casefold() == t.casefold()]
    if t in AIRCRAFT_NAMES or len(hits) == 1:
        return t if t in AIRCRAFT_NAMES else hits[0]
    return _catalog_aircraft(t, option)


def aircraft_or_all(text: str) -> str:
    """`--aircraft` of a command that also takes `all` (every registry aircraft), in any case."""
    return "all" if str(text).strip().casefold() == "all" else aircraft_name(text)


def simulator(text: str) -> str:
    """`--sim` of a command that flies one simulator."""
    return name_choice(text, "--sim", SIMULATORS, "simulator")


def simulators(text: str) -> str:
    """`--sim` of a command that flies one or both (`both`)."""
    return name_choice(text, "--sim", ("both", *SIMULATORS), "simulator")


def theta_N_per_s(text: str) -> float:
    """theta (N/s) from its command-line text with unit (`0`, `15.7N/s`, `1.6kg/s`)."""
    try:
        return parse_theta(text)
    except ValueError as e:
        raise UsageError(f"--theta: {e}") from None


def energy_range_m(text: str) -> tuple[float, float]:
    """(A, B) in m from `--energy-range-km A,B` (km), A < B, both finite."""
    parts = str(text).replace(" ", "").split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        a, b = float(parts[0]), float(parts[1])
    except ValueError:
        raise UsageError(f"--energy-range-km {text!r}: expected two numbers in km as A,B "
                         f"(e.g. {DEFAULT_ENERGY_RANGE_KM})") from None
    if not (np.isfinite(a) and np.isfinite(b)) or a >= b:
        raise UsageError(f"--energy-range-km {text!r}: need finite A < B (km)")
    return a * 1e3, b * 1e3


def _writable_ancestor(out: Path, option: str, text: str) -> None:
    """The nearest existing folder above `out` must be a writable folder (missing ones are made)."""
    parent = out.parent if str(out.parent) else Path(".")
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise UsageError(f"{option} {text}: {parent} is a file, not a folder; allowed: a path below a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise UsageError(f"{option} {text}: folder {parent} is not writable")


def output_file(text: str | None, option: str = "--out", inputs: dict[str, str] | None = None) -> Path | None:
    """A file to write (None when not given); its folder may be missing (`make_folders` makes it).
    It must not be one of the command's `inputs` ({what: path}): writing it would destroy that."""
    if text is None:
        return None
    if not text.strip():
        raise UsageError(f"{option}: empty path; allowed: a file path")
    out = Path(text)
    if out.is_dir():
        raise UsageError(f"{option} {text}: is a folder; allowed: a file path")
    for what, path in (inputs or {}).items():
        if out.resolve() == Path(path).resolve() or (out.exists() and Path(path).exists()
                                                     and os.path.samefile(out, path)):
            raise UsageError(f"{option} {text}: is {what}, which the output would overwrite; allowed: another path")
    _writable_ancestor(out, option, text)
    if out.exists() and not os.access(out, os.W_OK):
        raise UsageError(f"{option} {text}: exists and is not writable")
    return out


def recording_file(text: str | None, option: str, inputs: dict[str, str] | None = None) -> Path | None:
    """A Rerun recording to write (None when not given): a file path ending in .rrd (the viewer
    opens files by their suffix), not one of the command's `inputs` (`output_file`)."""
    out = output_file(text, option, inputs)
    if out is not None and out.suffix != ".rrd":
        raise UsageError(f"{option} {text}: not a .rrd file name; allowed: a file path ending in .rrd")
    return out


def viewer_command(path: Path) -> str:
    """The shell command that opens the recording `path` in the Rerun viewer from any folder:
    this installation's `rerun` and the recording, both absolute and quoted for the shell."""
    viewer = Path(sys.executable).parent / "rerun"   # rerun-sdk installs it beside this Python
    return f"{shlex.quote(str(viewer) if viewer.is_file() else 'rerun')} {shlex.quote(str(Path(path).resolve()))}"


def output_folder(text: str | None, option: str) -> Path | None:
    """A folder to write into: absent (made later) or an existing writable folder (None when not
    given). Checked before any work: an impossible path fails here, not after a long run."""
    if text is None:
        return None
    if not text.strip():
        raise UsageError(f"{option}: empty path; allowed: a folder path")
    out = Path(text)
    if out.exists() and not out.is_dir():
        raise UsageError(f"{option} {text}: exists and is not a folder")
    _writable_ancestor(out / "x", option, text)
    return out


def make_folders(*paths: Path | None, files: tuple[Path | None, ...] = ()) -> None:
    """Make the output folders `paths` and the folders of `files` (after every check passed)."""
    for p in [*paths, *(f.parent for f in files if f is not None)]:
        if p is not None:
            try:
                p.mkdir(parents=True, exist_ok=True)
            except OSError as e:
                raise UsageError(f"cannot make folder {p}: {e.strerror}") from None


@contextmanager
def output_lock(folder: Path, what: str, option: str = "--out") -> Iterator[None]:
    """Hold the output folder's lock (`sim_validation.runs.folder_lock`) for the block; a folder another
    run is writing is one UsageError line, before anything is written."""
    try:
        with folder_lock(folder, what):
            yield
    except FolderBusy as e:
        raise UsageError(f"{option} {folder}: {e}") from None


@contextmanager
def writing(option: str, path: Path) -> Iterator[None]:
    """An OSError while writing an output (disk full, permission) as one UsageError line; the
    atomic writer has already removed its temporary file."""
    try:
        yield
    except OSError as e:
        raise UsageError(f"{option} {path}: cannot write: {e.strerror or e}") from None


def bounded_float(value: float | None, option: str, lo: float, hi: float, unit: str = "") -> float | None:
    """`value` if finite and lo < value <= hi (None passes through), else one UsageError line."""
    if value is None:
        return None
    if not (np.isfinite(value) and lo < value <= hi):
        raise UsageError(f"{option} {value:g}: must be finite, > {lo:g} and <= {hi:g}{unit}")
    return value


def bounded_int(value: int | None, option: str, lo: int, hi: int, why: str = "") -> int | None:
    """`value` if lo <= value <= hi (None passes through), else one UsageError line."""
    if value is not None and not lo <= value <= hi:
        raise UsageError(f"{option} {value}: must be an integer from {lo} to {hi}{why}")
    return value


# Measured cycles a simulation may fly: a 50-cycle relaxation flight is ~2 hours of JSBSim time
# at 1,450x real time already; more is a typo (the default is 1-3).
MAX_CYCLES = 50


def cycles(text: str | None) -> int | None:
    """`--cycles` as an integer from 1 to MAX_CYCLES (None when not given)."""
    if text is None:
        return None
    try:
        n = int(text)
    except ValueError:
        raise UsageError(f"--cycles must be an integer from 1 to {MAX_CYCLES}, got {text!r}") from None
    return bounded_int(n, "--cycles", 1, MAX_CYCLES)


def flyable_profile(text: str) -> tuple[Profile, AircraftModel]:
    """The profile at path `text` and the model it is flown on, checked against each other
    (`planner.profile_check.check_against`) before anything flies; one UsageError line if not."""
    try:
        profile = Profile.load(text)
    except ProfileError as e:   # "profile <path>: ..."
        raise UsageError(str(e).splitlines()[0]) from None
    if profile.aircraft not in AIRCRAFT_NAMES:   # a file's name is exact (the planner wrote it): no case folding
        _catalog_aircraft(profile.aircraft, f"profile {text}: aircraft")
    model = load_aircraft(profile.aircraft)
    try:
        check_against(profile, model)
    except ProfileError as e:
        raise UsageError(f"profile {text}: {str(e).splitlines()[0]}") from None
    return profile, model


def _catalog_aircraft(text: str, option: str) -> str:
    """The aircraft `text` names in the catalog (a JSBSim aircraft, a registered one, or a folder
    path: `aircraft.catalog.resolve`), or one UsageError line saying what is wrong and what is allowed."""
    try:
        return catalog.resolve(text)
    except (UnknownAircraftError, catalog.UnsupportedAircraftError) as e:
        raise UsageError(f"{option} {text}: {e}") from None


def load_aircraft(name: str) -> AircraftModel:
    """The stored model of `name`; missing tables are one line naming `cruise-dash identify`."""
    try:
        return tables.load_model(name)
    except FileNotFoundError as e:
        raise UsageError(f"{name}: {e}") from None


_SCHEDULER = re.compile(r"^(?:(tcp|tls)://)?([A-Za-z0-9_.\-\[\]:]+?):(\d{1,5})$")


def scheduler_address(text: str | None) -> str | None:
    """A Dask scheduler address `tcp://HOST:PORT` (or `HOST:PORT`, or tls://), None when not given."""
    if text is None:
        return None
    m = _SCHEDULER.match(text.strip())
    if not m or not 0 < int(m[3]) < 65536:
        raise UsageError(f"--scheduler {text!r}: expected a Dask scheduler address tcp://HOST:PORT")
    return f"{m[1] or 'tcp'}://{m[2]}:{m[3]}"


def method_list(text: str) -> tuple[str, ...]:
    """The oscillation methods of --methods (planner.plan.METHODS): a comma list, all, both or none."""
    if text.strip() == "none":
        return ()
    if text.strip() == "all":
        return METHODS
    if text.strip() == "both":
        return ("relaxation", "averaging")
    methods = tuple(m.strip() for m in text.split(",") if m.strip())
    allowed = f"{', '.join(METHODS)} (comma-separated), all, both, none"
    for m in methods:
        if m not in METHODS:
            raise UsageError(f"--methods {text!r}: {m!r} unknown; allowed: {allowed}")
    if not methods:
        raise UsageError(f"--methods {text!r}: empty; allowed: {allowed}")
    return methods
