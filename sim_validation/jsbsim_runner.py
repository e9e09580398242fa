"""Fly a Profile in JSBSim (F4PM default, F4N) at 120 Hz under the shared guidance (DESIGN 6).

The flight starts trimmed at the profile's initial state (Session.set_ic + full trim, engines
settled on a frozen airframe), then the guidance and controllers run every `control_every`
JSBSim steps (commands held in between) and a history row is recorded at `record_hz`. All
property traffic goes through cached nodes.

Fuel is held by default: at each control update the fuel the tanks lost since the last update is
added to the flight's fuel and the tanks are topped up again (so the count is JSBSim's own,
exact, and the weight stays within a few lb of the start). `burn_fuel=True` lets the weight fall
and counts the fuel from the tank contents. That tank drain is the headline fuel on both
aircraft: F4N's engines burn it (FGTurbine's lagged fuel flow), F4PM's fuel system drains it
through the tanks' external flow at thrust / Isp. The recorded `fuel_flow_N_per_s` is the same
drain as a rate: the engines' `fuel-flow-rate-pps` plus the tanks' external drain.

Beside it the loop integrates the unlagged fuel JSBSim itself computes (`UnlaggedFuel`), at the
control rate (trapezoid); the switches carry it as `unlagged_fuel_N`.

Any divergence ends the flight as status "failed" with a named reason (`sim_validation.envelope`),
never an exception: trim failure, the envelope's checks (NaN, below 100 m, above the model's
altitude tables, Mach out of its tables, stall, altitude error, time limit) and out of fuel.
"""
from __future__ import annotations

import gc
import re
import time
import xml.etree.ElementTree as ET
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from aircraft.registry import PitchGains, facts
from aircraft.session import Session
from aircraft.tables import load_model
from aircraft.units import FT_TO_M, G0_M_PER_S2, LBF_TO_N, PPS_TO_N_PER_S, PSF_TO_PA
from planner.profile import Profile

from .conditions import FlightConditions, conditioned_model, conditioned_session
from .controllers import AutoThrottle, ElevatorLoop, LeverMap, PathController, PathGains, autothrottle_authority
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
from .guidance import Guidance, interp
from .measurement import FlightResult, Recorder, build_flight_result

N_SLEW_PER_S = 1.0            # load-factor command slew limit (g/s)
DEFAULT_CONTROL_EVERY = 6     # JSBSim steps per guidance/control update (20 Hz at 120 Hz)
DEFAULT_RECORD_HZ = 10.0
MIN_PATH_GAIN_SCALE = 0.4     # the path loops slow with sqrt(qbar / q_ref), to this share at most
WEIGHT_RATIO_EVERY_ROWS = 20  # the apparent-weight ratio (it drifts with h, V) is refreshed per so many rows
FUEL_RESERVE_SHARE = 0.005    # burning fuel: out of fuel below this share of the full tanks
# FGTurbine (JSBSim 1.3) floors its fuel flow at IdleFF = milthrust^0.2 * 107 pph per engine
IDLE_FF_EXPONENT = 0.2
IDLE_FF_PPH_COEFF = 107.0
S_PER_H = 3600.0


def idle_fuel_flow_pps(engine_xml: Path) -> float:
    """FGTurbine's idle fuel-flow floor (lb/s) of one engine: milthrust^0.2 * 107 pph, milthrust
    (lbf) read from the engine XML JSBSim loaded. Raises ValueError if it has no <milthrust>."""
    el = ET.parse(engine_xml).getroot().find("milthrust")
    if el is None or el.text is None:
        raise ValueError(f"{engine_xml}: no <milthrust>, cannot compute FGTurbine's idle fuel flow")
    return float(el.text) ** IDLE_FF_EXPONENT * IDLE_FF_PPH_COEFF / S_PER_H


def engine_xml_per_engine(sess: Session) -> list[Path]:
    """The engine XML of each engine, in JSBSim's engine order (the aircraft XML's <engine> tags)."""
    by_stem = {p.stem: p for p in sess.files.engine_xmls}
    refs = re.findall(r'<engine\s+file="([^"]+)"', sess.files.aircraft_xml.read_text())
    if len(refs) != sess.n_engines or any(r not in by_stem for r in refs):
        raise ValueError(f"{sess.name}: engine files {refs} do not match {sess.n_engines} engines {sorted(by_stem)}")
    return [by_stem[r] for r in refs]


class UnlaggedFuel:
    """The fuel flow JSBSim itself computes with no lag (lb/s), summed over engines:

    per engine max(thrust-lbs x tsfc / 3600, IdleFF), the target FGTurbine's lagged fuel flow
    seeks (at +1000 pph/s) and its idle floor, plus each engine's `ideal-fuel-flow-pps` where the
    aircraft defines it (F4PM: thrust / Isp, which its fuel system drains through the tanks; its
    tsfc is 0, so the engine term is just the 0.0024 % idle floor). IdleFF is computed from the
    engine XML's <milthrust> (`idle_fuel_flow_pps`), not measured; the settled-fuel test checks
    it against JSBSim. "Unlagged" removes the fuel-flow seek only: thrust still follows JSBSim's
    N2 spool, and thrust-lbs is JSBSim's net thrust. Dry only: FGTurbine's afterburner burns
    thrust x atsfc instead, and the controllers never light it (lever <= 0.99).
    """

    def __init__(self, sess: Session) -> None:
        nd, ne = sess.node, sess.n_engines
        self.thrust_lbf = [nd(f"propulsion/engine[{i}]/thrust-lbs").get_double_value for i in range(ne)]
        self.tsfc_per_h = [nd(f"propulsion/engine[{i}]/tsfc").get_double_value for i in range(ne)]
        self.idle_pps = [idle_fuel_flow_pps(p) for p in engine_xml_per_engine(sess)]
        ideal = []
        for i in range(ne):
            try:
                ideal.append(nd(f"propulsion/engine[{i}]/ideal-fuel-flow-pps").get_double_value)
            except KeyError:   # F4N: no such property, its engines burn everything
                pass
        if ideal and len(ideal) != ne:   # a burn law on some engines only would be summed short
            raise RuntimeError(f"{sess.name}: ideal-fuel-flow-pps on {len(ideal)} of {ne} engines")
        self.ideal_pps = ideal
        self._engines = list(zip(self.thrust_lbf, self.tsfc_per_h, self.idle_pps, strict=True))

    def pps(self) -> float:
        """The unlagged fuel flow now, lb/s (plain loops: called at the control rate)."""
        tot = 0.0
        for thr, tsfc, idle in self._engines:
            f = thr() * tsfc() / S_PER_H
            tot += f if f > idle else idle
        for g in self.ideal_pps:
            tot += g()
        return tot


@dataclass
class _Nodes:
    """Bound getters and setters of the properties the loop reads and writes (JSBSim units)."""

    get: dict[str, Callable[[], float]]
    thrust_lbf: list[Callable[[], float]]
    fuel_flow_pps: list[Callable[[], float]]
    external_flow_pps: list[Callable[[], float]]   # per tank, JSBSim's sign: positive INTO the tank
    unlagged: UnlaggedFuel
    tanks: list[tuple[float, Callable[[], float], Callable[[float], None]]]   # (full lb, get, set)
    elevator: Callable[[float], None]
    aileron: Callable[[float], None]
    throttles: list[Callable[[float], None]]
    pitch_trim_norm: float
    lever: float


_READ = ("position/h-sl-ft", "velocities/vt-fps", "velocities/mach", "flight-path/gamma-rad", "aero/alpha-rad",
         "velocities/q-rad_sec", "aero/qbar-psf", "velocities/vg-fps", "accelerations/Nz", "attitude/phi-rad",
         "velocities/p-rad_sec")


def _bind(sess: Session) -> _Nodes:
    nd, ne = sess.node, sess.n_engines
    tanks = [nd(f"propulsion/tank[{i}]/contents-lbs") for i in range(sess.n_tanks)]
    return _Nodes(
        get={k: nd(k).get_double_value for k in _READ},
        thrust_lbf=[nd(f"propulsion/engine[{i}]/thrust-lbs").get_double_value for i in range(ne)],
        fuel_flow_pps=[nd(f"propulsion/engine[{i}]/fuel-flow-rate-pps").get_double_value for i in range(ne)],
        external_flow_pps=[nd(f"propulsion/tank[{i}]/external-flow-rate-pps").get_double_value
                           for i in range(sess.n_tanks)],
        unlagged=UnlaggedFuel(sess),
        tanks=[(full, t.get_double_value, t.set_double_value)
               for full, t in zip(sess.tank_full_lbs, tanks, strict=True)],
        elevator=nd("fcs/elevator-cmd-norm").set_double_value, aileron=nd("fcs/aileron-cmd-norm").set_double_value,
        throttles=[nd(f"fcs/throttle-cmd-norm[{i}]").set_double_value for i in range(ne)],
        pitch_trim_norm=nd("fcs/pitch-trim-cmd-norm").get_double_value(),
        lever=nd("fcs/throttle-cmd-norm[0]").get_double_value())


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
    """The controllers of one JSBSim flight."""

    path: PathController
    elevator: ElevatorLoop
    throttle: AutoThrottle
    lever: LeverMap
    tau0: float               # the thrust fraction of the trimmed lever
    pitch: PitchGains


def fly_jsbsim(profile: Profile, aircraft: str | None = None, cycles: int | None = None,
               burn_fuel: bool = False, control_every: int = DEFAULT_CONTROL_EVERY,
               record_hz: float = DEFAULT_RECORD_HZ,
               max_altitude_error_m: float = DEFAULT_MAX_ALTITUDE_ERROR_M, model=None,
               path_gains: PathGains | None = None, pitch_gains: PitchGains | None = None,
               time_limit_s: float | None = None, session: Session | None = None,
               conditions: FlightConditions | None = None) -> FlightResult:
    """Fly `profile` in JSBSim: the settling pass and `cycles` measured cycles (profile's default).

    `record_hz` (1/s) is rounded to a whole number of control updates; `max_altitude_error_m` (m)
    and `time_limit_s` (s, default `envelope.time_limit_for`) bound the flight. Never raises on
    a divergence: the result is "failed" with a named kind and reason. `conditions` (weight, ISA
    offset, wind; `sim_validation.conditions`) are applied at set-up: the session's weight,
    atmosphere and IC wind, and the controllers' model at that weight and atmosphere.
    """
    name = aircraft or profile.aircraft
    nominal = model or load_model(name)
    model = conditioned_model(nominal, conditions)
    guid = Guidance(profile, cycles)
    sess = session or conditioned_session(name, nominal.weight_N, conditions)
    dt = sess.dt_s
    control_every = max(1, int(control_every))
    dt_u = control_every * dt
    rec_every = max(1, int(round(1.0 / (record_hz * dt_u))))
    record_hz = 1.0 / (rec_every * dt_u)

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
    pg = pitch_gains or facts(name).pitch_gains
    lever_of = LeverMap(model)
    tau0 = lever_of.inverse(nodes.lever)
    loops = _Loops(path=PathController(path_gains), elevator=ElevatorLoop(pg, nodes.pitch_trim_norm),
                   throttle=AutoThrottle(autothrottle_authority(model, h0, m0), tau0), lever=lever_of, tau0=tau0,
                   pitch=pg)
    with _gc_paused():
        failure, steps, wall_s = _fly(sess, nodes, model, guid, env, rec, loops, burn_fuel, control_every, rec_every)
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
         thrust_N: float, lever: float, drain_N_per_s: float, unl_N_per_s: float, guid: Guidance, gamma_cmd: float,
         tau: float, n_cmd: float, n: float, elev_cmd: float, fuel_N: float, unlagged_N: float) -> tuple:
    """One history row in `measurement.CHANNELS` order (SI units)."""
    return (t, rng, h, energy, mach, v, gam, alpha, thrust_N, lever, drain_N_per_s, unl_N_per_s,
            guid.altitude_cmd_m, gamma_cmd, tau, guid.mach_cmd, n_cmd, n, elev_cmd, guid.segment, guid.cycle,
            fuel_N, unlagged_N)


def _weight_ratio(model, h: float, v: float) -> float:
    """W / W_app at altitude h (m) and airspeed v (m/s): n measured against the apparent weight."""
    return model.weight_N / float(model.apparent_weight_N(h, v))


def _fly(sess: Session, nodes: _Nodes, model, guid: Guidance, env: Envelope, rec: Recorder, loops: _Loops,
         burn_fuel: bool, control_every: int, rec_every: int) -> tuple[Failure | None, int, float]:
    """The flight loop: (failure or None, JSBSim steps, wall time of the loop in s).

    Between control updates JSBSim runs alone (no Python but the step call). Per update the loop
    reads only the properties the guidance, the controllers, the envelope and the fuel count
    need, each once, into fast locals (no closure: a nested function would turn the loop's
    variables into cells); a history row reuses them and reads only the thrust and fuel flows
    it adds. Everything the loop touches is bound to a local first.
    """
    g = nodes.get
    g_h, g_vt, g_mach = g["position/h-sl-ft"], g["velocities/vt-fps"], g["velocities/mach"]
    g_gam, g_alpha, g_q = g["flight-path/gamma-rad"], g["aero/alpha-rad"], g["velocities/q-rad_sec"]
    g_qbar, g_vg = g["aero/qbar-psf"], g["velocities/vg-fps"]
    g_nz, g_phi, g_p = g["accelerations/Nz"], g["attitude/phi-rad"], g["velocities/p-rad_sec"]
    g_thr, g_ff, tanks = nodes.thrust_lbf, nodes.fuel_flow_pps, nodes.tanks
    g_drain = g_ff + [lambda f=f: -f() for f in nodes.external_flow_pps]   # what the tanks lose, lb/s
    unlagged_pps = nodes.unlagged.pps
    full_total = sum(full for full, _, _ in tanks)
    s_elev, s_ail, s_thr = nodes.elevator, nodes.aileron, nodes.throttles
    run = sess.fdm.run
    dt = sess.dt_s
    dt_u = control_every * dt
    path, elev, at, lever_of = loops.path, loops.elevator, loops.throttle, loops.lever
    load_factor, at_update, elev_update, guid_update = path.load_factor, at.update, elev.update, guid.update
    add_row = rec.add
    k_phi, k_p, q_ref = loops.pitch.k_phi, loops.pitch.k_p, loops.pitch.path_q_ref_Pa
    mach_l, clt_l = env.mach_grid, env.cl_top
    n_av_k = N_AVAILABLE_CL_SHARE * model.wing_area_m2 / model.weight_N
    h_floor, h_top, m_lo, m_hi = env.min_altitude_m, env.max_altitude_m, env.mach_min, env.mach_max
    a_lo_safe, a_hi_safe = env.alpha_lo_safe_rad, env.alpha_hi_safe_rad
    max_err = env.max_altitude_error_m
    max_steps = env.max_steps(dt)
    dn_step = N_SLEW_PER_S * dt_u
    lbf_n, pps_n, ft_m, two_g0 = LBF_TO_N, PPS_TO_N_PER_S, FT_TO_M, 2 * G0_M_PER_S2
    wr_every = rec_every * WEIGHT_RATIO_EVERY_ROWS

    h = g_h() * ft_m
    v = g_vt() * ft_m
    energy = h + v * v / two_g0
    wr = _weight_ratio(model, h, v)
    rng = 0.0
    vg_prev = g_vg() * ft_m
    fuel = 0.0
    unlagged = 0.0                                  # N, cumulative, trapezoid at the control rate
    unl_prev = unlagged_pps() * pps_n               # N/s
    steps = 0
    k_upd = 0
    lever_cmd = nodes.lever
    elev_cmd = 0.0
    n_cmd = 1.0
    tau = loops.tau0
    tau_of_lever = None      # the tau lever_cmd was computed for (a fixed tau is mapped once)
    guid.start(0.0, 0.0, energy, h)
    switches = guid.switches   # start() makes the list; the guidance appends to it
    switches[0].fuel_N, switches[0].unlagged_fuel_N = 0.0, unlagged
    nsw = 1

    failure = None
    wall0 = time.perf_counter()
    while True:
        for _ in range(control_every):
            run()
        steps += control_every
        k_upd += 1
        t = steps * dt
        h = g_h() * ft_m
        v = g_vt() * ft_m
        vg = g_vg() * ft_m
        rng += 0.5 * (vg + vg_prev) * dt_u
        vg_prev = vg
        energy = h + v * v / two_g0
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
        unl = unlagged_pps() * pps_n
        unlagged += 0.5 * (unl + unl_prev) * dt_u
        unl_prev = unl
        mach = g_mach()
        alpha = g_alpha()
        # one chained test for the common case; NaN fails it (JSBSim's Mach is NaN with V)
        if not (h_floor <= h <= h_top and m_lo <= mach <= m_hi and a_lo_safe < alpha < a_hi_safe):
            failure = env.state_failure(t, rng, h, energy, mach, alpha)
            if failure is not None:
                break
        if guid_update(t, rng, h, energy, v):
            sw = switches[-1]
            sw.fuel_N, sw.unlagged_fuel_N = fuel, unlagged
            sw.row = add_row(_row(t, rng, h, energy, mach, v, g_gam(), alpha, _sum_of(g_thr) * lbf_n, lever_cmd,
                                  _sum_of(g_drain) * pps_n, unl_prev, guid, path.gamma_cmd_rad, tau, n_cmd,
                                  g_nz() * wr, elev_cmd, fuel, unlagged))
            break
        if len(switches) > nsw:
            for sw in switches[nsw:]:
                sw.fuel_N, sw.unlagged_fuel_N = fuel, unlagged
            nsw = len(switches)
            wr = _weight_ratio(model, h, v)
            if guid.mach_cmd == guid.mach_cmd:
                at.reset(tau)
            switches[-1].row = add_row(_row(t, rng, h, energy, mach, v, g_gam(), alpha, _sum_of(g_thr) * lbf_n,
                                            lever_cmd, _sum_of(g_drain) * pps_n, unl_prev, guid, path.gamma_cmd_rad,
                                            tau, n_cmd, g_nz() * wr, elev_cmd, fuel, unlagged))
        h_cmd = guid.altitude_cmd_m
        if abs(h - h_cmd) > max_err:
            failure = env.altitude_error_failure(t, h, h_cmd, guid.segment, guid.cycle)
            break
        gam = g_gam()
        qbar = g_qbar() * PSF_TO_PA
        n_av = n_av_k * interp(mach, mach_l, clt_l) * qbar
        # the airframe's pitch response slows with sqrt(qbar): below q_ref the path loops slow
        # with it, or they outrun the inner loop (a growing 5 s oscillation at 13 km on F4PM)
        gs = (qbar / q_ref) ** 0.5 if qbar < q_ref else 1.0
        n_new = load_factor(h_cmd, guid.gamma_ff_rad, guid.gamma_rate_ff_rad_s, guid.load_factor_ff, h, gam, v,
                            n_av, gs if gs > MIN_PATH_GAIN_SCALE else MIN_PATH_GAIN_SCALE)
        # slew-limit the load-factor command: steps in n_c excite the airframe's pitch loop into
        # a growing oscillation at low dynamic pressure (F4PM at 11 km, M 0.75)
        dn = n_new - n_cmd
        n_cmd = n_cmd + (dn_step if dn > dn_step else (-dn_step if dn < -dn_step else dn))
        mc = guid.mach_cmd
        tau = at_update(mc, mach, dt_u) if mc == mc else guid.thrust_fraction_cmd
        if tau != tau_of_lever:
            tau_of_lever = tau
            lv = lever_of(tau)
            if lv != lever_cmd:
                lever_cmd = lv
                for s in s_thr:
                    s(lv)
        n_w = g_nz() * wr
        elev_cmd = elev_update(n_cmd, n_w, g_q(), qbar, dt_u)
        s_elev(elev_cmd)
        s_ail(-(k_phi * g_phi() + k_p * g_p()))
        if k_upd % rec_every == 0:
            add_row(_row(t, rng, h, energy, mach, v, gam, alpha, _sum_of(g_thr) * lbf_n, lever_cmd,
                         _sum_of(g_drain) * pps_n, unl_prev, guid, path.gamma_cmd_rad, tau, n_cmd, n_w, elev_cmd,
                         fuel, unlagged))
            if k_upd % wr_every == 0:
                wr = _weight_ratio(model, h, v)
        if steps >= max_steps:
            failure = env.time_limit_failure(steps, dt, guid.segment, guid.cycle)
            break
    wall = time.perf_counter() - wall0
    if failure is not None:
        add_row(_row(steps * dt, rng, h, energy, g_mach(), v, g_gam(), g_alpha(), _sum_of(g_thr) * lbf_n, lever_cmd,
                     _sum_of(g_drain) * pps_n, unl_prev, guid, path.gamma_cmd_rad, tau, n_cmd, g_nz() * wr, elev_cmd,
                     fuel, unlagged))
    return failure, steps, wall
