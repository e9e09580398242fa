"""Fly a Profile in JSBSim (F4PM default, F4N) at 120 Hz under the shared guidance (DESIGN 6).

The flight starts trimmed at the profile's initial state (Session.set_ic + full trim, engines
settled on a frozen airframe), then the guidance and controllers run every `control_every`
JSBSim steps (commands held in between) and a history row is recorded at `record_hz`. All
property traffic goes through cached nodes.

Fuel is held by default: at each control update the fuel the tanks lost since the last update is
added to the flight's fuel and the tanks are topped up again (so the count is JSBSim's own,
exact, and the weight stays within a few lb of the start). `burn_fuel=True` lets the weight fall
and counts the fuel from the tank contents.

Any divergence ends the flight as status "failed" with a named reason, never an exception: trim
failure, altitude below 100 m, NaN, stall (alpha beyond the model's alpha at min(CL_max, table
top)), leaving the model's altitude or Mach tables, out of fuel, an altitude error beyond
`max_altitude_error_m`, or a time limit (an end condition never reached).
"""
from __future__ import annotations

import math
import time

import numpy as np

from aircraft.registry import PitchGains, facts
from aircraft.session import Session
from aircraft.tables import load_model
from aircraft.units import FT_TO_M, G0_M_PER_S2, LBF_TO_N, PPS_TO_N_PER_S, PSF_TO_PA
from planner.profile import Profile

from .controllers import AutoThrottle, ElevatorLoop, LeverMap, PathController, PathGains, autothrottle_authority
from .guidance import Guidance, interp
from .measurement import FlightResult, Recorder, derive_model_channels

N_SLEW_PER_S = 1.0   # load-factor command slew limit (g/s)
DEFAULT_CONTROL_EVERY = 6     # JSBSim steps per guidance/control update (20 Hz at 120 Hz)
DEFAULT_RECORD_HZ = 10.0
DEFAULT_MAX_ALTITUDE_ERROR_M = 1500.0


def alpha_limits(model, n: int = 91):
    """Mach grid and the alpha range the model covers there (stall: min(CL_max, CL table top))."""
    m0, m1 = model.mach_range
    mach = np.linspace(m0, m1, n)
    lo, hi = model.cl_range
    cl_top = np.minimum(model.cl_max(mach), hi)
    a_hi = model.alpha_rad(mach, cl_top)
    a_lo = model.alpha_rad(mach, np.full_like(mach, lo))
    return [float(x) for x in mach], [float(x) for x in a_lo], [float(x) for x in a_hi]


N_AVAILABLE_CL_SHARE = 0.85   # the load-factor command keeps 15 % of CL_max in reserve


def cl_top_list(model, mach_list):
    m = np.asarray(mach_list)
    return [float(x) for x in np.minimum(model.cl_max(m), model.cl_range[1])]


def time_limit_for(profile: Profile, cycles: int) -> float:
    """Three times the predicted time of the settling pass and the measured cycles, plus 300 s."""
    t_cycle = sum(s.predicted.time_s for s in profile.segments)
    v = max(profile.initial_mach * 250.0, 50.0)
    settle = t_cycle if "settling_range_m" not in profile.notes else profile.notes["settling_range_m"] / v
    return 3.0 * (settle + cycles * t_cycle) + 300.0


def _result(status, reason, name, profile, guid, cycles, burn_fuel, rec, model, steps, dt, wall,
            control_hz, record_hz, notes=None) -> FlightResult:
    hist = rec.history() if rec is not None else {k: np.zeros(0) for k in __import__(
        "sim_validation.measurement", fromlist=["CHANNELS"]).CHANNELS}
    derive_model_channels(hist, model)
    switches = guid.switches if guid is not None else []
    done_cycles = 0
    if guid is not None:
        done_cycles = max(0, min(guid.cycle - 1, cycles))
    return FlightResult(
        status=status, failure_reason=reason, simulator="jsbsim", aircraft=name,
        theta_N_per_s=profile.theta_N_per_s, cycles=cycles, cycles_completed=done_cycles,
        burn_fuel=burn_fuel, predicted_cost_N_per_m=profile.predicted_cost_N_per_m,
        predicted_finite_cost_N_per_m=profile.predicted_finite_cost_N_per_m,
        history=hist, switches=switches, time_s=steps * dt, steps=steps, wall_s=wall,
        steps_per_s=steps / wall if wall > 0 else math.nan, record_hz=record_hz,
        control_hz=control_hz, notes=notes or {})


def fly_jsbsim(profile: Profile, aircraft: str | None = None, cycles: int | None = None,
               burn_fuel: bool = False, control_every: int = DEFAULT_CONTROL_EVERY,
               record_hz: float = DEFAULT_RECORD_HZ,
               max_altitude_error_m: float = DEFAULT_MAX_ALTITUDE_ERROR_M, model=None,
               path_gains: PathGains | None = None, pitch_gains: PitchGains | None = None,
               time_limit_s: float | None = None, session: Session | None = None) -> FlightResult:
    name = aircraft or profile.aircraft
    model = model or load_model(name)
    guid = Guidance(profile, cycles)
    cycles = guid.cycles
    sess = session or Session(name)
    dt = sess.dt_s
    control_every = max(1, int(control_every))
    dt_u = control_every * dt
    rec_every = max(1, int(round(1.0 / (record_hz * dt_u))))
    record_hz = 1.0 / (rec_every * dt_u)
    t_limit = time_limit_s if time_limit_s is not None else time_limit_for(profile, cycles)
    cap = int(t_limit * record_hz) + 64 if t_limit < 2e4 else int(2e4 * record_hz)
    rec = Recorder(min(cap, 400_000))
    hmin, hmax = model.altitude_range_m
    mmin, mmax = model.mach_range

    def fail(reason, steps=0, wall=0.0):
        return _result("failed", reason, name, profile, guid, cycles, burn_fuel, rec, model, steps, dt,
                       wall, 1.0 / dt_u, record_hz)

    h0, m0 = float(profile.initial_altitude_m), float(profile.initial_mach)
    if not (hmin <= h0 <= hmax and mmin <= m0 <= mmax):
        return fail(f"initial state h={h0:.0f} m, M={m0:.3f} outside the model's tables")
    lf = model.level_flight(h0, m0)
    try:
        sess.set_ic(h0, m0, alpha_rad=float(lf.alpha_rad), lever=float(np.clip(lf.lever, 0, model.lever_grid[-1])))
        sess.trim()
        sess.refill()
        sess.freeze(True)
        sess.settle_engines()
        sess.freeze(False)
        sess.refill()
    except RuntimeError as e:
        sess.freeze(False)
        return fail(f"trim failed at h={h0:.0f} m, M={m0:.3f}: {str(e).splitlines()[0] if str(e) else type(e).__name__}")

    nd = sess.node
    ne = sess.n_engines
    g_h, g_vt, g_mach = nd("position/h-sl-ft").get_double_value, nd("velocities/vt-fps").get_double_value, nd("velocities/mach").get_double_value
    g_gam, g_alpha, g_q = nd("flight-path/gamma-rad").get_double_value, nd("aero/alpha-rad").get_double_value, nd("velocities/q-rad_sec").get_double_value
    g_qbar, g_vg, g_nz = nd("aero/qbar-psf").get_double_value, nd("velocities/vg-fps").get_double_value, nd("accelerations/Nz").get_double_value
    g_phi, g_p = nd("attitude/phi-rad").get_double_value, nd("velocities/p-rad_sec").get_double_value
    g_thr = [nd(f"propulsion/engine[{i}]/thrust-lbs").get_double_value for i in range(ne)]
    g_ff = [nd(f"propulsion/engine[{i}]/fuel-flow-rate-pps").get_double_value for i in range(ne)]
    try:
        g_ideal = [nd(f"propulsion/engine[{i}]/ideal-fuel-flow-pps").get_double_value for i in range(ne)]
    except KeyError:
        g_ideal = None
    tanks = [nd(f"propulsion/tank[{i}]/contents-lbs") for i in range(sess.n_tanks)]
    t_get = [t.get_double_value for t in tanks]
    t_set = [t.set_double_value for t in tanks]
    t_full = list(sess.tank_full_lbs)
    full_total = sum(t_full)
    s_elev = nd("fcs/elevator-cmd-norm").set_double_value
    s_ail = nd("fcs/aileron-cmd-norm").set_double_value
    s_thr = [nd(f"fcs/throttle-cmd-norm[{i}]").set_double_value for i in range(ne)]
    trim_norm = nd("fcs/pitch-trim-cmd-norm").get_double_value()
    run = sess.fdm.run

    lever_of = LeverMap(model)
    path = PathController(path_gains)
    pg = pitch_gains or facts(name).pitch_gains
    elev = ElevatorLoop(pg, trim_norm)
    k_phi, k_p = pg.k_phi, pg.k_p
    lever0 = nd("fcs/throttle-cmd-norm[0]").get_double_value()
    tau0 = lever_of.inverse(lever0)
    at = AutoThrottle(autothrottle_authority(model, h0, m0), tau0)
    mach_l, alo_l, ahi_l = alpha_limits(model)
    clt_l = cl_top_list(model, mach_l)
    n_av_k = N_AVAILABLE_CL_SHARE * model.wing_area_m2 / model.weight_N
    alo_safe, ahi_safe = max(alo_l), min(ahi_l)    # inside these no interpolation is needed

    def weight_ratio(h, v):
        return model.weight_N / float(model.apparent_weight_N(h, v))

    h = g_h() * FT_TO_M
    v = g_vt() * FT_TO_M
    energy = h + v * v / (2 * G0_M_PER_S2)
    wr = weight_ratio(h, v)
    rng = 0.0
    vg_prev = g_vg() * FT_TO_M
    fuel = 0.0
    ideal = 0.0 if g_ideal else math.nan
    ideal_prev = sum(g() for g in g_ideal) * PPS_TO_N_PER_S if g_ideal else math.nan
    edot = 0.0
    steps = 0
    k_upd = 0
    lever_cmd = lever0
    elev_cmd = 0.0
    n_cmd = 1.0
    n_slew = N_SLEW_PER_S
    q_ref = pg.path_q_ref_Pa
    tau = tau0
    guid.start(0.0, 0.0, energy, h)
    guid.switches[0].fuel_N, guid.switches[0].ideal_fuel_N = 0.0, ideal
    nsw = 1
    f_edot = dt_u / (1.0 + dt_u)      # 1 s low-pass on the measured energy rate
    max_steps = int(t_limit / dt)
    lbf_n = LBF_TO_N
    isnan = math.isnan

    def row(t):
        mach = g_mach()
        thr = sum(g() for g in g_thr) * lbf_n
        ff = sum(g() for g in g_ff) * PPS_TO_N_PER_S
        idf = sum(g() for g in g_ideal) * PPS_TO_N_PER_S if g_ideal else math.nan
        return rec.add((t, rng, h, energy, mach, v, g_gam(), g_alpha(), thr, lever_cmd, ff, idf,
                        guid.altitude_cmd_m, path.gamma_cmd_rad, tau, guid.mach_cmd, n_cmd,
                        g_nz() * wr, elev_cmd, guid.segment, guid.cycle, fuel))

    reason = None
    wall0 = time.perf_counter()
    while True:
        for _ in range(control_every):
            run()
        steps += control_every
        k_upd += 1
        t = steps * dt
        h = g_h() * FT_TO_M
        v = g_vt() * FT_TO_M
        if isnan(h) or isnan(v):
            reason = f"NaN state at t={t:.1f} s"
            break
        if h < 100.0:
            reason = f"altitude below 100 m ({h:.0f} m) at t={t:.1f} s, range {rng / 1e3:.1f} km"
            break
        vg = g_vg() * FT_TO_M
        rng += 0.5 * (vg + vg_prev) * dt_u
        vg_prev = vg
        e_new = h + v * v / (2 * G0_M_PER_S2)
        edot += f_edot * ((e_new - energy) / dt_u - edot)
        energy = e_new
        # fuel: JSBSim's own, from the tanks (then topped up unless burning)
        if burn_fuel:
            left = 0.0
            for g in t_get:
                left += g()
            fuel = (full_total - left) * lbf_n
            if left < 0.005 * full_total:
                reason = f"out of fuel at t={t:.1f} s"
                break
        else:
            used = 0.0
            for i in range(len(t_get)):
                used += t_full[i] - t_get[i]()
                t_set[i](t_full[i])
            fuel += used * lbf_n
        if g_ideal:
            idf = 0.0
            for g in g_ideal:
                idf += g()
            idf *= PPS_TO_N_PER_S
            ideal += 0.5 * (idf + ideal_prev) * dt_u
            ideal_prev = idf
        mach = g_mach()
        if not (mmin <= mach <= mmax):
            reason = f"Mach {mach:.3f} left the model's tables ({mmin:g} to {mmax:g}) at t={t:.1f} s"
            break
        if h > hmax:
            reason = f"altitude {h:.0f} m above the model's tables at t={t:.1f} s"
            break
        alpha = g_alpha()
        if not (alo_safe < alpha < ahi_safe) and (alpha > interp(mach, mach_l, ahi_l) or alpha < interp(mach, mach_l, alo_l)):
            reason = f"stall: alpha {math.degrees(alpha):.1f} deg outside the model's range at M {mach:.2f}, t={t:.1f} s"
            break
        # guidance
        if guid.update(t, rng, h, energy, v, edot):
            sw = guid.switches[-1]
            sw.fuel_N, sw.ideal_fuel_N = fuel, ideal
            sw.row = row(t)
            break
        if len(guid.switches) > nsw:
            for sw in guid.switches[nsw:]:
                sw.fuel_N, sw.ideal_fuel_N = fuel, ideal
            nsw = len(guid.switches)
            wr = weight_ratio(h, v)
            if guid.mach_cmd == guid.mach_cmd:
                at.reset(tau)
            guid.switches[-1].row = row(t)
        h_cmd = guid.altitude_cmd_m
        if abs(h - h_cmd) > max_altitude_error_m:
            reason = (f"altitude error {h - h_cmd:+.0f} m beyond {max_altitude_error_m:.0f} m at t={t:.1f} s "
                      f"(segment {guid.segment}, cycle {guid.cycle})")
            break
        gam = g_gam()
        qbar = g_qbar() * PSF_TO_PA
        n_av = n_av_k * interp(mach, mach_l, clt_l) * qbar
        # the airframe's pitch response slows with sqrt(qbar): below q_ref the path loops slow
        # with it, or they outrun the inner loop (a growing 5 s oscillation at 13 km on F4PM)
        gs = (qbar / q_ref) ** 0.5 if qbar < q_ref else 1.0
        n_new = path.load_factor(h_cmd, guid.gamma_ff_rad, guid.gamma_rate_ff_rad_s, guid.load_factor_ff, h, gam, v,
                                 n_av, gs if gs > 0.4 else 0.4)
        # slew-limit the load-factor command: steps in n_c excite the airframe's pitch loop into
        # a growing oscillation at low dynamic pressure (F4PM at 11 km, M 0.75)
        dn_step = n_slew * dt_u
        n_cmd = n_cmd + (dn_step if n_new - n_cmd > dn_step else (-dn_step if n_new - n_cmd < -dn_step else n_new - n_cmd))
        mc = guid.mach_cmd
        tau = at.update(mc, mach, dt_u) if mc == mc else guid.thrust_fraction_cmd
        lv = lever_of(tau)
        if lv != lever_cmd:
            lever_cmd = lv
            for s in s_thr:
                s(lv)
        elev_cmd = elev.update(n_cmd, g_nz() * wr, g_q(), qbar, dt_u)
        s_elev(elev_cmd)
        s_ail(-(k_phi * g_phi() + k_p * g_p()))
        if k_upd % rec_every == 0:
            row(t)
            if k_upd % (rec_every * 20) == 0:
                wr = weight_ratio(h, v)
        if steps >= max_steps:
            reason = (f"time limit {t_limit:.0f} s reached in segment {guid.segment} of cycle {guid.cycle} "
                      f"(end condition not reached)")
            break
    wall = time.perf_counter() - wall0
    if reason is not None:
        row(steps * dt)
        return _result("failed", reason, name, profile, guid, cycles, burn_fuel, rec, model, steps, dt, wall,
                       1.0 / dt_u, record_hz)
    return _result("ok", None, name, profile, guid, cycles, burn_fuel, rec, model, steps, dt, wall,
                   1.0 / dt_u, record_hz)
