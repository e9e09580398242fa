"""Fly a Profile in JSBSim (F4PM default, F4N) at 120 Hz under the shared guidance (DESIGN 6).

Two rates. JSBSim runs the fast loops itself at 40 Hz, in C++: the load-factor loop through
the elevator, the n-command slew and the wings leveller (`sim_validation.flight.loop_system`, a
`<system>` loaded with the aircraft). Python wakes every
`control_every` steps (5 Hz by default) and runs the rest: the guidance, the altitude and
flight-path loops (which write the load-factor command), the autothrottle and lever, the
envelope checks, the range and fuel counts and the history rows (at `record_hz`, by default the
control rate, reading the channels only a row needs). Between wakes JSBSim runs alone: no Python
but the step call.
Ahead of a segment's end (by range or energy) Python wakes early, at the step its ground speed
or energy rate says the end is reached, so that a switch lands within a step or two of the
crossing instead of up to a whole wake late.

The flight starts trimmed at the profile's initial state (Session.set_ic + full trim, engines
settled on a frozen airframe), then the loops are engaged. All property traffic goes through
cached nodes.

Fuel is held by default: at each wake the fuel the tanks lost since the last one is added to the
flight's fuel and the tanks are topped up again (so the count is JSBSim's own, exact, and the
weight stays within a few lb of the start). `burn_fuel=True` lets the weight fall and counts
the fuel from the tank contents. That tank drain is the headline fuel on both aircraft: F4N's
engines burn it (FGTurbine's lagged fuel flow), F4PM's fuel system drains it through the tanks'
external flow at thrust / Isp. The recorded `fuel_flow_N_per_s` is the same drain as a rate:
the engines' `fuel-flow-rate-pps` plus the tanks' external drain.

Beside it JSBSim integrates the unlagged fuel it computes itself (`unlagged_fuel.UnlaggedFuelLaw`,
in the loop system); the switches carry it as `unlagged_fuel_N`.

Any divergence ends the flight as status "failed" with a named reason (`sim_validation.flight.envelope`),
never an exception: trim failure, the envelope's checks (NaN, below 100 m, above the model's
altitude tables, Mach out of its tables, stall, altitude error, time limit) and out of fuel.
"""
from __future__ import annotations

import gc
import math
import time
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Callable

import numpy as np

from aircraft.model import AircraftModel
from aircraft.registry import PitchGains, facts
from aircraft.session import DT_S, AircraftFiles, Session
from aircraft.units import FT_TO_M, G0_M_PER_S2, LBF_TO_N, PPS_TO_N_PER_S, PSF_TO_PA
from planner.profile import Profile

from . import loop_system as ls
from .conditions import FlightConditions, conditioned_model, conditioned_session
from .controllers import AutoThrottle, LeverMap, PathController, PathGains, autothrottle_authority
from .envelope import (
    DEFAULT_MAX_ALTITUDE_ERROR_M,
    N_AVAILABLE_CL_SHARE,
    Envelope,
    Failure,
    initial_state_failure,
    out_of_fuel,
    time_limit_for,
    trim_failure,
)
from .fast_model import ApparentWeight
from .flight_record import FlightResult, Recorder, build_flight_result
from .guidance import Guidance, interp
from .unlagged_fuel import UnlaggedFuelLaw

N_SLEW_PER_S = 1.0            # load-factor command slew limit (g/s), applied by the loop system
# JSBSim steps per Python wake (5 Hz at 120 Hz): the path loops' fastest mode is the gamma loop
# (0.65 rad/s) and the autothrottle's 0.12 rad/s, both far below 5 Hz; the n loop runs in JSBSim
DEFAULT_CONTROL_EVERY = 24
# history rows (a whole number of JSBSim steps apart): at the control rate, so that a row never
# wakes Python on its own (a wake costs ~5 us of Python, more than a bare JSBSim step of F4PM);
# 5 Hz still samples the pitch loop's few rad/s ten times a period
DEFAULT_RECORD_HZ = 1.0 / (DEFAULT_CONTROL_EVERY * DT_S)
MIN_PATH_GAIN_SCALE = 0.4     # the path loops slow with sqrt(qbar / q_ref), to this share at most
WEIGHT_RATIO_EVERY_S = 2.0    # the apparent-weight ratio (it drifts with h, V) is refreshed this often (at a row)
FUEL_RESERVE_SHARE = 0.005    # burning fuel: out of fuel below this share of the full tanks


@dataclass
class _Nodes:
    """Bound getters and setters of the properties the loop reads and writes (JSBSim units)."""

    get: dict[str, Callable[[], float]]
    thrust_lbf: list[Callable[[], float]]
    fuel_flow_pps: list[Callable[[], float]]
    external_flow_pps: list[Callable[[], float]]   # per tank, JSBSim's sign: positive INTO the tank
    tanks: list[tuple[float, Callable[[], float], Callable[[float], None]]]   # (full lb, get, set)
    n_cmd: Callable[[float], None]
    weight_ratio: Callable[[float], None]
    throttles: list[Callable[[float], None]]
    lever: float


# read at every wake (the guidance, the path loops, the envelope); the rest only for a row
_READ = ("position/h-sl-ft", "velocities/vt-fps", "velocities/mach", "flight-path/gamma-rad", "aero/alpha-rad",
         "aero/qbar-psf", "velocities/vg-fps", ls.UNLAGGED_FLOW_PPS, ls.UNLAGGED_LBS)
_ROW = ("accelerations/Nz", ls.N_SLEWED, ls.ELEVATOR)


def _bind(sess: Session) -> _Nodes:
    nd, ne = sess.node, sess.n_engines
    tanks = [nd(f"propulsion/tank[{i}]/contents-lbs") for i in range(sess.n_tanks)]
    return _Nodes(
        get={k: nd(k).get_double_value for k in _READ + _ROW},
        thrust_lbf=[nd(f"propulsion/engine[{i}]/thrust-lbs").get_double_value for i in range(ne)],
        fuel_flow_pps=[nd(f"propulsion/engine[{i}]/fuel-flow-rate-pps").get_double_value for i in range(ne)],
        external_flow_pps=[nd(f"propulsion/tank[{i}]/external-flow-rate-pps").get_double_value
                           for i in range(sess.n_tanks)],
        tanks=[(full, t.get_double_value, t.set_double_value)
               for full, t in zip(sess.tank_full_lbs, tanks, strict=True)],
        n_cmd=nd(ls.N_CMD).set_double_value, weight_ratio=nd(ls.WEIGHT_RATIO).set_double_value,
        throttles=[nd(f"fcs/throttle-cmd-norm[{i}]").set_double_value for i in range(ne)],
        lever=nd("fcs/throttle-cmd-norm[0]").get_double_value())


def loop_session(name: str, nominal_weight_N: float, conditions: FlightConditions | None = None,
                 pitch_gains: PitchGains | None = None) -> Session:
    """A JSBSim session of aircraft `name` under `conditions`, loaded with the loop system
    (`loop_system`) built from `pitch_gains` (the registry's by default): one flight's session."""
    xml = ls.loop_system_xml(pitch_gains or facts(name).pitch_gains, UnlaggedFuelLaw.of(AircraftFiles.find(name)),
                             N_SLEW_PER_S)
    return conditioned_session(name, nominal_weight_N, conditions, systems=(xml,))


def _trim(sess: Session, model, altitude_m: float, mach: float) -> Failure | None:
    """Trim at (h in m, Mach) with the engines settled; a "trim-failed" Failure if JSBSim cannot."""
    lf = model.level_flight(altitude_m, mach)
    try:
        sess.set_ic(altitude_m, mach, alpha_rad=float(lf.alpha_rad),
                    lever=float(np.clip(lf.lever, 0, model.lever_grid[-1])))
        sess.trim()
        sess.refill()
        sess.freeze(True)
        sess.settle_engines()
        sess.freeze(False)
        sess.refill()
    except RuntimeError as e:
        sess.freeze(False)
        return trim_failure(altitude_m, mach, e)
    return None


@dataclass
class _Loops:
    """The Python controllers of one JSBSim flight (the inner loops are JSBSim's)."""

    path: PathController
    throttle: AutoThrottle
    lever: LeverMap
    tau0: float               # the thrust fraction of the trimmed lever
    w_app: ApparentWeight     # the weight level flight must lift (the load-factor loop's reference)
    path_q_ref_Pa: float      # below this qbar the path loops slow with sqrt(qbar / path_q_ref_Pa)


def fly_jsbsim(profile: Profile, model: AircraftModel, *, cycles: int | None = None,
               burn_fuel: bool = False, control_every: int = DEFAULT_CONTROL_EVERY,
               record_hz: float = DEFAULT_RECORD_HZ,
               max_altitude_error_m: float = DEFAULT_MAX_ALTITUDE_ERROR_M,
               path_gains: PathGains | None = None, pitch_gains: PitchGains | None = None,
               time_limit_s: float | None = None, session: Session | None = None,
               conditions: FlightConditions | None = None) -> FlightResult:
    """Fly `profile` in JSBSim, its controllers on `model` (the nominal identified model, loaded
    once by the caller): the settling pass and `cycles` measured cycles (profile's default).

    `control_every` is the JSBSim steps per control update; `record_hz` (1/s) is rounded to a
    whole number of JSBSim steps (a row between updates wakes Python for the row only);
    `max_altitude_error_m` (m) and `time_limit_s` (s, default
    `envelope.time_limit_for`) bound the flight. Never raises on a divergence: the result is
    "failed" with a named kind and reason. `conditions` (weight, ISA offset, wind;
    `sim_validation.flight.conditions`) are applied at set-up: the session's weight, atmosphere and IC
    wind, and the controllers' model at that weight and atmosphere. A `session` given must come
    from `loop_session` (with the same pitch gains) and not have flown.
    """
    name = profile.aircraft
    registered = facts(name)
    nominal, model = model, conditioned_model(model, conditions)
    guid = Guidance(profile, cycles)
    pg = pitch_gains or registered.pitch_gains
    sess = session or loop_session(name, nominal.weight_N, conditions, pg)
    dt = sess.dt_s
    control_every = max(1, int(control_every))
    dt_u = control_every * dt
    rec_steps = max(1, int(round(1.0 / (record_hz * dt))))
    record_hz = 1.0 / (rec_steps * dt)

    def result(failure: Failure | None, rec: Recorder, steps: int = 0, wall_s: float = 0.0) -> FlightResult:
        return build_flight_result(simulator="jsbsim", aircraft=name, profile=profile, guidance=guid, model=model,
                                   history=rec.history(), failure=failure, burn_fuel=burn_fuel, steps=steps,
                                   dt_s=dt, wall_s=wall_s, control_hz=1.0 / dt_u, record_hz=record_hz)

    h0, m0 = float(profile.initial_altitude_m), float(profile.initial_mach)
    failure = initial_state_failure(model, h0, m0) or _trim(sess, model, h0, m0)
    if failure is not None:
        return result(failure, Recorder())
    t_limit = time_limit_s if time_limit_s is not None else time_limit_for(profile, guid.cycles, model)
    env = Envelope(model, max_altitude_error_m=max_altitude_error_m, time_limit_s=t_limit)
    rec = Recorder()
    nodes = _bind(sess)
    lever_of = LeverMap(model)
    tau0 = lever_of.inverse(nodes.lever)
    loops = _Loops(path=PathController(path_gains), throttle=AutoThrottle(autothrottle_authority(model, h0, m0), tau0),
                   lever=lever_of, tau0=tau0, w_app=ApparentWeight(model), path_q_ref_Pa=pg.path_q_ref_Pa)
    ls.engage(sess, _weight_ratio(loops.w_app, sess.altitude_m(), sess["velocities/vt-fps"] * FT_TO_M),
              registered.elevator_limits)
    with _gc_paused():
        failure, steps, wall_s = _fly(sess, nodes, model, guid, env, rec, loops, burn_fuel, control_every, rec_steps)
    return result(failure, rec, steps, wall_s)


@contextmanager
def _gc_paused():
    """Python's cyclic garbage collector off for the block: the loop makes no cycles (its rows are
    tuples of floats), and a collection pass inside it is pure overhead on JSBSim's clock."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def _sum_of(getters: list[Callable[[], float]]) -> float:
    """The sum of the getters' values (plain loop: a third of sum(generator)'s cost)."""
    tot = 0.0
    for f in getters:
        tot += f()
    return tot


def _row(t: float, rng: float, h: float, energy: float, mach: float, v: float, gam: float, alpha: float,
         lever: float, tau: float, guid: Guidance, gamma_cmd: float, fuel_N: float, unl_pps: float, unl_lbs: float,
         wr: float, thrust_lbf: list[Callable[[], float]], drain_pps: list[Callable[[], float]],
         row_get: tuple[Callable[[], float], ...]) -> tuple:
    """One history row in `flight_record.CHANNELS` order (SI units): the state the wake read, and
    the channels only a row needs read now (thrust, tank drain, n, the loop system's commands),
    and the unlagged fuel flow and integral (lb/s, lb) of the wake."""
    g_nz, g_ns, g_elev = row_get
    return (t, rng, h, energy, mach, v, gam, alpha, _sum_of(thrust_lbf) * LBF_TO_N, lever,
            _sum_of(drain_pps) * PPS_TO_N_PER_S, unl_pps * PPS_TO_N_PER_S, guid.altitude_cmd_m, gamma_cmd, tau,
            guid.mach_cmd, g_ns(), g_nz() * wr, g_elev(), guid.segment, guid.cycle, fuel_N, unl_lbs * LBF_TO_N)


def _weight_ratio(w_app: ApparentWeight, h: float, v: float) -> float:
    """W / W_app at altitude h (m) and airspeed v (m/s): n measured against the apparent weight."""
    return w_app.weight_N / w_app(h, v)


def _fly(sess: Session, nodes: _Nodes, model, guid: Guidance, env: Envelope, rec: Recorder, loops: _Loops,
         burn_fuel: bool, control_every: int, rec_steps: int) -> tuple[Failure | None, int, float]:
    """The Python loop: (failure or None, JSBSim steps, wall time of the loop in s).

    Between wakes JSBSim runs alone (the fast loops are its own system). Per wake the loop reads
    only the properties the guidance, the path loops, the autothrottle, the envelope and the
    fuel count need, each once, into fast locals (no closure: a nested function would turn the
    loop's variables into cells); a history row reads what it adds (`_row`). Everything the loop
    touches is bound to a local first.
    """
    g = nodes.get
    g_h, g_vt, g_mach = g["position/h-sl-ft"], g["velocities/vt-fps"], g["velocities/mach"]
    g_gam, g_alpha = g["flight-path/gamma-rad"], g["aero/alpha-rad"]
    g_qbar, g_vg = g["aero/qbar-psf"], g["velocities/vg-fps"]
    row_get = tuple(g[k] for k in _ROW)
    g_unl_pps, g_unl_lbs = g[ls.UNLAGGED_FLOW_PPS], g[ls.UNLAGGED_LBS]
    unlagged_lbs = ls.unlagged_lbs
    g_thr, tanks = nodes.thrust_lbf, nodes.tanks
    g_drain = nodes.fuel_flow_pps + [lambda f=f: -f() for f in nodes.external_flow_pps]   # what the tanks lose, lb/s
    full_total = sum(full for full, _, _ in tanks)
    s_ncmd, s_wr, s_thr = nodes.n_cmd, nodes.weight_ratio, nodes.throttles
    run = sess.fdm.run
    dt = sess.dt_s
    path, at, lever_of, w_app = loops.path, loops.throttle, loops.lever, loops.w_app
    load_factor, at_update, guid_update, to_end = path.load_factor, at.update, guid.update, guid.time_to_end_s
    add_row = rec.add
    q_ref = loops.path_q_ref_Pa
    mach_l, clt_l = env.mach_grid, env.cl_top
    n_av_k = N_AVAILABLE_CL_SHARE * model.wing_area_m2 / model.weight_N
    h_floor, h_top, m_lo, m_hi = env.min_altitude_m, env.max_altitude_m, env.mach_min, env.mach_max
    a_lo_safe, a_hi_safe = env.alpha_lo_safe_rad, env.alpha_hi_safe_rad
    max_err = env.max_altitude_error_m
    max_steps = env.max_steps(dt)
    lbf_n, ft_m, two_g0 = LBF_TO_N, FT_TO_M, 2 * G0_M_PER_S2
    wr_steps = rec_steps * max(1, round(WEIGHT_RATIO_EVERY_S / (rec_steps * dt)))

    h = g_h() * ft_m
    v = g_vt() * ft_m
    energy = h + v * v / two_g0
    wr = _weight_ratio(w_app, h, v)
    rng = 0.0
    vg_prev = g_vg() * ft_m
    fuel = 0.0
    steps = 0
    n_run = min(control_every, rec_steps)
    next_ctrl = control_every
    last_ctrl = 0            # the step of the last control update (the autothrottle's interval)
    next_row = rec_steps
    next_wr = wr_steps
    lever_cmd = nodes.lever
    tau = loops.tau0
    tau_of_lever = None      # the tau lever_cmd was computed for (a fixed tau is mapped once)
    guid.start(0.0, 0.0, energy, h)
    switches = guid.switches   # start() makes the list; the guidance appends to it
    switches[0].fuel_N, switches[0].unlagged_fuel_N = 0.0, 0.0
    nsw = 1
    gam = 0.0
    mach = g_mach()
    alpha = g_alpha()

    failure = None
    wall0 = time.perf_counter()
    while True:
        for _ in range(n_run):
            run()
        steps += n_run
        dt_w = n_run * dt
        t = steps * dt
        h = g_h() * ft_m
        v = g_vt() * ft_m
        vg = g_vg() * ft_m
        rng += 0.5 * (vg + vg_prev) * dt_w
        vg_prev = vg
        e_prev = energy
        energy = h + v * v / two_g0
        unl_pps = g_unl_pps()
        unl_lbs = unlagged_lbs(g_unl_lbs(), unl_pps, steps, dt)
        # fuel: JSBSim's own, from the tanks (then topped up unless burning)
        if burn_fuel:
            left = 0.0
            for _, get, _ in tanks:
                left += get()
            fuel = (full_total - left) * lbf_n
            if left < FUEL_RESERVE_SHARE * full_total:
                failure = out_of_fuel(t)
                break
        else:
            used = 0.0
            for full, get, put in tanks:
                used += full - get()
                put(full)
            fuel += used * lbf_n
        mach = g_mach()
        alpha = g_alpha()
        # one chained test for the common case; NaN fails it (JSBSim's Mach is NaN with V)
        if not (h_floor <= h <= h_top and m_lo <= mach <= m_hi and a_lo_safe < alpha < a_hi_safe):
            failure = env.state_failure(t, rng, h, energy, mach, alpha)
            if failure is not None:
                break
        if guid_update(t, rng, h, energy, v):
            sw = switches[-1]
            sw.fuel_N, sw.unlagged_fuel_N = fuel, unl_lbs * lbf_n
            sw.row = add_row(_row(t, rng, h, energy, mach, v, g_gam(), alpha, lever_cmd, tau, guid,
                                  path.gamma_cmd_rad, fuel, unl_pps, unl_lbs, wr, g_thr, g_drain, row_get))
            break
        if len(switches) > nsw:
            unl = unl_lbs * lbf_n
            for sw in switches[nsw:]:
                sw.fuel_N, sw.unlagged_fuel_N = fuel, unl
            nsw = len(switches)
            wr = _weight_ratio(w_app, h, v)
            s_wr(wr)
            if guid.mach_cmd == guid.mach_cmd:
                at.reset(tau)
            switches[-1].row = add_row(_row(t, rng, h, energy, mach, v, g_gam(), alpha, lever_cmd, tau, guid,
                                            path.gamma_cmd_rad, fuel, unl_pps, unl_lbs, wr, g_thr, g_drain,
                                            row_get))
        h_cmd = guid.altitude_cmd_m
        if abs(h - h_cmd) > max_err:
            failure = env.altitude_error_failure(t, h, h_cmd, guid.segment, guid.cycle)
            break
        gam = g_gam()
        if steps >= next_ctrl:
            # a row-only wake (rows run at twice the control rate) leaves the commands alone
            next_ctrl = steps + control_every
            qbar = g_qbar() * PSF_TO_PA
            n_av = n_av_k * interp(mach, mach_l, clt_l) * qbar
            # the airframe's pitch response slows with sqrt(qbar): below q_ref the path loops slow
            # with it, or they outrun the inner loop (a growing 5 s oscillation at 13 km on F4PM)
            gs = (qbar / q_ref) ** 0.5 if qbar < q_ref else 1.0
            s_ncmd(load_factor(h_cmd, guid.gamma_ff_rad, guid.gamma_rate_ff_rad_s, guid.load_factor_ff, h, gam, v,
                               n_av, gs if gs > MIN_PATH_GAIN_SCALE else MIN_PATH_GAIN_SCALE))
            mc = guid.mach_cmd
            tau = at_update(mc, mach, (steps - last_ctrl) * dt) if mc == mc else guid.thrust_fraction_cmd
            last_ctrl = steps
            if tau != tau_of_lever:
                tau_of_lever = tau
                lv = lever_of(tau)
                if lv != lever_cmd:
                    lever_cmd = lv
                    for s in s_thr:
                        s(lv)
        if steps >= next_row:
            next_row += rec_steps
            add_row(_row(t, rng, h, energy, mach, v, gam, alpha, lever_cmd, tau, guid, path.gamma_cmd_rad, fuel,
                         unl_pps, unl_lbs, wr, g_thr, g_drain, row_get))
            if steps >= next_wr:
                next_wr += wr_steps
                wr = _weight_ratio(w_app, h, v)
                s_wr(wr)
        if steps >= max_steps:
            failure = env.time_limit_failure(steps, dt, guid.segment, guid.cycle)
            break
        # wake for the next control update or row, or early where the segment's end falls before
        n_run = min(next_ctrl, next_row) - steps
        t_end = to_end(rng, energy, vg, (energy - e_prev) / dt_w)
        if t_end < n_run * dt:
            n_run = max(1, math.ceil(t_end / dt))
    wall = time.perf_counter() - wall0
    if failure is not None:
        add_row(_row(steps * dt, rng, h, energy, mach, v, g_gam(), alpha, lever_cmd, tau, guid, path.gamma_cmd_rad,
                     fuel, unl_pps, unl_lbs, wr, g_thr, g_drain, row_get))
    return failure, steps, wall
