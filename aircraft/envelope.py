"""Where an aircraft's identified model holds, measured: the identification domain and the envelope.

Two stages (docs/design.md §4):

- before the sweeps, `identification_domain`: the Mach numbers and altitudes the aircraft's own
  tables cover, read from the XML files JSBSim loads. Above its last Mach breakpoint a JSBSim
  table holds its last row (a drag-rise table stops rising, a thrust table keeps its last thrust),
  so the domain ends at the lowest top Mach breakpoint of the Mach-dependent aerodynamic tables
  and at the engine's thrust table's last row that still holds thrust (a row or column of zeros
  marks thrust the engine does not have: the CFM56's M 1.2 row, its 60,000 ft column). Below the
  first Mach breakpoint the table holds its first row, which is how compressibility corrections
  are written (they vanish at low Mach), so the domain starts at the grid's lowest Mach. A
  registry entry's `mach_cap` / `altitude_top_m` replaces what the files say.
- after the sweeps, `measure_envelope`: from the identified model, over a dense (h, M) grid of
  level flight, the ceiling (the highest altitude where the full dry thrust still exceeds the drag
  at some Mach), the altitude the plans stay under (the tables' top less `PLAN_TOP_MARGIN_M`, or
  the ceiling if that is lower), the energy range of the plans and the trimmable angle of attack.

Every number is written to the tables' provenance with how it was found.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .units import FT_TO_M, G0_M_PER_S2

MACH_VARIABLE = "velocities/mach"
ALTITUDE_VARIABLES = ("atmosphere/density-altitude", "position/h-sl-ft")
# plans stay this far below the top of the tables, so that a flight of the plan's highest point
# (tracking errors of metres, a cycle's overshoot of tens of metres) stays inside them
PLAN_TOP_MARGIN_M = 500.0
PLAN_MACH_TOP_MARGIN = 0.02       # plans keep this much Mach below the tables' top Mach
# the plan's energies span from this share of the envelope's top energy to the top (less its margin):
# below it a jet's steady cost rises steeply with falling altitude and no cruise-dash optimum lies
PLAN_ENERGY_LOW_SHARE = 1.0 / 3.0
PLAN_ENERGY_TOP_MARGIN = 0.02     # the top energy keeps 2 % below the envelope's highest energy
PLAN_ENERGY_ROUND_M = 100.0
MIN_PLAN_ALTITUDE_M = 300.0       # profiles fly no lower (planner.profile_check)
ENVELOPE_ALTITUDE_STEP_M = 50.0
ENVELOPE_MACH_STEP = 0.0025


@dataclass(frozen=True)
class TableRange:
    """What one JSBSim table covers in Mach (and altitude, ft), and in which file and function."""

    source: str
    mach_lo: float
    mach_hi: float
    altitude_hi_ft: float | None = None


def _numbers(line: str) -> list[float]:
    return [float(x) for x in line.split()]


def _axes(table: ET.Element) -> dict[str, tuple[list[float], list[list[float]]]]:
    """{independent variable: (its breakpoints, the table's rows of values)} of a 1-D or 2-D table."""
    ivs = table.findall("independentVar")
    rows = [_numbers(line) for line in (table.findtext("tableData") or "").strip().splitlines() if line.strip()]
    if len(ivs) == 1:
        return {(ivs[0].text or "").strip(): ([r[0] for r in rows], [r[1:] for r in rows])}
    out = {}
    for iv in ivs:
        name = (iv.text or "").strip()
        if iv.get("lookup", "row") == "row":
            out[name] = ([r[0] for r in rows[1:]], [r[1:] for r in rows[1:]])
        else:
            out[name] = (rows[0], [r[1:] for r in rows[1:]])
    return out


def aero_mach_ranges(aircraft_xml: Path) -> list[TableRange]:
    """Every Mach-dependent table of the aircraft's <aerodynamics>, with the Mach range it covers."""
    root = ET.parse(aircraft_xml).getroot()
    out = []
    for fn in root.iter("function"):
        for table in fn.findall(".//table"):
            axes = _axes(table)
            if MACH_VARIABLE in axes and _inside_aero(root, fn):
                m = axes[MACH_VARIABLE][0]
                out.append(TableRange(f"{aircraft_xml.name}: {fn.get('name')}", min(m), max(m)))
    return out


def _inside_aero(root: ET.Element, fn: ET.Element) -> bool:
    aero = root.find("aerodynamics")
    return aero is not None and any(f is fn for f in aero.iter("function"))


def engine_thrust_range(engine_xml: Path) -> TableRange:
    """The Mach and altitude (ft) range of an FGTurbine's MilThrust table where it holds thrust:
    its last Mach row and last altitude column that are not all zeros."""
    root = ET.parse(engine_xml).getroot()
    fn = next((f for f in root.iter("function") if f.get("name") == "MilThrust"), None)
    table = fn.find(".//table") if fn is not None else None
    if table is None:
        raise ValueError(f"{engine_xml.name}: no MilThrust table; allowed: FGTurbine engines with one")
    ivs = [(iv.text or "").strip() for iv in table.findall("independentVar")]
    alt = next((v for v in ivs if v in ALTITUDE_VARIABLES), None)
    if MACH_VARIABLE not in ivs or alt is None or len(ivs) != 2:
        raise ValueError(f"{engine_xml.name}: MilThrust keyed on {ivs}; allowed: Mach and one of "
                         f"{', '.join(ALTITUDE_VARIABLES)}")
    axes = _axes(table)
    mach, _ = axes[MACH_VARIABLE]
    alts, _ = axes[alt]
    rows = [_numbers(line)[1:] for line in table.findtext("tableData").strip().splitlines()[1:] if line.strip()]
    data = np.array(rows) if ivs.index(MACH_VARIABLE) == 0 else np.array(rows).T
    live_m = [m for m, r in zip(mach, data, strict=True) if np.any(r != 0)]
    live_h = [h for h, c in zip(alts, data.T, strict=True) if np.any(c != 0)]
    return TableRange(f"{engine_xml.name}: MilThrust", min(mach), max(live_m), max(live_h))


@dataclass(frozen=True)
class Domain:
    """The box the identification sweeps: Mach numbers and altitudes [m], with why."""

    mach_hi: float
    altitude_top_m: float
    why: dict

    def as_dict(self) -> dict:
        return asdict(self)


def turbine_xmls(files) -> list[Path]:
    """The FGTurbine engine files among `files.engine_xmls` (thrusters left out)."""
    return [p for p in files.engine_xmls if ET.parse(p).getroot().tag == "turbine_engine"]


def identification_domain(files, mach_cap: float | None, altitude_top_m: float | None,
                          grid_mach_hi: float, grid_altitude_top_m: float) -> Domain:
    """The Mach and altitude range [m] to identify the aircraft of `files` (session.AircraftFiles)
    over: the registry's caps where given, else the lowest top of its tables (module docstring)
    and of the identification grid."""
    engines = [engine_thrust_range(p) for p in turbine_xmls(files)]
    why = {}
    if mach_cap is not None:
        mach_hi, why["mach_hi"] = float(mach_cap), "the registry's mach_cap"
    else:
        cands = [(r.mach_hi, r.source) for r in [*aero_mach_ranges(files.aircraft_xml), *engines]]
        mach_hi, src = min([*cands, (grid_mach_hi, "the identification grid's end")])
        why["mach_hi"] = f"lowest top Mach breakpoint, {src}"
    if altitude_top_m is not None:
        top, why["altitude_top_m"] = float(altitude_top_m), "the registry's altitude_top_m"
    else:
        cands = [(r.altitude_hi_ft * FT_TO_M, r.source) for r in engines]
        top, src = min([*cands, (grid_altitude_top_m, "the identification grid's end")])
        why["altitude_top_m"] = f"last altitude with thrust, {src} (density altitude = geometric in ISA)"
    return Domain(mach_hi, top, why)


def _level_grid(model, altitude_step_m: float = ENVELOPE_ALTITUDE_STEP_M, mach_step: float = ENVELOPE_MACH_STEP):
    h_lo, h_hi = model.table_altitude_range_m
    m_lo, m_hi = model.mach_range
    h = np.arange(max(h_lo, MIN_PLAN_ALTITUDE_M), h_hi + 1e-9, altitude_step_m)
    mach = np.arange(m_lo, m_hi + 1e-12, mach_step)
    hh, mm = np.meshgrid(h, mach, indexing="ij")
    return hh, mm, model.level_flight(hh, mm)


def measure_envelope(model, alpha_trim_deg: tuple[float, float] | None = None,
                     altitude_step_m: float = ENVELOPE_ALTITUDE_STEP_M, mach_step: float = ENVELOPE_MACH_STEP) -> dict:
    """The envelope of the identified `model` (module docstring), as the provenance records it;
    `altitude_step_m` [m] and `mach_step` set the level-flight grid."""
    hh, mm, lf = _level_grid(model, altitude_step_m, mach_step)
    ok = lf.feasible & (lf.thrust_fraction <= 1.0)
    if not ok.any():
        raise ValueError(f"{model.name}: no level flight anywhere in the identified tables "
                         "(full dry thrust below the drag, or the lift above CL_max, everywhere)")
    ceiling = float(hh[ok].max())
    table_top = float(model.table_altitude_range_m[1])
    plan_top = min(ceiling, table_top - PLAN_TOP_MARGIN_M)
    inside = ok & (hh <= plan_top)
    e = hh + (mm * model.sound_speed_m_s(hh)) ** 2 / (2 * G0_M_PER_S2)
    e_top = float(e[inside].max())
    hi = math.floor(e_top * (1 - PLAN_ENERGY_TOP_MARGIN) / PLAN_ENERGY_ROUND_M) * PLAN_ENERGY_ROUND_M
    lo = max(math.ceil(e_top * PLAN_ENERGY_LOW_SHARE / PLAN_ENERGY_ROUND_M) * PLAN_ENERGY_ROUND_M,
             math.ceil(float(e[inside].min()) / PLAN_ENERGY_ROUND_M) * PLAN_ENERGY_ROUND_M)
    at_ceiling = mm[ok & (hh == ceiling)]
    out = {
        "ceiling_m": ceiling,
        "ceiling_mach": [float(at_ceiling.min()), float(at_ceiling.max())],
        "table_altitude_top_m": table_top,
        "plan_altitude_max_m": plan_top,
        "plan_top_margin_m": PLAN_TOP_MARGIN_M,
        "mach_range": [float(x) for x in model.mach_range],
        "plan_mach_max": float(model.mach_range[1]) - PLAN_MACH_TOP_MARGIN,
        "level_flight_energy_max_m": e_top,
        "energy_range_m": [float(lo), float(hi)],
        "how": (f"level flight (T_mil >= D, CL <= CL_max) of the identified model on a "
                f"{altitude_step_m:g} m x {mach_step:g} Mach grid from {MIN_PLAN_ALTITUDE_M:g} m; "
                "the ceiling is its highest altitude; "
                f"plans stay below min(ceiling, table top - {PLAN_TOP_MARGIN_M:g} m) and "
                f"{PLAN_MACH_TOP_MARGIN:g} below the top Mach; their energies span "
                f"{PLAN_ENERGY_LOW_SHARE:.3g} to {1 - PLAN_ENERGY_TOP_MARGIN:g} of the highest level-flight energy "
                f"below that, rounded to {PLAN_ENERGY_ROUND_M:g} m"),
    }
    if alpha_trim_deg is not None:
        out["alpha_trimmable_deg"] = [float(alpha_trim_deg[0]), float(alpha_trim_deg[1])]
    return out


def altitude_grid_top_ft(top_m: float, step_ft: float) -> float:
    """The highest multiple of `step_ft` at or below `top_m` (ft)."""
    return math.floor(top_m / FT_TO_M / step_ft + 1e-9) * step_ft


def reference_point(model, altitude_max_m: float) -> dict:
    """The best level flight at theta = 0 (least fuel per metre, F / V) at or below `altitude_max_m`
    [m]: where a transport cruises, and where the pitch gains are set."""
    hh, mm, lf = _level_grid(model)
    ok = lf.feasible & (hh <= altitude_max_m)
    if not ok.any():
        raise ValueError(f"{model.name}: no level flight below {altitude_max_m:.0f} m")
    cost = np.where(ok, lf.fuel_flow_N_per_s / lf.speed_m_s, np.inf)
    i = np.unravel_index(np.argmin(cost), cost.shape)
    h, mach = float(hh[i]), float(mm[i])
    return {"altitude_m": h, "mach": mach, "lift_coefficient": float(lf.lift_coefficient[i]),
            "dynamic_pressure_Pa": float(model.dynamic_pressure_Pa(h, mach)),
            "fuel_per_distance_N_per_km": float(1e3 * cost[i])}
