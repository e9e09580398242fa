"""Honest measurement (issue 13): JSBSim's own unlagged fuel, the energy-drift correction, the
statuses, and an F4PM flight whose headline (tank drain) and unlagged costs agree.

References are JSBSim itself (settled fuel flow on a frozen airframe) and hand-worked numbers,
never the code's own output.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from test_flights import RELAX_LINES, relaxation_like

from aircraft.session import Session
from aircraft.tables import load_model
from planner.flight_brief import EnergyCost, energy_costs, profile_energy_costs
from planner.methods.hodograph import chattering_points
from planner.profiles.profile import Profile
from sim_validation.flight.flight_record import CHANNELS, DERIVED, FlightResult
from sim_validation.flight.guidance import SwitchEvent
from sim_validation.flight.jsbsim_runner import fly_jsbsim
from sim_validation.flight.unlagged_fuel import UnlaggedFuel
from sim_validation.measure.measurement import measure
from sim_validation.measure.status import ENGINE_LAG, FAILED, OFF_PLAN, OK, OPEN_CYCLES, PITCH_LOOP, flight_status

# (altitude m, Mach, lever): cruise to full dry thrust, and (9 km, M 0.95, idle) where thrust x
# tsfc falls below FGTurbine's idle fuel flow, so the floor decides the fuel there
F4N_SETTLED_POINTS = [(9000.0, 0.85, 0.9), (3000.0, 0.6, 0.5), (12000.0, 0.9, 0.2), (6000.0, 0.5, 0.3),
                      (1000.0, 0.4, 0.99), (9000.0, 0.95, 0.0)]


@pytest.fixture(scope="module")
def f4n_session():
    return Session("F4N")


@pytest.mark.parametrize("altitude_m,mach,lever", F4N_SETTLED_POINTS)
def test_f4n_unlagged_fuel_equals_jsbsim_settled_fuel_flow(f4n_session, altitude_m, mach, lever):
    sess = f4n_session
    unlagged = UnlaggedFuel(sess)
    sess.set_ic(altitude_m, mach, lever=lever)
    sess.freeze(True)
    try:
        sess.settle_engines()
        settled = sess.fuel_flow_pps()          # what the tanks lose once the lag has run out
        assert sess.external_drain_pps() == 0.0
        assert unlagged.pps() == pytest.approx(settled, rel=2e-3)
        if lever == 0.0:   # the floor point: thrust x tsfc alone would be below what JSBSim burns
            raw = sum(sess[f"propulsion/engine[{i}]/thrust-lbs"] * sess[f"propulsion/engine[{i}]/tsfc"] / 3600
                      for i in range(sess.n_engines))
            assert raw < 0.5 * settled
    finally:
        sess.freeze(False)


# -- energy correction on a synthetic record --------------------------------------------------
def _synthetic_result(theta_N_per_s: float, predicted_N_per_m: float) -> FlightResult:
    """Settling pass to 20 km, then two measured cycles to 60 km (two segments each); energy
    rises linearly with range from 10,000 m at 20 km to 10,030 m at 60 km."""
    rng = np.linspace(0.0, 60e3, 61)
    t = rng / 200.0                                           # 200 m/s
    energy = np.where(rng < 20e3, 10000.0, 10000.0 + 30.0 * (rng - 20e3) / 40e3)
    hist = {k: np.full(rng.size, np.nan) for k in CHANNELS + DERIVED}
    hist.update(time_s=t, range_m=rng, energy_m=energy, altitude_m=np.full(rng.size, 9000.0),
                altitude_cmd_m=np.full(rng.size, 9000.0), segment=np.zeros(rng.size),
                model_fuel_N=np.zeros(rng.size))

    def sw(cycle, segment, r_m, fuel, unlagged):
        i = int(round(r_m / 1e3))
        return SwitchEvent(cycle=cycle, segment=segment, time_s=float(t[i]), range_m=r_m, energy_m=float(energy[i]),
                           altitude_m=9000.0, fuel_N=fuel, unlagged_fuel_N=unlagged, row=i)

    switches = [sw(0, 0, 0.0, 0.0, 0.0), sw(1, 0, 20e3, 1000.0, 1010.0), sw(1, 1, 30e3, 1500.0, 1500.0),
                sw(2, 0, 40e3, 2000.0, 1980.0), sw(2, 1, 50e3, 2600.0, 2500.0), sw(3, 0, 60e3, 3100.0, 3000.0)]
    return FlightResult(status="ok", failure_reason=None, failure_kind=None, simulator="jsbsim", aircraft="X",
                        theta_N_per_s=theta_N_per_s, cycles=2, cycles_completed=2, burn_fuel=False,
                        predicted_cost_N_per_m=predicted_N_per_m, predicted_finite_cost_N_per_m=None, history=hist,
                        switches=switches, time_s=300.0, steps=0, wall_s=0.0, steps_per_s=math.nan, record_hz=1.0,
                        control_hz=1.0, segment_laws=["hold", "hold"])


def test_energy_correction_by_hand():
    k = EnergyCost(energy_m=10000.0, energy_cost_N_per_m=0.5)  # N per m of energy, at the planned energy
    m = measure(_synthetic_result(theta_N_per_s=10.0, predicted_N_per_m=0.1), k)
    # window 20 -> 60 km: fuel 3100 - 1000 = 2100 N, time 200 s, range 40 km, dE = +30 m
    assert m.cycles == 2 and m.fuel_N == 2100.0 and m.time_s == 200.0 and m.range_m == 40e3
    assert m.mean_energy_m == pytest.approx(10015.0)           # the flown range-weighted mean energy
    assert (m.energy_cost_N_per_m, m.energy_cost_energy_m) == (0.5, 10000.0)   # k as handed, where planned
    assert m.energy_change_m == pytest.approx(30.0)
    assert m.cost_sim_N_per_km == pytest.approx(1e3 * (2100 + 10 * 200) / 40e3)            # 102.5
    # it gained 30 m of energy, worth 0.5 N/m: credited 15 N -> (4100 - 15) / 40 km = 102.125
    assert m.cost_sim_corrected_N_per_km == pytest.approx(102.125)
    assert m.energy_correction_pp == pytest.approx(-0.375)     # (102.125 - 102.5) / 100 N/km
    assert m.gap_pct == pytest.approx(2.125) and m.gap_raw_pct == pytest.approx(2.5)
    # unlagged 3000 - 1010 = 1990 N -> 99.75 N/km; lag share (102.5 - 99.75) / 100 = 2.75 pp
    assert m.cost_sim_unlagged_N_per_km == pytest.approx(99.75)
    assert m.lag_share_pp == pytest.approx(2.75)


def test_energy_cost_is_the_slope_of_the_supporting_line():
    """k = dc/dr of the hull at r = 0, checked on its definition and on points the planner never
    saw: on 20,000 random level-flight states (h, tau; half of them at tau = 0 or 1) at the same
    energy, no point lies below the line c = c_ch + k r, and points come within 0.1 % of it on
    both sides of r = 0 (a wrong k, or its sign, puts points below the line on one side)."""
    from planner.methods.level_eval import hodograph_eval

    model = load_model("F4PM")
    rng = np.random.default_rng(3)
    for theta in (0.0, 15.69):
        energy = 11000.0
        p = chattering_points(model, [energy], theta)[0]
        assert not p.convex
        k = energy_costs(model, theta, [energy])[0].energy_cost_N_per_m
        assert k > 0
        h = rng.uniform(p.thrust.altitude_m - 3000.0, p.coast.altitude_m + 3000.0, 20000)
        # the tangency points sit on the throttle's bounds (bang-bang), so sample those too
        tau = np.where(rng.uniform(size=h.size) < 0.5, rng.uniform(0.0, 1.0, h.size),
                       rng.integers(0, 2, h.size))
        he = hodograph_eval(model, energy, h, tau.astype(float), theta)
        ok = np.isfinite(he.cost_N_per_m) & np.isfinite(he.energy_rate_m_per_m)
        r, c = he.energy_rate_m_per_m[ok], he.cost_N_per_m[ok]
        above = c - (p.cost_N_per_m + k * r)
        assert above.min() >= -1e-6 * p.cost_N_per_m
        for side in (r < 0, r > 0):
            assert side.any() and above[side].min() < 1e-3 * p.cost_N_per_m


# -- statuses ---------------------------------------------------------------------------------
CLEAN = {"status": "ok", "failure_reason": None, "cycles": 3, "cycles_completed": 3, "cost_sim_N_per_km": 40.0,
         "altitude_err_max_by_law_m": {"command": 60.0, "track": 70.0}, "energy_cost_N_per_m": 0.4,
         "lag_share_pp": 0.3, "energy_span_planned_m": 3155.0, "energy_span_flown_m": [3160.0, 3150.0],
         "switch_energy_errors_m": {"segment 1 (A) start": 12.0}, "cycle_energy_error_m": 12.0,
         "cycle_energy_tolerance_m": 157.75, "load_factor_err_rms_g": 0.03}


def test_a_flight_on_another_cycle_is_off_plan_whatever_its_altitude_error():
    # the case: a 50 m relaxation cycle flown as a 620 m one with 43 m of altitude error
    row = {**CLEAN, "altitude_err_max_by_law_m": {"command": 43.0}, "energy_span_planned_m": 50.0,
           "energy_span_flown_m": [620.0, 618.0], "switch_energy_errors_m": {"segment 2 (B) start": 30.0},
           "cycle_energy_error_m": 570.0, "cycle_energy_tolerance_m": 100.0}
    status, reason = flight_status(row)
    assert status == "off-plan"
    assert "570 m of energy > 100 m" in reason and "energy span 620 m flown, 50 m planned" in reason
    switch = {**row, "energy_span_flown_m": [60.0], "switch_energy_errors_m": {"segment 3 (C) start": 570.0}}
    assert "energy at segment 3 (C) start off by 570 m" in flight_status(switch)[1]
    unjudged = {k: v for k, v in CLEAN.items() if k != "cycle_energy_error_m"}
    assert flight_status(unjudged) == ("off-plan", "left its plan: flown cycle energies not compared with the plan's")


def test_a_load_factor_loop_that_misses_its_command_is_named_whatever_its_altitude_error():
    # the 737's steady hold on F4PM-scaled gains: the altitude within 6 m, n -0.56 to 2.57 g
    status, reason = flight_status({**CLEAN, "altitude_err_max_by_law_m": {"hold": 6.0}, "load_factor_err_rms_g": 0.8})
    assert status == PITCH_LOOP and "0.80 g RMS about its command (> 0.14 g)" in reason
    both = flight_status({**CLEAN, "altitude_err_max_by_law_m": {"hold": 80.0}, "load_factor_err_rms_g": 0.8})
    assert both[0] == OFF_PLAN and "0.80 g RMS" in both[1]
    assert flight_status({**CLEAN, "load_factor_err_rms_g": None}) == (PITCH_LOOP,
                                                                       "load-factor error not measured")


def test_jsbsim_hold_on_hot_pitch_gains_oscillates_and_is_not_ok():
    """JSBSim itself: F4PM's steady hold at 11 km, M 0.8, flown with its load-factor loop's gains
    four times too high, holds its altitude within ~8 m while n swings about its command by
    about 1 g RMS, and pays for it (the induced drag of n^2): not `ok`, and the reason says the
    pitch loop oscillates. On its own gains the same hold is `ok`."""
    import dataclasses

    from aircraft.registry import facts
    from planner.profiles.cycle_energies import planned_energies
    from planner.profiles.steady_profile import steady_profile

    model = load_model("F4PM")
    prof = steady_profile(model, 0.0, 11000.0, 0.8, range_m=60e3, settling_range_m=30e3)
    base = facts("F4PM").pitch_gains
    rows = {}
    for mult in (1.0, 4.0):
        gains = dataclasses.replace(base, ki_n=base.ki_n * mult, kp_n=base.kp_n * mult)
        res = fly_jsbsim(prof, model, pitch_gains=gains)
        (k,) = profile_energy_costs(model, 0.0, [prof])
        m = measure(res, k, planned_energies(prof, model))
        rows[mult] = {"status": res.status, "failure_reason": res.failure_reason, "cycles": res.cycles,
                      "cycles_completed": res.cycles_completed, **m.to_json()}
    assert flight_status(rows[1.0]) == (OK, None) and rows[1.0]["load_factor_err_rms_g"] < 0.02
    hot = rows[4.0]
    assert hot["altitude_err_max_by_law_m"]["hold"] < 10.0 and hot["load_factor_err_rms_g"] > 0.5
    status, reason = flight_status(hot)   # its energy swings ~110 m too: off-plan comes first
    assert status != OK and "the pitch loop oscillates or lags" in reason
    assert hot["gap_pct"] > rows[1.0]["gap_pct"] + 10.0


def test_status_ok_for_a_clean_flight():
    assert flight_status(dict(CLEAN)) == (OK, None)


def test_status_engine_lag():
    status, reason = flight_status({**CLEAN, "lag_share_pp": -7.3})
    assert status == ENGINE_LAG and "-7.3 pp" in reason


def test_status_off_plan_names_the_error():
    status, reason = flight_status({**CLEAN, "altitude_err_max_by_law_m": {"command": 725.0, "track": 70.0}})
    assert status == OFF_PLAN and "command altitude error 725 m" in reason


def test_status_off_plan_first_and_every_reason_listed():
    status, reason = flight_status({**CLEAN, "lag_share_pp": 5.0, "altitude_err_max_by_law_m": {"hold": 80.0}})
    assert status == OFF_PLAN and "hold altitude error 80 m" in reason and "+5.0 pp" in reason


def test_status_failed_and_open_cycles():
    failed = {**CLEAN, "status": "failed", "failure_reason": "stall at t=3 s"}
    assert flight_status(failed) == (FAILED, "stall at t=3 s")
    assert flight_status({**CLEAN, "cost_sim_N_per_km": None})[0] == FAILED
    status, reason = flight_status({**CLEAN, "cycles_completed": 2})
    assert status == OPEN_CYCLES and "2 of 3" in reason


# -- end to end -------------------------------------------------------------------------------
def test_f4pm_flight_headline_equals_unlagged():
    """F4PM's fuel system drains thrust / Isp with no lag: over a relaxation-like flight (thrust
    bursts at full lever, coasts at idle) the tanks' loss and JSBSim's unlagged fuel agree."""
    model = load_model("F4PM")
    p: Profile = relaxation_like(model, h1=RELAX_LINES["F4PM"][0], h0=RELAX_LINES["F4PM"][1])
    r = fly_jsbsim(p, model=model)
    assert r.ok, r.failure_reason
    m = measure(r, profile_energy_costs(model, p.theta_N_per_s, [p])[0])
    assert m.cost_sim_unlagged_N_per_km == pytest.approx(m.cost_sim_N_per_km, rel=3e-3)
    assert abs(m.lag_share_pp) < 0.3
    # and the recorded fuel-flow channel is the tanks' loss, not the engines' (near-zero) burn
    win = (r.history["time_s"] >= r.switches[1].time_s)
    assert np.min(r.history["fuel_flow_N_per_s"][win]) >= 0.0
    assert np.max(r.history["fuel_flow_N_per_s"][win]) > 1.0



def test_status_of_an_incomplete_row_is_not_ok():
    """A row that lacks what the rules read cannot be judged: `failed`, never `ok` by omission."""
    for k in ("cycles", "cycles_completed", "altitude_err_max_by_law_m"):
        status, reason = flight_status({**CLEAN, k: None})
        assert status == FAILED and k in reason
    assert flight_status({**CLEAN, "altitude_err_max_by_law_m": {}})[0] == FAILED
    status, reason = flight_status({**CLEAN, "altitude_err_max_by_law_m": {"track": None}})
    assert status == OFF_PLAN and "not measured" in reason
