"""Flights in both simulators: steady state, altitude steps, failures, relaxation-like cycles, CLI.

Run from /work/main: `.venv/bin/python -m pytest -q tests/test_flights.py`.
"""
from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aircraft.registry import AIRCRAFT_NAMES
from aircraft.tables import load_model
from aircraft.units import G0_M_PER_S2 as g0
from planner.flight_brief import EnergyCost, energy_costs
from planner.methods.hodograph import chattering_points
from planner.profiles.profile import EndCondition, Prediction, Profile, Segment
from planner.profiles.steady_profile import steady_profile
from sim_validation.flight.fast_model import fast_model
from sim_validation.flight.flight_record import FlightResult
from sim_validation.flight.jsbsim_runner import fly_jsbsim
from sim_validation.flight.pointmass_runner import fly_pointmass
from sim_validation.measure.measurement import flown_mean_energy_m
from sim_validation.measure.measurement import measure as measure_with
from sim_validation.runs.pipeline import FlightJob, PlannedProfile, add_splits, longest_first

ROOT = Path(__file__).resolve().parents[1]
AIRCRAFT = [n for n in AIRCRAFT_NAMES if (ROOT / "aircraft" / "tables" / f"{n}.npz").is_file()]
# hand-made relaxation-like cycles (E1 = 11 km to E2 = 12.5 km): thrust line h_c1, coast line h_c0
RELAX_LINES = {"F4PM": ((6000.0, 6500.0), (7500.0, 8000.0)), "F4N": ((8000.0, 8500.0), (9300.0, 10000.0))}


@pytest.fixture(scope="module", params=AIRCRAFT)
def ac(request):
    return request.param, load_model(request.param)


def best_steady_point(model, theta=0.0, energy_range=(6000.0, 17000.0)):
    """min (F + theta)/V over a level-flight (h, M) grid, feasible points in the energy range only."""
    H, M = np.meshgrid(np.arange(1000.0, 17001.0, 50.0), np.arange(0.3, 1.79, 0.0025), indexing="ij")
    lf = model.level_flight(H, M)
    E = H + lf.speed_m_s**2 / (2 * g0)
    ok = lf.feasible & (E >= energy_range[0]) & (E <= energy_range[1])
    c = np.where(ok, (lf.fuel_flow_N_per_s + theta) / lf.speed_m_s, np.inf)
    i = np.unravel_index(np.argmin(c), c.shape)
    return float(H[i]), float(M[i])


def relaxation_like(model, e1=11000.0, e2=12500.0, h1=(6000.0, 6500.0), h0=(7500.0, 8000.0),
                    track_range_m=15e3, n_track=41) -> Profile:
    """D (tau=1 up along h_c1), A (track climb at E2), B (tau=0 down along h_c0), C (track descent at E1).

    Straight-line command tables (extended 500 m of energy each side), cosine h(R) tracks with
    gamma = atan(dh/dR) and the level-flight tau along them; predictions from the model
    (transitions: dR/dE = W/|T - D| in level flight at the command altitude).
    """
    W = model.weight_N

    def line(e, hs):
        return hs[0] + (hs[1] - hs[0]) * (e - e1) / (e2 - e1)

    def transition(hs_line, tau, direction):
        es = np.linspace(e1, e2, 31)
        hs = line(es, hs_line)
        v = np.sqrt(2 * g0 * (es - hs))
        mach = v / model.sound_speed_m_s(hs)
        _, _, ex, _ = model.forces(hs, mach, np.full_like(hs, tau), np.ones_like(hs))
        drde = W / np.abs(ex)
        ff = model.fuel_flow_N_per_s(hs, mach, np.full_like(hs, tau))
        et = [e1 - 500.0, e1, e2, e2 + 500.0]
        return Segment(label="D" if direction > 0 else "B", law="command",
                       end=EndCondition(type="energy", energy_m=e2 if direction > 0 else e1, direction=direction),
                       predicted=Prediction(float(np.trapezoid(drde * ff / v, es)), float(np.trapezoid(drde / v, es)),
                                            float(np.trapezoid(drde, es))),
                       thrust_fraction=float(tau), energy_table_m=et,
                       altitude_table_m=[float(line(e, hs_line)) for e in et])

    def track(e, ha, hb, label):
        r = np.linspace(0.0, track_range_m, n_track)
        h = ha + (hb - ha) * 0.5 * (1 - np.cos(np.pi * r / track_range_m))
        gam = np.arctan((hb - ha) * 0.5 * np.pi / track_range_m * np.sin(np.pi * r / track_range_m))
        v = np.sqrt(2 * g0 * (e - h))
        lf = model.level_flight(h, v / model.sound_speed_m_s(h))
        tau = np.clip(lf.thrust_fraction, 0.0, 1.0)
        ff = model.fuel_flow_N_per_s(h, lf.mach, tau)
        return Segment(label=label, law="track", end=EndCondition(type="range", range_m=float(track_range_m)),
                       predicted=Prediction(float(np.trapezoid(ff / v, r)), float(np.trapezoid(1 / v, r)),
                                            float(track_range_m)),
                       range_table_m=r.tolist(), altitude_track_m=h.tolist(), gamma_track_rad=gam.tolist(),
                       thrust_fraction_track=tau.tolist(), energy_m=float(e))

    segs = [transition(h1, 1.0, +1), track(e2, h1[1], h0[1], "A"), transition(h0, 0.0, -1),
            track(e1, h0[0], h1[0], "C")]
    v0 = math.sqrt(2 * g0 * (e1 - h1[0]))
    p = Profile(aircraft=model.name, method="relaxation", theta_N_per_s=0.0, weight_N=float(W),
                initial_altitude_m=float(h1[0]), initial_mach=float(v0 / model.sound_speed_m_s(h1[0])),
                segments=segs, cycles_default=3, notes={"hand_made": True})
    p.predicted_cost_N_per_m = p.cycle_cost_N_per_m()
    return p.validate()


def measure(r: FlightResult):
    """The flight's measurement, with k from the hull of its aircraft's model at its theta, at
    the energy it flew (these flights are hand-made, no plan's)."""
    e = flown_mean_energy_m(r)
    if not math.isfinite(e):    # no measured cycle
        return measure_with(r, EnergyCost(energy_m=e, energy_cost_N_per_m=math.nan))
    return measure_with(r, energy_costs(load_model(r.aircraft), r.theta_N_per_s, [e])[0])


def _measured_window(r: FlightResult):
    """The switches that open the first and close the last measured cycle."""
    starts = [s for s in r.switches if s.segment == 0 and s.cycle >= 1]
    return starts[0], starts[r.cycles_completed]


def _steady_fuel_N(r: FlightResult, model, a, b) -> float:
    """The model's steady fuel flow at the recorded (h, M, thrust), trapezoid between switches a and b."""
    h = r.history
    win = (h["time_s"] >= a.time_s) & (h["time_s"] <= b.time_s)
    alt, mach, thrust, t = h["altitude_m"][win], h["mach"][win], h["thrust_N"][win], h["time_s"][win]
    ti, tm = model.thrust_idle_N(alt, mach), model.thrust_mil_N(alt, mach)
    ff = model.fuel_flow_N_per_s(alt, mach, np.clip((thrust - ti) / (tm - ti), 0.0, 1.0))
    return float(np.trapezoid(ff, t))


def _k_by_hand(model, theta: float, energy_m: float) -> float:
    """dc/dr of the hull at r = 0: the secant of its two tangency points (the local slope where
    the hull is a single point, i.e. -lambda_E there)."""
    p = chattering_points(model, [energy_m], theta)[0]
    if p.convex:
        return -p.lambda_E
    return (p.thrust.cost_N_per_m - p.coast.cost_N_per_m) / (p.thrust.energy_rate_m_per_m - p.coast.energy_rate_m_per_m)


def check_split_by_hand(rp: FlightResult, rj: FlightResult, model, profile: Profile) -> dict:
    """The pipeline's gap split of the two flights against one computed here from their raw records.

    Corrected costs (fuel + theta time - k dE) / range over the measured cycles, k from the hull's
    tangency points at each flight's mean energy: the point mass's fuel from the model's fuel flow
    along its recorded states, JSBSim's from its tank count and its unlagged fuel at the switches.
    Returns the split.
    """
    th = profile.theta_N_per_s
    jp = 1e3 * profile.predicted_cost_N_per_m
    mp, mj = measure(rp), measure(rj)
    a, b = _measured_window(rp)
    k = _k_by_hand(model, th, mp.mean_energy_m)
    c_pm = 1e3 * (_steady_fuel_N(rp, model, a, b) + th * (b.time_s - a.time_s) - k * (b.energy_m - a.energy_m)) / (
        b.range_m - a.range_m)
    a, b = _measured_window(rj)
    k = _k_by_hand(model, th, mj.mean_energy_m)
    dt, dr, de = b.time_s - a.time_s, b.range_m - a.range_m, b.energy_m - a.energy_m
    c_jsb = 1e3 * (b.fuel_N - a.fuel_N + th * dt - k * de) / dr
    c_jsb_unlagged = 1e3 * (b.unlagged_fuel_N - a.unlagged_fuel_N + th * dt - k * de) / dr
    rows = [{"aircraft": model.name, "method": profile.method, "label": "-", "theta_N_per_s": th, "sim": sim,
             **m.to_json()} for sim, m in (("pointmass", mp), ("jsbsim", mj))]
    add_splits(rows)
    split = rows[1]["gap_split"]
    want = {"pointmass_pct": 100 * (c_pm - jp) / jp, "sixdof_engine_pct": 100 * (c_jsb - c_pm) / jp,
            "fuel_lag_pct": 100 * (c_jsb - c_jsb_unlagged) / jp,
            "sixdof_rest_pct": 100 * (c_jsb_unlagged - c_pm) / jp}
    for k, v in want.items():
        assert split[k] == pytest.approx(v, rel=1e-6, abs=1e-7), k
    return split


def step_profile(model, h0, mach, dh):
    """A hold at h0 + dh started at h0: the settling pass is the step (no settling distance)."""
    p = steady_profile(model, 0.0, h0 + dh, mach, range_m=120.0 * mach * 300.0)
    p.initial_altitude_m = h0
    p.notes = {}
    return p


# -- steady state -----------------------------------------------------------------------------
def test_steady_state_gap_and_pointmass_agreement(ac):
    name, model = ac
    h, mach = best_steady_point(model)
    prof = steady_profile(model, 0.0, h, mach)
    rj, rp = fly_jsbsim(prof, model=model), fly_pointmass(prof, model=model)
    assert rj.ok, rj.failure_reason
    assert rp.ok, rp.failure_reason
    mj, mp = measure(rj), measure(rp)
    assert mj.cycles == 1 and mj.range_m == pytest.approx(150e3, rel=1e-3)
    assert abs(mj.gap_pct) <= 1.0, mj
    assert abs(mp.gap_pct) <= 1.0, mp
    assert abs(mj.cost_sim_N_per_km - mp.cost_sim_N_per_km) <= 0.01 * mp.cost_sim_N_per_km
    assert mj.altitude_err_max_m < 5.0
    split = check_split_by_hand(rp, rj, model, prof)
    assert abs(split["sixdof_engine_pct"]) <= 1.0   # steady flight: the two simulators agree


# -- altitude step ----------------------------------------------------------------------------
def test_altitude_step_settles(ac):
    name, model = ac
    h, mach = best_steady_point(model)
    dh = 300.0
    r = fly_jsbsim(step_profile(model, h, mach, dh), model=model)
    assert r.ok, r.failure_reason
    t, alt = r.history["time_s"], r.history["altitude_m"]
    overshoot = (alt.max() - (h + dh)) / dh
    outside = np.nonzero(np.abs(alt - (h + dh)) > 0.05 * dh)[0]
    settle = t[outside[-1]] if outside.size else 0.0
    assert overshoot <= 0.10
    assert settle <= 60.0


# -- failures ---------------------------------------------------------------------------------
def test_into_the_ground_fails_with_reason(ac):
    name, model = ac
    p = steady_profile(model, 0.0, 1200.0, 0.5, range_m=60e3)
    p.segments[0].altitude_m = 50.0   # the command itself is below the 100 m floor
    p.notes = {}
    for fly in (fly_jsbsim, fly_pointmass):
        r = fly(p, model=model)
        assert r.status == "failed" and r.failure_kind == "below-minimum-altitude"
        assert "altitude below 100 m" in r.failure_reason
        assert measure(r) is None


def test_unreachable_energy_fails_on_time_limit(ac):
    name, model = ac
    p = relaxation_like(model, *(), h1=RELAX_LINES[name][0], h0=RELAX_LINES[name][1])
    p.segments[0].thrust_fraction = 0.0          # D can never reach E2 coasting
    # 100 s: coasting on, F4N loses its altitude command (altitude error) after about 110 s
    r = fly_pointmass(p, model=model, time_limit_s=100.0)
    assert r.status == "failed" and r.failure_kind == "time-limit", r.failure_reason
    assert "time limit 100 s reached in segment 0 of cycle 0" in r.failure_reason
    assert r.time_s == pytest.approx(100.0, abs=0.1)     # it flew to the limit, not beyond
    assert r.history["energy_m"][-1] < 12500.0 - 100.0   # and D's end, E2, was never reached


# -- profiles ---------------------------------------------------------------------------------
def test_profile_json_round_trip(ac, tmp_path):
    name, model = ac
    h, mach = best_steady_point(model)
    relax = relaxation_like(model, h1=RELAX_LINES[name][0], h0=RELAX_LINES[name][1])
    for p in (steady_profile(model, 15.7, h, mach), relax):
        assert Profile.from_json(p.to_json()) == p
        p.save(tmp_path / "p.json")
        assert Profile.load(tmp_path / "p.json") == p


# -- point mass -------------------------------------------------------------------------------
def test_pointmass_conserves_energy_when_thrust_equals_drag(ac):
    name, model = ac
    fm = fast_model(model)
    h, mach = best_steady_point(model)
    lo, hi = 0.0, 1.0
    for _ in range(60):   # tau with T cos(alpha) = D at n = 1 for the point mass's own forces
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fm.forces(h, mach, mid, 1.0)[2] < 0 else (lo, mid)
    tau = 0.5 * (lo + hi)
    v = mach * float(model.sound_speed_m_s(h))
    e0 = h + v * v / (2 * g0)
    r = np.linspace(0.0, 50e3, 5)
    seg = Segment(label="level", law="track", end=EndCondition(type="range", range_m=50e3),
                  predicted=Prediction(0.0, 50e3 / v, 50e3), range_table_m=r.tolist(),
                  altitude_track_m=[h] * 5, gamma_track_rad=[0.0] * 5, thrust_fraction_track=[tau] * 5, energy_m=e0)
    p = Profile(aircraft=name, method="steady", theta_N_per_s=0.0, weight_N=model.weight_N, initial_altitude_m=h,
                initial_mach=mach, segments=[seg], cycles_default=1, predicted_cost_N_per_m=1.0)
    res = fly_pointmass(p, model=model)
    assert res.ok, res.failure_reason
    e = res.history["energy_m"]
    assert np.max(np.abs(e - e0)) < 0.05         # m, over ~400 s
    assert np.max(np.abs(res.history["altitude_m"] - h)) < 0.05


# -- relaxation-like cycles -------------------------------------------------------------------
@pytest.mark.slow
def test_relaxation_like_profile_flies_three_cycles(ac):
    name, model = ac
    p = relaxation_like(model, h1=RELAX_LINES[name][0], h0=RELAX_LINES[name][1])
    rp, rj = fly_pointmass(p, model=model), fly_jsbsim(p, model=model)
    for r in (rp, rj):
        assert r.ok, r.failure_reason
        assert r.cycles_completed == 3
        m = measure(r)
        assert m.cycles == 3 and m.range_m > 0
        assert abs(m.energy_drift_per_cycle_m) < 5.0
        assert m.altitude_err_max_m < 200.0
        # each measured cycle costs the same (a periodic flight)
        assert np.ptp(m.cycle_costs_N_per_km) < 0.01 * np.mean(m.cycle_costs_N_per_km)
    s = check_split_by_hand(rp, rj, model, p)
    if name == "F4PM":   # its fuel system drains thrust / Isp: no fuel-flow lag left to count
        assert abs(s["fuel_lag_pct"]) < 0.3


# -- CLI --------------------------------------------------------------------------------------
def _cli(*args):
    return subprocess.run([sys.executable, "-m", "sim_validation.cli", "simulate", *map(str, args)],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)


def test_cli_corrupt_profile_exits_2_one_line(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "cruise-dash-profile/1", "segments": [')
    for args in ((bad,), (tmp_path / "missing.json",)):
        r = _cli(*args)
        assert r.returncode == 2, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and r.stdout == ""


@pytest.mark.slow
def test_cli_bad_cycles_and_json_output(tmp_path):
    model = load_model(AIRCRAFT[0])
    h, mach = best_steady_point(model)
    path = tmp_path / "steady.json"
    steady_profile(model, 0.0, h, mach, range_m=20e3, settling_range_m=5e3).save(path)
    r = _cli(path, "--cycles", "0")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    r = _cli(path, "--cycles", "x")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    import json
    r = _cli(path, "--sim", "pointmass", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    for k in ("status", "failure_reason", "fuel_N", "time_s", "range_m", "cost_sim_N_per_km",
              "cost_pred_N_per_km", "gap_pct", "altitude_err_rms_m", "steps_per_s", "cost_sim_unlagged_N_per_km",
              "lag_share_pp", "energy_change_m", "energy_correction_pp", "cost_sim_corrected_N_per_km",
              "status_reason"):
        assert k in d
    assert d["status"] == "ok" and abs(d["gap_pct"]) < 1.0 and d["lag_share_pp"] == 0.0


def test_flights_are_submitted_longest_first():
    # planned flight time (settling + cycles) x the simulator's share: a 300 km steady flight in
    # either simulator before a 30 km one, and JSBSim before the point mass at the same profile
    m = load_model("F4PM")
    jobs = []
    for rng_m in (30e3, 300e3):
        prof = steady_profile(m, 0.0, 9000.0, 0.8, range_m=rng_m)
        pp = PlannedProfile(aircraft="F4PM", method="steady", label=f"{rng_m / 1e3:.0f} km", theta_N_per_s=0.0,
                            profile=prof.to_dict(), cycles=1, refusal=None, energy_cost=None)
        jobs += [FlightJob(pp, sim, f"/nowhere/{sim}.rrd") for sim in ("pointmass", "jsbsim")]
    order = [(j.planned.label, j.sim) for j in longest_first(jobs)]
    assert order == [("300 km", "jsbsim"), ("300 km", "pointmass"), ("30 km", "jsbsim"), ("30 km", "pointmass")]


def test_only_the_plan_whose_hodographs_plan_rrd_draws_computes_them(monkeypatch, tmp_path):
    # plan.rrd draws the first plan of the report's order (aircraft as given, then theta):
    # F4N at the lower theta here, though it is not the first job made
    import contextlib

    import sim_validation.runs.pipeline as pl

    jobs = []
    monkeypatch.setattr(pl, "open_pool", lambda *a, **k: contextlib.nullcontext())
    monkeypatch.setattr(pl, "_run_plans_and_flights", lambda pool, js, *a, **k: jobs.extend(js))
    pl.run_pipeline(["F4N", "F4PM"], [15.69, 0.0], tmp_path, True)
    assert [(j.aircraft, j.theta_N_per_s) for j in jobs if j.hodographs] == [("F4N", 0.0)]
    assert len(jobs) == 4


class _BreakpointSession:
    """A session whose JSBSim trim fails at the Mach numbers in `fails` (a table breakpoint)."""

    def __init__(self, fails):
        self.fails, self.mach, self.tried = fails, None, []

    def set_ic(self, altitude_m, mach, alpha_rad, lever):
        self.mach = mach
        self.tried.append(round(mach, 6))

    def trim(self):
        if any(abs(self.mach - m) < 1e-9 for m in self.fails):
            raise RuntimeError("Trim Failed")

    def refill(self):
        pass

    def freeze(self, frozen=True):
        pass

    def settle_engines(self):
        pass


def test_a_start_jsbsim_cannot_trim_moves_to_the_nearest_mach_that_trims():
    """JSBSim's trim failing at the profile's start (the F-16's best cruise on its alpha = 5 deg
    breakpoint) starts the flight at the nearest Mach offset that trims, below first, with a
    note; where none does, the flight is the named trim failure at the profile's own state."""
    from sim_validation.flight.jsbsim_runner import _trim

    model = load_model("F4PM")
    s = _BreakpointSession([0.918, 0.916])
    failure, note = _trim(s, model, 9000.0, 0.918)
    assert failure is None and s.tried == [0.918, 0.916, 0.92]
    assert "started trimmed at M 0.920" in note
    assert _trim(_BreakpointSession([]), model, 9000.0, 0.85) == (None, None)
    everywhere = _BreakpointSession([0.8 + dm for dm in (0.0, -0.002, 0.002, -0.004, 0.004, -0.006, 0.006,
                                                          -0.008, 0.008, -0.01, 0.01)])
    failure, note = _trim(everywhere, model, 9000.0, 0.8)
    assert note is None and failure.kind == "trim-failed" and "M=0.8" in failure.reason.replace(" ", "")
