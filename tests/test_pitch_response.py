"""The elevator step response and the integral gain it allows (aircraft.pitch_response): the fit
against hand-made responses, and the gain limit against JSBSim's own closed loop."""
import dataclasses

import numpy as np
import pytest

from aircraft.pitch_response import (
    INTEGRAL_MARGIN,
    ShortPeriod,
    fit_short_period,
    measure_short_period,
    step_response,
)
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


def test_a_tail_first_dip_is_fitted_with_its_right_half_plane_zero():
    """K w^2 (1 - T s) / (s^2 + 2 z w s + w^2): the step's zero term is -T times the plain step's
    slope (finite differences), n first moves against the command at -K d T w^2 g/s (the plain
    step's second derivative at t' = 0+ is w^2), and where the plain step misses the record by
    more than 5 % of its peak the fit with the zero recovers every parameter."""
    K, w, z, tau, T, d = 4.7, 3.1, 0.49, 0.02, 0.4, 0.02
    t = np.arange(1, 481) / 120.0
    dn = step_response(t, K, w, z, tau, d, zero_s=T)
    plain = step_response(t, K, w, z, tau, d)
    slope = np.gradient(plain, t)
    past = t > tau + 2 / 120.0        # central differences, away from the dead time's kink
    np.testing.assert_allclose((dn - plain)[past], -T * slope[past], atol=2e-4 * np.max(np.abs(dn)))
    tt = np.array([1e-4, 2e-4])
    early = step_response(tt + tau, K, w, z, tau, d, zero_s=T)
    assert (early[1] - early[0]) / 1e-4 == pytest.approx(-K * d * T * w**2, rel=2e-3)
    assert dn.min() < -0.25 * dn.max()      # a tail-first dip of a quarter of the rise and more
    got = fit_short_period(t, dn + 1e-4 * np.sin(37 * t), d)
    np.testing.assert_allclose([got[0], got[1], got[2], got[5]], (K, w, z, T), rtol=2e-2)
    assert got[4] < 1e-3 * np.max(np.abs(dn))


@pytest.mark.parametrize("T", [0.0, 0.15])
def test_the_integral_gain_limit_is_the_routh_boundary_halved(T):
    """ki K w^2 (1 - T s) closed on s (s^2 + 2 z w s + w^2): at twice the limit a root pair sits on
    the imaginary axis (numpy's roots of the cubic), below it every root is in the left half plane."""
    sp = ShortPeriod(altitude_m=0.0, mach=0.5, dynamic_pressure_Pa=1e4, g_per_unit=4.0, omega_rad_s=3.0,
                     damping=0.5, dead_time_s=0.0, fit_rms_g=0.0, zero_time_s=T)
    K, w, z = 4.0, 3.0, 0.5

    def roots(ki):
        return np.roots([1.0, 2 * z * w, w**2 * (1 - ki * K * T), ki * K * w**2])
    boundary = sp.integral_gain_limit / INTEGRAL_MARGIN
    assert np.max(roots(boundary).real) == pytest.approx(0.0, abs=1e-9)
    assert np.max(roots(0.99 * boundary).real) < 0 < np.max(roots(1.01 * boundary).real)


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
