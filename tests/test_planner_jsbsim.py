"""The planner's steady-state cost against direct JSBSim level-flight trims (not against the model).

At each energy: take the planner's c_ss(E) and best altitude, then scan altitudes around it at
the same E (V from E, M from V and JSBSim's own speed of sound), trim JSBSim fully in level flight
there, freeze the airframe, settle the engines, and read fuel flow and true airspeed. The minimum
over the scan of (F + theta)/V must be within 1 % of the planner's c_ss.
"""
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from aircraft.tables import TABLES_DIR  # noqa: E402
from aircraft.units import FT_TO_M, G0_M_PER_S2, PPS_TO_N_PER_S  # noqa: E402

ENERGIES_M = (7000.0, 9500.0, 12000.0, 14500.0, 16500.0)
THETAS_N_PER_S = (0.0, 1.6 * G0_M_PER_S2)
OFFSETS_M = np.arange(-1500.0, 1501.0, 250.0)


def _stored():
    return [n for n in ("F4PM", "F4N") if (TABLES_DIR / f"{n}.npz").is_file()]


def _jsbsim_level_point(session, model, energy_m, altitude_m):
    """(fuel flow N/s, true airspeed m/s) of a trimmed level flight at (E, h), or None."""
    v = np.sqrt(2.0 * G0_M_PER_S2 * (energy_m - altitude_m))
    session.set_ic(altitude_m, 0.5)
    mach = v / (session["atmosphere/a-fps"] * FT_TO_M)
    lo, hi = model.mach_range
    if not lo <= mach <= hi:
        return None
    lf = model.level_flight(altitude_m, mach)        # only the starting lever for the trim
    lever = float(np.clip(lf.lever, 0.0, model.lever_grid[-1]))
    session.set_ic(altitude_m, mach, lever=lever)
    try:
        session.trim()
    except RuntimeError:
        return None
    session.freeze()
    session.settle_engines()
    return session.fuel_flow_pps() * PPS_TO_N_PER_S, session["velocities/vt-fps"] * FT_TO_M


@pytest.mark.parametrize("name", _stored() or [pytest.param("none", marks=pytest.mark.skip("no tables"))])
def test_steady_state_cost_matches_jsbsim_trims(name):
    from aircraft.session import Session
    from aircraft.tables import load_model
    from planner.steady_state import steady_state_points

    model = load_model(name)
    session = Session(name)
    lo, hi = model.altitude_range_m
    report = []
    for theta in THETAS_N_PER_S:
        planned = steady_state_points(model, ENERGIES_M, theta)
        compared = 0
        for p in planned:
            assert p.feasible, (name, theta, p.energy_m)
            best = np.inf
            for dh in OFFSETS_M:
                h = p.altitude_m + dh
                if not (lo <= h <= hi and h < p.energy_m - 100.0):
                    continue
                r = _jsbsim_level_point(session, model, p.energy_m, h)
                if r is not None:
                    best = min(best, (r[0] + theta) / r[1])
            assert np.isfinite(best), f"{name}: no JSBSim trim near E = {p.energy_m} m"
            err = p.cost_N_per_m / best - 1.0
            report.append((theta, p.energy_m, p.cost_N_per_km, best * 1e3, err))
            assert abs(err) < 0.01, (name, theta, p.energy_m, p.cost_N_per_km, best * 1e3)
            compared += 1
        assert compared >= 5
    print(name, [(f"{t:.3g}", e, f"{c:.3f}", f"{j:.3f}", f"{100 * x:+.3f}%") for t, e, c, j, x in report])
