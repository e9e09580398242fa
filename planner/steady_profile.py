"""The steady-state cruise as a flyable Profile: one "hold" segment at (h, M).

Its prediction is the model's level flight there: fuel F range / V, time range / V, cost
(F + theta) / V. The runners fly `notes["settling_range_m"]` (default 30 km) of the same hold
first, then `cycles_default` (1) measured pass of `range_m`.
"""
from __future__ import annotations

from aircraft.model import AircraftModel

from .profile import EndCondition, Prediction, Profile, ProfileError, Segment

DEFAULT_RANGE_M = 150e3
DEFAULT_SETTLING_RANGE_M = 30e3


def steady_profile(model: AircraftModel, theta_N_per_s: float, altitude_m: float, mach: float,
                   range_m: float = DEFAULT_RANGE_M,
                   settling_range_m: float = DEFAULT_SETTLING_RANGE_M) -> Profile:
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
                   notes={"settling_range_m": float(settling_range_m)}).validate()


# Thrust margin of a flown steady state: the autothrottle needs room above the level-flight
# thrust to hold Mach through disturbances, and JSBSim cannot trim a point that needs all of the
# dry thrust (F4N at theta = 1.6 kg/s: the cost optimum sits on tau = 1).
FLYABLE_TAU_MAX = 0.97


def flyable_steady_point(model: AircraftModel, theta_N_per_s: float, energy_m: float,
                         altitude_m: float, mach: float, tau_max: float = FLYABLE_TAU_MAX,
                         n_altitudes: int = 801) -> tuple[float, float, str | None]:
    """(altitude, Mach, note): the planned point if its thrust fraction is <= tau_max, else the
    cheapest level flight at the same energy with tau <= tau_max (the note says how much that
    costs). Raises ProfileError if no such point exists."""
    lf = model.level_flight(altitude_m, mach)
    if float(lf.thrust_fraction) <= tau_max:
        return altitude_m, mach, None
    import numpy as np

    h0, h1 = model.altitude_range_m
    hs = np.linspace(h0, min(h1, energy_m - 1.0), n_altitudes)
    v = model.speed_from_energy_m_s(energy_m, hs)
    m = v / model.sound_speed_m_s(hs)
    lo, hi = model.mach_range
    ok = (m >= lo) & (m <= hi)
    hs, v, m = hs[ok], v[ok], m[ok]
    cand = model.level_flight(hs, m)
    good = cand.feasible & (cand.thrust_fraction <= tau_max)
    if not good.any():
        raise ProfileError(f"no level flight with thrust fraction <= {tau_max} at E = {energy_m:.0f} m")
    cost = np.where(good, (cand.fuel_flow_N_per_s + theta_N_per_s) / v, np.inf)
    i = int(np.argmin(cost))
    base = (float(lf.fuel_flow_N_per_s) + theta_N_per_s) / float(lf.speed_m_s)
    note = (f"planned optimum needs thrust fraction {float(lf.thrust_fraction):.3f}; flown at the best "
            f"point with <= {tau_max} at the same energy (h {hs[i]:.0f} m, M {m[i]:.3f}), "
            f"{100 * (cost[i] / base - 1):+.2f} % cost")
    return float(hs[i]), float(m[i]), note
