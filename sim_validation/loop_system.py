"""The JSBSim flight's fast loops as a JSBSim `<system>`, run in C++ at every step (DESIGN 6).

What runs here every JSBSim step (120 Hz), in this order, before the aircraft's own systems and
flight control (so the commands reach the surfaces in the same step):

    n-command slew     n_s = n_c rate-limited to N_SLEW (g/s)              (<actuator>; n_c from Python)
    gain schedule      s = clip(q_ref / qbar, s_min, s_max)
    load-factor error  se = s (n_s - Nz W / W_app)                          (W / W_app from Python)
    anti-windup        hold = u_prev on a limit and se pushing further into it
    elevator           J += -Ki_n se dt unless hold                        (<pid>, rectangular)
                       u = clip(J - Kp_n se + Kq s q, -1 - trim, 1 - trim)  -> fcs/elevator-cmd-norm
    wings leveller     aileron = -(K_phi phi + K_p p)                       (<pid> as a PD) -> fcs/aileron-cmd-norm
    unlagged fuel      F += f_unlagged dt, every FUEL_EVERY_STEPS steps     (`UnlaggedFuelLaw`, trapezoid)

u is `controllers.ElevatorLoop`'s command (J = -I: nose-up integral, JSBSim's elevator is positive
nose-down), with two differences of one step (1/120 s) that a discrete PI has to choose: the
integral enters u in the step it is updated, and the anti-windup tests the previous step's
(clipped) u. The gains are the registry's `PitchGains`, written into the XML here and nowhere
else. The Python loop writes the load-factor command before the slew, the weight ratio and the
throttle levers at its own rate, and reads the unlagged fuel integral when it needs it.

Component semantics (JSBSim 1.3: FGPID.cpp, FGActuator.cpp, FGFCSChannel.h, FGFCS.cpp): a `<pid>`
outputs Kp input + total + Kd pvdot, adds Ki dt input to its total per run (`type="rect"`; `trap`
adds Ki dt (input + previous input) / 2) unless its `<trigger>` is non-zero, and takes a new
total when `<name>/initial-integrator-value` is written; its dt is the channel's (the step times
`execrate`). An `<actuator>`'s rate limit starts from its input on its first run. JSBSim runs
FGPropagate first in a step and FGAuxiliary after the systems, so a component reads this step's
states (q, phi, p) but the previous step's Nz and qbar, and this step's output of a component
above it. A channel with `execute=` runs only while that property
is non-zero, so the loops stay off through the set-up, the trim and the engines' settling;
`engage` starts them.

The per-step cost counts against the flight loop (DESIGN 8; benchmarks/flight_loop.py): JSBSim's
function trees cost ~15-30 ns a node, so the loops here are few and small; the range (a
trapezoid in Python at every wake, as exact as JSBSim's integrator at this size) and the guidance
stay in Python.

All properties carry the `cruise-dash/` prefix; JSBSim units (ft, lb, psf) at this edge only.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from aircraft.registry import PitchGains
from aircraft.session import AircraftFiles
from aircraft.units import PSF_TO_PA

PREFIX = "cruise-dash"
ENGAGED = f"{PREFIX}/engaged"
N_CMD = f"{PREFIX}/n-cmd-g"                       # written by Python: the path loop's load factor
WEIGHT_RATIO = f"{PREFIX}/weight-ratio"           # written by Python: W / W_app
N_SLEWED = f"{PREFIX}/n-cmd-slewed-g"
N_SLEW_RATE = f"{PREFIX}/n-cmd-slew-rate-g_s"
SCHEDULE = f"{PREFIX}/pitch/gain-schedule"
KP = f"{PREFIX}/pitch/kp-norm_g"                  # the scheduled gains of the elevator's <pid>
KI = f"{PREFIX}/pitch/ki-norm_g_s"
KD = f"{PREFIX}/pitch/kd-norm_rad_s"
N_ERROR = f"{PREFIX}/pitch/n-error-g"
HOLD = f"{PREFIX}/pitch/integrator-hold"
ELEVATOR = f"{PREFIX}/pitch/elevator-cmd-norm"      # the PI + damping, JSBSim's <pid>
ELEVATOR_MIN = f"{PREFIX}/pitch/elevator-min-norm"  # -1 - trim, written when the loops engage
ELEVATOR_MAX = f"{PREFIX}/pitch/elevator-max-norm"  # 1 - trim
AILERON = f"{PREFIX}/roll/aileron-cmd-norm"
UNLAGGED_FLOW_PPS = f"{PREFIX}/unlagged-fuel-flow-pps"
UNLAGGED_LBS = f"{PREFIX}/unlagged-fuel-lbs"
# the integrators `engage` resets (their totals start at 0)
INTEGRATORS = (ELEVATOR, UNLAGGED_LBS)
# qbar changes over seconds: the schedule at 10 Hz is the 120 Hz one to a fraction of a percent
SCHEDULE_EVERY_STEPS = 12
FUEL_EVERY_STEPS = 1          # every step: read between runs the integral is stale (at 4, a +0.11 pp fake lag on F4PM)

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

    per engine max(thrust-lbs x tsfc / 3600, IdleFF), the target FGTurbine's lagged fuel flow
    seeks (at +1000 pph/s) and its idle floor, plus the engine's `ideal-fuel-flow-pps` where its
    XML defines it (F4PM: thrust / Isp, which its fuel system drains through the tanks; its tsfc
    is 0, so the engine term is just the 0.0024 % idle floor). IdleFF is computed from the engine
    XML's <milthrust> (`idle_fuel_flow_pps`), not measured; the settled-fuel test checks it
    against JSBSim. "Unlagged" removes the fuel-flow seek only: thrust still follows JSBSim's N2
    spool, and thrust-lbs is JSBSim's net thrust. Dry only: FGTurbine's afterburner burns
    thrust x atsfc instead, and the controllers never light it (lever <= 0.99).

    One law, two evaluations: `xml_function` for the loop system (integrated at every step) and
    `terms` for Python (`jsbsim_runner.UnlaggedFuel`, the settled-fuel check).
    """

    idle_pps: tuple[float, ...]    # per engine, lb/s
    ideal: tuple[bool, ...]        # per engine: its XML defines ideal-fuel-flow-pps

    @classmethod
    def of(cls, files: AircraftFiles) -> "UnlaggedFuelLaw":
        """The law of the aircraft whose files JSBSim loads."""
        xmls = engine_xml_per_engine(files)
        return cls(tuple(idle_fuel_flow_pps(p) for p in xmls), tuple(_defines_ideal_flow(p) for p in xmls))

    def terms(self) -> list[tuple[str, str, float, str | None]]:
        """Per engine: (thrust property, tsfc property, idle floor lb/s, ideal-flow property or None)."""
        return [(f"propulsion/engine[{i}]/thrust-lbs", f"propulsion/engine[{i}]/tsfc", idle,
                 f"propulsion/engine[{i}]/{IDEAL_FUEL_FLOW}" if ideal else None)
                for i, (idle, ideal) in enumerate(zip(self.idle_pps, self.ideal, strict=True))]

    def xml_function(self) -> str:
        """The law as a JSBSim <function> body (lb/s)."""
        parts = []
        for thrust, tsfc, idle, ideal in self.terms():
            parts.append(f"<max><product><p>{thrust}</p><p>{tsfc}</p><v>{1.0 / S_PER_H!r}</v></product>"
                         f"<v>{idle!r}</v></max>")
            if ideal:
                parts.append(f"<p>{ideal}</p>")
        return "<sum>" + "".join(parts) + "</sum>" if len(parts) > 1 else parts[0]


def loop_system_xml(gains: PitchGains, fuel: UnlaggedFuelLaw, n_slew_per_s: float,
                    schedule_every_steps: int = SCHEDULE_EVERY_STEPS, fuel_every_steps: int = FUEL_EVERY_STEPS) -> str:
    """The `<system>` element (XML text) of the fast loops for one aircraft.

    `n_slew_per_s` (g/s) bounds the rate of the load-factor command; `gains` are the registry's;
    the gain schedule runs every `schedule_every_steps` JSBSim steps, the unlagged fuel is
    integrated every `fuel_every_steps` (trapezoid).
    """
    g = gains
    q_ref_psf = g.q_ref_Pa / PSF_TO_PA

    def scheduled(name: str, gain: float) -> str:
        return (f'<fcs_function name="{name}"><function><product><v>{gain!r}</v><p>{SCHEDULE}</p></product>'
                f'</function></fcs_function>')

    return f"""<system name="{PREFIX}-loops">
 <property value="0">{ENGAGED}</property>
 <property value="1">{N_CMD}</property>
 <property value="1">{WEIGHT_RATIO}</property>
 <property value="-1">{ELEVATOR_MIN}</property>
 <property value="1">{ELEVATOR_MAX}</property>
 <channel name="{PREFIX} gain schedule" execrate="{int(schedule_every_steps)}">
  <fcs_function name="{SCHEDULE}">
   <function><quotient><v>{q_ref_psf!r}</v><p>aero/qbar-psf</p></quotient></function>
   <clipto><min>{g.s_min!r}</min><max>{g.s_max!r}</max></clipto>
  </fcs_function>
  {scheduled(KP, -g.kp_n)}
  {scheduled(KI, -g.ki_n)}
  {scheduled(KD, g.kq)}
 </channel>
 <channel name="{PREFIX} fast loops" execute="{ENGAGED}">
  <actuator name="{N_SLEWED}"><input>{N_CMD}</input><rate_limit>{float(n_slew_per_s)!r}</rate_limit></actuator>
  <fcs_function name="{N_ERROR}">
   <function><difference><p>{N_SLEWED}</p><product><p>accelerations/Nz</p><p>{WEIGHT_RATIO}</p></product></difference></function>
  </fcs_function>
  <fcs_function name="{HOLD}">
   <description>u on a limit (+1 at the top, -1 at the bottom) times e below 0: e pushes further</description>
   <function><lt><product><p>{N_ERROR}</p>
    <difference><ge><p>{ELEVATOR}</p><p>{ELEVATOR_MAX}</p></ge><le><p>{ELEVATOR}</p><p>{ELEVATOR_MIN}</p></le></difference>
   </product><v>0</v></lt></function>
  </fcs_function>
  <pid name="{ELEVATOR}">
   <input>{N_ERROR}</input><kp>{KP}</kp><ki type="rect">{KI}</ki><kd>{KD}</kd><pvdot>velocities/q-rad_sec</pvdot>
   <trigger>{HOLD}</trigger><clipto><min>{ELEVATOR_MIN}</min><max>{ELEVATOR_MAX}</max></clipto>
   <output>fcs/elevator-cmd-norm</output>
  </pid>
  <pid name="{AILERON}">
   <input>attitude/phi-rad</input><kp>{-g.k_phi!r}</kp><kd>{-g.k_p!r}</kd><pvdot>velocities/p-rad_sec</pvdot>
   <output>fcs/aileron-cmd-norm</output>
  </pid>
 </channel>
 <channel name="{PREFIX} unlagged fuel" execute="{ENGAGED}" execrate="{int(fuel_every_steps)}">
  <fcs_function name="{UNLAGGED_FLOW_PPS}"><function>{fuel.xml_function()}</function></fcs_function>
  <pid name="{UNLAGGED_LBS}"><input>{UNLAGGED_FLOW_PPS}</input><ki type="trap">1</ki></pid>
 </channel>
</system>
"""


class LoopsAlreadyFlown(RuntimeError):
    """A session whose loop system has flown once: its slew actuator keeps that flight's state."""


def engage(sess, weight_ratio: float) -> None:
    """Start the loops of a session loaded with `loop_system_xml`, after its trim: the elevator
    limits from the pitch trim JSBSim's trim left (held in flight), the load-factor command at
    level flight, the weight ratio W / W_app, every integrator at 0.

    The slew actuator cannot be reset from outside (JSBSim re-initialises it only in a trim or
    a model reset), so a session flies its loops once: a second engage raises LoopsAlreadyFlown."""
    f = sess.fdm
    if f[ENGAGED] != 0.0:
        raise LoopsAlreadyFlown(f"{sess.name}: this session's loops have flown; load a new session")
    trim = f["fcs/pitch-trim-cmd-norm"]
    f[ELEVATOR_MIN], f[ELEVATOR_MAX] = -1.0 - trim, 1.0 - trim
    f[N_CMD] = 1.0
    f[WEIGHT_RATIO] = float(weight_ratio)
    for name in INTEGRATORS:
        f[f"{name}/initial-integrator-value"] = 0.0
    f[ENGAGED] = 1.0
