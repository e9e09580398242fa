"""How the elevator command reaches the surface, and the pitch gains that follow from it, measured.

The harness's load-factor loop writes `fcs/elevator-cmd-norm` (sim_validation.flight.loop_system). What
happens between that command and the surface is the aircraft's FCS, measured here on a frozen
airframe through the pitching moment (the one quantity every aircraft's surface acts on, whatever
it names its surface properties):

- the command range the surface follows: JSBSim clips `elevator-cmd-norm + pitch-trim-cmd-norm`
  somewhere (the 737 at +-1, the F-16's override at -1 and 0.44); beyond the clip the moment stops
  changing. The limits are found by bisection on that flat, and every elevator trim is bracketed
  inside them;
- the kind of path: `static` (the moment follows the command in the same IC: a summer and a
  scale), `actuated` (an actuator or kinematic element in between: the moment follows the command
  over time, and in an IC under JSBSim's trim status, which sets those elements to their
  commands), or `integrating` (a fly-by-wire FCS integrates the command: the moment drifts on a
  frozen airframe whatever the IC). The last is refused unless the registry names the FCS's own
  switch that drives the surface directly (`AircraftFacts.fcs_settings`, the F-16's
  fcs/fbw-override).

The pitch gains come from the static gain of the trimmed polar: the change of the trimmed lift
coefficient per unit of command at the reference Mach, times q S / W, is the load factor one unit
of command holds in a steady pull-up (g per unit). The registry's hand-tuned F4PM gains put the
load-factor loop near 2 rad/s on F4PM's 9 g per unit at 14 kPa (aircraft.registry.PitchGains);
another aircraft gets the same loop: its gains are F4PM's scaled by 9 g / its g per unit, at its
own dynamic pressure, and the gain schedule (q_ref / qbar) carries them across the envelope. The
integral gain is then capped by the airframe's measured elevator step response
(`aircraft.pitch_response`): the same loop on a slower, lightly damped short period oscillates.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from .registry import PitchGains

STATIC, ACTUATED, INTEGRATING = "static", "actuated", "integrating"
PROBE_ALPHA_RAD = math.radians(2.0)
LIMIT_GRID = np.linspace(-1.0, 1.0, 41)
LIMIT_XTOL = 1e-6              # command resolution of the measured limits
FLAT_REL = 1e-9                # a moment this close (relative) to the clipped one is on the flat
FROZEN_STEPS = 60              # 0.5 s of frozen steps at 120 Hz: a 0.3 s kinematic has arrived
PATH_DRIFT_SHARE = 0.01        # a static surface moves the moment by less than this share of its step
# F4PM, the aircraft the registry's default gains were tuned on: its static gain (g per unit of
# normalised elevator) at the dynamic pressure those gains hold at (PitchGains.q_ref_Pa)
F4PM_G_PER_UNIT = 9.0


@dataclass(frozen=True)
class PitchPath:
    """What the elevator command does to the surface: its limits (on command + trim) and kind."""

    kind: str = STATIC
    command_limits: tuple[float, float] = (-1.0, 1.0)

    @property
    def settle_in_ic(self) -> bool:
        """True if an IC must run under trim status for the surface to be at its command."""
        return self.kind == ACTUATED

    def as_dict(self) -> dict:
        return asdict(self)


def _moment(s, mach: float, h_m: float, cmd: float, settle: bool) -> float:
    s.set_ic(h_m, mach, alpha_rad=PROBE_ALPHA_RAD, lever=0.0, elevator_cmd_norm=cmd, settle_actuators=settle)
    return s["moments/m-aero-lbsft"]


def _after_frozen_steps(s) -> float:
    """The pitching moment after FROZEN_STEPS steps of the frozen airframe (lbf ft)."""
    s.freeze()
    try:
        s.run(FROZEN_STEPS)
        return s["moments/m-aero-lbsft"]
    finally:
        s.freeze(False)


def path_kind(s, mach: float, h_m: float) -> str:
    """STATIC, ACTUATED or INTEGRATING (module docstring), from a command step of -0.2 from 0.

    The moment's change over frozen steps after an IC at the stepped command is compared with
    the step's own effect on the moment: within PATH_DRIFT_SHARE of it the surface was there in
    the IC. (A frozen airframe still drifts a little: the fuel burnt in the steps moves the CG.)"""
    _moment(s, mach, h_m, 0.0, True)
    before = _after_frozen_steps(s)
    ic = _moment(s, mach, h_m, -0.2, False)
    after = _after_frozen_steps(s)
    effect = abs(after - before)
    if effect == 0.0:
        raise ValueError(f"{s.name}: the pitching moment does not move with fcs/elevator-cmd-norm at M {mach:g}")
    if abs(after - ic) <= PATH_DRIFT_SHARE * effect:
        return STATIC
    _moment(s, mach, h_m, 0.0, True)
    ic = _moment(s, mach, h_m, -0.2, True)
    return ACTUATED if abs(_after_frozen_steps(s) - ic) <= PATH_DRIFT_SHARE * effect else INTEGRATING


def _limit(moment, inside: float, outside: float) -> float:
    """The command between `inside` (where the moment still moves) and `outside` (on the flat
    beyond the clip) at which the flat starts, by bisection to LIMIT_XTOL."""
    flat = moment(outside)
    scale = max(abs(flat), 1.0)
    while abs(outside - inside) > LIMIT_XTOL:
        mid = 0.5 * (inside + outside)
        if abs(moment(mid) - flat) <= FLAT_REL * scale:
            outside = mid
        else:
            inside = mid
    return outside


def command_limits(s, mach: float, h_m: float, settle: bool) -> tuple[float, float]:
    """The command range the surface follows (on elevator-cmd-norm with no pitch trim)."""
    def moment(c):
        return _moment(s, mach, h_m, c, settle)

    m = np.array([moment(c) for c in LIMIT_GRID])
    scale = np.max(np.abs(m))
    moving = np.flatnonzero(np.abs(np.diff(m)) > FLAT_REL * scale)
    if moving.size == 0:
        raise ValueError(f"{s.name}: the pitching moment does not move with fcs/elevator-cmd-norm at M {mach:g}")
    i0, i1 = moving[0], moving[-1] + 1        # LIMIT_GRID[i0]..[i1] spans the moving part
    lo = -1.0 if i0 == 0 else _limit(moment, LIMIT_GRID[i0 + 1], LIMIT_GRID[i0])
    hi = 1.0 if i1 == len(LIMIT_GRID) - 1 else _limit(moment, LIMIT_GRID[i1 - 1], LIMIT_GRID[i1])
    return float(lo), float(hi)


def measure_path(s, mach: float, h_m: float) -> PitchPath:
    """The aircraft's PitchPath at (Mach, h [m]); ValueError (one line) on an integrating FCS."""
    kind = path_kind(s, mach, h_m)
    if kind == INTEGRATING:
        raise ValueError(f"{s.name}: its FCS integrates fcs/elevator-cmd-norm (fly-by-wire): the surface drifts on a "
                         "frozen airframe; allowed: an FCS that passes the command to the surface, or a registry "
                         "entry naming the FCS's own direct-surface switch (aircraft.registry.OVERRIDES)")
    return PitchPath(kind, command_limits(s, mach, h_m, kind == ACTUATED))


def gains_from_static_gain(g_per_unit: float, q_ref_Pa: float) -> PitchGains:
    """F4PM's loop on another aircraft: its gains scaled by F4PM_G_PER_UNIT / `g_per_unit` (g per
    unit of command at `q_ref_Pa`), scheduled from that dynamic pressure [Pa]."""
    if not (math.isfinite(g_per_unit) and g_per_unit > 0):
        raise ValueError(f"static gain {g_per_unit!r} g per unit of elevator: must be finite and > 0 "
                         "(more nose-up command, more lift)")
    base, k = PitchGains(), F4PM_G_PER_UNIT / g_per_unit
    return PitchGains(ki_n=base.ki_n * k, kp_n=base.kp_n * k, kq=base.kq * k, q_ref_Pa=float(q_ref_Pa),
                      path_q_ref_Pa=float(q_ref_Pa))


def static_gain_g_per_unit(model, trimmed, ref: dict, cl_half_width: float = 0.15) -> float:
    """Load factor per unit of command (g) the trimmed polar holds at the reference point `ref`
    (envelope.reference_point): -dCL/d(command) at its Mach (the sweep's nearest) by a least-squares
    line through the trimmed points within `cl_half_width` of its lift coefficient, times
    q S / W there. `trimmed` is the sweep's identification.TrimmedSweep."""
    i = int(np.argmin(np.abs(np.asarray(trimmed.mach) - ref["mach"])))
    cl, el = np.asarray(trimmed.cl[i]), np.asarray(trimmed.elevator[i])
    near = np.abs(cl - ref["lift_coefficient"]) <= cl_half_width
    if near.sum() < 3:
        raise ValueError(f"{model.name}: {int(near.sum())} trimmed points within {cl_half_width} of CL "
                         f"{ref['lift_coefficient']:.3f} at M {trimmed.mach[i]:.3f}; need 3 to fit dCL/d(elevator)")
    slope = np.polyfit(el[near], cl[near], 1)[0]
    qs_per_w = ref["dynamic_pressure_Pa"] * model.wing_area_m2 / model.weight_N
    return float(-slope * qs_per_w)
