"""Guidance shared by both simulators: profile + aircraft state -> commands (docs/design.md §5.6, §6).

The guidance walks a `Profile`'s segments in order, switching on their end conditions, and
counts cycles: pass 0 is the settling pass, passes 1..N are the measured cycles. For a profile
with `notes["settling_range_m"]` (the steady-state profile) the settling pass is segment 0 flown
for that range only instead of the whole profile.

Commands (attributes of `Guidance`, updated by `update`):
- `altitude_cmd_m`: the altitude to be at now;
- `gamma_ff_rad`: the flight-path angle the command moves with (feed-forward);
- `thrust_fraction_cmd`: the fixed thrust fraction, or NaN when `mach_cmd` is to be held
  (autothrottle);
- `mach_cmd`: the Mach to hold by autothrottle, None unless the segment is a "hold";
- `load_factor_ff`: a track segment's planned load factor (NaN if the profile has none);
- `gamma_rate_ff_rad_s`: a track segment's planned d(gamma)/dt = (d gamma / dR) V (0 otherwise).

Per law:
- "hold": altitude and Mach of the segment (autothrottle), gamma 0;
- "command": h_c(E) interpolated in the segment's table at the current energy, tau fixed; the
  feed-forward climb angle is atan((dh_c/dE) (dE/dR)_plan), the slope of the planned path, with
  the segment's planned mean energy change per metre of range, dE/dR (not a measured energy
  rate: see `_enter`);
- "track": h(R), gamma(R), tau(R) (and n(R)) interpolated at the range flown since the segment
  started; with a speed table (energy varying along the track) tau(R) plus ENERGY_GAIN_PER_M
  times the energy error against E(R), clipped to [0, 1].

Everything here is scalar pure Python (bisect on lists): it runs inside the 120 Hz flight loop.
"""
from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass

from planner.profiles.profile import Profile, Segment

NAN = float("nan")
_MIN_SPEED_M_S = 1.0   # guards the climb-angle division at (unflyable) zero speed
BLEND_S = 15.0          # shortest fade of a switch's step in the altitude command (s)
BLEND_RATE_M_S = 15.0   # mean climb rate of the fade (the peak is 1.5 times this)
BLEND_MAX_SIN_GAMMA = 0.9   # the faded feed-forward path angle stays within +-64 deg
# A track with a speed table (the periodic optimum, energy varying along it): thrust fraction added
# per metre of energy below the plan (1/m). Full throttle span at 100 m of error: the correction
# acts where the plan's tau is off its bounds, and against the one bound it is not at on the
# bang-bang arcs (too much energy at full thrust, too little at idle).
ENERGY_GAIN_PER_M = 0.01


def interp(x: float, xs: list[float], ys: list[float]) -> float:
    """numpy.interp for one float (clamped at the ends), without numpy's call overhead."""
    if x <= xs[0]:
        return ys[0]
    if x >= xs[-1]:
        return ys[-1]
    i = bisect_right(xs, x)
    x0, x1 = xs[i - 1], xs[i]
    return ys[i - 1] + (ys[i] - ys[i - 1]) * (x - x0) / (x1 - x0)


def slope(x: float, xs: list[float], ys: list[float]) -> float:
    """d(ys)/d(xs) of the linear interpolant at x (0 outside the table)."""
    if x < xs[0] or x > xs[-1]:
        return 0.0
    i = min(max(bisect_right(xs, x), 1), len(xs) - 1)
    return (ys[i] - ys[i - 1]) / (xs[i] - xs[i - 1])


@dataclass
class SwitchEvent:
    """One segment switch (or the start of the flight / of a cycle).

    `cycle` and `segment` are those being entered; cycle 0 is the settling pass. Time in s,
    range, energy and altitude in m, cumulative fuel in N (weight).
    """

    cycle: int
    segment: int
    time_s: float
    range_m: float
    energy_m: float
    altitude_m: float
    fuel_N: float = NAN          # cumulative, filled in by the runner
    unlagged_fuel_N: float = NAN  # cumulative unlagged fuel JSBSim computes (N), filled in by the runner
    row: int = -1                # history row recorded at the switch


class Guidance:
    """Profile -> commands. Call `start(...)` once, then `update(...)` at the guidance rate.

    The commands are the attributes listed in the module docstring (altitude in m, angles in
    rad, their rate in rad/s, thrust fraction, Mach and load factor dimensionless).
    """

    def __init__(self, profile: Profile, cycles: int | None = None) -> None:
        profile.validate()
        self.profile = profile
        self.cycles = int(profile.cycles_default if cycles is None else cycles)
        if self.cycles < 1:
            raise ValueError(f"cycles must be >= 1, got {self.cycles}")
        self.settling_range_m = profile.notes.get("settling_range_m") if profile.notes else None
        if self.settling_range_m is not None and profile.segments[0].law != "hold":
            raise ValueError("settling_range_m needs a first segment with the hold law")
        self.segments: list[Segment] = profile.segments
        # per-segment tables as plain lists (fast scalar interpolation)
        self._tables = []
        for s in self.segments:
            if s.law == "command":
                self._tables.append((list(s.energy_table_m), list(s.altitude_table_m)))
            elif s.law == "track":
                nt = list(s.load_factor_track) if s.load_factor_track else None
                et = s.track_energies_m() if s.speed_track_m_s else None
                self._tables.append((list(s.range_table_m), list(s.altitude_track_m),
                                     list(s.gamma_track_rad), list(s.thrust_fraction_track), nt, et))
            else:
                self._tables.append(None)
        self.cycle = 0
        self.segment = 0
        self.done = False
        self.seg_start_range_m = 0.0
        self.switches: list[SwitchEvent] = []
        self.altitude_cmd_m = NAN
        self.gamma_ff_rad = 0.0
        self.thrust_fraction_cmd = NAN
        self.mach_cmd: float | None = None
        self.load_factor_ff = NAN
        self.gamma_rate_ff_rad_s = 0.0
        self._planned_dE_dR = 0.0   # command law: planned energy change per metre of range (m/m)
        self._blend_pending = True
        self._blend_offset_m = 0.0
        self._blend_t0_s = 0.0
        self._blend_s = BLEND_S
        self._range_end_m: float | None = None
        self._end_energy_m: float | None = None
        self._end_rising = True

    # -- segment bookkeeping --------------------------------------------------------------
    def start(self, time_s: float, range_m: float, energy_m: float, altitude_m: float) -> None:
        """Begin the settling pass at time (s), range, energy and altitude (m)."""
        self.cycle, self.segment, self.done = 0, 0, False
        self.seg_start_range_m = range_m
        self.switches = [SwitchEvent(0, 0, time_s, range_m, energy_m, altitude_m)]
        self._enter()

    def _enter(self) -> None:
        s = self.segments[self.segment]
        # the end condition, looked up once per segment rather than at every update
        if self.cycle == 0 and self.settling_range_m is not None:
            self._range_end_m = float(self.settling_range_m)
        else:
            self._range_end_m = s.end.range_m if s.end.type == "range" else None
        self._end_energy_m, self._end_rising = s.end.energy_m, s.end.direction > 0
        self.mach_cmd = None
        self.load_factor_ff = NAN
        self.gamma_rate_ff_rad_s = 0.0
        if s.law == "hold":
            self.altitude_cmd_m = float(s.altitude_m)
            self.gamma_ff_rad = 0.0
            self.thrust_fraction_cmd = NAN
            self.mach_cmd = float(s.mach)
        elif s.law == "command":
            self.thrust_fraction_cmd = float(s.thrust_fraction)
            # the planned mean energy change per metre of range: the zeroth-order path's
            # slope is dh_c/dE * dE/dR. Using the MEASURED energy rate here instead closes a
            # runaway loop: a push-over adds induced drag, E falls faster, the command falls
            # faster, and the aircraft is pushed harder (seen on F4PM coasting at n = -0.5).
            es = self._tables[self.segment][0]
            e_from = es[0] if s.end.direction > 0 else es[-1]
            self._planned_dE_dR = ((s.end.energy_m - e_from) / s.predicted.range_m
                                  if s.predicted.range_m > 0 else 0.0)
        else:
            self.thrust_fraction_cmd = float(s.thrust_fraction_track[0])

    def _ended(self, range_m: float, energy_m: float) -> bool:
        r_end = self._range_end_m
        if r_end is not None:
            return range_m - self.seg_start_range_m >= r_end
        return energy_m >= self._end_energy_m if self._end_rising else energy_m <= self._end_energy_m

    def time_to_end_s(self, range_m: float, energy_m: float, ground_speed_m_s: float,
                      energy_rate_m_s: float) -> float:
        """The time (s) until the segment's end condition at the present ground speed (m/s) or
        energy rate (m/s), from range and energy (m); inf when it is not being approached (or
        the flight is done). A runner with a coarse update uses it to update at the crossing."""
        if self.done:
            return math.inf
        r_end = self._range_end_m
        if r_end is not None:
            left, rate = r_end - (range_m - self.seg_start_range_m), ground_speed_m_s
        elif self._end_rising:
            left, rate = self._end_energy_m - energy_m, energy_rate_m_s
        else:
            left, rate = energy_m - self._end_energy_m, -energy_rate_m_s
        return left / rate if rate > 0.0 else math.inf

    def _advance(self, time_s: float, range_m: float, energy_m: float, altitude_m: float) -> None:
        settling_short = self.cycle == 0 and self.settling_range_m is not None
        if settling_short or self.segment == len(self.segments) - 1:
            self.cycle += 1
            self.segment = 0
            if self.cycle > self.cycles:
                self.done = True
        else:
            self.segment += 1
        self.seg_start_range_m = range_m
        self.switches.append(SwitchEvent(self.cycle, self.segment, time_s, range_m, energy_m, altitude_m))
        if not self.done:
            self._enter()
            self._blend_pending = True

    # -- the commands -----------------------------------------------------------------------
    def update(self, time_s: float, range_m: float, altitude_m: float, energy_m: float,
               speed_m_s: float) -> bool:
        """Switch segments if their end is reached, then set the commands. Returns `done`.

        Time in s; range, altitude and specific energy in m; airspeed in m/s.

        Several switches in one call are allowed (a segment that is already over on entry).
        """
        n_sw = 0
        while not self.done and self._ended(range_m, energy_m):
            self._advance(time_s, range_m, energy_m, altitude_m)
            n_sw += 1
            if n_sw > 2 * len(self.segments) + 2:
                break  # a profile whose segments all end at once: let the runner's time limit act
        if self.done:
            return True
        seg = self.segments[self.segment]
        law = seg.law
        if law == "hold":
            self.altitude_cmd_m = float(seg.altitude_m)
            self.gamma_ff_rad = 0.0
        elif law == "command":
            es, hs = self._tables[self.segment]
            self.altitude_cmd_m = interp(energy_m, es, hs)
            self.gamma_ff_rad = math.atan(slope(energy_m, es, hs) * self._planned_dE_dR)
        elif law == "track":
            rs, hs, gs, ts, ns, es = self._tables[self.segment]
            r = range_m - self.seg_start_range_m
            self.altitude_cmd_m = interp(r, rs, hs)
            self.gamma_ff_rad = interp(r, rs, gs)
            tau = interp(r, rs, ts)
            if es is not None:
                # the planned energy E(R) is a state of this track: the throttle corrects its error
                tau += ENERGY_GAIN_PER_M * (interp(r, rs, es) - energy_m)
                tau = 0.0 if tau < 0.0 else (1.0 if tau > 1.0 else tau)
            self.thrust_fraction_cmd = tau
            self.gamma_rate_ff_rad_s = slope(r, rs, gs) * speed_m_s
            if ns is not None:
                self.load_factor_ff = interp(r, rs, ns)
        if self._blend_pending or self._blend_offset_m != 0.0:
            self._blend(time_s, altitude_m, speed_m_s)
        return False

    def _blend(self, time_s: float, altitude_m: float, speed_m_s: float) -> None:
        """Fade the step a switch makes in the altitude command (smoothstep, >= BLEND_S).

        The zeroth-order cycle has corners: a transient ends where its energy drifted to, and
        the next segment's h_c(E) starts elsewhere (hundreds of metres on F4PM). A step that size
        drives the path loops into saturation; the command starts at the aircraft's altitude and
        joins the segment's law smoothly, with the matching climb-rate feed-forward.
        """
        if self._blend_pending:
            self._blend_pending = False
            self._blend_offset_m = altitude_m - self.altitude_cmd_m
            self._blend_t0_s = time_s
            self._blend_s = max(BLEND_S, abs(self._blend_offset_m) / BLEND_RATE_M_S)
        if self._blend_offset_m == 0.0:
            return
        u = (time_s - self._blend_t0_s) / self._blend_s
        if u >= 1.0:
            self._blend_offset_m = 0.0
            return
        # smoothstep: the faded offset and its rate both start and end continuously
        self.altitude_cmd_m += self._blend_offset_m * (1.0 - u * u * (3.0 - 2.0 * u))
        rate = -self._blend_offset_m * 6.0 * u * (1.0 - u) / self._blend_s
        s = math.sin(self.gamma_ff_rad) + rate / max(speed_m_s, _MIN_SPEED_M_S)
        lim = BLEND_MAX_SIN_GAMMA
        self.gamma_ff_rad = math.asin(-lim if s < -lim else (lim if s > lim else s))
