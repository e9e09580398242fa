"""Flight conditions off the nominal ones: weight, ISA temperature offset, steady wind (docs/design.md §12).

A plan is made at nominal conditions (the identified model: its weight, JSBSim's standard
atmosphere, still air). `FlightConditions` says how a flight differs, and both runners apply it
at set-up only:

- weight: JSBSim loads the aircraft with the difference added to its empty weight
  (`AircraftChanges.extra_weight_lbf`, inertia unchanged); the point mass and the JSBSim runner's
  controllers use the model at that weight (`conditioned_model`).
- ISA offset: JSBSim's `atmosphere/delta-T`. The point mass flies "the same atmosphere": JSBSim's
  temperature, density and speed of sound under that offset, measured from JSBSim itself on a
  100 m altitude grid (`measured_atmosphere`), not a formula. Its engine is the identified ISA
  tables read where JSBSim's engine reads its own: at the geometric altitude when the engine's
  thrust tables are keyed on `position/h-sl-ft` (F4PM: the literature data, so thrust and
  fuel = T / Isp are unchanged by the offset), at JSBSim's density altitude when they are keyed
  on `atmosphere/density-altitude` (F4N's J79), with FGTurbine's TSFC temperature factor
  sqrt(T / T_ISA(density altitude)) on the fuel when the engine's <tsfc> is a plain number.
  What this misses: FGTurbine's idle fuel floor is not temperature-corrected (the factor is
  applied to it too). `tests/test_sweep.py` measures the remaining fuel-flow error against
  JSBSim trims under the offset.
- wind: a steady wind along the flight heading (`FLIGHT_HEADING_DEG`, + tail, - head), JSBSim's
  atmosphere wind set through its IC at the planned airspeed; the point mass adds the same wind
  to its ground speed. Both simulators then schedule their guidance and measure their cost per
  km of GROUND range (JSBSim's runner integrates ground speed): what a headwind costs a
  mission. The sweep rows give the cost per km of air range beside it.
"""
from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass, field
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

from aircraft.model import AircraftModel
from aircraft.units import FT_TO_M, LBF_TO_N

if TYPE_CHECKING:
    from aircraft.session import Session

ATMOSPHERE_STEP_M = 100.0
SLUG_FT3_TO_KG_M3 = 515.378818
RANKINE_TO_KELVIN = 1.0 / 1.8
# what a JSBSim engine table may be keyed on, and the altitude the conditioned model reads it at
ENGINE_ALTITUDE_KEYS = {"position/h-sl-ft": "geometric", "atmosphere/density-altitude": "density"}
FGTURBINE_TSFC_TEMPERATURE_EXPONENT = 0.5   # TSFC = tsfc sqrt(T_amb / 389.7 R) (...), notes/jsbsim.md


@dataclass(frozen=True)
class FlightConditions:
    """How a flight differs from the plan's nominal conditions (SI).

    weight_factor: W / W_nominal; isa_offset_K: temperature offset from JSBSim's standard
    atmosphere (K); tailwind_m_s: steady wind along the flight heading (m/s, negative: headwind).
    """

    weight_factor: float = 1.0
    isa_offset_K: float = 0.0
    tailwind_m_s: float = 0.0

    @property
    def nominal(self) -> bool:
        """True when nothing differs from the plan's conditions."""
        return self.weight_factor == 1.0 and self.isa_offset_K == 0.0 and self.tailwind_m_s == 0.0

    def to_json(self) -> dict:
        """The perturbation as a JSON-ready dict."""
        return asdict(self)

    def extra_weight_lbf(self, nominal_weight_N: float) -> float:
        """The weight added to the nominal one (lbf)."""
        return (self.weight_factor - 1.0) * nominal_weight_N / LBF_TO_N


@dataclass(frozen=True)
class MeasuredAtmosphere:
    """JSBSim's atmosphere at altitudes `altitude_m` under one ISA offset (K): temperature (K),
    density (kg/m^3), speed of sound (m/s) and JSBSim's density altitude (m)."""

    isa_offset_K: float
    altitude_m: np.ndarray
    temperature_K: np.ndarray
    density_kg_m3: np.ndarray
    sound_speed_m_s: np.ndarray
    density_altitude_m: np.ndarray

    def at(self, name: str, altitude_m):
        """Channel `name` at altitudes (m), linear between the 100 m samples; ValueError outside."""
        h = np.asarray(altitude_m, float)
        lo, hi = self.altitude_m[0], self.altitude_m[-1]
        if np.any((h < lo - 1e-6) | (h > hi + 1e-6)):
            raise ValueError(f"altitude {np.min(h):.0f}..{np.max(h):.0f} m outside the measured atmosphere "
                             f"{lo:.0f}..{hi:.0f} m")
        out = np.interp(h, self.altitude_m, getattr(self, name))
        return out if out.shape else float(out)


@lru_cache(maxsize=64)
def measured_atmosphere(aircraft: str, isa_offset_K: float, lo_m: float, hi_m: float) -> MeasuredAtmosphere:
    """JSBSim's atmosphere under `isa_offset_K` (K) from lo_m to hi_m (m), read after run_ic at each
    altitude of a 100 m grid (about 20 ms for 20 km)."""
    from aircraft.session import Session  # JSBSim only where it is used: a nominal point-mass flight loads none
    sess = Session(aircraft)
    sess.set_isa_offset(isa_offset_K)
    f = sess.fdm
    hs = np.linspace(lo_m, hi_m, int(np.ceil((hi_m - lo_m) / ATMOSPHERE_STEP_M)) + 1)
    rows = []
    f["ic/mach"] = 0.5
    for h in hs:
        f["ic/h-sl-ft"] = h / FT_TO_M
        if not f.run_ic():
            raise RuntimeError(f"JSBSim run_ic failed reading the atmosphere at {h:.0f} m")
        rows.append((f["atmosphere/T-R"] * RANKINE_TO_KELVIN, f["atmosphere/rho-slugs_ft3"] * SLUG_FT3_TO_KG_M3,
                     f["atmosphere/a-fps"] * FT_TO_M, f["atmosphere/density-altitude"] * FT_TO_M))
    a = np.array(rows)
    return MeasuredAtmosphere(float(isa_offset_K), hs, a[:, 0], a[:, 1], a[:, 2], a[:, 3])


@dataclass(frozen=True)
class EngineLookup:
    """Where a JSBSim engine reads its thrust tables ("geometric" or "density" altitude) and the
    exponent of its fuel flow's ambient-temperature factor (0: none)."""

    altitude: str
    tsfc_temperature_exponent: float


@lru_cache(maxsize=32)
def engine_lookup(aircraft: str) -> EngineLookup:
    """What the aircraft's engine XML (the file JSBSim loads) keys its thrust on, and whether its
    fuel flow carries FGTurbine's temperature factor (a plain-number <tsfc>). ValueError if the
    engines disagree or key their thrust on anything else."""
    from aircraft.session import AircraftFiles  # JSBSim only where it is used: a nominal point-mass flight loads none
    found = set()
    for xml in AircraftFiles.find(aircraft).engine_xmls:
        root = ET.parse(xml).getroot()
        if not root.tag.endswith("_engine"):   # a thruster (direct.xml), not an engine
            continue
        keys = {v.text.strip() for fn in root.iter("function") if fn.get("name") in ("MilThrust", "IdleThrust")
                for v in fn.iter("independentVar") if v.get("lookup") == "column" and v.text}
        unknown = keys - set(ENGINE_ALTITUDE_KEYS)
        if len(keys) != 1 or unknown:
            raise ValueError(f"{xml.name}: thrust keyed on {sorted(keys)}; "
                             f"allowed: one of {sorted(ENGINE_ALTITUDE_KEYS)}")
        tsfc = root.find("tsfc")
        plain = tsfc is not None and len(tsfc) == 0 and bool(re.fullmatch(r"\s*[0-9.eE+-]+\s*", tsfc.text or ""))
        found.add((ENGINE_ALTITUDE_KEYS[keys.pop()], FGTURBINE_TSFC_TEMPERATURE_EXPONENT if plain else 0.0))
    if len(found) != 1:
        raise ValueError(f"{aircraft}: engines differ in their lookups {sorted(found)}")
    return EngineLookup(*found.pop())


@dataclass
class ConditionedModel(AircraftModel):
    """The identified model under `FlightConditions` (numpy only: flights, not the planner).

    Weight is the conditioned one; the atmosphere is JSBSim's measured under the offset; the
    engine reads the ISA tables at the altitude JSBSim's engine reads (module docstring).
    """

    base: AircraftModel | None = None
    atmosphere: MeasuredAtmosphere | None = None
    engine: EngineLookup | None = None
    conditions: FlightConditions = field(default_factory=FlightConditions)

    def _air(self, name: str, altitude_m):
        # no offset: the identified tables themselves, exactly as at nominal conditions
        return getattr(self.base, name)(altitude_m) if self.atmosphere is None else self.atmosphere.at(name, altitude_m)

    def temperature_K(self, altitude_m):
        return self._air("temperature_K", altitude_m)

    def density_kg_m3(self, altitude_m):
        return self._air("density_kg_m3", altitude_m)

    def sound_speed_m_s(self, altitude_m):
        return self._air("sound_speed_m_s", altitude_m)

    def engine_altitude_m(self, altitude_m):
        """The altitude (m) at which the ISA engine tables are read for flight at `altitude_m`."""
        if self.engine.altitude == "geometric" or self.atmosphere is None:
            return altitude_m
        return self.atmosphere.at("density_altitude_m", altitude_m)

    def thrust_idle_N(self, altitude_m, mach):
        return self.base.thrust_idle_N(self.engine_altitude_m(altitude_m), mach)

    def thrust_mil_N(self, altitude_m, mach):
        return self.base.thrust_mil_N(self.engine_altitude_m(altitude_m), mach)

    def fuel_flow_N_per_s(self, altitude_m, mach, thrust_fraction):
        # FGTurbine's temperature factor scales thrust x TSFC, not its idle floor (IdleFF, a constant)
        h_e = self.engine_altitude_m(altitude_m)
        ff = self.base.table("fuel_flow_N_per_s", h_e, mach, thrust_fraction)
        if self.engine.tsfc_temperature_exponent and self.atmosphere is not None:
            ratio = self.temperature_K(altitude_m) / self.base.temperature_K(h_e)
            ff = ff * ratio ** self.engine.tsfc_temperature_exponent
        return self.base.with_fuel_floor(ff)


def conditioned_model(model: AircraftModel, conditions: FlightConditions | None) -> AircraftModel:
    """`model` itself at nominal conditions, else a `ConditionedModel` (weight, atmosphere, engine)."""
    if conditions is None or conditions.nominal:
        return model
    lo, hi = model.table_altitude_range_m
    atm = (measured_atmosphere(model.name, float(conditions.isa_offset_K), float(lo), float(hi))
           if conditions.isa_offset_K else None)
    return ConditionedModel(name=model.name, weight_N=model.weight_N * conditions.weight_factor,
                            wing_area_m2=model.wing_area_m2, tables=model.tables, lever_grid=model.lever_grid,
                            tau_of_lever_grid=model.tau_of_lever_grid, provenance=model.provenance,
                            warnings=list(model.warnings), base=model, atmosphere=atm,
                            engine=engine_lookup(model.name), conditions=conditions)


def conditioned_session(aircraft: str, nominal_weight_N: float, conditions: FlightConditions | None,
                        systems: tuple[str, ...] = ()) -> Session:
    """A JSBSim session under `conditions`: weight added to the empty weight, delta-T, and the
    tailwind that every `set_ic` applies; `systems` (`<system>` XML text) loaded with the aircraft."""
    from aircraft.session import (  # JSBSim only where it is used: a nominal point-mass flight loads none
        AircraftChanges,
        Session,
    )
    if conditions is None or conditions.nominal:
        return Session(aircraft, changes=AircraftChanges(systems=systems))
    extra = conditions.extra_weight_lbf(nominal_weight_N)
    sess = Session(aircraft, changes=AircraftChanges(extra_weight_lbf=extra, systems=systems))
    sess.set_isa_offset(conditions.isa_offset_K)
    sess.tailwind_m_s = float(conditions.tailwind_m_s)
    return sess
