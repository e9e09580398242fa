"""Fly a Profile on the aircraft model itself: the flat-earth point mass (DESIGN 6).

States range R, altitude h, flight-path angle gamma and specific energy E = h + V^2 / (2 g0):

    dR/dt = V cos(gamma)        dh/dt = V sin(gamma)
    dE/dt = V (T cos(alpha) - D) / W               (model.forces: excess along the path)
    dgamma/dt = (g_app / V) (n - cos(gamma))

n is the load factor against the model's apparent weight W_app (what JSBSim's rotating Earth
asks level flight to lift, `AircraftModel.apparent_weight_N`; drag is computed with that lift)
and g_app = g0 W_app / W, so n = 1, gamma = 0 is level flight here exactly as in the model's
`level_flight` and in JSBSim. With W_app = W this is the textbook dgamma/dt = (g0/V)(n - cos gamma).

The guidance and the altitude/flight-path loops are those of the JSBSim flight
(`sim_validation.controllers`); below them the point mass takes n and tau directly (no pitch
dynamics, no spool, no fuel-flow lag). RK4 with the commands held over each step of `dt_s`.
Fuel is the model's steady fuel flow F(h, M, tau) integrated (trapezoid) along the flown states.

For speed the model's smooth tables are sampled once per aircraft on fine regular grids and
read by pure-Python bilinear interpolation (relative error ~1e-5 against the splines); the
fuel flow is evaluated by the model itself, vectorised, after the flight.
"""
from __future__ import annotations

import math
import time

import numpy as np

from aircraft.tables import load_model
from aircraft.units import G0_M_PER_S2
from planner.profile import Profile

from .controllers import AutoThrottle, PathController, PathGains, autothrottle_authority
from .fast_model import fast_model
from .guidance import Guidance, interp
from .jsbsim_runner import (DEFAULT_MAX_ALTITUDE_ERROR_M, N_AVAILABLE_CL_SHARE, alpha_limits, cl_top_list,
                            time_limit_for)
from .measurement import FlightResult, Recorder, derive_model_channels

DEFAULT_DT_S = 0.1


def fly_pointmass(profile: Profile, aircraft: str | None = None, cycles: int | None = None,
                  burn_fuel: bool = False, dt_s: float = DEFAULT_DT_S,
                  max_altitude_error_m: float = DEFAULT_MAX_ALTITUDE_ERROR_M, model=None,
                  path_gains: PathGains | None = None, time_limit_s: float | None = None) -> FlightResult:
    """`burn_fuel` is accepted for symmetry; the point mass flies at the model's constant weight."""
    name = aircraft or profile.aircraft
    model = model or load_model(name)
    fm = fast_model(model)
    guid = Guidance(profile, cycles)
    cycles = guid.cycles
    t_limit = time_limit_s if time_limit_s is not None else time_limit_for(profile, cycles)
    rec = Recorder(min(int(t_limit / dt_s) + 64, 400_000))
    hmin, hmax = model.altitude_range_m
    mmin, mmax = model.mach_range
    mach_l, alo_l, ahi_l = alpha_limits(model)
    clt_l = cl_top_list(model, mach_l)
    n_av_k = N_AVAILABLE_CL_SHARE * fm.S / fm.weight_N
    W = fm.weight_N
    g0 = G0_M_PER_S2

    h, m0 = float(profile.initial_altitude_m), float(profile.initial_mach)
    steps = 0
    wall0 = time.perf_counter()

    def finish(status, reason):
        hist = rec.history()
        derive_model_channels(hist, model)
        hist["fuel_flow_N_per_s"] = hist["model_fuel_flow_N_per_s"].copy()
        hist["fuel_N"] = hist["model_fuel_N"].copy()
        for sw in guid.switches:
            if 0 <= sw.row < len(hist["fuel_N"]):
                sw.fuel_N = float(hist["fuel_N"][sw.row])
        wall = time.perf_counter() - wall0
        return FlightResult(
            status=status, failure_reason=reason, simulator="pointmass", aircraft=name,
            theta_N_per_s=profile.theta_N_per_s, cycles=cycles,
            cycles_completed=max(0, min(guid.cycle - 1, cycles)), burn_fuel=False,
            predicted_cost_N_per_m=profile.predicted_cost_N_per_m,
            predicted_finite_cost_N_per_m=profile.predicted_finite_cost_N_per_m,
            history=hist, switches=guid.switches, time_s=steps * dt_s, steps=steps, wall_s=wall,
            steps_per_s=steps / wall if wall > 0 else math.nan, record_hz=1.0 / dt_s,
            control_hz=1.0 / dt_s, notes={"burn_fuel_ignored": bool(burn_fuel)})

    if not (hmin <= h <= hmax and mmin <= m0 <= mmax):
        return finish("failed", f"initial state h={h:.0f} m, M={m0:.3f} outside the model's tables")
    lf = model.level_flight(h, m0)
    tau = float(np.clip(lf.thrust_fraction, 0.0, 1.0))
    v = m0 * fm.a(h)
    energy = h + v * v / (2 * g0)
    gamma = 0.0
    rng = 0.0
    path = PathController(path_gains)
    at = AutoThrottle(autothrottle_authority(model, h, m0), tau)
    edot = 0.0
    guid.start(0.0, 0.0, energy, h)

    def deriv(h, gamma, energy, n, tau):
        ke = energy - h
        if not ke > 0.0:
            raise _Diverged(f"speed fell to zero (altitude {h:.0f} m above the energy {energy:.0f} m)")
        v = math.sqrt(2 * g0 * ke)
        mach = v / fm.a(h)
        _, _, excess, alpha, w_app = fm.forces(h, mach, tau, n)
        return (v * math.cos(gamma), v * math.sin(gamma), (w_app / W) * g0 / v * (n - math.cos(gamma)),
                v * excess / W), v, mach, alpha

    reason = None
    n_cmd = 1.0
    max_steps = int(t_limit / dt_s)
    try:
        while True:
            t = steps * dt_s
            if h < 100.0:
                reason = f"altitude below 100 m ({h:.0f} m) at t={t:.1f} s, range {rng / 1e3:.1f} km"
                break
            if h != h or energy != energy:
                reason = f"NaN state at t={t:.1f} s"
                break
            if h > hmax:
                reason = f"altitude {h:.0f} m above the model's tables at t={t:.1f} s"
                break
            ke = energy - h
            if not ke > 0.0:
                reason = f"speed fell to zero (altitude {h:.0f} m above the energy {energy:.0f} m) at t={t:.1f} s"
                break
            v = math.sqrt(2 * g0 * ke)
            mach = v / fm.a(h)
            if not (mmin <= mach <= mmax):
                reason = f"Mach {mach:.3f} left the model's tables ({mmin:g} to {mmax:g}) at t={t:.1f} s"
                break
            nsw = len(guid.switches)
            done = guid.update(t, rng, h, energy, v, edot)
            if len(guid.switches) > nsw and guid.mach_cmd == guid.mach_cmd:
                at.reset(tau)
            h_cmd = guid.altitude_cmd_m
            if not done and abs(h - h_cmd) > max_altitude_error_m:
                reason = (f"altitude error {h - h_cmd:+.0f} m beyond {max_altitude_error_m:.0f} m at t={t:.1f} s "
                          f"(segment {guid.segment}, cycle {guid.cycle})")
                break
            qbar = 0.5 * fm.rho(h) * v * v
            n_av = n_av_k * interp(mach, mach_l, clt_l) * qbar
            n_cmd = path.load_factor(h_cmd, guid.gamma_ff_rad, guid.gamma_rate_ff_rad_s, guid.load_factor_ff,
                                     h, gamma, v, n_av)
            mc = guid.mach_cmd
            tau = at.update(mc, mach, dt_s) if mc == mc else guid.thrust_fraction_cmd
            # the row holds the state at t and the commands applied over [t, t + dt]
            d0, _, _, alpha = deriv(h, gamma, energy, n_cmd, tau)
            edot = d0[3]
            if alpha > interp(mach, mach_l, ahi_l) or alpha < interp(mach, mach_l, alo_l):
                reason = f"stall: alpha {math.degrees(alpha):.1f} deg outside the model's range at M {mach:.2f}, t={t:.1f} s"
                break
            thrust = fm.ti(h, mach) + tau * (fm.tm(h, mach) - fm.ti(h, mach))
            r_i = rec.add((t, rng, h, energy, mach, v, gamma, alpha, thrust, math.nan, math.nan, math.nan,
                           h_cmd, path.gamma_cmd_rad, tau, mc, n_cmd, n_cmd, math.nan, guid.segment,
                           guid.cycle, math.nan))
            if len(guid.switches) > nsw:
                for sw in guid.switches[nsw:]:
                    sw.row = r_i
            if done:
                break
            # RK4, commands held
            hh = 0.5 * dt_s
            k1 = d0
            k2 = deriv(h + hh * k1[1], gamma + hh * k1[2], energy + hh * k1[3], n_cmd, tau)[0]
            k3 = deriv(h + hh * k2[1], gamma + hh * k2[2], energy + hh * k2[3], n_cmd, tau)[0]
            k4 = deriv(h + dt_s * k3[1], gamma + dt_s * k3[2], energy + dt_s * k3[3], n_cmd, tau)[0]
            s6 = dt_s / 6.0
            rng += s6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            h += s6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
            gamma += s6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
            energy += s6 * (k1[3] + 2 * k2[3] + 2 * k3[3] + k4[3])
            steps += 1
            if steps >= max_steps:
                reason = (f"time limit {t_limit:.0f} s reached in segment {guid.segment} of cycle {guid.cycle} "
                          f"(end condition not reached)")
                break
    except _Diverged as e:
        reason = f"{e} at t={steps * dt_s:.1f} s"
    if reason is not None:
        return finish("failed", reason)
    return finish("ok", None)


class _Diverged(Exception):
    pass
