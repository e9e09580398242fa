"""The JSBSim loop system (sim_validation/flight/loop_system.py) against an independent Python reference,
step by step, and the session changes that load it (weight, conditions, order in the FCS).

Run from /work/main: `.venv/bin/python -m pytest -q tests/test_loop_system.py`.
"""
from __future__ import annotations

import math

import pytest

from aircraft.registry import AIRCRAFT_NAMES, facts
from aircraft.session import AircraftChanges, AircraftFiles, Session
from aircraft.tables import load_model
from aircraft.units import FT_TO_M, LBF_TO_N, PSF_TO_PA
from sim_validation.flight import loop_system as ls
from sim_validation.flight.conditions import FlightConditions
from sim_validation.flight.jsbsim_runner import N_SLEW_PER_S, loop_session
from sim_validation.flight.unlagged_fuel import UnlaggedFuel

POINTS = {"F4PM": (8850.0, 0.80), "F4N": (13450.0, 0.8925)}


class ReferencePitchLoop:
    """The load-factor loop of the module docstring, written from it (not from the XML): rate-
    limited command, PI on s (n_s - n) with pitch-rate damping, clipped to [-1 - trim, 1 - trim],
    the integral held while the previous command sits on a limit that the error pushes into."""

    def __init__(self, gains, trim: float, dt: float, slew: float) -> None:
        self.g, self.dt, self.slew = gains, dt, slew
        self.lo, self.hi = -1.0 - trim, 1.0 - trim
        self.n_s = None
        self.total = 0.0
        self.u = 0.0

    def step(self, n_cmd: float, nz_w: float, q: float, s: float) -> float:
        if self.n_s is None:
            self.n_s = n_cmd
        else:
            dn = self.slew * self.dt
            self.n_s += min(max(n_cmd - self.n_s, -dn), dn)
        e = self.n_s - nz_w
        g = self.g
        pushes = (self.u >= self.hi and e < 0) or (self.u <= self.lo and e > 0)
        if not pushes:
            self.total += -g.ki_n * s * e * self.dt
        self.u = min(max(-g.kp_n * s * e + self.total + g.kq * s * q, self.lo), self.hi)
        return self.u


def _trimmed(name: str) -> Session:
    model = load_model(name)
    h, m = POINTS[name]
    sess = loop_session(name, model.weight_N, facts(name).pitch_gains)
    lf = model.level_flight(h, m)
    sess.set_ic(h, m, alpha_rad=float(lf.alpha_rad), lever=float(lf.lever))
    sess.trim()
    return sess


@pytest.mark.parametrize("name", AIRCRAFT_NAMES)
def test_pitch_loop_matches_reference_step_by_step(name):
    """Free flight with load-factor command steps (slew, P, I, damping), then a frozen airframe
    whose error never closes (the command saturates, the integral holds, then unwinds)."""
    sess = _trimmed(name)
    f, g = sess.fdm, facts(name).pitch_gains
    wr = 1.0007
    ls.engage(sess, wr)
    k = ls.FAST_LOOPS_EVERY_STEPS
    ref = ReferencePitchLoop(g, f["fcs/pitch-trim-cmd-norm"], k * sess.dt_s, N_SLEW_PER_S)
    q_ref_psf = g.q_ref_Pa / PSF_TO_PA
    qbars, saturated, held, engaged_steps = [], 0, 0, 0
    plan = [(1.0, 240), (1.4, 240), (0.7, 240), (1.0, 120), ("freeze", 0), (2.5, 1200), (-0.5, 1200)]
    for n_cmd, steps in plan:
        if n_cmd == "freeze":
            sess.freeze(True)
            continue
        f[ls.N_CMD] = n_cmd
        for _ in range(steps):
            # what the system reads in this step: FGAuxiliary's Nz and qbar of the previous step
            # (it runs after the systems), the states Propagate (run first) has just advanced
            nz_w = f["accelerations/Nz"] * wr
            qbars.append(f["aero/qbar-psf"])
            f.run()
            engaged_steps += 1
            q = f["velocities/q-rad_sec"]
            s = f[ls.SCHEDULE]
            # the schedule runs every SCHEDULE_EVERY_STEPS steps: it is the clip of one of them
            assert any(s == min(max(q_ref_psf / qb, g.s_min), g.s_max) for qb in qbars[-ls.SCHEDULE_EVERY_STEPS:])
            assert (f[ls.KP], f[ls.KI], f[ls.KD]) == (-g.kp_n * s, -g.ki_n * s, g.kq * s)
            # the loops run on the k-th engaged step and every k-th after; between, u holds
            want = ref.step(n_cmd, nz_w, q, s) if engaged_steps % k == 0 else ref.u
            assert f[ls.ELEVATOR] == pytest.approx(want, abs=1e-12)
            assert f["fcs/elevator-cmd-norm"] == f[ls.ELEVATOR]
            assert f[ls.N_SLEWED] == pytest.approx(ref.n_s if ref.n_s is not None else 0.0, abs=1e-12)
            saturated += want in (ref.lo, ref.hi)
            held += f[ls.HOLD] == 1.0
    sess.freeze(False)
    assert saturated > 100 and held > 100     # the anti-windup was exercised
    assert ref.lo < ref.u < ref.hi            # and it unwound off the limit afterwards


@pytest.mark.parametrize("name", AIRCRAFT_NAMES)
def test_wings_leveller_at_the_loops_rate(name):
    sess = _trimmed(name)
    f, g = sess.fdm, facts(name).pitch_gains
    ls.engage(sess, 1.0)
    f["ic/phi-deg"] = 0.0
    k = ls.FAST_LOOPS_EVERY_STEPS
    want = f[ls.AILERON]
    for i in range(1, 601):
        f.run()
        phi, p = f["attitude/phi-rad"], f["velocities/p-rad_sec"]   # the states of this step (Propagate runs first)
        if i % k == 0:
            want = -(g.k_phi * phi + g.k_p * p)
        assert f[ls.AILERON] == pytest.approx(want, abs=1e-15)
        if i >= k:   # from the loops' first run on, they hold the aileron
            assert f["fcs/aileron-cmd-norm"] == f[ls.AILERON]


@pytest.mark.parametrize("name", AIRCRAFT_NAMES)
def test_unlagged_fuel_is_the_per_step_integral_at_any_step(name):
    """`loop_system.unlagged_lbs` read at every step, against the Python law's flow times the step
    summed over every step (shifted by one: the loops, like F4PM's drain, see the thrust of the
    previous step), through a lever step down to 30 % and back up. A rectangle per run of the
    loops weights each step's change of the flow by 0, 1 or 2 instead of 1, and a read between
    runs misses at most k steps' changes: the gap is at most dt times (the flow's total variation
    + k times its largest step)."""
    sess = _trimmed(name)
    ls.engage(sess, 1.0)
    unlagged = UnlaggedFuel(sess)
    f, dt, k = sess.fdm, sess.dt_s, ls.FAST_LOOPS_EVERY_STEPS
    lever = sess["fcs/throttle-cmd-norm[0]"]
    flows, per_step, steps, worst = [unlagged.pps()], 0.0, 0, 0.0
    for lv, n in ((lever, 241), (0.3 * lever, 601), (lever, 601)):
        for i in range(sess.n_engines):
            sess[f"fcs/throttle-cmd-norm[{i}]"] = lv
        for _ in range(n):
            sess.run()
            steps += 1
            per_step += flows[-1] * dt
            flows.append(unlagged.pps())
            got = ls.unlagged_lbs(f[ls.UNLAGGED_LBS], f[ls.UNLAGGED_FLOW_PPS], steps, dt)
            if steps < k:      # before the loops' first run: nothing counted yet (a constant offset)
                assert got == 0.0
                continue
            last_run = flows[-1 - steps % k - 1]            # the flow the loops' last run saw
            assert f[ls.UNLAGGED_FLOW_PPS] == pytest.approx(last_run, rel=1e-9)
            worst = max(worst, abs(got - per_step) / (dt * (variation(flows) + k * max_step(flows))))
    assert max(flows) > 1.3 * min(flows)                 # the flow moved
    assert worst <= 1.0
    assert f[ls.UNLAGGED_LBS] > 0.9 * per_step           # and the integral is the fuel, not a rounding


def max_step(flows: list[float]) -> float:
    """The largest change of the flow from one step to the next (lb/s)."""
    return max(abs(b - a) for a, b in zip(flows[:-1], flows[1:], strict=True))


def variation(flows: list[float]) -> float:
    """The total variation of the flow over the steps (lb/s)."""
    return sum(abs(b - a) for a, b in zip(flows[:-1], flows[1:], strict=True))


def test_a_session_flies_its_loops_once():
    sess = _trimmed("F4PM")
    ls.engage(sess, 1.0)
    with pytest.raises(ls.LoopsAlreadyFlown):
        ls.engage(sess, 1.0)


def test_loops_off_until_engaged():
    """Set-up, trim and engine settling run without the loops: the elevator stays where the trim
    and set_ic put it, the integrals at 0."""
    sess = _trimmed("F4PM")
    f = sess.fdm
    for _ in range(240):
        f.run()
    assert f["fcs/elevator-cmd-norm"] == 0.0 and f[ls.ELEVATOR] == 0.0 and f[ls.AILERON] == 0.0


def test_system_runs_before_the_aircraft_fcs():
    """The loop system is put before the aircraft's own <system>/<flight_control> elements (outside
    comments), so JSBSim runs it first in each step; with no such element it closes the file."""
    files = AircraftFiles.find("F4N")
    text = AircraftChanges(systems=('<system name="x"/>',)).apply(files.aircraft_xml.read_text(), files.aircraft_xml)
    assert text.index('<system name="x"/>') < text.index('<system file="holdback"/>') < text.index("<flight_control")
    plain = '<fdm_config>\n <!-- <system file="a"/> -->\n <propulsion/>\n</fdm_config>'
    out = AircraftChanges(systems=('<system name="x"/>',)).apply(plain, files.aircraft_xml)
    assert out.index("<!-- <system") < out.index('<system name="x"/>') < out.index("</fdm_config>")


@pytest.mark.parametrize("name", AIRCRAFT_NAMES)
def test_conditions_apply_with_the_loop_system(name):
    """Weight, ISA offset and wind reach JSBSim in a session that also carries the loop system."""
    model = load_model(name)
    cond = FlightConditions(weight_factor=1.06, isa_offset_K=12.0, tailwind_m_s=-25.0)
    sess = loop_session(name, model.weight_N, facts(name).pitch_gains, cond)
    plain = Session(name)
    h, m = POINTS[name]
    for s in (sess, plain):
        s.set_ic(h, m)
    assert sess.fdm.get_property_manager().hasNode(ls.ENGAGED)
    assert sess["inertia/weight-lbs"] * LBF_TO_N == pytest.approx(1.06 * plain["inertia/weight-lbs"] * LBF_TO_N,
                                                                   rel=1e-9)
    assert sess["atmosphere/delta-T"] == pytest.approx(12.0 * 1.8)
    assert sess["atmosphere/T-R"] - plain["atmosphere/T-R"] == pytest.approx(12.0 * 1.8, abs=1e-6)
    # the steady headwind along the heading: ground speed = airspeed - 25 m/s
    assert (sess["velocities/vt-fps"] - sess["velocities/vg-fps"]) * FT_TO_M == pytest.approx(25.0, abs=0.05)
    assert math.isclose(sess["velocities/mach"], m, rel_tol=1e-6)
