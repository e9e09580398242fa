"""The fuel JSBSim's engines would burn with no fuel-flow lag: the law, read from the engine XMLs
JSBSim loads, and its evaluation from a session's properties (docs/design.md §6, honest fuel).

One law, two evaluations: `UnlaggedFuelLaw.xml_function` for the loop system, which integrates
it inside JSBSim beside the tanks' own drain (`loop_system`; `lag_share_pp` is the difference of
the two), and `UnlaggedFuel` in Python, the settled-fuel check against JSBSim.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from aircraft.session import AircraftFiles, Session

# FGTurbine (JSBSim 1.3) floors its fuel flow at IdleFF = milthrust^0.2 * 107 pph per engine
IDLE_FF_EXPONENT = 0.2
IDLE_FF_PPH_COEFF = 107.0
S_PER_H = 3600.0
IDEAL_FUEL_FLOW = "ideal-fuel-flow-pps"


def idle_fuel_flow_pps(engine_xml: Path) -> float:
    """FGTurbine's idle fuel-flow floor (lb/s) of one engine: milthrust^0.2 * 107 pph, milthrust
    (lbf) read from the engine XML JSBSim loaded. Raises ValueError if it has no <milthrust>."""
    el = ET.parse(engine_xml).getroot().find("milthrust")
    if el is None or el.text is None:
        raise ValueError(f"{engine_xml}: no <milthrust>, cannot compute FGTurbine's idle fuel flow")
    return float(el.text) ** IDLE_FF_EXPONENT * IDLE_FF_PPH_COEFF / S_PER_H


def bleed_share(engine_xml: Path) -> float:
    """FGTurbine's `<bleed>` of one engine (0 where absent): the share of the thrust it takes off
    after computing its fuel flow, so that thrust-lbs x tsfc undercounts the fuel by that share."""
    el = ET.parse(engine_xml).getroot().find("bleed")
    return float(el.text) if el is not None and el.text and el.text.strip() else 0.0


def engine_xml_per_engine(files: AircraftFiles) -> list[Path]:
    """The engine XML of each engine, in JSBSim's engine order (the aircraft XML's <engine> tags)."""
    by_stem = {p.stem: p for p in files.engine_xmls}
    refs = [e.get("file") for e in ET.parse(files.aircraft_xml).getroot().iter("engine")]
    if not refs or any(r not in by_stem for r in refs):
        raise ValueError(f"{files.name}: engine files {refs} do not match the engine XMLs {sorted(by_stem)}")
    return [by_stem[r] for r in refs]


def _defines_ideal_flow(engine_xml: Path) -> bool:
    """True if the engine XML defines `propulsion/engine[#]/ideal-fuel-flow-pps` (F4PM's T / Isp)."""
    return any((f.get("name") or "").endswith("/" + IDEAL_FUEL_FLOW)
               for f in ET.parse(engine_xml).getroot().iter("function"))


@dataclass(frozen=True)
class UnlaggedFuelLaw:
    """The fuel flow JSBSim itself computes with no lag (lb/s), summed over engines:

    per engine max(thrust-lbs / (1 - bleed) x tsfc / 3600, IdleFF), the target FGTurbine's lagged
    fuel flow seeks (at +1000 pph/s) and its idle floor (FGTurbine computes the fuel flow on the
    thrust before its <bleed> share comes off: thrust-lbs is after it), plus the engine's
    `ideal-fuel-flow-pps` where its
    XML defines it (F4PM: thrust / Isp, which its fuel system drains through the tanks; its tsfc
    is 0, so the engine term is just the 0.0024 % idle floor). IdleFF is computed from the engine
    XML's <milthrust> (`idle_fuel_flow_pps`), not measured; the settled-fuel test checks it
    against JSBSim. "Unlagged" removes the fuel-flow seek only: thrust still follows JSBSim's N2
    spool, and thrust-lbs is JSBSim's net thrust. Dry only: FGTurbine's afterburner burns
    thrust x atsfc instead, and the controllers never light it (lever <= 0.99).
    """

    idle_pps: tuple[float, ...]    # per engine, lb/s
    ideal: tuple[bool, ...]        # per engine: its XML defines ideal-fuel-flow-pps
    bleed: tuple[float, ...]       # per engine: FGTurbine's <bleed> share (0 where the XML has none)

    @classmethod
    def of(cls, files: AircraftFiles) -> "UnlaggedFuelLaw":
        """The law of the aircraft whose files JSBSim loads."""
        xmls = engine_xml_per_engine(files)
        return cls(tuple(idle_fuel_flow_pps(p) for p in xmls), tuple(_defines_ideal_flow(p) for p in xmls),
                   tuple(bleed_share(p) for p in xmls))

    def xml_function(self) -> str:
        """The law as a JSBSim <function> body (lb/s), for the loop system."""
        parts = []
        for thrust, tsfc, idle, ideal, scale in self.terms():
            parts.append(f"<max><product><p>{thrust}</p><p>{tsfc}</p><v>{scale!r}</v></product>"
                         f"<v>{idle!r}</v></max>")
            if ideal:
                parts.append(f"<p>{ideal}</p>")
        return "<sum>" + "".join(parts) + "</sum>" if len(parts) > 1 else parts[0]

    def terms(self) -> list[tuple[str, str, float, str | None, float]]:
        """Per engine: (thrust property, tsfc property, idle floor lb/s, ideal-flow property or None,
        the factor from thrust-lbs x tsfc to lb/s: 1 / (3600 (1 - bleed)))."""
        return [(f"propulsion/engine[{i}]/thrust-lbs", f"propulsion/engine[{i}]/tsfc", idle,
                 f"propulsion/engine[{i}]/{IDEAL_FUEL_FLOW}" if ideal else None,
                 1.0 / S_PER_H if b == 0.0 else 1.0 / (S_PER_H * (1.0 - b)))
                for i, (idle, ideal, b) in enumerate(zip(self.idle_pps, self.ideal, self.bleed, strict=True))]


class UnlaggedFuel:
    """`UnlaggedFuelLaw` evaluated in Python from a session's properties (lb/s): the independent
    evaluation the tests hold JSBSim's settled fuel flow and the loop system's integral against."""

    def __init__(self, sess: Session) -> None:
        nd = sess.node
        self._terms = [(nd(thr).get_double_value, nd(tsfc).get_double_value, idle,
                        nd(ideal).get_double_value if ideal else None, scale)
                       for thr, tsfc, idle, ideal, scale in UnlaggedFuelLaw.of(sess.files).terms()]

    def pps(self) -> float:
        """The unlagged fuel flow now, lb/s."""
        tot = 0.0
        for thr, tsfc, idle, ideal, scale in self._terms:
            f = thr() * tsfc() * scale
            tot += f if f > idle else idle
            if ideal is not None:
                tot += ideal()
        return tot
