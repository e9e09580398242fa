"""The facts of an aircraft without a full registry entry: what its identification measured.

`cruise-dash identify` records the envelope, the pitch path and the pitch gains in the tables'
provenance (`aircraft.envelope`, `aircraft.pitch_response`); `measured_facts` reads them back as
`AircraftFacts`, with an OVERRIDES entry's fields on top. Before the aircraft is identified the
measured fields are None.
"""
from __future__ import annotations

import dataclasses
import json

from .catalog import aircraft_folder
from .registry import TABLES_DIR, AircraftFacts, PitchGains

_DEFAULTS = AircraftFacts(name="", description="")


def stored_provenance(name: str) -> dict | None:
    """The provenance record of `name`'s stored tables, or None where it has none."""
    path = TABLES_DIR / f"{name}.json"
    return json.loads(path.read_text()) if path.is_file() else None


def measured_facts(name: str, override: AircraftFacts | None = None) -> AircraftFacts:
    """`AircraftFacts` of `name` from its stored provenance, `override`'s set fields winning.

    Raises UnknownAircraftError (one line) if no folder holds the aircraft."""
    folder = aircraft_folder(name)
    prov = stored_provenance(name) or {}
    env, pitch = prov.get("envelope") or {}, prov.get("pitch") or {}
    base = AircraftFacts(
        name=name, description=f"JSBSim aircraft {name} ({folder})",
        energy_range_m=tuple(env["energy_range_m"]) if "energy_range_m" in env else None,
        pitch_gains=PitchGains(**pitch["gains"]) if "gains" in pitch else None,
        pitch_path=pitch.get("path"),
        elevator_limits=tuple(pitch["command_limits"]) if "command_limits" in pitch else None)
    if override is None:
        return base
    changed = {f.name: getattr(override, f.name) for f in dataclasses.fields(AircraftFacts)
               if getattr(override, f.name) != getattr(_DEFAULTS, f.name) and f.name != "name"}
    return dataclasses.replace(base, **changed)
