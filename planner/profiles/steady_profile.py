"""The steady-state cruise as a flyable Profile: one "hold" segment at (h, M).

Its prediction is the model's level flight there: fuel F range / V, time range / V, cost
(F + theta) / V. The runners fly `notes["settling_range_m"]` (default 30 km) of the same hold
first, then `cycles_default` (1) measured pass of `range_m`.
"""
from __future__ import annotations

from aircraft.model import AircraftModel, tables_sha256
from planner.profiles.profile import EndCondition, Prediction, Profile, ProfileError, Segment

DEFAULT_RANGE_M = 150e3          # measured range of a steady profile (m)
DEFAULT_SETTLING_RANGE_M = 30e3  # hold flown before it so that the trim transient has settled (m)


def steady_profile(model: AircraftModel, theta_N_per_s: float, altitude_m: float, mach: float,
                   range_m: float = DEFAULT_RANGE_M,
                   settling_range_m: float = DEFAULT_SETTLING_RANGE_M) -> Profile:
    """Level flight at (altitude m, Mach) held for `range_m` (m) after `settling_range_m` (m) of
    the same hold, theta in N/s. Raises ProfileError where the model has no level flight there.
    Where the thrust margin moves the point flown: `planner.flyable.flyable_steady_point`."""
    lf = model.level_flight(altitude_m, mach)
    if not bool(lf.feasible):
        raise ProfileError(f"no level flight at h={altitude_m:.0f} m, M={mach:.3f} "
                           f"(thrust fraction {float(lf.thrust_fraction):.3f})")
    v = float(lf.speed_m_s)
    ff = float(lf.fuel_flow_N_per_s)
    t = range_m / v
    seg = Segment(label="steady", law="hold", end=EndCondition(type="range", range_m=float(range_m)),
                  predicted=Prediction(fuel_N=ff * t, time_s=t, range_m=float(range_m)),
                  altitude_m=float(altitude_m), mach=float(mach),
                  thrust_fraction=float(lf.thrust_fraction))
    return Profile(aircraft=model.name, method="steady", theta_N_per_s=float(theta_N_per_s),
                   weight_N=float(model.weight_N), initial_altitude_m=float(altitude_m),
                   initial_mach=float(mach), segments=[seg], cycles_default=1,
                   predicted_cost_N_per_m=(ff + theta_N_per_s) / v,
                   notes={"settling_range_m": float(settling_range_m)},
                   tables_sha256=tables_sha256(model)).validate()
