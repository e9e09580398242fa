"""The flight envelope both runners enforce, and the named reasons a flight fails (docs/design.md §6).

A flight that leaves the envelope ends as status "failed" with a `Failure`: a short, stable
`kind` (one of `FAILURE_KINDS`, for statuses and tests to branch on) and the human `reason`
(what, how far, when). The checks, in the order a runner applies them to one state:

- "nan": altitude, energy, Mach or angle of attack is NaN (the integration diverged);
- "below-minimum-altitude": altitude under `MIN_ALTITUDE_M` (100 m);
- "above-model": altitude above the model's altitude tables;
- "mach-out-of-tables": Mach outside the model's Mach tables;
- "stall": angle of attack outside the model's range at that Mach (above the alpha at
  min(CL_max, CL table top), or below the alpha at the CL table's bottom);
- "altitude-error": |h - h_cmd| above the flight's bound (default 1500 m);
- "time-limit": the flight ran past its time limit (an end condition never reached).

Reached before or outside the loop: "initial-state" (the profile starts outside the tables),
"trim-failed" (JSBSim could not trim there), "out-of-fuel" (JSBSim, burning fuel) and
"speed-zero" (point mass: the energy fell below the altitude).

The limits are computed once per flight into plain floats and lists, so that the runners can
test the common case (well inside) with one chained comparison and call the methods here only
near an edge. Nothing here imports JSBSim.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.profiles.profile import Profile

from .guidance import interp

MIN_ALTITUDE_M = 100.0                 # the floor below which a flight counts as flown into the ground
DEFAULT_MAX_ALTITUDE_ERROR_M = 1500.0  # |h - h_cmd| beyond which the tracking has been lost
N_AVAILABLE_CL_SHARE = 0.85            # the load-factor command keeps 15 % of CL_max in reserve
ALPHA_LIMIT_MACH_POINTS = 91           # Mach samples of the stall-limit tables
TIME_LIMIT_FACTOR = 3.0                # time limit = factor x the planned flight time + margin
TIME_LIMIT_MARGIN_S = 300.0

NAN_STATE = "nan"
BELOW_MINIMUM_ALTITUDE = "below-minimum-altitude"
ABOVE_MODEL = "above-model"
MACH_OUT_OF_TABLES = "mach-out-of-tables"
STALL = "stall"
ALTITUDE_ERROR = "altitude-error"
TIME_LIMIT = "time-limit"
INITIAL_STATE = "initial-state"
TRIM_FAILED = "trim-failed"
OUT_OF_FUEL = "out-of-fuel"
SPEED_ZERO = "speed-zero"
FAILURE_KINDS = (NAN_STATE, BELOW_MINIMUM_ALTITUDE, ABOVE_MODEL, MACH_OUT_OF_TABLES, STALL, ALTITUDE_ERROR,
                 TIME_LIMIT, INITIAL_STATE, TRIM_FAILED, OUT_OF_FUEL, SPEED_ZERO)


@dataclass(frozen=True)
class Failure:
    """Why a flight failed: `kind`, one of `FAILURE_KINDS`, and the human `reason` text."""

    kind: str
    reason: str


def alpha_limits(model, n: int = ALPHA_LIMIT_MACH_POINTS) -> tuple[list[float], list[float], list[float]]:
    """Mach grid (-) and the alpha range (rad) the model covers there: (mach, alpha_lo, alpha_hi).

    alpha_hi is the alpha at min(CL_max, CL table top) (the stall limit), alpha_lo the alpha at
    the CL table's bottom.
    """
    m0, m1 = model.mach_range
    mach = np.linspace(m0, m1, n)
    lo, hi = model.cl_range
    cl_top = np.minimum(model.cl_max(mach), hi)
    a_hi = model.alpha_rad(mach, cl_top)
    a_lo = model.alpha_rad(mach, np.full_like(mach, lo))
    return [float(x) for x in mach], [float(x) for x in a_lo], [float(x) for x in a_hi]


def cl_top_list(model, mach_list: list[float]) -> list[float]:
    """min(CL_max, CL table top) (-) at each Mach of `mach_list`: the lift coefficient available."""
    m = np.asarray(mach_list)
    return [float(x) for x in np.minimum(model.cl_max(m), model.cl_range[1])]


def planned_flight_time_s(profile: Profile, cycles: int, model) -> float:
    """The planned time (s) of a flight: its settling pass and `cycles` cycles.

    A settling distance (`notes["settling_range_m"]`, m) is timed at the initial Mach and the
    model's speed of sound at the initial altitude (the initial state must lie in the tables);
    without one the settling pass is a cycle.
    """
    t_cycle = profile.cycle_prediction().time_s
    if "settling_range_m" in profile.notes:
        speed = profile.initial_mach * float(model.sound_speed_m_s(profile.initial_altitude_m))
        settle = profile.notes["settling_range_m"] / speed
    else:
        settle = t_cycle
    return settle + cycles * t_cycle


def time_limit_for(profile: Profile, cycles: int, model) -> float:
    """The flight's time limit (s): 3 x its planned time (`planned_flight_time_s`), + 300 s."""
    return TIME_LIMIT_FACTOR * planned_flight_time_s(profile, cycles, model) + TIME_LIMIT_MARGIN_S


def initial_state_failure(model, altitude_m: float, mach: float) -> Failure | None:
    """An "initial-state" failure if (h in m, Mach) lies outside the model's tables, else None."""
    hmin, hmax = model.table_altitude_range_m
    mmin, mmax = model.mach_range
    if hmin <= altitude_m <= hmax and mmin <= mach <= mmax:
        return None
    return Failure(INITIAL_STATE, f"initial state h={altitude_m:.0f} m, M={mach:.3f} outside the model's tables")


def trim_failure(altitude_m: float, mach: float, error: Exception) -> Failure:
    """A "trim-failed" failure at (h in m, Mach) with the first line of JSBSim's error."""
    text = str(error).splitlines()[0] if str(error) else type(error).__name__
    return Failure(TRIM_FAILED, f"trim failed at h={altitude_m:.0f} m, M={mach:.3f}: {text}")


def out_of_fuel(time_s: float) -> Failure:
    """An "out-of-fuel" failure at `time_s` (s)."""
    return Failure(OUT_OF_FUEL, f"out of fuel at t={time_s:.1f} s")


class Envelope:
    """One model's envelope for one flight: the limits as plain floats, the checks as methods.

    Attributes the runners read in their loops: `min_altitude_m`, `max_altitude_m` (m),
    `mach_min`, `mach_max` (-), `alpha_lo_safe_rad`, `alpha_hi_safe_rad` (inside these no Mach
    interpolation of the stall limit is needed), `max_altitude_error_m` (m), `time_limit_s` (s),
    and the tables `mach_grid`, `alpha_lo_rad`, `alpha_hi_rad`, `cl_top` over `mach_grid`.
    """

    def __init__(self, model, *, max_altitude_error_m: float, time_limit_s: float) -> None:
        self.min_altitude_m = MIN_ALTITUDE_M
        self.max_altitude_m = float(model.table_altitude_range_m[1])
        self.mach_min, self.mach_max = (float(x) for x in model.mach_range)
        self.mach_grid, self.alpha_lo_rad, self.alpha_hi_rad = alpha_limits(model)
        self.cl_top = cl_top_list(model, self.mach_grid)
        self.alpha_lo_safe_rad, self.alpha_hi_safe_rad = max(self.alpha_lo_rad), min(self.alpha_hi_rad)
        self.max_altitude_error_m = float(max_altitude_error_m)
        self.time_limit_s = float(time_limit_s)

    def altitude_failure(self, time_s: float, range_m: float, altitude_m: float, energy_m: float) -> Failure | None:
        """"nan", "below-minimum-altitude" or "above-model" for altitude and energy in m, else None."""
        if altitude_m != altitude_m or energy_m != energy_m:
            return Failure(NAN_STATE, f"NaN state at t={time_s:.1f} s")
        if altitude_m < self.min_altitude_m:
            return Failure(BELOW_MINIMUM_ALTITUDE,
                           f"altitude below {self.min_altitude_m:.0f} m ({altitude_m:.0f} m) at t={time_s:.1f} s, "
                           f"range {range_m / 1e3:.1f} km")
        if altitude_m > self.max_altitude_m:
            return Failure(ABOVE_MODEL, f"altitude {altitude_m:.0f} m above the model's tables at t={time_s:.1f} s")
        return None

    def mach_failure(self, time_s: float, mach: float) -> Failure | None:
        """"nan" or "mach-out-of-tables" for `mach` (-), else None."""
        if mach != mach:
            return Failure(NAN_STATE, f"NaN state at t={time_s:.1f} s")
        if self.mach_min <= mach <= self.mach_max:
            return None
        return Failure(MACH_OUT_OF_TABLES, f"Mach {mach:.3f} left the model's tables ({self.mach_min:g} to "
                                           f"{self.mach_max:g}) at t={time_s:.1f} s")

    def stall_failure(self, time_s: float, mach: float, alpha_rad: float) -> Failure | None:
        """"nan" or "stall" for `alpha_rad` (rad) against the model's alpha range at `mach`, else None."""
        if alpha_rad != alpha_rad:
            return Failure(NAN_STATE, f"NaN state at t={time_s:.1f} s")
        if self.alpha_lo_safe_rad < alpha_rad < self.alpha_hi_safe_rad:
            return None
        if (alpha_rad > interp(mach, self.mach_grid, self.alpha_hi_rad)
                or alpha_rad < interp(mach, self.mach_grid, self.alpha_lo_rad)):
            return Failure(STALL, f"stall: alpha {math.degrees(alpha_rad):.1f} deg outside the model's range "
                                  f"at M {mach:.2f}, t={time_s:.1f} s")
        return None

    def state_failure(self, time_s: float, range_m: float, altitude_m: float, energy_m: float, mach: float,
                      alpha_rad: float) -> Failure | None:
        """All state checks in order: altitude (and NaN), Mach, stall. None inside the envelope."""
        return (self.altitude_failure(time_s, range_m, altitude_m, energy_m)
                or self.mach_failure(time_s, mach) or self.stall_failure(time_s, mach, alpha_rad))

    def altitude_error_failure(self, time_s: float, altitude_m: float, altitude_cmd_m: float, segment: int,
                               cycle: int) -> Failure | None:
        """"altitude-error" if |h - h_cmd| (m) exceeds `max_altitude_error_m`, else None."""
        err = altitude_m - altitude_cmd_m
        if not abs(err) > self.max_altitude_error_m:
            return None
        return Failure(ALTITUDE_ERROR, f"altitude error {err:+.0f} m beyond {self.max_altitude_error_m:.0f} m at "
                                       f"t={time_s:.1f} s (segment {segment}, cycle {cycle})")

    def max_steps(self, dt_s: float) -> int:
        """The number of steps of `dt_s` (s) the time limit allows."""
        return int(self.time_limit_s / dt_s)

    def time_limit_failure(self, steps: int, dt_s: float, segment: int, cycle: int) -> Failure | None:
        """"time-limit" once `steps` steps of `dt_s` (s) reach the limit (the segment and cycle that
        did not end named), else None."""
        if steps < self.max_steps(dt_s):
            return None
        return Failure(TIME_LIMIT, f"time limit {self.time_limit_s:.0f} s reached in segment {segment} of cycle "
                                   f"{cycle} (end condition not reached)")

    @staticmethod
    def speed_failure(time_s: float, altitude_m: float, energy_m: float) -> Failure:
        """"speed-zero": the point mass's energy (m) fell to its altitude (m) or below."""
        return Failure(SPEED_ZERO, f"speed fell to zero (altitude {altitude_m:.0f} m above the energy "
                                   f"{energy_m:.0f} m) at t={time_s:.1f} s")
