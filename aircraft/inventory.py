"""What is known of every aircraft the catalog finds: engines, identification, envelope.

For `cruise-dash aircraft list`. An aircraft whose tables were identified before this harness
measured envelopes (both F-4s) shows its registry's energy range and the ceiling and Mach range
of its stored model (aircraft.envelope.measure_envelope, numpy only).
"""
from __future__ import annotations

from .catalog import UnsupportedAircraftError, aircraft_folder, check_engines, engine_label, known_names
from .measured import stored_provenance
from .registry import AIRCRAFT, facts

# the listing's grid for a stored model without an envelope record: coarser than the identification's
LIST_ALTITUDE_STEP_M, LIST_MACH_STEP = 250.0, 0.01


def _source(name: str) -> str:
    if name in AIRCRAFT:
        return "registered"
    folder = aircraft_folder(name)
    from .catalog import jsbsim_aircraft_root

    return "jsbsim" if folder.parent == jsbsim_aircraft_root() else "folder"


def _identified(name: str, prov: dict | None) -> str:
    if prov is None:
        return "no"
    from .tables import provenance_mismatches

    return "stale" if provenance_mismatches(prov, name) else "yes"


def _envelope(name: str, prov: dict) -> dict | None:
    if "envelope" in prov:
        return prov["envelope"]
    from .envelope import measure_envelope
    from .tables import load_model

    try:
        return measure_envelope(load_model(name, check_provenance=False), altitude_step_m=LIST_ALTITUDE_STEP_M,
                                mach_step=LIST_MACH_STEP)
    except (ValueError, FileNotFoundError):
        return None


def describe(name: str) -> dict:
    """One aircraft's row: name, source, engines, supported (or the refusal), identified, envelope."""
    row = {"name": name, "source": _source(name), "folder": str(aircraft_folder(name))}
    try:
        check_engines(name)
        row.update(supported=True, engines=engine_label(name))
    except UnsupportedAircraftError as e:
        row.update(supported=False, engines="", identified="-", refusal=str(e).split(": ", 1)[-1].split(";")[0])
        return row
    prov = stored_provenance(name)
    row["identified"] = _identified(name, prov)
    if prov is not None:
        f = facts(name)
        row["envelope"] = _envelope(name, prov)
        row["energy_range_m"] = list(f.energy_range_m) if f.energy_range_m else None
        row["pitch_path"] = f.pitch_path
    return row


def aircraft_inventory() -> list[dict]:
    """Every known aircraft's row (`describe`), registered ones first."""
    return [describe(n) for n in known_names()]
