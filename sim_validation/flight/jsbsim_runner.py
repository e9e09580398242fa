"""Fly a Profile in JSBSim (F4PM default, F4N) at 120 Hz under the shared guidance (docs/design.md §6).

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
from planner.profiles.profile import Profile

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
# wakes Python on its own (a wake's Python costs more than a bare JSBSim step of F4PM);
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


def loop_session(name: str, nominal_weight_N: float, pitch_gains: PitchGains,
                 conditions: FlightConditions | None = None) -> Session:
    """A JSBSim session of aircraft `name` under `conditions`, loaded with the loop system
    (`loop_system`) built from `pitch_gains` (the registry's: `facts(name).pitch_gains`): one
    flight's session."""
    xml = ls.loop_system_xml(pitch_gains, UnlaggedFuelLaw.of(AircraftFiles.find(name)), N_SLEW_PER_S)
    return conditioned_session(name, nominal_weight_N, conditions, systems=(xml,))


# JSBSim's trimmer steps on finite differences and fails where the trimmed state sits on a
# breakpoint of the aircraft's tables (the F-16's best level flight at theta 0 lies on its alpha
# = 5 deg breakpoint, which an exact polar puts it on): the flight then starts trimmed at the
# nearest of these Mach offsets that trims, and its hold flies it to the profile's own state
TRIM_MACH_OFFSETS = (-0.002, 0.002, -0.004, 0.004, -0.006, 0.006, -0.008, 0.008, -0.01, 0.01)


def _trim(sess: Session, model, altitude_m: float, mach: float) -> tuple[Failure | None, str | None]:
    """Trim at (h in m, Mach) with the engines settled, or at the nearest Mach of
    TRIM_MACH_OFFSETS that JSBSim trims (the note says so); a "trim-failed" Failure if none."""
    try:
        _trim_at(sess, model, altitude_m, mach)
        return None, None
    except RuntimeError as e:
        first = e
    for dm in TRIM_MACH_OFFSETS:
        try:
            _trim_at(sess, model, altitude_m, mach + dm)
        except RuntimeError:
            continue
        return None, (f"JSBSim's trim fails at M {mach:.3f} (a breakpoint of its tables); started trimmed at "
                      f"M {mach + dm:.3f}, the hold flies it to the profile's state")
    return trim_failure(altitude_m, mach, first), None


def _trim_at(sess: Session, model, altitude_m: float, mach: float) -> None:
    """JSBSim's full trim at (h in m, Mach), then the engines settled; RuntimeError if it fails."""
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
    except RuntimeError:
        sess.freeze(False)
        raise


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
    sess = session or loop_session(name, nominal.weight_N, pg, conditions)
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
    failure, trim_note = initial_state_failure(model, h0, m0), None
    if failure is None:
        failure, trim_note = _trim(sess, model, h0, m0)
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
    res = result(failure, rec, steps, wall_s)
    if trim_note:
        res.notes["start_trim"] = trim_note
    return res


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
    nz, load_factor_cmd, elevator_cmd = row_get   # _ROW's order
    return (t, rng, h, energy, mach, v, gam, alpha, _sum_of(thrust_lbf) * LBF_TO_N, lever,
            _sum_of(drain_pps) * PPS_TO_N_PER_S, unl_pps * PPS_TO_N_PER_S, guid.altitude_cmd_m, gamma_cmd, tau,
            math.nan if guid.mach_cmd is None else guid.mach_cmd, load_factor_cmd(), nz() * wr, elevator_cmd(),
            guid.segment, guid.cycle, fuel_N, unl_lbs * LBF_TO_N)


def _weight_ratio(w_app: ApparentWeight, h: float, v: float) -> float:
    """W / W_app at altitude h (m) and airspeed v (m/s): n measured against the apparent weight."""
    return w_app.weight_N / w_app(h, v)


def _fly(sess: Session, nodes: _Nodes, model, guid: Guidance, env: Envelope, rec: Recorder, loops: _Loops,
         burn_fuel: bool, control_every: int, rec_steps: int) -> tuple[Failure | None, int, float]:
    """The Python loop: (failure or None, JSBSim steps, wall time of the loop in s).

    Between wakes JSBSim runs alone (the fast loops are its own system); each wake is the named
    steps of `_Wake`, in order: read the state, count the fuel, check the envelope, follow the
    guidance (segment switches), check the tracking, then at their rates the control update and
    the history row, the time limit, and when to wake next.
    """
    wake = _Wake(sess, nodes, model, guid, env, rec, loops, burn_fuel, control_every, rec_steps)
    run = sess.fdm.run
    n_run = wake.first_run()
    failure = None
    wall0 = time.perf_counter()
    while True:
        for _ in range(n_run):
            run()
        wake.read_state(n_run)
        failure = wake.count_fuel() or wake.check_envelope()
        if failure is not None or wake.follow_guidance():
            break
        failure = wake.check_tracking()
        if failure is not None:
            break
        if wake.steps >= wake.next_control_step:
            wake.control()
        if wake.steps >= wake.next_row_step:
            wake.record()
        failure = wake.check_time_limit()
        if failure is not None:
            break
        n_run = wake.steps_to_next_wake()
    wall = time.perf_counter() - wall0
    if failure is not None:
        wake.add_row()
    return failure, wake.steps, wall


class _Wake:
    """One JSBSim flight's Python side: the state a wake reads, and the steps it takes.

    A wake is a few attribute reads and method calls on top of JSBSim's steps between wakes
    (`benchmarks/flight_loop.py` holds the loop at >= 90 % of bare `fdm.run()`): every property
    getter and setter is bound once here, the state is plain floats in slots, and each step
    reads only what it needs. Units: SI inside (m, m/s, s, N), JSBSim's at its nodes (ft, fps,
    lbf, lb/s, psf), converted where read.
    """

    __slots__ = (
        "guid", "env", "rec", "path", "throttle", "lever_of", "w_app", "burn_fuel", "dt_s", "control_every",
        "rec_steps", "weight_ratio_steps", "max_steps", "path_q_ref_Pa", "n_available_per_Pa",
        "mach_grid", "cl_top", "limits", "tanks", "full_tanks_lbs", "switches",
        "get_altitude_ft", "get_true_airspeed_fps", "get_ground_speed_fps", "get_mach", "get_gamma_rad",
        "get_alpha_rad", "get_qbar_psf", "get_unlagged_flow_pps", "get_unlagged_lbs", "row_getters",
        "thrust_getters", "drain_getters", "set_load_factor_cmd", "set_weight_ratio", "throttle_setters",
        "steps", "time_s", "range_m", "altitude_m", "speed_m_s", "ground_speed_m_s", "energy_m", "energy_rate_m_s",
        "mach", "alpha_rad", "gamma_rad", "fuel_N", "unlagged_flow_pps", "unlagged_lbs", "weight_ratio",
        "lever_cmd", "thrust_fraction", "thrust_fraction_of_lever", "next_control_step", "last_control_step",
        "next_row_step", "next_weight_ratio_step", "switches_booked",
    )

    def __init__(self, sess: Session, nodes: _Nodes, model, guid: Guidance, env: Envelope, rec: Recorder,
                 loops: _Loops, burn_fuel: bool, control_every: int, rec_steps: int) -> None:
        self.guid, self.env, self.rec = guid, env, rec
        self.path, self.throttle, self.lever_of, self.w_app = loops.path, loops.throttle, loops.lever, loops.w_app
        self.burn_fuel, self.dt_s, self.control_every, self.rec_steps = burn_fuel, sess.dt_s, control_every, rec_steps
        self.weight_ratio_steps = rec_steps * max(1, round(WEIGHT_RATIO_EVERY_S / (rec_steps * sess.dt_s)))
        self.max_steps = env.max_steps(sess.dt_s)
        self.path_q_ref_Pa = loops.path_q_ref_Pa
        self.n_available_per_Pa = N_AVAILABLE_CL_SHARE * model.wing_area_m2 / model.weight_N
        self.mach_grid, self.cl_top = env.mach_grid, env.cl_top
        # the common case (well inside) is one chained comparison of these
        self.limits = (env.min_altitude_m, env.max_altitude_m, env.mach_min, env.mach_max, env.alpha_lo_safe_rad,
                       env.alpha_hi_safe_rad, env.max_altitude_error_m)
        self.tanks = nodes.tanks
        self.full_tanks_lbs = sum(full for full, _, _ in nodes.tanks)
        self._bind(nodes)
        self._start(nodes.lever, loops.tau0)

    def _bind(self, nodes: _Nodes) -> None:
        get = nodes.get
        self.get_altitude_ft, self.get_true_airspeed_fps = get["position/h-sl-ft"], get["velocities/vt-fps"]
        self.get_ground_speed_fps, self.get_mach = get["velocities/vg-fps"], get["velocities/mach"]
        self.get_gamma_rad, self.get_alpha_rad = get["flight-path/gamma-rad"], get["aero/alpha-rad"]
        self.get_qbar_psf = get["aero/qbar-psf"]
        self.get_unlagged_flow_pps, self.get_unlagged_lbs = get[ls.UNLAGGED_FLOW_PPS], get[ls.UNLAGGED_LBS]
        self.row_getters = tuple(get[k] for k in _ROW)
        self.thrust_getters = nodes.thrust_lbf
        # what the tanks lose, lb/s: the engines' burn and the tanks' external drain (JSBSim's sign: into the tank)
        self.drain_getters = nodes.fuel_flow_pps + [lambda f=f: -f() for f in nodes.external_flow_pps]
        self.set_load_factor_cmd, self.set_weight_ratio = nodes.n_cmd, nodes.weight_ratio
        self.throttle_setters = nodes.throttles

    def _start(self, lever: float, thrust_fraction: float) -> None:
        """The state at the trimmed start, and the guidance's first segment entered there."""
        self.steps, self.time_s, self.range_m, self.fuel_N = 0, 0.0, 0.0, 0.0
        self.altitude_m = self.get_altitude_ft() * FT_TO_M
        self.speed_m_s = self.get_true_airspeed_fps() * FT_TO_M
        self.energy_m = self.altitude_m + self.speed_m_s * self.speed_m_s / (2 * G0_M_PER_S2)
        self.energy_rate_m_s = 0.0
        self.weight_ratio = _weight_ratio(self.w_app, self.altitude_m, self.speed_m_s)
        self.ground_speed_m_s = self.get_ground_speed_fps() * FT_TO_M
        self.unlagged_flow_pps, self.unlagged_lbs = 0.0, 0.0
        self.next_control_step, self.last_control_step = self.control_every, 0
        self.next_row_step, self.next_weight_ratio_step = self.rec_steps, self.weight_ratio_steps
        self.lever_cmd, self.thrust_fraction = lever, thrust_fraction
        self.thrust_fraction_of_lever = None     # the tau lever_cmd was mapped from (a fixed tau is mapped once)
        self.guid.start(0.0, 0.0, self.energy_m, self.altitude_m)
        self.switches = self.guid.switches       # start() makes the list; the guidance appends to it
        self.switches[0].fuel_N, self.switches[0].unlagged_fuel_N = 0.0, 0.0
        self.switches_booked = 1
        self.gamma_rad = 0.0
        self.mach, self.alpha_rad = self.get_mach(), self.get_alpha_rad()

    def first_run(self) -> int:
        """JSBSim steps before the first wake: the first control update or row."""
        return min(self.control_every, self.rec_steps)

    def read_state(self, n_run: int) -> None:
        """After `n_run` more steps: time, altitude, speeds, range (trapezoid of ground speed),
        energy and its rate over the run, Mach, alpha, gamma and the unlagged fuel count."""
        self.steps += n_run
        dt_run = n_run * self.dt_s
        self.time_s = self.steps * self.dt_s
        h = self.altitude_m = self.get_altitude_ft() * FT_TO_M
        v = self.speed_m_s = self.get_true_airspeed_fps() * FT_TO_M
        vg = self.get_ground_speed_fps() * FT_TO_M
        self.range_m += 0.5 * (vg + self.ground_speed_m_s) * dt_run
        self.ground_speed_m_s = vg
        e_prev = self.energy_m
        self.energy_m = h + v * v / (2 * G0_M_PER_S2)
        self.energy_rate_m_s = (self.energy_m - e_prev) / dt_run
        self.unlagged_flow_pps = flow = self.get_unlagged_flow_pps()
        self.unlagged_lbs = ls.unlagged_lbs(self.get_unlagged_lbs(), flow, self.steps, self.dt_s)
        self.mach, self.alpha_rad = self.get_mach(), self.get_alpha_rad()
        self.gamma_rad = self.get_gamma_rad()

    def count_fuel(self) -> Failure | None:
        """JSBSim's own fuel, from the tanks: what they lost since the last wake, topped up again;
        burning fuel, what they lost since the start ("out-of-fuel" below the reserve)."""
        if self.burn_fuel:
            left = 0.0
            for _, get, _ in self.tanks:
                left += get()
            self.fuel_N = (self.full_tanks_lbs - left) * LBF_TO_N
            return out_of_fuel(self.time_s) if left < FUEL_RESERVE_SHARE * self.full_tanks_lbs else None
        used = 0.0
        for full, get, put in self.tanks:
            used += full - get()
            put(full)
        self.fuel_N += used * LBF_TO_N
        return None

    def check_envelope(self) -> Failure | None:
        """The envelope's state checks: one chained test for the common case (NaN fails it:
        JSBSim's Mach is NaN with V), the named failure only near an edge."""
        h, mach, alpha = self.altitude_m, self.mach, self.alpha_rad
        h_floor, h_top, m_lo, m_hi, a_lo, a_hi, _ = self.limits
        if h_floor <= h <= h_top and m_lo <= mach <= m_hi and a_lo < alpha < a_hi:
            return None
        return self.env.state_failure(self.time_s, self.range_m, h, self.energy_m, mach, alpha)

    def follow_guidance(self) -> bool:
        """The guidance's update at this state; True when the flight is done (its last switch
        recorded). A switch gets the fuel counts, a fresh weight ratio, an autothrottle reset
        (holding Mach) and a history row."""
        guid = self.guid
        if guid.update(self.time_s, self.range_m, self.altitude_m, self.energy_m, self.speed_m_s):
            last = self.switches[-1]
            last.fuel_N, last.unlagged_fuel_N = self.fuel_N, self.unlagged_lbs * LBF_TO_N
            last.row = self.add_row()
            return True
        if len(self.switches) > self.switches_booked:
            unlagged_N = self.unlagged_lbs * LBF_TO_N
            for sw in self.switches[self.switches_booked:]:
                sw.fuel_N, sw.unlagged_fuel_N = self.fuel_N, unlagged_N
            self.switches_booked = len(self.switches)
            self._refresh_weight_ratio()
            if guid.mach_cmd is not None:
                self.throttle.reset(self.thrust_fraction)
            self.switches[-1].row = self.add_row()
        return False

    def check_tracking(self) -> Failure | None:
        """"altitude-error" beyond the flight's bound, else None."""
        h_cmd = self.guid.altitude_cmd_m
        if abs(self.altitude_m - h_cmd) > self.limits[6]:
            return self.env.altitude_error_failure(self.time_s, self.altitude_m, h_cmd, self.guid.segment,
                                                   self.guid.cycle)
        return None

    def control(self) -> None:
        """The path loops' load-factor command (their gains slowed with sqrt(qbar) below q_ref,
        or they outrun the airframe's pitch response: a growing 5 s oscillation at 13 km on F4PM),
        and the thrust fraction (autothrottle holding Mach, else the guidance's) as a lever."""
        guid = self.guid
        steps = self.steps
        self.next_control_step = steps + self.control_every
        qbar = self.get_qbar_psf() * PSF_TO_PA
        n_available = self.n_available_per_Pa * interp(self.mach, self.mach_grid, self.cl_top) * qbar
        scale = (qbar / self.path_q_ref_Pa) ** 0.5 if qbar < self.path_q_ref_Pa else 1.0
        self.set_load_factor_cmd(self.path.load_factor(
            guid.altitude_cmd_m, guid.gamma_ff_rad, guid.gamma_rate_ff_rad_s, guid.load_factor_ff, self.altitude_m,
            self.gamma_rad, self.speed_m_s, n_available, scale if scale > MIN_PATH_GAIN_SCALE else MIN_PATH_GAIN_SCALE))
        mach_cmd = guid.mach_cmd
        if mach_cmd is not None:
            tau = self.throttle.update(mach_cmd, self.mach, (steps - self.last_control_step) * self.dt_s)
        else:
            tau = guid.thrust_fraction_cmd
        self.thrust_fraction = tau
        self.last_control_step = steps
        if tau != self.thrust_fraction_of_lever:
            self.thrust_fraction_of_lever = tau
            new_lever = self.lever_of(tau)
            if new_lever != self.lever_cmd:
                self.lever_cmd = new_lever
                for set_throttle in self.throttle_setters:
                    set_throttle(new_lever)

    def record(self) -> None:
        """A history row, and the apparent-weight ratio refreshed at its own (slower) rate."""
        self.next_row_step += self.rec_steps
        self.add_row()
        if self.steps >= self.next_weight_ratio_step:
            self.next_weight_ratio_step += self.weight_ratio_steps
            self._refresh_weight_ratio()

    def _refresh_weight_ratio(self) -> None:
        self.weight_ratio = _weight_ratio(self.w_app, self.altitude_m, self.speed_m_s)
        self.set_weight_ratio(self.weight_ratio)

    def check_time_limit(self) -> Failure | None:
        """"time-limit" once the steps reach the flight's limit, else None."""
        if self.steps >= self.max_steps:
            return self.env.time_limit_failure(self.steps, self.dt_s, self.guid.segment, self.guid.cycle)
        return None

    def steps_to_next_wake(self) -> int:
        """Steps to the next control update or row, or fewer where the segment's end (by range at
        the ground speed, or by energy at its rate) falls before: a switch lands within a step."""
        n_run = min(self.next_control_step, self.next_row_step) - self.steps
        t_end = self.guid.time_to_end_s(self.range_m, self.energy_m, self.ground_speed_m_s, self.energy_rate_m_s)
        if t_end < n_run * self.dt_s:
            n_run = max(1, math.ceil(t_end / self.dt_s))
        return n_run

    def add_row(self) -> int:
        """One history row (`_row`) of this wake's state; its index."""
        return self.rec.add(_row(self.time_s, self.range_m, self.altitude_m, self.energy_m, self.mach, self.speed_m_s,
                                 self.gamma_rad, self.alpha_rad, self.lever_cmd, self.thrust_fraction, self.guid,
                                 self.path.gamma_cmd_rad, self.fuel_N, self.unlagged_flow_pps, self.unlagged_lbs,
                                 self.weight_ratio, self.thrust_getters, self.drain_getters, self.row_getters))
