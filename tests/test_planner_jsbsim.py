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

from aircraft.registry import AIRCRAFT_NAMES  # noqa: E402
from aircraft.tables import TABLES_DIR  # noqa: E402
from aircraft.units import FT_TO_M, G0_M_PER_S2, PPS_TO_N_PER_S  # noqa: E402

ENERGIES_M = (7000.0, 9500.0, 12000.0, 14500.0, 16500.0)
THETAS_N_PER_S = (0.0, 1.6 * G0_M_PER_S2)
OFFSETS_M = np.arange(-1500.0, 1501.0, 250.0)


def _stored():
    return [n for n in AIRCRAFT_NAMES if (TABLES_DIR / f"{n}.npz").is_file()]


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


def _scan_altitudes(planned_altitudes_m, energy_m, altitude_range_m):
    """One altitude scan serving every theta at this energy: a 250 m grid over +-1.5 km around
    the planned altitudes, plus the planned altitudes themselves (each theta's own optimum)."""
    lo, hi = altitude_range_m
    a, b = min(planned_altitudes_m) + OFFSETS_M[0], max(planned_altitudes_m) + OFFSETS_M[-1]
    step = OFFSETS_M[1] - OFFSETS_M[0]
    grid = np.arange(np.floor(a / step) * step, b + 1.0, step)
    hs = np.unique(np.concatenate([grid, planned_altitudes_m]))
    return [float(h) for h in hs if lo <= h <= hi and h < energy_m - 100.0]


@pytest.mark.parametrize("name", _stored() or [pytest.param("none", marks=pytest.mark.skip("no tables"))])
def test_steady_state_cost_matches_jsbsim_trims(name):
    from aircraft.session import Session
    from aircraft.tables import load_model
    from planner.methods.steady_state import steady_state_points

    model = load_model(name)
    session = Session(name)
    planned = {theta: steady_state_points(model, ENERGIES_M, theta) for theta in THETAS_N_PER_S}
    report = []
    for k, energy in enumerate(ENERGIES_M):
        points = [planned[theta][k] for theta in THETAS_N_PER_S]
        assert all(p.feasible for p in points), (name, energy)
        # a trim does not depend on theta: trim once, judge every theta on the same flights
        trims = [_jsbsim_level_point(session, model, energy, h)
                 for h in _scan_altitudes([p.altitude_m for p in points], energy, model.altitude_range_m)]
        trims = [t for t in trims if t is not None]
        assert trims, f"{name}: no JSBSim trim near E = {energy} m"
        for theta, p in zip(THETAS_N_PER_S, points, strict=True):
            best = min((fuel + theta) / v for fuel, v in trims)
            err = p.cost_N_per_m / best - 1.0
            report.append((theta, energy, p.cost_N_per_km, best * 1e3, err))
            assert abs(err) < 0.01, (name, theta, energy, p.cost_N_per_km, best * 1e3)
    print(name, [(f"{t:.3g}", e, f"{c:.3f}", f"{j:.3f}", f"{100 * x:+.3f}%") for t, e, c, j, x in report])
