"""The flight envelope without flying: each named check on a crafted state, the time limit by hand,
and the point-mass runner free of JSBSim."""
from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from aircraft.tables import load_model
from planner.profiles.steady_profile import steady_profile
from sim_validation.flight.envelope import FAILURE_KINDS, Envelope, initial_state_failure, time_limit_for

ROOT = Path(__file__).resolve().parents[1]
NAN = float("nan")
ISA_SOUND_SPEED_11KM_M_S = 295.07   # ISA tropopause (216.65 K): sqrt(1.4 * 287.053 * 216.65)
H, E, MACH, ALPHA = 9000.0, 12000.0, 0.8, 0.05   # a state well inside the F4PM envelope (m, m, -, rad)


@pytest.fixture(scope="module")
def f4pm():
    return load_model("F4PM")


@pytest.fixture(scope="module")
def env(f4pm):
    return Envelope(f4pm, max_altitude_error_m=1500.0, time_limit_s=100.0)


def test_failure_kinds_are_the_stable_names():
    for kind in ("nan", "below-minimum-altitude", "above-model", "mach-out-of-tables", "stall", "altitude-error",
                 "time-limit", "initial-state", "trim-failed", "out-of-fuel", "speed-zero"):
        assert kind in FAILURE_KINDS
    assert len(set(FAILURE_KINDS)) == len(FAILURE_KINDS) == 11


def test_a_state_well_inside_passes(env):
    assert env.state_failure(10.0, 1e3, H, E, MACH, ALPHA) is None
    assert env.altitude_error_failure(10.0, H, H - 1499.0, 0, 1) is None
    assert env.time_limit_failure(999, 0.1, 0, 1) is None


@pytest.mark.parametrize("h, e, mach, alpha", [(NAN, E, MACH, ALPHA), (H, NAN, MACH, ALPHA), (H, E, NAN, ALPHA),
                                               (H, E, MACH, NAN)])
def test_nan_state(env, h, e, mach, alpha):
    f = env.state_failure(12.5, 1e3, h, e, mach, alpha)
    assert f.kind == "nan" and "t=12.5 s" in f.reason


def test_below_100_m(env):
    f = env.state_failure(3.0, 2500.0, 99.0, 5000.0, MACH, ALPHA)
    assert f.kind == "below-minimum-altitude"
    assert "altitude below 100 m (99 m)" in f.reason and "range 2.5 km" in f.reason
    assert env.state_failure(3.0, 2500.0, 100.0, 5000.0, MACH, ALPHA) is None


def test_above_the_model(env, f4pm):
    top = f4pm.altitude_range_m[1]
    assert env.state_failure(1.0, 0.0, top + 1.0, top + 5e3, MACH, ALPHA).kind == "above-model"
    assert env.state_failure(1.0, 0.0, top - 1.0, top + 5e3, MACH, ALPHA) is None


def test_mach_outside_the_tables(env, f4pm):
    lo, hi = f4pm.mach_range
    for mach in (hi + 0.01, lo - 0.01):
        f = env.state_failure(1.0, 0.0, H, E, mach, ALPHA)
        assert f.kind == "mach-out-of-tables" and f"{mach:.3f}" in f.reason


def test_stall_on_both_sides_of_the_alpha_range(env, f4pm):
    # the limits straight from the model at this Mach, not through the envelope's Mach grid
    cl_top = min(float(f4pm.cl_max(MACH)), f4pm.cl_range[1])
    a_hi = float(f4pm.alpha_rad(MACH, cl_top))
    a_lo = float(f4pm.alpha_rad(MACH, f4pm.cl_range[0]))
    assert a_lo < ALPHA < a_hi
    for alpha in (a_hi + 0.01, a_lo - 0.01):
        f = env.state_failure(1.0, 0.0, H, E, MACH, alpha)
        assert f.kind == "stall" and f"{math.degrees(alpha):.1f} deg" in f.reason
    for alpha in (a_hi - 0.01, a_lo + 0.01):
        assert env.state_failure(1.0, 0.0, H, E, MACH, alpha) is None


def test_altitude_error_above_the_bound(env):
    for err in (1501.0, -1501.0):
        f = env.altitude_error_failure(7.0, H + err, H, 2, 3)
        assert f.kind == "altitude-error"
        assert f"{err:+.0f} m beyond 1500 m" in f.reason and "(segment 2, cycle 3)" in f.reason


def test_time_over_the_limit(env):
    f = env.time_limit_failure(1000, 0.1, 1, 2)    # 1000 steps of 0.1 s: the 100 s limit
    assert f.kind == "time-limit" and "time limit 100 s" in f.reason and "segment 1 of cycle 2" in f.reason
    assert env.time_limit_failure(999, 0.1, 1, 2) is None


def test_speed_zero_and_initial_state(env, f4pm):
    assert env.speed_failure(4.0, 9000.0, 8990.0).kind == "speed-zero"
    lo, hi = f4pm.mach_range
    assert initial_state_failure(f4pm, H, hi + 0.1).kind == "initial-state"
    assert initial_state_failure(f4pm, -10.0, MACH).kind == "initial-state"
    assert initial_state_failure(f4pm, H, MACH) is None


def test_time_limit_by_hand(f4pm):
    # settling 30 km at M 0.8 at 11 km, timed with the speed of sound there (ISA to 0.1 %)
    p = steady_profile(f4pm, 0.0, 11000.0, 0.8, range_m=60e3, settling_range_m=30e3)
    t_cycle = 60e3 / (0.8 * ISA_SOUND_SPEED_11KM_M_S)
    want = 3.0 * (30e3 / (0.8 * ISA_SOUND_SPEED_11KM_M_S) + 2 * t_cycle) + 300.0
    assert time_limit_for(p, 2, f4pm) == pytest.approx(want, rel=1e-3)
    p.notes = {}   # no settling distance: the settling pass is a whole cycle
    assert time_limit_for(p, 2, f4pm) == pytest.approx(3.0 * 3 * t_cycle + 300.0, rel=1e-3)


def test_pointmass_runner_does_not_import_jsbsim():
    code = "import sys, sim_validation.flight.pointmass_runner; assert 'jsbsim' not in sys.modules, 'jsbsim imported'"
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert r.returncode == 0, r.stderr


def test_plans_keep_below_a_recorded_plan_mach_cap_and_flights_keep_the_tables():
    """A measured envelope's `plan_mach_max` bounds what a plan may use (the f16's steady optimum
    at 1.6 kg/s sat on its tables' 1.2 and left them at t = 0.2 s), while a flight's envelope stays
    the tables'. F4PM's steady optimum at 16-17 km and 15.69 N/s flies above M 0.9; capped at 0.9
    it is the best level flight at or below 0.9, dearer than without the cap."""
    import copy

    from planner.methods.steady_state import steady_state_points

    model = load_model("F4PM")
    free = steady_state_points(model, [16000.0, 17000.0], 15.69)
    capped_model = copy.copy(model)
    capped_model.provenance = {**model.provenance, "envelope": {**(model.provenance.get("envelope") or {}),
                                                                 "plan_mach_max": 0.9}}
    capped = steady_state_points(capped_model, [16000.0, 17000.0], 15.69)
    assert all(p.mach > 0.905 for p in free)
    assert all(p.mach <= 0.9 + 1e-9 and p.cost_N_per_m > q.cost_N_per_m for p, q in zip(capped, free, strict=True))
    assert capped_model.plan_mach_range == (model.mach_range[0], 0.9) and capped_model.mach_range == model.mach_range
    assert Envelope(capped_model, max_altitude_error_m=100.0, time_limit_s=60.0).mach_max == model.mach_range[1]
