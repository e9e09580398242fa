"""One JSBSim session set-up for any aircraft folder (F4PM in this package, F4N and the other
JSBSim aircraft in JSBSim's data root, a user's folder: `aircraft.catalog`).

Every trap of notes/jsbsim.md is handled here once: gear up before anything else, latitude and
longitude before Mach, engines started at the commanded lever, tank refilled, and the airframe
frozen for measurements. Callers never repeat this set-up. The aircraft XML is loaded as it is
but for its sockets and data logs (`strip_io`), which are taken out of the loaded copy only.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import re
import shutil
import sys
import tempfile
import xml.parsers.expat
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import jsbsim

from .catalog import aircraft_folder
from .registry import (
    AIRCRAFT_NAMES,
    DEFAULT_AIRCRAFT,
    FLIGHT_HEADING_DEG,
    FLIGHT_LATITUDE_DEG,
    FLIGHT_LONGITUDE_DEG,
    facts,
)
from .units import FT_TO_M, M_TO_FT

KELVIN_TO_RANKINE = 1.8
_EMPTY_WEIGHT = re.compile(r'(<emptywt\s+unit="LBS"\s*>)\s*([0-9.eE+-]+)\s*(</emptywt>)')

_LIBC = ctypes.CDLL(None)  # the process's C library: fflush(NULL) flushes every stdio stream
KNOWN_AIRCRAFT = AIRCRAFT_NAMES  # re-exported for callers of the session
DT_S = 1.0 / 120.0
_FREEZE_PROPS = (
    "simulation/integrator/rate/rotational",
    "simulation/integrator/rate/translational",
    "simulation/integrator/position/rotational",
    "simulation/integrator/position/translational",
)


@contextmanager
def jsbsim_prints_to_stderr():
    """File descriptor 1 points at stderr inside the block, and is put back after it.

    JSBSim prints on C++ cout even at debug level 0 ("Sorry, udot doesn't appear to be
    trimmable" before a TrimFailureError, load messages): a `--json` command's stdout must hold
    only its JSON object. Some of JSBSim's text reaches Python's `sys.stdout` object (under a
    test's capture it is not fd 1), so that is pointed at `sys.stderr` too. Both stdio buffers are
    flushed on both sides, so that no text lands on the other stream.
    """
    sys.stdout.flush()
    _LIBC.fflush(None)
    saved, saved_py = os.dup(1), sys.stdout
    try:
        os.dup2(2, 1)
        sys.stdout = sys.stderr
        yield
    finally:
        _LIBC.fflush(None)
        sys.stdout = saved_py
        os.dup2(saved, 1)
        os.close(saved)


def aircraft_dir(name: str) -> Path:
    """Folder holding `<name>/<name>.xml` (`aircraft.catalog.aircraft_folder`)."""
    return aircraft_folder(name)


# JSBSim's I/O elements, children of <fdm_config>: a socket (<input port=...>, which binds a TCP
# port in every session) and data logs (<output ...>, which write files as the aircraft flies)
_IO_ELEMENTS = ("input", "output")


def strip_io(text: str) -> str:
    """The aircraft XML `text` without its top-level <input> and <output> elements (sockets and
    data logs), byte for byte otherwise. Component <input>/<output> inside the FCS are deeper in the
    tree and stay."""
    data = text.encode()
    spans: list[tuple[int, int]] = []
    depth, start = 0, -1
    parser = xml.parsers.expat.ParserCreate()

    def begin(tag, _attrs):
        nonlocal depth, start
        depth += 1
        if depth == 2 and tag in _IO_ELEMENTS:
            start = parser.CurrentByteIndex

    def end(tag):
        nonlocal depth, start
        if depth == 2 and tag in _IO_ELEMENTS and start >= 0:
            at = parser.CurrentByteIndex
            spans.append((start, data.index(b">", at) + 1))
            start = -1
        depth -= 1

    parser.StartElementHandler, parser.EndElementHandler = begin, end
    parser.Parse(data, True)
    for a, b in reversed(spans):
        data = data[:a] + data[b:]
    return data.decode()


def sha256_file(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


@dataclass
class AircraftFiles:
    """The XML files JSBSim actually loads for an aircraft (the aircraft's own Engines/ first)."""

    name: str
    folder: Path
    aircraft_xml: Path
    engine_xmls: list[Path] = field(default_factory=list)
    system_xmls: list[Path] = field(default_factory=list)

    @classmethod
    def find(cls, name: str) -> "AircraftFiles":
        folder = aircraft_dir(name)
        xml = folder / f"{name}.xml"
        text = xml.read_text()
        root = Path(jsbsim.get_default_root_dir())

        def referenced(tag: str, own: str, shared: str, required: bool) -> list[Path]:
            """Files JSBSim loads for <tag file="...">: the aircraft's own folder first."""
            out = []
            for ref in dict.fromkeys(re.findall(rf'<{tag}\s+file="([^"]+)"', text)):
                cands = [p for p in (folder / own / f"{ref}.xml", root / shared / f"{ref}.xml") if p.is_file()]
                if cands:
                    out.append(cands[0])
                elif required:
                    raise FileNotFoundError(f"{tag} file {ref!r} of {name} not found")
            return out

        engines = referenced("engine", "Engines", "engine", True) + referenced("thruster", "Engines", "engine", False)
        systems = referenced("system", "Systems", "systems", False)
        return cls(name, folder, xml, engines, systems)

    def has_io(self) -> bool:
        """True if the aircraft XML holds sockets or data logs (`strip_io` changes it)."""
        text = self.aircraft_xml.read_text()
        return strip_io(text) != text

    def hashes(self) -> dict[str, str]:
        files = [self.aircraft_xml, *self.engine_xmls, *self.system_xmls]
        return {f"{p.parent.name}/{p.name}": sha256_file(p) for p in files}


# the first element JSBSim runs in its FCS: systems (in document order), then autopilot, flight_control
_FIRST_FCS_ELEMENT = re.compile(r"<(?:system|autopilot|flight_control)[\s>/]")
_XML_COMMENT = re.compile(r"<!--.*?-->", re.S)


@dataclass(frozen=True)
class AircraftChanges:
    """What a session changes in the aircraft JSBSim loads (the files on disk stay as they are).

    `extra_weight_lbf` (lbf, may be negative) is added to the aircraft's <emptywt> (at its
    empty-weight CG, inertia unchanged): JSBSim has no writable weight and clamps tank contents at
    capacity (the F-4s carry 13,000 of 13,160 lb). `systems` are `<system>` elements (XML text)
    put before the aircraft's own systems, autopilot and flight control, so that JSBSim runs them
    first in every step (FGFDMExec loads systems in document order, then the autopilot, then the
    flight control, and FGFCS runs its channels in that order).
    """

    extra_weight_lbf: float = 0.0
    systems: tuple[str, ...] = ()

    @property
    def none(self) -> bool:
        """True when the aircraft is loaded as it is (its sockets and data logs aside)."""
        return not self.extra_weight_lbf and not self.systems

    def apply(self, text: str, source: Path) -> str:
        """The aircraft XML `text` (read from `source`, named in errors) with the changes made and
        its sockets and data logs taken out (`strip_io`)."""
        text = strip_io(text)
        if self.extra_weight_lbf:
            if len(_EMPTY_WEIGHT.findall(text)) != 1:
                raise RuntimeError(f"{source}: expected one <emptywt unit=\"LBS\">, cannot change the weight")
            text = _EMPTY_WEIGHT.sub(lambda m: f"{m[1]} {float(m[2]) + self.extra_weight_lbf:.6f} {m[3]}", text)
        if self.systems:
            at = _first_fcs_element(text)
            if at is None:
                at = text.rindex("</fdm_config>")
            text = text[:at] + "\n".join(self.systems) + "\n " + text[at:]
        return text


def _first_fcs_element(text: str) -> int | None:
    """Offset of the first <system>, <autopilot> or <flight_control> tag outside comments."""
    comments = [m.span() for m in _XML_COMMENT.finditer(text)]
    for m in _FIRST_FCS_ELEMENT.finditer(text):
        if not any(a <= m.start() < b for a, b in comments):
            return m.start()
    return None


def load_modified(fdm, files: AircraftFiles, changes: AircraftChanges) -> bool:
    """Load `files`' aircraft into `fdm` with `changes` made to its aircraft XML.

    The changed XML is a copy in a temporary folder, the other entries of the aircraft folder
    linked beside it (engines and systems are found as before); the copy is removed once loaded."""
    text = changes.apply(files.aircraft_xml.read_text(), files.aircraft_xml)
    tmp = Path(tempfile.mkdtemp(prefix=f"cruise-dash-{files.name}-"))
    try:
        copy = tmp / files.name
        copy.mkdir()
        for entry in files.folder.iterdir():
            if entry.name != files.aircraft_xml.name:
                (copy / entry.name).symlink_to(entry)
        (copy / files.aircraft_xml.name).write_text(text)
        fdm.set_aircraft_path(str(tmp))
        with jsbsim_prints_to_stderr():
            return fdm.load_model(files.name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


class Session:
    """A JSBSim FDM for one aircraft, set up for energy-state work.

    Weight is held constant (tank refilled) unless `burn_fuel` is asked for; fuel flow is what
    the tanks lose (engines plus the tanks' external flow). All setters take SI.
    """

    def __init__(self, name: str = DEFAULT_AIRCRAFT, dt_s: float = DT_S,
                 changes: AircraftChanges | None = None) -> None:
        """`changes` (`AircraftChanges`: extra weight, extra systems) are made to the aircraft XML
        JSBSim loads; without them the aircraft loads as it is."""
        self.files = AircraftFiles.find(name)
        self.name = name
        jsbsim.FGJSBBase().debug_lvl = 0  # silence the load banner and model dump
        fdm = jsbsim.FGFDMExec(None)
        fdm.set_debug_level(0)
        folder = self.files.folder
        if (folder / "Engines").is_dir():
            fdm.set_engine_path(str(folder / "Engines"))
        if (folder / "Systems").is_dir():
            fdm.set_systems_path(str(folder / "Systems"))
        self.changes = changes or AircraftChanges()
        if not self.changes.none or self.files.has_io():
            loaded = load_modified(fdm, self.files, self.changes)
        else:
            fdm.set_aircraft_path(str(folder.parent))
            with jsbsim_prints_to_stderr():
                loaded = fdm.load_model(name)
        if not loaded:
            raise RuntimeError(f"JSBSim could not load aircraft {name} from {folder}")
        fdm.set_dt(dt_s)
        # steady wind along the flight heading (m/s, + tail), applied by every set_ic
        self.tailwind_m_s = 0.0
        self.last_ic: tuple[float, float] | None = None   # (altitude m, Mach) of the last set_ic
        self.fdm = fdm
        self.dt_s = dt_s
        self.n_engines = int(fdm.get_propulsion().get_num_engines())
        self._pm = fdm.get_property_manager()
        self.n_tanks = 0
        while self._pm.hasNode(f"propulsion/tank[{self.n_tanks}]/contents-lbs"):
            self.n_tanks += 1
        self.tank_full_lbs = [fdm[f"propulsion/tank[{i}]/contents-lbs"] for i in range(self.n_tanks)]
        for prop, value in facts(name).fcs_settings:
            fdm[prop] = value
        self._gear_up()

    # -- property access --------------------------------------------------------------------
    def node(self, name: str):
        """A cached property node: several times cheaper than fdm[name] in a loop."""
        n = self._pm.get_node(name, False)
        if n is None:
            raise KeyError(f"JSBSim property {name!r} does not exist for {self.name}")
        return n

    def __getitem__(self, name: str) -> float:
        return self.fdm[name]

    def __setitem__(self, name: str, value: float) -> None:
        self.fdm[name] = value

    # -- set-up -----------------------------------------------------------------------------
    def _gear_up(self) -> None:
        for p in ("gear/gear-cmd-norm", "gear/gear-pos-norm"):
            self.fdm[p] = 0.0

    def refill(self) -> None:
        for i, lbs in enumerate(self.tank_full_lbs):
            self.fdm[f"propulsion/tank[{i}]/contents-lbs"] = lbs

    def set_isa_offset(self, offset_K: float) -> None:
        """ISA temperature offset (K): JSBSim's `atmosphere/delta-T` (in degrees Rankine). It
        survives run_ic and trims; JSBSim recomputes pressure and density with it."""
        self.fdm["atmosphere/delta-T"] = float(offset_K) * KELVIN_TO_RANKINE

    def set_lever(self, lever: float | list[float]) -> None:
        levers = lever if isinstance(lever, (list, tuple)) else [lever] * self.n_engines
        for i, x in enumerate(levers):
            self.fdm[f"fcs/throttle-cmd-norm[{i}]"] = float(x)

    def set_ic(self, altitude_m: float, mach: float, alpha_rad: float = 0.0,
               gamma_rad: float = 0.0, lever: float | list[float] = 0.0,
               elevator_cmd_norm: float | None = None, settle_actuators: bool = False) -> None:
        """Initial conditions in the order JSBSim needs, engines running at `lever`, tank full.

        `settle_actuators`: run the IC with JSBSim's trim status set, under which the FCS's
        actuators and kinematic elements reach their commands at once (FGActuator, FGKinemat), so
        that a surface behind one is where its command puts it in the same IC."""
        f = self.fdm
        self._gear_up()
        f["ic/lat-geod-deg"] = FLIGHT_LATITUDE_DEG
        f["ic/long-gc-deg"] = FLIGHT_LONGITUDE_DEG
        f["ic/psi-true-deg"] = FLIGHT_HEADING_DEG
        f["ic/h-sl-ft"] = altitude_m * M_TO_FT
        if self.tailwind_m_s:   # the IC keeps the previous set_ic's wind: calm first
            f["ic/vw-mag-fps"] = 0.0
        f["ic/mach"] = mach
        if self.tailwind_m_s:
            self._wind_ic(self.tailwind_m_s)
        f["ic/alpha-rad"] = alpha_rad
        f["ic/beta-rad"] = 0.0
        f["ic/gamma-rad"] = gamma_rad
        f["ic/q-rad_sec"] = 0.0
        f["ic/p-rad_sec"] = 0.0
        f["ic/r-rad_sec"] = 0.0
        self.set_lever(lever)
        # a previous trim leaves its solution in the trim channels; start every IC clean
        for axis in ("pitch", "roll", "yaw"):
            f[f"fcs/{axis}-trim-cmd-norm"] = 0.0
        f["fcs/aileron-cmd-norm"] = 0.0
        f["fcs/rudder-cmd-norm"] = 0.0
        f["fcs/elevator-cmd-norm"] = 0.0 if elevator_cmd_norm is None else elevator_cmd_norm
        self.refill()
        f["propulsion/set-running"] = -1
        self._run_ic(settle_actuators, f"h={altitude_m} m, M={mach}")
        self.last_ic = (altitude_m, mach)

    def set_attitude_ic(self, alpha_rad: float, elevator_cmd_norm: float, settle_actuators: bool = False) -> None:
        """An IC that differs from the last `set_ic` only in alpha (gamma still 0) and the elevator
        command: the same altitude, Mach, wind and engines, and the same forces and moments as a full
        `set_ic` (tests/test_identification.py), at a fifth of its cost (no engine restart, no
        position and speed re-set). For sweeps of the aerodynamics, which need no engine."""
        f = self.fdm
        f["ic/alpha-rad"] = alpha_rad
        f["fcs/elevator-cmd-norm"] = elevator_cmd_norm
        self._run_ic(settle_actuators, f"alpha {alpha_rad} rad, elevator {elevator_cmd_norm}")

    def _run_ic(self, settle_actuators: bool, where: str) -> None:
        """JSBSim's run_ic on the ICs set (with `settle_actuators` under trim status, so the
        actuators start at their commands), then the gear up; RuntimeError naming `where` if it fails."""
        f = self.fdm
        if settle_actuators:
            f.set_trim_status(True)
        try:
            with jsbsim_prints_to_stderr():
                ok = f.run_ic()
        finally:
            if settle_actuators:
                f.set_trim_status(False)
        if not ok:
            raise RuntimeError(f"JSBSim run_ic failed at {where}")
        self._gear_up()

    def _wind_ic(self, tailwind_m_s: float) -> None:
        """A steady wind along FLIGHT_HEADING_DEG (m/s, + tail) at the IC's airspeed.

        Measured with JSBSim 1.3: run_ic resets `atmosphere/wind-*` to the IC's wind, so the wind
        goes through `ic/vw-mag-fps` then `ic/vw-dir-deg` (the direction it blows toward; a
        direction set on a zero wind is lost, a negative magnitude flies the aircraft backwards).
        Setting the IC wind keeps the IC's ground velocity, so the ground speed is raised by the
        tailwind first: the airspeed stays the one `ic/mach` asked for."""
        f = self.fdm
        f["ic/vt-fps"] = f["ic/vt-fps"] + tailwind_m_s * M_TO_FT
        f["ic/vw-mag-fps"] = abs(tailwind_m_s) * M_TO_FT
        f["ic/vw-dir-deg"] = (FLIGHT_HEADING_DEG + (0.0 if tailwind_m_s > 0 else 180.0)) % 360.0

    def freeze(self, frozen: bool = True) -> None:
        """Hold the airframe's state still while engines and FCS keep running."""
        for p in _FREEZE_PROPS:
            self.fdm[p] = 0 if frozen else 1

    def trim(self) -> None:
        """Full trim; raises jsbsim.TrimFailureError (a RuntimeError) when it fails."""
        with jsbsim_prints_to_stderr():
            self.fdm["simulation/do_simple_trim"] = 1

    def run(self, steps: int = 1, hold_weight: bool = True) -> None:
        f = self.fdm
        for _ in range(steps):
            f.run()
        if hold_weight:
            self.refill()

    # -- readings (SI) ------------------------------------------------------------------------
    def altitude_m(self) -> float:
        return self.fdm["position/h-sl-ft"] * FT_TO_M

    def thrust_lbf(self) -> float:
        """Total thrust of all engines, JSBSim's `thrust-lbs` summed [lbf]."""
        return sum(self.fdm[f"propulsion/engine[{i}]/thrust-lbs"] for i in range(self.n_engines))

    def engine_fuel_flow_pps(self) -> float:
        """The engines' own fuel flow, sum of `fuel-flow-rate-pps` [lb/s] (FGTurbine's lagged law)."""
        return sum(self.fdm[f"propulsion/engine[{i}]/fuel-flow-rate-pps"] for i in range(self.n_engines))

    def external_drain_pps(self) -> float:
        """Fuel drained through the tanks' `external-flow-rate-pps` [lb/s, positive = leaving].

        JSBSim's convention is positive into the tank, hence the sign. F4PM's fuel system burns
        T / Isp this way; F4N has no external flow (0).
        """
        return -sum(self.fdm[f"propulsion/tank[{i}]/external-flow-rate-pps"] for i in range(self.n_tanks))

    def fuel_flow_pps(self) -> float:
        """Rate at which the tanks really lose fuel [lb/s]: engines' burn plus external drain.

        Both terms are what FGPropulsion takes from the tanks each step (ConsumeFuel, then
        FGTank::Calculate with the external flow), so this is the true burn on every aircraft.
        Stale right after a trim (JSBSim computes no fuel in trim): settle before reading it.
        """
        return self.engine_fuel_flow_pps() + self.external_drain_pps()

    def settle_engines(self, tol_rel: float = 2e-5, max_steps: int = 12000, chunk: int = 24) -> int:
        """Step until thrust and fuel flow stop moving (spool and fuel-flow lags settled).

        Returns the steps taken; raises RuntimeError if they never settle.
        """
        prev_t, prev_f = self.thrust_lbf(), self.fuel_flow_pps()
        taken = 0
        while taken < max_steps:
            self.run(chunk)
            taken += chunk
            t, f = self.thrust_lbf(), self.fuel_flow_pps()
            if abs(t - prev_t) <= tol_rel * max(abs(t), 1.0) and abs(f - prev_f) <= tol_rel * max(abs(f), 1e-3):
                return taken
            prev_t, prev_f = t, f
        raise RuntimeError(f"{self.name}: engines did not settle in {max_steps} steps")
