"""The F4PM JSBSim aircraft against the Bryson F-4 point-mass data it is meant to reproduce.

JSBSim is set up through the project's one session helper (aircraft.session); the references
are computed here with numpy from the data file read at test time, independently of the XML.
"""

import json
import math
import re
from pathlib import Path

import jsbsim
import numpy as np
import pytest

from aircraft.registry import AIRCRAFT_NAMES
from aircraft.session import Session

DATA_FILE = Path(__file__).resolve().parents[1] / "aircraft" / "F4PM" / "f4-bryson-1969.json"

FT = 0.3048
G0 = 9.80665
DT = 1.0 / 120.0
ISP_S = 1600.0


@pytest.fixture(scope="module")
def data():
    return json.loads(DATA_FILE.read_text())


def init(fdm, h_ft, mach, alpha_deg=2.0, lever=0.5, elevator=0.0, gamma_deg=0.0):
    fdm.set_ic(h_ft * FT, mach, alpha_rad=math.radians(alpha_deg), gamma_rad=math.radians(gamma_deg),
               lever=lever, elevator_cmd_norm=elevator)



def run(fdm, seconds, refill=True):
    for _ in range(int(round(seconds / DT))):
        fdm.fdm.run()
        if refill:
            fdm["propulsion/tank[0]/contents-lbs"] = 13000.0


def total(fdm, prop):
    return sum(fdm[f"propulsion/engine[{i}]/{prop}"] for i in range(2))


def aero_coeffs(fdm):
    qs = fdm["aero/qbar-psf"] * 530.0
    return fdm["forces/fwz-aero-lbs"] / qs, fdm["forces/fwx-aero-lbs"] / qs


def ref_aero(data, alpha_rad, mach):
    a = data["aero"]
    m = np.array(a["mach"])
    cla = np.interp(mach, m, a["CLalpha_per_rad"])
    cd0 = np.interp(mach, m, a["CD0"])
    eta = np.interp(mach, m, a["eta"])
    return cla * alpha_rad, cd0 + eta * cla * alpha_rad**2


def ref_tmax_lbf(data, mach, h_ft):
    """Bilinear interpolation of T_max (both engines) in lbf; rows Mach, columns altitude."""
    t = data["max_thrust"]
    assert t["rows_are"] == "mach"
    m = np.array(t["mach"])
    h = np.array(t["altitude_kft"]) * 1000.0
    tab = np.array(t["table"])
    along_h = np.array([np.interp(h_ft, h, row) for row in tab])
    return 1000.0 * float(np.interp(mach, m, along_h))


def isa(h_m):
    """US76 below 20 km (geopotential layers), enough for energy heights."""
    r_e = 6356766.0
    hg = r_e * h_m / (r_e + h_m)
    if hg < 11000.0:
        t = 288.15 - 0.0065 * hg
    else:
        t = 216.65
    return t


def short_period(fdm):
    """Damping ratio and frequency of the fast longitudinal pair of JSBSim's linearisation."""
    lin = jsbsim.FGLinearization(fdm.fdm)
    names = list(lin.x_names)
    idx = [names.index(n) for n in ("Vt", "Alpha", "Theta", "Q")]
    a = np.asarray(lin.system_matrix)[np.ix_(idx, idx)]
    ev = np.linalg.eigvals(a)
    ev = ev[np.argsort(-np.abs(ev))]
    s1, s2 = ev[0], ev[1]
    wn = math.sqrt((s1 * s2).real)
    return -(s1 + s2).real / (2.0 * wn), wn


# --------------------------------------------------------------------------------------

def test_data_file_is_the_expected_one(data):
    assert data["wing_area_ft2"] == 530.0
    assert data["isp_s"] == 1600.0
    assert len(data["max_thrust"]["table"]) == len(data["max_thrust"]["mach"])


def test_mass_geometry_and_gear():
    fdm = Session("F4PM", dt_s=DT)
    init(fdm, 30000.0, 0.8)
    assert fdm["inertia/weight-lbs"] == pytest.approx(41000.0, abs=1e-6)
    assert fdm["metrics/Sw-sqft"] == pytest.approx(530.0)
    assert fdm["inertia/iyy-slugs_ft2"] == pytest.approx(132077.0)
    assert fdm["gear/gear-pos-norm"] == 0.0
    # thrust line on the CG: no pitching moment from the engines
    fdm.freeze()
    for i in range(2):
        fdm[f"fcs/throttle-cmd-norm[{i}]"] = 1.0
    run(fdm, 3.0)
    assert total(fdm, "thrust-lbs") > 10000.0
    assert abs(fdm["moments/m-prop-lbsft"]) < 1e-6
    assert abs(fdm["moments/n-prop-lbsft"]) < 1e-6


ALPHA_MACH = [(-8.3, 0.25), (-3.1, 0.63), (1.7, 0.85), (4.4, 0.87), (6.2, 0.93), (3.3, 0.97),
              (9.5, 1.05), (12.7, 1.13), (17.9, 1.27), (2.2, 1.33), (7.7, 1.47), (14.1, 1.55),
              (5.5, 1.71), (19.4, 1.79)]


def test_lift_and_drag_match_the_table(data):
    fdm = Session("F4PM", dt_s=DT)
    for alpha_deg, mach in ALPHA_MACH:
        init(fdm, 30000.0, mach, alpha_deg=alpha_deg)
        assert fdm["velocities/mach"] == pytest.approx(mach, abs=1e-9)
        cl, cd = aero_coeffs(fdm)
        cl_ref, cd_ref = ref_aero(data, math.radians(alpha_deg), mach)
        assert cl == pytest.approx(cl_ref, rel=5e-3), (alpha_deg, mach)
        assert cd == pytest.approx(cd_ref, rel=5e-3), (alpha_deg, mach)


def test_elevator_and_gear_do_not_change_lift_or_drag():
    fdm = Session("F4PM", dt_s=DT)
    for alpha_deg, mach in [(4.0, 0.85), (10.0, 1.3), (-5.0, 0.6)]:
        init(fdm, 30000.0, mach, alpha_deg=alpha_deg, elevator=0.0)
        cl0, cd0 = aero_coeffs(fdm)
        for de in (-1.0, -0.4, 0.5, 1.0):
            init(fdm, 30000.0, mach, alpha_deg=alpha_deg, elevator=de)
            assert abs(fdm["fcs/elevator-pos-rad"]) > 0.1
            cl, cd = aero_coeffs(fdm)
            assert cl == pytest.approx(cl0, rel=1e-12, abs=1e-12)
            assert cd == pytest.approx(cd0, rel=1e-12, abs=1e-12)
        # gear position (in the air) has no drag term either
        init(fdm, 30000.0, mach, alpha_deg=alpha_deg)
        fdm["gear/gear-pos-norm"] = 1.0
        fdm["gear/gear-cmd-norm"] = 1.0
        fdm.fdm.run_ic()
        cl, cd = aero_coeffs(fdm)
        assert cd == pytest.approx(cd0, rel=1e-12, abs=1e-12)


MACH_ALT = [(0.1, 2500.0), (0.33, 7300.0), (0.55, 12200.0), (0.71, 18800.0), (0.85, 32808.4),
            (0.93, 27500.0), (1.07, 36000.0), (1.26, 44400.0), (1.38, 9100.0), (1.52, 23300.0),
            (1.66, 57000.0), (1.75, 3900.0)]


def test_max_thrust_matches_the_table(data):
    fdm = Session("F4PM", dt_s=DT)
    for mach, h_ft in MACH_ALT:
        init(fdm, h_ft, mach, lever=1.0)
        fdm.freeze()
        run(fdm, 2.0)
        assert fdm["position/h-sl-ft"] == pytest.approx(h_ft, abs=1e-3)
        assert fdm["velocities/mach"] == pytest.approx(mach, abs=1e-9)
        assert fdm["propulsion/engine[0]/n2"] == pytest.approx(100.0)
        ref = ref_tmax_lbf(data, mach, h_ft)
        assert total(fdm, "thrust-lbs") == pytest.approx(ref, rel=5e-3), (mach, h_ft)
        assert fdm["propulsion/engine[0]/thrust-lbs"] == pytest.approx(fdm["propulsion/engine[1]/thrust-lbs"])


def test_spool_law_is_lever_squared(data):
    fdm = Session("F4PM", dt_s=DT)
    mach, h_ft = 0.85, 10000.0 / FT
    tmax = ref_tmax_lbf(data, mach, h_ft)
    for lever in (0.2, 0.5, 0.8, 0.99):
        init(fdm, h_ft, mach, lever=lever)
        fdm.freeze()
        run(fdm, 3.0)
        assert total(fdm, "thrust-lbs") == pytest.approx(tmax * lever**2, rel=5e-3)


def idle_ff_pps():
    """FGTurbine's idle fuel floor for both engines [lb/s]: IdleFF = milthrust^0.2 * 107 pph per
    engine (FGTurbine::Load, jsbsim 1.3), with milthrust read from the engine file."""
    text = (DATA_FILE.parent / "Engines" / "F4PM-engine.xml").read_text()
    milthrust = float(re.search(r"<milthrust>\s*([^<\s]+)\s*</milthrust>", text).group(1))
    return 2 * 107.0 * milthrust**0.2 / 3600.0


def tank_loss_lbs(fdm, seconds, lever=None):
    """Fuel the tank loses [lb] over `seconds`, not refilled, and the rectangle-rule integral of
    JSBSim's total thrust-lbs [lbf s] over the same steps. `lever` is held if given."""
    c0 = fdm["propulsion/tank[0]/contents-lbs"]
    thrust_s = 0.0
    for _ in range(int(round(seconds / DT))):
        if lever is not None:
            fdm.set_lever(lever)
        fdm.fdm.run()
        thrust_s += total(fdm, "thrust-lbs") * DT
    return c0 - fdm["propulsion/tank[0]/contents-lbs"], thrust_s


@pytest.mark.parametrize("mach,h_ft,lever", [(0.85, 10000.0 / FT, 0.55), (0.5, 0.0, 0.4),
                                             (1.5, 40000.0, 0.9), (1.2, 25000.0, 1.0),
                                             (0.7, 20000.0, 0.2)])
def test_fuel_flow_is_thrust_over_isp(mach, h_ft, lever):
    """Settled: the tank loses sum(thrust) / 1600 s plus the idle floor, as the session reports."""
    fdm = Session("F4PM", dt_s=DT)
    init(fdm, h_ft, mach, lever=lever)
    fdm.freeze()
    run(fdm, 3.0)  # the 2 s spool; the fuel itself has no lag
    thrust = total(fdm, "thrust-lbs")
    assert thrust > 500.0
    lost, thrust_s = tank_loss_lbs(fdm, 5.0)
    assert lost == pytest.approx(thrust_s / ISP_S + idle_ff_pps() * 5.0, rel=1e-9)
    assert lost == pytest.approx(thrust_s / ISP_S, rel=3e-4)  # the floor is < 2e-4 of this
    assert fdm.fuel_flow_pps() == pytest.approx(thrust / ISP_S + idle_ff_pps(), rel=1e-9)
    # the engines' own (lagged) fuel flow is only the floor; the rest goes through the tank
    assert total(fdm, "fuel-flow-rate-pps") == pytest.approx(idle_ff_pps(), rel=1e-9)
    assert fdm["propulsion/tank[0]/external-flow-rate-pps"] == pytest.approx(-thrust / ISP_S, rel=1e-9)


@pytest.mark.parametrize("half_period_s,periods", [(2.0, 10), (5.0, 6), (30.0, 3)])
def test_square_wave_tank_drain_is_thrust_over_isp(data, half_period_s, periods):
    """Acceptance (issue 13): lever square waves 0 <-> 1 on a frozen airframe at 30,000 ft,
    M 0.85: the tank loses the integral of JSBSim's total thrust / 1600 s within 0.3 %.
    (FGTurbine's own fuel law lost 74 % less at 5 s half-periods, 23 % less at 30 s.)"""
    fdm = Session("F4PM", dt_s=DT)
    init(fdm, 30000.0, 0.85, lever=0.0)
    fdm.freeze()
    run(fdm, 5.0)
    lost = thrust_s = 0.0
    ends = []
    for _ in range(periods):
        for lever in (1.0, 0.0):
            d_lost, d_thrust = tank_loss_lbs(fdm, half_period_s, lever)
            lost += d_lost
            thrust_s += d_thrust
            ends.append(total(fdm, "thrust-lbs"))
    # the wave really swings the engines over their range (N2 spools 0 -> 1 in 2 s)
    assert min(ends[0::2]) > 0.99 * ref_tmax_lbf(data, 0.85, 30000.0)
    assert max(ends[1::2]) < 0.01 * ref_tmax_lbf(data, 0.85, 30000.0)
    assert lost == pytest.approx(thrust_s / ISP_S, rel=3e-3), (lost, thrust_s / ISP_S)


def test_idle_floor_below_0p3_percent_of_cruise():
    fdm = Session("F4PM", dt_s=DT)
    h_ft = 10000.0 / FT
    init(fdm, h_ft, 0.85, alpha_deg=4.0, lever=0.5)
    fdm["simulation/do_simple_trim"] = 1
    fdm.freeze()
    fdm.settle_engines()  # fuel is stale right after the trim
    cruise_thrust = fdm.thrust_lbf()
    cruise_ff = fdm.fuel_flow_pps()
    assert 3000.0 < cruise_thrust < 7000.0
    assert cruise_ff == pytest.approx(cruise_thrust / ISP_S, rel=1e-4)

    init(fdm, h_ft, 0.85, lever=0.0)
    fdm.freeze()
    run(fdm, 5.0)
    assert total(fdm, "thrust-lbs") == pytest.approx(0.0, abs=1e-9)
    lost, _ = tank_loss_lbs(fdm, 10.0)
    idle_ff = lost / 10.0
    assert idle_ff < 0.003 * cruise_ff
    assert idle_ff == pytest.approx(idle_ff_pps(), rel=1e-3)
    assert fdm.fuel_flow_pps() == pytest.approx(idle_ff_pps(), rel=1e-9)


@pytest.mark.parametrize("name", AIRCRAFT_NAMES)
def test_session_fuel_flow_is_what_the_tanks_lose(name):
    """Session.fuel_flow_pps [lb/s] = engines' fuel-flow-rate-pps + tanks' external drain, on both
    aircraft; F4N has no external flow, so there it is its engines' fuel flow as before."""
    fdm = Session(name, dt_s=DT)
    init(fdm, 30000.0, 0.8, lever=0.6)
    fdm.freeze()
    fdm.settle_engines()
    c0 = sum(fdm[f"propulsion/tank[{i}]/contents-lbs"] for i in range(fdm.n_tanks))
    ff = fdm.fuel_flow_pps()
    fdm.run(120, hold_weight=False)
    lost = c0 - sum(fdm[f"propulsion/tank[{i}]/contents-lbs"] for i in range(fdm.n_tanks))
    assert lost == pytest.approx(ff * 1.0, rel=1e-6)
    if name == "F4N":
        assert fdm.external_drain_pps() == 0.0
        assert ff == fdm.engine_fuel_flow_pps()
    else:
        assert fdm.external_drain_pps() == pytest.approx(fdm.thrust_lbf() / ISP_S, rel=1e-9)


# (h [m], Mach): energy heights 7-17 km, subsonic and supersonic
TRIM_POINTS = [(5000.0, 0.6), (8000.0, 0.8), (10000.0, 0.85), (12000.0, 0.9), (9000.0, 1.2),
               (13000.0, 0.92), (11000.0, 1.1), (6000.0, 0.55)]


def test_full_trim_succeeds_across_the_energy_range():
    fdm = Session("F4PM", dt_s=DT)
    energies = []
    for h_m, mach in TRIM_POINTS:
        v = mach * math.sqrt(1.4 * 287.053 * isa(h_m))
        energies.append(h_m + v * v / (2.0 * G0))
        init(fdm, h_m / FT, mach, alpha_deg=3.0, lever=0.5)
        fdm["simulation/do_simple_trim"] = 1  # raises on failure
        lever = fdm["fcs/throttle-cmd-norm[0]"]
        assert 0.0 < lever < 1.0
        assert -20.0 < fdm["aero/alpha-deg"] < 20.0
        assert abs(fdm["accelerations/qdot-rad_sec2"]) < 1e-3
        # it stays trimmed for a while
        h0 = fdm["position/h-sl-ft"]
        run(fdm, 5.0)
        assert abs(fdm["position/h-sl-ft"] - h0) < 20.0
        assert fdm["velocities/mach"] == pytest.approx(mach, abs=2e-3)
    assert min(energies) < 8000.0 and max(energies) > 16000.0
    assert all(6000.0 <= e <= 17000.0 for e in energies)


@pytest.mark.parametrize("h_m,mach,gamma_deg", [(3000.0, 0.6, 0.0), (10000.0, 0.85, 0.0),
                                                (15000.0, 1.5, 0.0), (17000.0, 1.0, -5.0)])
def test_short_period_is_well_damped(h_m, mach, gamma_deg):
    fdm = Session("F4PM", dt_s=DT)
    init(fdm, h_m / FT, mach, alpha_deg=3.0, lever=0.5, gamma_deg=gamma_deg)
    fdm["simulation/do_simple_trim"] = 1
    zeta, wn = short_period(fdm)
    assert zeta >= 0.5
    assert 0.8 < wn < 15.0


def test_long_straight_flight_does_not_diverge():
    fdm = Session("F4PM", dt_s=DT)
    init(fdm, 10000.0 / FT, 0.85, alpha_deg=4.0, lever=0.5)
    fdm["simulation/do_simple_trim"] = 1
    # lateral kick: 1 s of aileron and rudder
    fdm["fcs/aileron-cmd-norm"] = 0.1
    fdm["fcs/rudder-cmd-norm"] = 0.1
    run(fdm, 1.0)
    fdm["fcs/aileron-cmd-norm"] = 0.0
    fdm["fcs/rudder-cmd-norm"] = 0.0
    run(fdm, 300.0)
    assert abs(fdm["attitude/phi-deg"]) < 2.0
    assert abs(fdm["aero/beta-deg"]) < 0.2
    assert abs(fdm["velocities/p-rad_sec"]) < 1e-3
    assert abs(fdm["velocities/r-rad_sec"]) < 1e-3
