"""The JSBSim flight's fast loops as a JSBSim `<system>`, run in C++ between the Python wakes (docs/design.md §6).

What runs here every FAST_LOOPS_EVERY_STEPS JSBSim steps (40 Hz of the 120 Hz), in this order,
before the aircraft's own systems and flight control (so the commands reach the surfaces in the
same step; in the steps between, the surfaces hold the last commands, as a digital FCS's do):

    n-command slew     n_s = n_c rate-limited to N_SLEW (g/s)              (<actuator>; n_c from Python)
    gain schedule      s = clip(q_ref / qbar, s_min, s_max)                (every SCHEDULE_EVERY_STEPS steps)
    load-factor error  se = s (n_s - Nz W / W_app)                          (W / W_app from Python)
    anti-windup        hold = u_prev on a limit and se pushing further into it
    elevator           J += -Ki_n se dt unless hold                        (<pid>, rectangular)
                       u = clip(J - Kp_n se + Kq s q, -1 - trim, 1 - trim)  -> fcs/elevator-cmd-norm
    wings leveller     aileron = -(K_phi phi + K_p p)                       (<pid> as a PD) -> fcs/aileron-cmd-norm
    unlagged fuel      f = `UnlaggedFuelLaw`, F += f dt                     (<pid>, rectangular)

u is a discrete PI with pitch-rate damping (J = -I: nose-up integral, JSBSim's elevator is
positive nose-down) with two choices a discrete PI has to make: the integral enters u in the run
it is updated, and the anti-windup tests the previous run's (clipped) u. dt is the channel's,
FAST_LOOPS_EVERY_STEPS / 120 s. The gains are the registry's `PitchGains`, written into the XML
here and nowhere else. The Python loop writes the load-factor command before the slew, the
weight ratio and the throttle levers at its own rate, and reads the unlagged fuel when it needs
it (`unlagged_lbs`: the integral of the last run plus the steps since at its flow).

The unlagged flow is computed where F4PM's tank drain is (a system, before propulsion: the
thrust of the previous step), so on F4PM the two agree to 0.001 pp of the cost. Integrated at
the loops' rate (a rectangle per run) it differs from the per-step sum by at most dt times the
flow's total variation between two reads (for a smooth flow, dt times its net change, which a
whole cycle returns to zero).

Why 40 Hz: the load-factor loop's crossover is a few rad/s (the F-4's short period), where a
zero-order hold at 40 Hz lags by a few degrees. Its cost counts against the flight loop (docs/design.md §10,
`benchmarks/flight_loop.py`): in instructions inside FGFDMExec::Run (callgrind, 8000 steps of
F4PM's trimmed benchmark flight) bare JSBSim takes 42,400 a step, with this system 44,700
(+5.4 %); the same loops and the unlagged fuel at every step took 47,070 (+11 %).

Component semantics (JSBSim 1.3: FGPID.cpp, FGActuator.cpp, FGFCSChannel.h, FGFCS.cpp): a `<pid>`
outputs Kp input + total + Kd pvdot, adds Ki dt input to its total per run (`type="rect"`)
unless its `<trigger>` is non-zero, and takes a new total when
`<name>/initial-integrator-value` is written; its dt is the channel's (the step times
`execrate`). An `<actuator>`'s rate limit starts from its input on its first run. A channel with
`execrate` k runs on the k-th step it is enabled, and every k-th after. JSBSim runs
FGPropagate first in a step and FGAuxiliary after the systems, so a component reads this step's
states (q, phi, p) but the previous step's Nz and qbar, and this step's output of a component
above it. A channel with `execute=` runs only while that property is non-zero, so the loops
stay off through the set-up, the trim and the engines' settling; `engage` starts them.

JSBSim's function trees cost ~15-30 ns a node, so the loops here are few and small; the range
(a trapezoid in Python at every wake) and the guidance stay in Python.

All properties carry the `cruise-dash/` prefix; JSBSim units (ft, lb, psf) at this edge only.
"""
from __future__ import annotations

from aircraft.registry import PitchGains
from aircraft.units import PSF_TO_PA

from .unlagged_fuel import UnlaggedFuelLaw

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
FAST_LOOPS_EVERY_STEPS = 3    # 40 Hz (see the module docstring)
# qbar changes over seconds: the schedule at 5 Hz is the 120 Hz one to a fraction of a percent
SCHEDULE_EVERY_STEPS = 24


def loop_system_xml(gains: PitchGains, fuel: UnlaggedFuelLaw, n_slew_per_s: float,
                    fast_every_steps: int = FAST_LOOPS_EVERY_STEPS,
                    schedule_every_steps: int = SCHEDULE_EVERY_STEPS) -> str:
    """The `<system>` element (XML text) of the fast loops for one aircraft.

    `n_slew_per_s` (g/s) bounds the rate of the load-factor command; `gains` are the registry's,
    `fuel` the aircraft's unlagged-fuel law;
    the fast loops run every `fast_every_steps` JSBSim steps, the gain schedule every
    `schedule_every_steps`.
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
 <channel name="{PREFIX} fast loops" execute="{ENGAGED}" execrate="{int(fast_every_steps)}">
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
  <fcs_function name="{UNLAGGED_FLOW_PPS}"><function>{fuel.xml_function()}</function></fcs_function>
  <pid name="{UNLAGGED_LBS}"><input>{UNLAGGED_FLOW_PPS}</input><ki type="rect">1</ki></pid>
 </channel>
</system>
"""


class LoopsAlreadyFlown(RuntimeError):
    """A session whose loop system has flown once: its slew actuator keeps that flight's state."""


def engage(sess, weight_ratio: float, elevator_limits: tuple[float, float] = (-1.0, 1.0)) -> None:
    """Start the loops of a session loaded with `loop_system_xml`, after its trim: the elevator
    limits from the pitch trim JSBSim's trim left (held in flight) and the range of command + trim
    the aircraft's FCS passes to the surface (`elevator_limits`, registry.AircraftFacts), the
    load-factor command at level flight, the weight ratio W / W_app, every integrator at 0.

    The slew actuator cannot be reset from outside (JSBSim re-initialises it only in a trim or
    a model reset), so a session flies its loops once: a second engage raises LoopsAlreadyFlown."""
    f = sess.fdm
    if f[ENGAGED] != 0.0:
        raise LoopsAlreadyFlown(f"{sess.name}: this session's loops have flown; load a new session")
    trim = f["fcs/pitch-trim-cmd-norm"]
    f[ELEVATOR_MIN], f[ELEVATOR_MAX] = elevator_limits[0] - trim, elevator_limits[1] - trim
    f[N_CMD] = 1.0
    f[WEIGHT_RATIO] = float(weight_ratio)
    for name in INTEGRATORS:
        f[f"{name}/initial-integrator-value"] = 0.0
    f[ENGAGED] = 1.0


def unlagged_lbs(integral_lbs: float, flow_pps: float, steps_since_engage: int, dt_s: float,
                 fast_every_steps: int = FAST_LOOPS_EVERY_STEPS) -> float:
    """The unlagged fuel (lb) burnt since `engage`, `steps_since_engage` steps of `dt_s` s later:
    the loops' integral (UNLAGGED_LBS) up to their last run plus the steps since at its flow
    (UNLAGGED_FLOW_PPS, lb/s). The loops run on every `fast_every_steps`-th engaged step, so
    before their first run this is 0 (a constant offset of k - 1 steps' fuel at the start)."""
    return integral_lbs + (steps_since_engage % fast_every_steps) * dt_s * flow_pps
