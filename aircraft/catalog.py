"""Which aircraft exist and where their files are: the registry's, JSBSim's own, a user's folders.

An aircraft is named by its folder's name: `F4PM` (this package), any aircraft of JSBSim's data
root (`737`, `f16`, ...), or a folder the user gives (`--aircraft path/to/MyJet`, a folder holding
`MyJet.xml`), which is then known by its name in this process and in the processes it starts
(`USER_DIRS_ENV`, inherited by workers). A user's folder wins over a JSBSim aircraft of the same
name; a registered name (aircraft.registry) cannot be taken by a folder.

The harness models FGTurbine engines with a direct thruster only: every other engine kind (piston,
turboprop, rocket, electric) or thruster is refused by `check_engines` with one line.
"""
from __future__ import annotations

import difflib
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import jsbsim

from .registry import AIRCRAFT, OVERRIDES, UnknownAircraftError

PACKAGE_AIRCRAFT_DIR = Path(__file__).resolve().parent
USER_DIRS_ENV = "CRUISE_DASH_AIRCRAFT_DIRS"   # aircraft folders given on command lines, os.pathsep-separated
SUPPORTED_ENGINE = "turbine_engine"
SUPPORTED_THRUSTER = "direct"


class UnsupportedAircraftError(ValueError):
    """An aircraft the harness cannot model (its engine kind, its thruster, its files)."""


def jsbsim_aircraft_root() -> Path:
    """JSBSim's own aircraft folder (the jsbsim package's data root)."""
    return Path(jsbsim.get_default_root_dir()) / "aircraft"


def _user_dirs() -> list[Path]:
    return [Path(p) for p in os.environ.get(USER_DIRS_ENV, "").split(os.pathsep) if p]


def _holds_aircraft(folder: Path) -> bool:
    return (folder / f"{folder.name}.xml").is_file()


def aircraft_folder(name: str) -> Path:
    """The folder holding `<name>/<name>.xml`; UnknownAircraftError (one line) if none does."""
    if name in AIRCRAFT:
        base = PACKAGE_AIRCRAFT_DIR if AIRCRAFT[name].in_package else jsbsim_aircraft_root()
        return base / name
    for folder in [*_user_dirs(), PACKAGE_AIRCRAFT_DIR / name, jsbsim_aircraft_root() / name]:
        if folder.name == name and _holds_aircraft(folder):
            return folder
    near = [n for n in known_names() if n.lower() == name.lower()] or difflib.get_close_matches(name, known_names(), 3)
    hint = f" (did you mean {', '.join(near)}?)" if near else ""
    raise UnknownAircraftError(f"unknown aircraft {name!r}{hint}; allowed: a JSBSim aircraft (`cruise-dash aircraft "
                               f"list`) or a folder path holding NAME/NAME.xml")


def resolve(spec: str) -> str:
    """The aircraft name of `spec` (a name, or a path to an aircraft folder), checked to exist and
    to have engines the harness models. A folder is remembered for this process and its children."""
    text = str(spec).strip()
    if not text:
        raise UnknownAircraftError("empty aircraft name; allowed: a JSBSim aircraft name or an aircraft folder")
    if os.sep in text or text.startswith((".", "~")):
        return _remember_folder(Path(text))
    aircraft_folder(text)
    if text not in AIRCRAFT:
        check_engines(text)
    return text


def _remember_folder(path: Path) -> str:
    folder = path.expanduser().resolve()
    if not folder.is_dir():
        raise UnknownAircraftError(f"aircraft folder {path} does not exist; allowed: a folder holding NAME.xml")
    if not _holds_aircraft(folder):
        raise UnknownAircraftError(f"aircraft folder {path} holds no {folder.name}.xml; "
                                   "allowed: a folder NAME holding NAME.xml")
    if folder.name in AIRCRAFT:
        raise UnknownAircraftError(f"aircraft folder {path}: {folder.name} is a registered aircraft's name; "
                                   "rename the folder and its XML")
    dirs = [d for d in _user_dirs() if d.name != folder.name]
    os.environ[USER_DIRS_ENV] = os.pathsep.join(str(d) for d in [folder, *dirs])
    check_engines(folder.name)
    return folder.name


@dataclass(frozen=True)
class EngineKind:
    """One engine of an aircraft as its XML declares it: the engine file's element and the thruster's."""

    file: str         # the engine XML's name without .xml
    kind: str         # its root element: turbine_engine, piston_engine, turboprop_engine, ...
    thruster: str     # the thruster's root element: direct, propeller, nozzle, rotor

    @property
    def supported(self) -> bool:
        return self.kind == SUPPORTED_ENGINE and self.thruster == SUPPORTED_THRUSTER


def _find_engine_file(folder: Path, ref: str) -> Path | None:
    for p in (folder / "Engines" / f"{ref}.xml", Path(jsbsim.get_default_root_dir()) / "engine" / f"{ref}.xml"):
        if p.is_file():
            return p
    return None


def engine_kinds(name: str) -> list[EngineKind]:
    """The engines of aircraft `name`, in JSBSim's engine order, read from the files JSBSim loads
    (the aircraft's own Engines/ folder first)."""
    folder = aircraft_folder(name)
    try:
        root = ET.parse(folder / f"{name}.xml").getroot()
    except ET.ParseError as e:
        raise UnsupportedAircraftError(f"{name}: {name}.xml is not readable XML: {e}") from None
    out = []
    for eng in root.iter("engine"):
        ref = eng.get("file") or ""
        thr = eng.find("thruster")
        path = _find_engine_file(folder, ref)
        tpath = _find_engine_file(folder, thr.get("file") or "") if thr is not None else None
        kind = ET.parse(path).getroot().tag if path else "missing"
        thruster = ET.parse(tpath).getroot().tag if tpath else "missing"
        out.append(EngineKind(ref, kind, thruster))
    return out


def check_engines(name: str) -> list[EngineKind]:
    """The engines of `name`; UnsupportedAircraftError (one line) unless every one is an FGTurbine
    with a direct thruster."""
    kinds = engine_kinds(name)
    if not kinds:
        raise UnsupportedAircraftError(f"{name}: no <engine> in {name}.xml; allowed: FGTurbine jets")
    for k in kinds:
        if not k.supported:
            what = k.kind.replace("_engine", "") if k.kind != "missing" else "missing engine file"
            raise UnsupportedAircraftError(
                f"{name}: engine {k.file!r} is a {what} with a {k.thruster} thruster; allowed: FGTurbine "
                f"(turbine_engine) engines with a direct thruster")
    return kinds


def stock_names() -> list[str]:
    """Every aircraft folder of JSBSim's data root (whatever its engines)."""
    root = jsbsim_aircraft_root()
    return sorted((p.name for p in root.iterdir() if p.is_dir() and _holds_aircraft(p)), key=str.lower)


def known_names() -> list[str]:
    """Registered, user-folder and stock aircraft, each once, registered first."""
    names = list(AIRCRAFT) + [d.name for d in _user_dirs() if _holds_aircraft(d)] + list(OVERRIDES) + stock_names()
    return list(dict.fromkeys(names))


def engine_label(name: str) -> str:
    """The engines of `name` as a reader names them: "CFM56 x2", "F100-PW-229"."""
    files = [k.file for k in engine_kinds(name)]
    counts = {f: files.count(f) for f in dict.fromkeys(files)}
    return ", ".join(f if n == 1 else f"{f} x{n}" for f, n in counts.items())
