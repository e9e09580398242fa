"""The identified F4PM model reproduces the published Bryson data it was written from (<= 1 %).

The references are computed here from the data file alone (linear interpolation, as the data
file prescribes), independent of the JSBSim XML and of the identification code.
"""
import json

import numpy as np
import pytest
from conftest import ROOT
from scipy.interpolate import RegularGridInterpolator

from aircraft.tables import TABLES_DIR, load_model
from aircraft.units import LBF_TO_N

pytestmark = pytest.mark.skipif(not (TABLES_DIR / "F4PM.npz").is_file(), reason="F4PM not identified")

DATA_FILE = ROOT / "aircraft" / "F4PM" / "f4-bryson-1969.json"
DATA = json.loads(DATA_FILE.read_text())


def test_data_copy_is_the_shared_data_file():
    shared = (ROOT / "../shared/data/f4-bryson-1969.json").resolve()
    if not shared.is_file():
        pytest.skip("no ../shared beside this checkout")
    assert shared.read_bytes() == DATA_FILE.read_bytes()


def _aero(mach):
    a = DATA["aero"]
    return (np.interp(mach, a["mach"], a["CLalpha_per_rad"]), np.interp(mach, a["mach"], a["CD0"]),
            np.interp(mach, a["mach"], a["eta"]))


def _tmax_N(h_m, mach):
    t = DATA["max_thrust"]
    f = RegularGridInterpolator((np.array(t["mach"]), np.array(t["altitude_kft"]) * 304.8),
                                np.array(t["table"]) * 1000 * LBF_TO_N)
    return f(np.column_stack([mach, h_m]))


def test_drag_polar_reproduces_the_data():
    m = load_model("F4PM")
    rng = np.random.default_rng(5)
    mach = rng.uniform(0.25, 1.75, 400)
    cl = rng.uniform(0.05, 0.9, 400)
    cla, cd0, eta = _aero(mach)
    ref = cd0 + eta * cl**2 / cla          # CD = CD0 + eta CLa alpha^2 with alpha = CL / CLa
    err = m.drag_coefficient(mach, cl) / ref - 1
    assert np.max(np.abs(err)) < 0.01, (np.max(np.abs(err)), mach[np.argmax(np.abs(err))])
    assert np.median(np.abs(err)) < 0.002
    assert np.allclose(m.alpha_rad(mach, cl), cl / cla, rtol=0.01)


def test_maximum_thrust_and_fuel_flow_reproduce_the_data():
    m = load_model("F4PM")
    rng = np.random.default_rng(6)
    h = rng.uniform(200, 18000, 300)
    mach = rng.uniform(0.25, 1.75, 300)
    ref = _tmax_N(h, mach)
    ok = ref > 5000.0  # thin air at the top of the table: relative errors of tiny thrusts say little
    err = m.thrust_mil_N(h, mach)[ok] / ref[ok] - 1
    assert np.max(np.abs(err)) < 0.01, np.max(np.abs(err))
    assert np.max(np.abs(m.thrust_idle_N(h, mach))) < 1e-6 * np.max(ref)
    tau = rng.uniform(0.05, 1.0, 300)
    isp_s = DATA["isp_s"]
    fuel = m.fuel_flow_N_per_s(h, mach, tau)
    assert np.allclose(fuel[ok], (tau * m.thrust_mil_N(h, mach))[ok] / isp_s, rtol=0.01)
    # JSBSim burns T / Isp plus a constant idle floor (F4PM-fuel system, README "Fuel"), so above
    # the floor the identified fuel is exactly the data's, at every (h, M, tau) of the grid
    above_floor = fuel - m.fuel_flow_N_per_s(h, mach, np.zeros_like(tau))
    assert np.allclose(above_floor, tau * m.thrust_mil_N(h, mach) / isp_s, rtol=1e-9)


def test_coasting_costs_no_fuel():
    """The data say zero thrust burns nothing; JSBSim's idle floor (FGTurbine's IdleFF with
    milthrust 1e-15 lbf, 5.9e-5 lb/s for both engines) stays below 0.3 % of cruise (issue 13)."""
    m = load_model("F4PM")
    cruise = m.level_flight(10000.0, 0.85)
    assert cruise.feasible
    idle = m.fuel_flow_N_per_s(10000.0, 0.85, 0.0)
    assert idle < 0.003 * cruise.fuel_flow_N_per_s


def test_f4pm_trims_across_the_planners_envelope():
    """JSBSim full trims at level-flight points spread over energies 6-17 km."""
    from aircraft.check import check_model

    results = check_model(load_model("F4PM"), points=12, seed=99)
    assert all(r.trimmed for r in results), [r.failure for r in results if not r.trimmed]
