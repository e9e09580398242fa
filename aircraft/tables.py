"""Stored identification tables, their provenance, and the model built from them.

Raw tables (what JSBSim measured, on the identification grids) are stored in
`aircraft/tables/<NAME>.npz` with `<NAME>.json` beside it. The smooth model is rebuilt from the
raw tables at load time (a fraction of a second), so the stored data stay small and readable.
"""
from __future__ import annotations

import json
import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .fileio import atomic_path, write_atomic
from .model import AircraftModel
from .registry import DEFAULT_AIRCRAFT, FLIGHT_LATITUDE_DEG, TABLES_DIR, facts
from .splines import SmoothTable

EARTH_ROTATION_RAD_S = 7.292115e-5  # JSBSim's (WGS84) rotation rate
# the polar tables' input that a level-flight query may take off them (the envelope keeps the others inside)
POLAR_VARIABLE = "lift_coefficient"

# Fine knot spacings of the smooth model. Kinks of the raw tables are rounded over about two
# spacings, so these set the worst local error against the raw (linear) tables.
SPACING = {
    "altitude_m": 250.0,
    "mach_aero": 0.005,
    "mach_engine": 0.01,
    "cl": 0.01,
    "tau": 0.025,
}

RAW_KEYS = (
    "atm_altitude_m", "atm_temperature_K", "atm_density_kg_m3", "atm_sound_speed_m_s", "atm_gravity_m_s2",
    "atm_radius_m",
    "aero_mach", "aero_cl", "aero_cd", "aero_alpha_rad", "aero_cl_max",
    "eng_altitude_m", "eng_mach", "eng_tau", "eng_thrust_idle_N", "eng_thrust_mil_N",
    "eng_fuel_flow_N_per_s", "eng_lever", "eng_tau_of_lever",
)


@dataclass
class RawTables:
    arrays: dict[str, np.ndarray]
    provenance: dict

    def save(self, name: str, folder: Path = TABLES_DIR) -> None:
        """Write both files under temporary names, then rename: never a half-written table."""
        folder.mkdir(parents=True, exist_ok=True)
        missing = [k for k in RAW_KEYS if k not in self.arrays]
        if missing:
            raise ValueError(f"raw tables lack {missing}")
        with atomic_path(folder / f"{name}.npz", ".npz.tmp") as tmp:
            with open(tmp, "wb") as f:
                np.savez_compressed(f, **self.arrays)
        write_atomic(folder / f"{name}.json", json.dumps(self.provenance, indent=1, sort_keys=True) + "\n")

    @classmethod
    def load(cls, name: str, folder: Path = TABLES_DIR) -> "RawTables":
        npz, js = folder / f"{name}.npz", folder / f"{name}.json"
        if not npz.is_file() or not js.is_file():
            raise FileNotFoundError(f"no identified tables for {name} in {folder}; "
                                    f"run `cruise-dash identify --aircraft {name}`")
        with np.load(npz) as data:
            arrays = {k: data[k] for k in data.files}
        missing = [k for k in RAW_KEYS if k not in arrays]
        if missing:
            raise ValueError(f"{npz} is incomplete: missing {missing}")
        return cls(arrays, json.loads(js.read_text()))


def build_model(raw: RawTables, name: str) -> AircraftModel:
    a, s = raw.arrays, SPACING
    hs = s["altitude_m"]
    t = {}
    t["temperature_K"] = SmoothTable.from_grid("temperature_K", ("altitude_m",), ("m",),
                                               [a["atm_altitude_m"]], a["atm_temperature_K"], [hs])
    t["density_kg_m3"] = SmoothTable.from_grid("density_kg_m3", ("altitude_m",), ("m",),
                                               [a["atm_altitude_m"]], a["atm_density_kg_m3"], [hs])
    t["sound_speed_m_s"] = SmoothTable.from_grid("sound_speed_m_s", ("altitude_m",), ("m",),
                                                 [a["atm_altitude_m"]], a["atm_sound_speed_m_s"], [hs])
    # gravity less the centrifugal relief of Earth's rotation at the latitude flights start at
    # (registry.FLIGHT_LATITUDE_DEG, where the JSBSim session puts them)
    coslat2 = math.cos(math.radians(FLIGHT_LATITUDE_DEG)) ** 2
    g_eff = a["atm_gravity_m_s2"] - EARTH_ROTATION_RAD_S**2 * a["atm_radius_m"] * coslat2
    t["gravity_m_s2"] = SmoothTable.from_grid("gravity_m_s2", ("altitude_m",), ("m",),
                                              [a["atm_altitude_m"]], g_eff, [hs])
    t["radius_m"] = SmoothTable.from_grid("radius_m", ("altitude_m",), ("m",),
                                          [a["atm_altitude_m"]], a["atm_radius_m"], [hs])
    am, acl = a["aero_mach"], a["aero_cl"]
    t["cd"] = SmoothTable.from_grid("drag_coefficient", ("mach", POLAR_VARIABLE), ("", ""),
                                    [am, acl], a["aero_cd"], [s["mach_aero"], s["cl"]])
    t["alpha_rad"] = SmoothTable.from_grid("alpha_rad", ("mach", POLAR_VARIABLE), ("", ""),
                                           [am, acl], a["aero_alpha_rad"], [s["mach_aero"], s["cl"]])
    t["cl_max"] = SmoothTable.from_grid("cl_max", ("mach",), ("",), [am], a["aero_cl_max"],
                                        [s["mach_aero"]])
    eh, em, etau = a["eng_altitude_m"], a["eng_mach"], a["eng_tau"]
    t["thrust_idle_N"] = SmoothTable.from_grid("thrust_idle_N", ("altitude_m", "mach"), ("m", ""),
                                               [eh, em], a["eng_thrust_idle_N"], [hs, s["mach_engine"]])
    t["thrust_mil_N"] = SmoothTable.from_grid("thrust_mil_N", ("altitude_m", "mach"), ("m", ""),
                                              [eh, em], a["eng_thrust_mil_N"], [hs, s["mach_engine"]])
    t["fuel_flow_N_per_s"] = SmoothTable.from_grid(
        "fuel_flow_N_per_s", ("altitude_m", "mach", "thrust_fraction"), ("m", "", ""),
        [eh, em, etau], a["eng_fuel_flow_N_per_s"], [hs, s["mach_engine"], s["tau"]])
    p = raw.provenance
    floor = float(a["eng_fuel_floor_N_per_s"]) if "eng_fuel_floor_N_per_s" in a else None
    return AircraftModel(name=name, weight_N=float(p["weight_N"]), wing_area_m2=float(p["wing_area_m2"]),
                         tables=t, lever_grid=np.asarray(a["eng_lever"], float),
                         tau_of_lever_grid=np.asarray(a["eng_tau_of_lever"], float), provenance=p,
                         fuel_floor_N_per_s=floor)


def provenance_mismatches(provenance: dict, name: str) -> list[str]:
    """What differs between the stored tables' provenance and what is installed now."""
    import jsbsim

    from .session import AircraftFiles, sha256_file

    out = []
    if provenance.get("jsbsim_version") != jsbsim.__version__:
        out.append(f"tables of {name} were identified with jsbsim {provenance.get('jsbsim_version')}, "
                   f"installed is {jsbsim.__version__}")
    now = AircraftFiles.find(name).hashes()
    then = provenance.get("xml_sha256", {})
    for k in sorted(set(now) | set(then)):
        if now.get(k) != then.get(k):
            out.append(f"{name}: {k} differs from the file the tables were identified from")
    data = provenance.get("data_file")
    if data:
        path = (Path(__file__).resolve().parents[1] / data["path"]).resolve()
        if not path.is_file():
            out.append(f"{name}: data file {data['path']} the tables were written from is missing")
        elif sha256_file(path) != data["sha256"]:
            out.append(f"{name}: data file {path} changed since identification")
    return out


_CACHE: dict[str, AircraftModel] = {}


def load_model(name: str = DEFAULT_AIRCRAFT, check_provenance: bool = True) -> AircraftModel:
    """The stored model of an aircraft; mismatched provenance is reported, loudly, not hidden."""
    if name in _CACHE:
        return _CACHE[name]
    facts(name)  # an unknown name raises here, naming the allowed ones
    raw = RawTables.load(name)
    model = build_model(raw, name)
    if check_provenance:
        model.warnings = provenance_mismatches(raw.provenance, name)
        for w in model.warnings:
            warnings.warn(w + "; re-run `cruise-dash identify --force`", stacklevel=2)
    _CACHE[name] = model
    return model
