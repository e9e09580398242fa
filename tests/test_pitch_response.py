"""The elevator step response and the integral gain it allows (aircraft.pitch_response): the fit
against hand-made responses, and the gain limit against JSBSim's own closed loop."""
import dataclasses

import numpy as np
import pytest

from aircraft.pitch_response import fit_short_period, measure_short_period, step_response
from aircraft.registry import facts
from aircraft.session import Session
from aircraft.tables import load_model
from planner.profiles.steady_profile import steady_profile
from sim_validation.flight.jsbsim_runner import fly_jsbsim
from sim_validation.measure.measurement import measured_switches


@pytest.mark.parametrize("K, omega, zeta, tau", [(1.2, 1.44, 0.25, 0.11), (6.0, 2.5, 1.05, 0.0), (3.0, 4.0, 0.6, 0.03)])
def test_the_fit_recovers_a_second_order_step(K, omega, zeta, tau):
    t = np.arange(1, 481) / 120.0
    dn = step_response(t, K, omega, zeta, tau, 0.02)
    if zeta < 1:    # the under-damped step by its textbook closed form, written out apart
        wd = omega * np.sqrt(1 - zeta**2)
        tt = np.maximum(t - tau, 0.0)
        ref = 0.02 * K * (1 - np.exp(-zeta * omega * tt) / np.sqrt(1 - zeta**2)
                          * np.sin(wd * tt + np.arccos(zeta)))
        np.testing.assert_allclose(dn, ref, atol=1e-12)
    got = fit_short_period(t, dn + 1e-4 * np.sin(37 * t), 0.02)
    np.testing.assert_allclose(got[:3], (K, omega, zeta), rtol=2e-2)


def test_a_record_that_is_no_second_order_step_is_refused():
    t = np.arange(1, 481) / 120.0
    with pytest.raises(ValueError, match="not a second-order step"):
        fit_short_period(t, 0.05 * np.sign(np.sin(5 * t)), 0.02)


def _n_error_rms(prof, model, gains) -> float:
    res = fly_jsbsim(prof, model, pitch_gains=gains)
    a, b, _ = measured_switches(res)
    h = res.history
    win = (h["time_s"] >= a.time_s) & (h["time_s"] <= b.time_s)
    return float(np.sqrt(np.nanmean((h["load_factor"] - h["load_factor_cmd"])[win] ** 2)))


def test_the_integral_gain_limit_holds_in_jsbsims_closed_loop():
    """F4PM at 8.9 km, M 0.8, measured in JSBSim: the response gives ki's limit, half of the bare
    airframe's Routh limit. JSBSim's closed loop (PI, pitch-rate damper, slew, the path loops)
    flies a hold at the limit within 0.01 g of its command, and oscillates at the Routh limit
    itself: the margin is real, and the hand-tuned F4PM gain lies inside it."""
    model = load_model("F4PM")
    sp = measure_short_period(Session("F4PM"), model, {"altitude_m": 8900.0, "mach": 0.8})
    assert 2.0 < sp.omega_rad_s < 3.2 and sp.damping > 0.7 and sp.fit_rms_g < 0.002
    assert facts("F4PM").pitch_gains.ki_n < sp.integral_gain_limit
    prof = steady_profile(model, 0.0, 8900.0, 0.8, range_m=60e3, settling_range_m=30e3)
    at = dataclasses.replace(facts("F4PM").pitch_gains, q_ref_Pa=sp.dynamic_pressure_Pa)
    assert _n_error_rms(prof, model, dataclasses.replace(at, ki_n=sp.integral_gain_limit)) < 0.01
    assert _n_error_rms(prof, model, dataclasses.replace(at, ki_n=2 * sp.integral_gain_limit)) > 0.3
