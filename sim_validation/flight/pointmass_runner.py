"""Fly a Profile on the aircraft model itself: the flat-earth point mass (docs/design.md §6).

States range R, altitude h, flight-path angle gamma and specific energy E = h + V^2 / (2 g0):

    dR/dt = V cos(gamma)        dh/dt = V sin(gamma)
    dE/dt = V (T cos(alpha) - D) / W               (model.forces: excess along the path)
    dgamma/dt = (g_app / V) (n - cos(gamma))

n is the load factor against the model's apparent weight W_app (what JSBSim's rotating Earth
asks level flight to lift, `AircraftModel.apparent_weight_N`; drag is computed with that lift)
and g_app = g0 W_app / W, so n = 1, gamma = 0 is level flight here exactly as in the model's
`level_flight` and in JSBSim. With W_app = W this is the textbook dgamma/dt = (g0/V)(n - cos gamma).

The guidance and the altitude/flight-path loops are those of the JSBSim flight
(`sim_validation.flight.controllers`); below them the point mass takes n and tau directly (no pitch
dynamics, no spool, no fuel-flow lag). RK4 with the commands held over each step of `dt_s`.
Fuel is the model's steady fuel flow F(h, M, tau) integrated (trapezoid) along the flown states;
with no engine dynamics that is also its unlagged fuel (lag share 0).
The envelope (`sim_validation.flight.envelope`) is the JSBSim flight's; nothing here imports JSBSim.

For speed the model's smooth tables are sampled once per aircraft on fine regular grids and
read by pure-Python bilinear interpolation (`fast_model`, relative error ~1e-5 against the
splines); the fuel flow is evaluated by the model itself, vectorised, after the flight.
"""
from __future__ import annotations

import math
import time

import numpy as np

from aircraft.model import AircraftModel
from aircraft.units import G0_M_PER_S2
from planner.profiles.profile import Profile

from .conditions import FlightConditions, conditioned_model
from .controllers import AutoThrottle, PathController, PathGains, autothrottle_authority
from .envelope import (
    DEFAULT_MAX_ALTITUDE_ERROR_M,
    N_AVAILABLE_CL_SHARE,
    Envelope,
    Failure,
    initial_state_failure,
    time_limit_for,
)
from .fast_model import FastModel, fast_model
from .flight_record import FlightResult, Recorder, build_flight_result
from .guidance import Guidance, interp

DEFAULT_DT_S = 0.1

Rates = tuple[float, float, float, float]   # dR/dt, dh/dt (m/s), dgamma/dt (rad/s), dE/dt (m/s)


class _Diverged(Exception):
    """The energy fell to the altitude inside an RK4 stage: no speed left (altitude, energy in m)."""

    def __init__(self, altitude_m: float, energy_m: float) -> None:
        super().__init__(altitude_m, energy_m)
        self.altitude_m, self.energy_m = altitude_m, energy_m


class PointMassODE:
    """The ODE of the module docstring on the fast model's forces, and its RK4 step: the same ODE as
    `planner.ocp.dynamics.PointMass` written in time (tests/test_dynamics.py holds the two to 1e-8 on
    the same forces)."""

    def __init__(self, fm: FastModel) -> None:
        self.fm = fm
        self.weight_N = fm.weight_N

    def rates(self, h: float, gamma: float, energy: float, n: float,
              tau: float) -> tuple[Rates, float, float, float, float]:
        """(rates, V in m/s, Mach, alpha in rad, thrust in N) at (h, gamma, E) under load factor n and
        thrust fraction tau."""
        ke = energy - h
        if not ke > 0.0:
            raise _Diverged(h, energy)
        g0, W = G0_M_PER_S2, self.weight_N
        v = math.sqrt(2 * g0 * ke)
        mach, thrust, _, excess, alpha, w_app = self.fm.state_forces(h, 0.0, v, tau, n)
        return (v * math.cos(gamma), v * math.sin(gamma), (w_app / W) * g0 / v * (n - math.cos(gamma)),
                v * excess / W), v, mach, alpha, thrust

    def rk4(self, h: float, gamma: float, energy: float, k1: Rates, n: float, tau: float,
            dt_s: float) -> tuple[float, float, float, float]:
        """One RK4 step of `dt_s` (s) with (n, tau) held, from rates `k1` at the start: (dR, h, gamma, E)."""
        hh = 0.5 * dt_s
        k2 = self.rates(h + hh * k1[1], gamma + hh * k1[2], energy + hh * k1[3], n, tau)[0]
        k3 = self.rates(h + hh * k2[1], gamma + hh * k2[2], energy + hh * k2[3], n, tau)[0]
        k4 = self.rates(h + dt_s * k3[1], gamma + dt_s * k3[2], energy + dt_s * k3[3], n, tau)[0]
        s6 = dt_s / 6.0
        return (s6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]), h + s6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]),
                gamma + s6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2]),
                energy + s6 * (k1[3] + 2 * k2[3] + 2 * k3[3] + k4[3]))


class _PointMassInWind(PointMassODE):
    """The point mass in a steady wind along its track: the ground speed is V cos(gamma) plus the
    tailwind (m/s); everything else is air-relative and unchanged."""

    def __init__(self, fm: FastModel, tailwind_m_s: float) -> None:
        super().__init__(fm)
        self.tailwind_m_s = tailwind_m_s

    def rates(self, h: float, gamma: float, energy: float, n: float,
              tau: float) -> tuple[Rates, float, float, float, float]:
        r, v, mach, alpha, thrust = super().rates(h, gamma, energy, n, tau)
        return (r[0] + self.tailwind_m_s, r[1], r[2], r[3]), v, mach, alpha, thrust


def initial_thrust_fraction(model: AircraftModel, altitude_m: float, mach: float) -> tuple[float, dict]:
    """The thrust fraction the flight starts at, level flight at (h m, Mach), and a note: where
    level flight there is infeasible (tau outside [0, 1], or more lift than CL_max) the flight
    starts at tau clipped to [0, 1] and the note `initial_level_flight` says so (the aircraft
    then leaves level flight from its first step: its guidance and the envelope take over)."""
    lf = model.level_flight(altitude_m, mach)
    tau = float(lf.thrust_fraction)
    start = float(np.clip(tau, 0.0, 1.0))
    if bool(lf.feasible):
        return start, {}
    why = (f"infeasible at h={altitude_m:.0f} m, M={mach:.3f}: needs tau {tau:.4f}, "
           f"CL {float(lf.lift_coefficient):.4f}; started at tau {start:.4f}")
    return start, {"initial_level_flight": why}


def fly_pointmass(profile: Profile, model: AircraftModel, *, cycles: int | None = None,
                  burn_fuel: bool = False, dt_s: float = DEFAULT_DT_S,
                  max_altitude_error_m: float = DEFAULT_MAX_ALTITUDE_ERROR_M,
                  path_gains: PathGains | None = None, time_limit_s: float | None = None,
                  conditions: FlightConditions | None = None) -> FlightResult:
    """Fly `profile` on the point mass of `model` (the nominal identified model, loaded once by
    the caller): the settling pass and `cycles` measured cycles.

    Steps of `dt_s` (s), one history row per step; `max_altitude_error_m` (m) and `time_limit_s`
    (s, default `envelope.time_limit_for`) bound the flight. `burn_fuel` is accepted for symmetry
    with JSBSim; the point mass flies at the model's constant weight (noted in the result).
    `conditions` (`sim_validation.flight.conditions`): the model at that weight and in JSBSim's
    atmosphere under the ISA offset, and the tailwind added to the ground speed (range).
    """
    name = profile.aircraft
    model = conditioned_model(model, conditions)
    guid = Guidance(profile, cycles)
    h, m0 = float(profile.initial_altitude_m), float(profile.initial_mach)
    failure = initial_state_failure(model, h, m0)
    rec, steps, wall_s, start_note = Recorder(), 0, 0.0, {}
    if failure is None:
        t_limit = time_limit_s if time_limit_s is not None else time_limit_for(profile, guid.cycles, model)
        env = Envelope(model, max_altitude_error_m=max_altitude_error_m, time_limit_s=t_limit)
        rec = Recorder()
        fm = fast_model(model)
        tau, start_note = initial_thrust_fraction(model, h, m0)
        v = m0 * fm.a(h)
        energy = h + v * v / (2 * G0_M_PER_S2)
        guid.start(0.0, 0.0, energy, h)
        at = AutoThrottle(autothrottle_authority(model, h, m0), tau)
        wall0 = time.perf_counter()
        wind = conditions.tailwind_m_s if conditions is not None else 0.0
        pm = _PointMassInWind(fm, wind) if wind else PointMassODE(fm)
        failure, steps = _fly(pm, guid, env, rec, PathController(path_gains), at, h, energy, tau, dt_s)
        wall_s = time.perf_counter() - wall0
    result = build_flight_result(simulator="pointmass", aircraft=name, profile=profile, guidance=guid, model=model,
                                 history=rec.history(), failure=failure, burn_fuel=False, steps=steps, dt_s=dt_s,
                                 wall_s=wall_s, control_hz=1.0 / dt_s, record_hz=1.0 / dt_s,
                                 notes={"burn_fuel_ignored": bool(burn_fuel), **start_note})
    # the point mass burns the model's steady fuel flow: its own fuel is the derived one, and
    # with no engine dynamics its unlagged fuel is the same fuel
    hist = result.history
    for own, unl, model_key in (("fuel_flow_N_per_s", "unlagged_fuel_flow_N_per_s", "model_fuel_flow_N_per_s"),
                                ("fuel_N", "unlagged_fuel_N", "model_fuel_N")):
        hist[own] = hist[model_key].copy()
        hist[unl] = hist[model_key].copy()
    for sw in result.switches:
        if 0 <= sw.row < len(hist["fuel_N"]):
            sw.fuel_N = sw.unlagged_fuel_N = float(hist["fuel_N"][sw.row])
    return result


def _fly(pm: PointMassODE, guid: Guidance, env: Envelope, rec: Recorder, path: PathController, at: AutoThrottle,
         h: float, energy: float, tau: float, dt_s: float) -> tuple[Failure | None, int]:
    """The point-mass loop from level flight at (h, E in m) and thrust fraction `tau`: (failure, steps).

    Each row holds the state at t and the commands applied over [t, t + dt].
    """
    fm = pm.fm
    mach_grid, cl_top = env.mach_grid, env.cl_top
    n_available_per_Pa = N_AVAILABLE_CL_SHARE * fm.S / fm.weight_N
    max_steps = env.max_steps(dt_s)
    gamma = rng = 0.0
    n_cmd = 1.0
    steps = 0
    failure = None
    try:
        while True:
            t = steps * dt_s
            failure = env.altitude_failure(t, rng, h, energy)
            if failure is not None:
                break
            ke = energy - h
            if not ke > 0.0:
                failure = env.speed_failure(t, h, energy)
                break
            v = math.sqrt(2 * G0_M_PER_S2 * ke)
            mach = v / fm.a(h)
            failure = env.mach_failure(t, mach)
            if failure is not None:
                break
            nsw = len(guid.switches)
            done = guid.update(t, rng, h, energy, v)
            if len(guid.switches) > nsw and guid.mach_cmd is not None:
                at.reset(tau)
            h_cmd = guid.altitude_cmd_m
            if not done:
                failure = env.altitude_error_failure(t, h, h_cmd, guid.segment, guid.cycle)
                if failure is not None:
                    break
            qbar = 0.5 * fm.rho(h) * v * v
            n_available = n_available_per_Pa * interp(mach, mach_grid, cl_top) * qbar
            n_cmd = path.load_factor(h_cmd, guid.gamma_ff_rad, guid.gamma_rate_ff_rad_s, guid.load_factor_ff,
                                     h, gamma, v, n_available)
            mach_cmd = guid.mach_cmd
            tau = at.update(mach_cmd, mach, dt_s) if mach_cmd is not None else guid.thrust_fraction_cmd
            d0, _, _, alpha, thrust = pm.rates(h, gamma, energy, n_cmd, tau)
            failure = env.stall_failure(t, mach, alpha)
            if failure is not None:
                break
            r_i = rec.add((t, rng, h, energy, mach, v, gamma, alpha, thrust, math.nan, math.nan, math.nan,
                           h_cmd, path.gamma_cmd_rad, tau, math.nan if mach_cmd is None else mach_cmd, n_cmd, n_cmd,
                           math.nan, guid.segment,
                           guid.cycle, math.nan, math.nan))
            for sw in guid.switches[nsw:]:
                sw.row = r_i
            if done:
                break
            dr, h, gamma, energy = pm.rk4(h, gamma, energy, d0, n_cmd, tau, dt_s)
            rng += dr
            steps += 1
            if steps >= max_steps:
                failure = env.time_limit_failure(steps, dt_s, guid.segment, guid.cycle)
                break
    except _Diverged as e:
        failure = env.speed_failure(steps * dt_s, e.altitude_m, e.energy_m)
    return failure, steps
