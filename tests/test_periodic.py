"""planner.methods.periodic: the exact periodic optimum, on synthetic aircraft with hand-worked hulls.

The NLP needs CasADi evaluation, so the two synthetic aircraft of `synthetic_aircraft.py` (no
thrust lift, constant thrust, zero idle thrust) are given symbolic forms of the same formulas here.
Known answers (module docstring of synthetic_aircraft.py, theta = 0):
- convex: c_ss = c_ch = phi(D_min / T1); no periodic cycle can beat it (the hodograph is convex at
  every energy and level flight is the cheapest way to hold any energy rate);
- non-convex: c_ch = g0 + g1 D0 / T1 < c_ss; the chord A-B is a lower bound of any cycle (points
  off level flight only scale (r, c) by 1 / cos(gamma) away from the origin, and the maneuver
  drag D0 n^2 only adds cost), so a cycle wins with c_ch <= J < c_ss.
"""
import casadi as ca
import numpy as np
import pytest
import synthetic_aircraft as syn

from aircraft.splines import is_symbolic
from planner.methods import periodic
from planner.methods.steady_state import SteadyStatePoint


class SymbolicSynthetic(syn.SyntheticAircraft):
    """The synthetic aircraft's formulas on CasADi symbols too (no table checks symbolically)."""

    def _exp(self, x):
        return ca.exp(x) if is_symbolic(x) else np.exp(x)

    def sound_speed_m_s(self, h):
        return 0 * h + self.sound_speed_const_m_s if is_symbolic(h) else super().sound_speed_m_s(h)

    def dynamic_pressure_Pa(self, h, mach):
        if not is_symbolic(h, mach):
            return super().dynamic_pressure_Pa(h, mach)
        return 0.5 * self.rho0_kg_m3 * self._exp(-h / self.scale_height_m) * (mach * self.sound_speed_const_m_s) ** 2

    def apparent_weight_N(self, h, speed_m_s):
        return 0 * h + self.weight_N if is_symbolic(h, speed_m_s) else super().apparent_weight_N(h, speed_m_s)

    def cl_max(self, mach):
        return 0 * mach + self.cl_max_value if is_symbolic(mach) else super().cl_max(mach)

    def forces(self, h, mach, tau, n):
        if not is_symbolic(h, mach, tau, n):
            return super().forces(h, mach, tau, n)
        thrust = tau * self.thrust_mil_fn(h, mach)
        if self.drag == "constant":
            drag = self.drag_constant_N * n ** 2
        else:
            qs = self.dynamic_pressure_Pa(h, mach) * self.wing_area_m2
            drag = qs * (self.zero_lift_drag(mach) + self.k_induced * (n * self.weight_N / qs) ** 2)
        return thrust, drag, thrust - drag, 0 * h

    def fuel_flow_N_per_s(self, h, mach, tau):
        if not is_symbolic(h, mach, tau):
            return super().fuel_flow_N_per_s(h, mach, tau)
        v = mach * self.sound_speed_const_m_s
        return self.fuel_fn(h, mach, tau, v, tau * self.thrust_mil_fn(h, mach))


def _symbolic(factory) -> SymbolicSynthetic:
    ac = factory()
    return SymbolicSynthetic(**{f: getattr(ac, f) for f in ac.__dataclass_fields__})


def _steady_point(ac, energy_m, altitude_m, tau, cost):
    v = float(np.sqrt(2 * 9.80665 * (energy_m - altitude_m)))
    return SteadyStatePoint(energy_m, True, cost, altitude_m, v / 300.0, v, tau, float("nan"), float("nan"))


def test_convex_aircraft_periodic_optimum_is_steady_flight():
    ac = _symbolic(syn.convex_aircraft)
    E = 11000.0
    ans = syn.convex_answer(ac, E)
    ss = _steady_point(ac, E, ans["altitude_m"], ans["thrust_fraction"], ans["cost_N_per_m"])
    res = periodic.plan_periodic(ac, 0.0, (6e3, 17e3), _inputs(ss), periods_m=(), start_classes=("steady",),
                                 mesh_check_on=False)
    assert not res.beats_steady
    (start,) = res.starts
    assert start.converged and not start.is_cycle          # collapsed to steady flight
    # what it collapsed to is the hand-worked steady state (the NLP's own point mass, to its mesh)
    assert start.cost_N_per_m == pytest.approx(ans["cost_N_per_m"], rel=2e-4)
    assert res.to_json()["best"]["throttle_structure"] == "steady"
    assert res.cost_N_per_m == ss.cost_N_per_m


def _inputs(steady_point):
    """The starts' inputs of a synthetic aircraft: its steady point only (the steady start)."""
    return periodic.StartInputs(steady_point, None, None, None)


def _nonconvex_steady():
    """The nonconvex synthetic aircraft, its hand-worked answer and its steady point at 250 m/s."""
    ac = _symbolic(syn.nonconvex_aircraft)
    ans = syn.nonconvex_answer(ac)
    h_ss = ans["steady_altitude_m"]
    ss = _steady_point(ac, h_ss + 250.0**2 / (2 * 9.80665), h_ss, ans["steady_thrust_fraction"],
                       ans["steady_cost_N_per_m"])
    return ac, ans, ss


def test_nonconvex_aircraft_a_cycle_wins_above_the_chord():
    ac, ans, ss = _nonconvex_steady()
    res = periodic.plan_periodic(ac, 0.0, (6e3, 17e3), _inputs(ss), periods_m=(), start_classes=("steady",),
                                 mesh_check_on=True)
    assert res.beats_steady
    J = res.best.cost_N_per_m
    assert ans["chattering_cost_N_per_m"] * (1 - 1e-9) <= J < ans["steady_cost_N_per_m"] * (1 - 1e-3)
    # bang-bang between the hull's vertices: idle and full thrust on the arcs
    tau = res.best.thrust_fraction
    assert np.mean((tau < 1e-3) | (tau > 1 - 1e-3)) > 0.9
    c = res.checks
    # the re-integration (scipy DOP853 of the ODE under the solved controls) agrees with the NLP
    assert abs(c["reintegration"]["cost_rel_diff"]) < 5e-4
    assert abs(c["reintegration"]["altitude_closure_m"]) < 1.0
    assert abs(c["reintegration"]["speed_closure_m_s"]) < 0.1
    assert c["reintegration"]["ok"] and c["mesh"]["ok"]
    assert abs(c["mesh"]["cost_rel_diff"]) < 5e-4
    # the free period: H = J (the transversality condition of a free period)
    assert abs(c["minimum_principle"]["hamiltonian_minus_cost_pct"]) < 0.1


@pytest.fixture(scope="module")
def f4pm_theta_16():
    """F4PM at theta = 1.6 kg/s: every start class, from the plan's curves (no period sweep)."""
    from aircraft.tables import load_model
    from planner.methods.command_altitudes import command_altitudes_from_curve
    from planner.methods.hodograph import chattering_curve
    from planner.methods.steady_state import steady_state_curve
    from planner.theta import parse_theta

    model = load_model("F4PM")
    theta = parse_theta("1.6kg/s")
    ss = steady_state_curve(model, theta, n_energies=45)
    ch = chattering_curve(model, theta, energies_m=ss.energy_m, steady=ss.points)
    inputs = periodic.start_inputs(model, theta, (6e3, 17e3), ss.best, ch, command_altitudes_from_curve(ch))
    return ss, periodic.plan_periodic(model, theta, (6e3, 17e3), inputs, periods_m=())


@pytest.mark.slow
def test_f4pm_theta_16_a_cycle_carried_up_in_theta_still_pays(f4pm_theta_16):
    """At 1.6 kg/s every start made at the plan's own theta collapses onto the steady-state
    module's optimum (level flight over altitude at each energy); the continuation start, explored
    at 0.6 theta and carried up, arrives at a cycle that still beats it, by ~0.04 %, and passes
    every check (the gain is ~200 times what doubling the mesh moves J)."""
    ss, res = f4pm_theta_16
    own = [s for s in res.starts if s.start in periodic.START_CLASSES]
    assert [s.start for s in own] == list(periodic.START_CLASSES)
    assert all(s.converged and not s.is_cycle for s in own)
    np.testing.assert_allclose([s.cost_N_per_m for s in own], ss.best.cost_N_per_m, rtol=1e-4)
    assert res.best_start == periodic.CONTINUATION and res.beats_steady and res.checks_passed
    gain = 1 - res.best.cost_N_per_m / ss.best.cost_N_per_m
    assert 2e-4 < gain < 1e-3
    assert gain > 50 * abs(res.checks["mesh"]["cost_rel_diff"])


def test_global_bound_from_the_chattering_grid_hulls_is_the_bound_of_every_grid_point():
    """The bound reuses each energy's grid lower-hull vertices and polishes in a window round its
    vertices; brute force (every grid point, the fine grid everywhere) must give the same hull."""
    from planner.methods import hodograph

    ac = syn.nonconvex_aircraft()
    e = np.linspace(9200.0, 14000.0, 13)
    ch = hodograph.chattering_curve(ac, 0.0, energies_m=e, n_alt=41, n_tau=11)
    fast = hodograph.global_relaxed_bound(ac, 0.0, e, n_alt=41, n_tau=11, chattering=ch)
    assert ch.grid_hull_points is not None and ch.grid_hull_points[0].size < 13 * 41 * 11 / 10
    brute_curve = hodograph.ChatteringCurve(**{**ch.__dict__, "grid_hull_points": None})
    window = hodograph.GLOBAL_FINE_WINDOW
    try:
        hodograph.GLOBAL_FINE_WINDOW = 10**6
        brute = hodograph.global_relaxed_bound(ac, 0.0, e, n_alt=41, n_tau=11, chattering=brute_curve)
    finally:
        hodograph.GLOBAL_FINE_WINDOW = window
    assert fast.cost_N_per_m == pytest.approx(brute.cost_N_per_m, rel=1e-12)
    assert fast.thrust_share == pytest.approx(brute.thrust_share, rel=1e-12)
    for f, b in ((fast.coast, brute.coast), (fast.thrust, brute.thrust)):    # (r, c) of the vertices
        # (this aircraft's vertices repeat at every energy, so which energy holds them is a tie)
        assert (f.energy_rate_m_per_m, f.cost_N_per_m) == pytest.approx((b.energy_rate_m_per_m, b.cost_N_per_m),
                                                                        rel=1e-12)
    # and the hand-worked chord of this aircraft bounds it from above (mixing energies can only help)
    assert fast.cost_N_per_m <= syn.nonconvex_answer(ac)["chattering_cost_N_per_m"] * (1 + 1e-9)


def test_thrust_arcs_counted_cyclically():
    """A thrust arc that wraps around the period's end is one arc, not two."""
    from types import SimpleNamespace

    from planner.methods.periodic import thrust_arcs
    tau = np.array([1.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0])   # arcs: [0-1 + 7-8 wrapped], [4]
    assert thrust_arcs(SimpleNamespace(thrust_fraction=tau)) == 2
    assert thrust_arcs(SimpleNamespace(thrust_fraction=np.zeros(5))) == 0
    assert thrust_arcs(SimpleNamespace(thrust_fraction=np.ones(5))) == 0


@pytest.mark.slow
def test_the_best_cycle_found_in_another_process_gives_the_same_plan():
    # planner.plan finds the best cycle (best_periodic) in the process beside the relaxation and
    # checks it (checked_periodic) in the main one, with a solver of its own: handed over by
    # pickle, the outcome is the plan found in one go, start by start and number for number
    import pickle

    ac, _, ss = _nonconvex_steady()
    kw = dict(start_classes=("steady", "relaxation"), mesh_check_on=False)
    plain = periodic.plan_periodic(ac, 0.0, (6e3, 17e3), _inputs(ss), periods_m=(40e3,), **kw)
    found = periodic.best_periodic(ac, 0.0, (6e3, 17e3), _inputs(ss), **kw)
    handed = pickle.loads(pickle.dumps(found))
    later = periodic.checked_periodic(ac, 0.0, _inputs(ss), handed, periodic.PeriodicSolver(ac, (6e3, 17e3)),
                                      periods_m=(40e3,), mesh_check_on=False)
    assert [s.cost_N_per_m for s in later.starts] == [s.cost_N_per_m for s in plain.starts]
    assert later.notes == plain.notes and any("start relaxation" in n for n in later.notes)
    assert later.best.cost_N_per_m == plain.best.cost_N_per_m
    assert [p.cost_N_per_m for p in later.sweep] == [p.cost_N_per_m for p in plain.sweep]
    assert later.checks == plain.checks


def _trapezoid_reference(ac, theta, guess, n_intervals=240):
    """An independent solve of the periodic problem on `ac` (SyntheticAircraft fields, flat earth,
    no thrust lift): the point-mass equations written out here, trapezoidal collocation on a
    uniform mesh in CasADi Opti, gamma(0) = 0, period free, started from `guess` (a cycle, turned
    to its lowest node). Returns (J in N/m, period in m, tau and Mach at the nodes)."""
    g0, W, S, a = 9.80665, ac.weight_N, ac.wing_area_m2, ac.sound_speed_const_m_s
    p = syn.DRAG_RISE
    r = np.asarray(guess.range_m) / guess.period_m
    i = int(np.argmin(guess.altitude_m))
    s = np.linspace(0.0, 1.0, n_intervals + 1)
    shifted = (r - r[i]) % 1.0
    order = np.argsort(shifted, kind="stable")

    def resample(y):
        return np.interp(s, np.append(shifted[order], 1.0), np.append(np.asarray(y)[order], np.asarray(y)[i]))
    opti = ca.Opti()
    h, V, gam = (opti.variable(n_intervals + 1) for _ in range(3))
    n, tau = opti.variable(n_intervals + 1), opti.variable(n_intervals + 1)
    P = opti.variable()
    rho = ac.rho0_kg_m3 * ca.exp(-h / ac.scale_height_m)
    mach = V / a
    q = 0.5 * rho * V**2
    cd0 = p["cd0"] + p["dcd0"] * 0.5 * (1 + ca.tanh((mach - p["mach_dd"]) / p["width"]))
    drag = q * S * (cd0 + p["k"] * (n * W / (q * S))**2)
    thrust = tau * p["T0"] * ca.exp(-p["lapse"] * h / 8000.0)
    cg = ca.cos(gam)
    rates = [ca.tan(gam), g0 * ((thrust - drag) / W - ca.sin(gam)) / (V * cg), g0 / V**2 * (n / cg - 1)]
    cost = (thrust / p["isp_s"] + theta) / (V * cg)
    dR = P / n_intervals
    for x, f in zip((h, V, gam), rates, strict=True):
        opti.subject_to(x[1:] - x[:-1] == 0.5 * dR * (f[1:] + f[:-1]))
    opti.subject_to([h[-1] == h[0], V[-1] == V[0], gam[-1] == gam[0], gam[0] == 0])
    opti.subject_to(opti.bounded(0, tau, 1))
    opti.subject_to(opti.bounded(-0.5, n, 3.0))
    opti.subject_to(opti.bounded(5e3, P, 500e3))
    J = ca.sum1(0.5 * dR * (cost[1:] + cost[:-1])) / P
    opti.minimize(J * 1e2)
    for x, y in ((h, guess.altitude_m), (V, guess.speed_m_s), (gam, guess.gamma_rad), (n, guess.load_factor),
                 (tau, guess.thrust_fraction)):
        opti.set_initial(x, resample(y))
    opti.set_initial(P, guess.period_m)
    # from a converged cycle: a small barrier and no push off the bounds, or the interior point
    # re-centres the bang-bang throttle and the cycle collapses to steady flight
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes", "tol": 1e-9, "max_iter": 1000,
                                                 "mu_init": 1e-5, "bound_push": 1e-8, "bound_frac": 1e-8,
                                                 "acceptable_iter": 0})
    sol = opti.solve()           # raises on a failed solve: the reference must converge
    assert sol.stats()["return_status"] == "Solve_Succeeded", sol.stats()["return_status"]
    return float(sol.value(J)), float(sol.value(P)), np.asarray(sol.value(tau)), np.asarray(sol.value(mach))


def test_drag_rise_aircraft_cycle_has_a_singular_arc_that_an_independent_solve_confirms():
    """A closed-form aircraft with F4PM's physics (Mach drag rise, thrust lapse, fuel = T / Isp):
    its periodic optimum at theta = 0 beats steady flight with a partial-throttle (singular) arc
    climbing just below the drag rise. An independent solve (the equations written out in
    `_trapezoid_reference`, another transcription) confirms the cost and the arc."""
    from planner.methods.steady_state import steady_state_curve

    ac = _symbolic(syn.drag_rise_aircraft)
    ss = steady_state_curve(ac, 0.0, energy_range_m=(11e3, 16e3), n_energies=21)
    res = periodic.plan_periodic(ac, 0.0, (6e3, 17e3), _inputs(ss.best), periods_m=(), start_classes=("steady",))
    assert res.beats_steady and res.checks_passed, (res.failed_checks, res.best_attempts)
    b = res.best
    arcs = res.to_json()["best"]["throttle_arcs"].split("-")
    assert "singular" in arcs and "thrust" in arcs and "coast" in arcs
    partial = (b.thrust_fraction > 0.02) & (b.thrust_fraction < 0.98)
    J_ref, P_ref, tau_ref, mach_ref = _trapezoid_reference(ac, 0.0, b)
    # the same cycle: cost within 0.02 % (the gain over steady flight is ~0.4 %), period within 2 %
    assert J_ref == pytest.approx(b.cost_N_per_m, rel=2e-4)
    assert P_ref == pytest.approx(b.period_m, rel=0.02)
    assert b.cost_N_per_m < ss.best.cost_N_per_m * (1 - 2e-3)
    # its singular arc: partial throttle over a stretch of the period, at the same throttle and
    # just below the drag rise (M_dd 0.93), in both solves
    ref_partial = (tau_ref > 0.02) & (tau_ref < 0.98)
    assert ref_partial.mean() > 0.15
    assert np.mean(tau_ref[ref_partial]) == pytest.approx(np.mean(b.thrust_fraction[partial]), abs=0.05)
    for m in (mach_ref[ref_partial], b.mach[partial]):
        assert 0.84 < m.min() and m.max() < syn.DRAG_RISE["mach_dd"]


# the independent prototype of issue 32 (the same point-mass problem, many start families, 400 to 800
# intervals, free period): F4PM at theta 0 and 12.5 N/s
PROTOTYPE_N_PER_KM = {0.0: 39.9736, 12.5: 90.658}


@pytest.fixture(scope="module")
def f4pm_theta_12_5():
    """F4PM at theta = 12.5 N/s: the periodic method from its own starts (no period sweep)."""
    from aircraft.tables import load_model
    from planner.methods.command_altitudes import command_altitudes_from_curve
    from planner.methods.hodograph import chattering_curve
    from planner.methods.steady_state import steady_state_curve

    model = load_model("F4PM")
    ss = steady_state_curve(model, 12.5, n_energies=45)
    ch = chattering_curve(model, 12.5, energies_m=ss.energy_m, steady=ss.points)
    inputs = periodic.start_inputs(model, 12.5, (6e3, 17e3), ss.best, ch, command_altitudes_from_curve(ch))
    return ss, periodic.plan_periodic(model, 12.5, (6e3, 17e3), inputs, periods_m=())


@pytest.mark.slow
def test_f4pm_theta_12_5_a_cycle_with_a_singular_arc_beats_steady(f4pm_theta_12_5):
    ss, res = f4pm_theta_12_5
    assert res.beats_steady and res.checks_passed, (res.failed_checks, res.best_attempts)
    J = res.best.cost_N_per_m * 1e3
    # against the steady-state module's own optimum (level flight over altitude at each energy)
    assert J < ss.best.cost_N_per_km * (1 - 5e-3)
    assert J == pytest.approx(PROTOTYPE_N_PER_KM[12.5], rel=1e-4)
    # full, then a long partial arc (the prototype: tau ~ 0.63 over 28 % of the period), then idle
    best = res.to_json()["best"]
    arcs = list(zip(best["throttle_arcs"].split("-"), best["arc_shares"], strict=True))
    assert {k for k, _ in arcs} == {"thrust", "singular", "coast"}
    longest = max(range(len(arcs)), key=lambda i: arcs[i][1] if arcs[i][0] == "singular" else -1.0)
    assert 0.2 < arcs[longest][1] < 0.35
    start = sum(share for _, share in arcs[:longest])
    s = res.best.range_m / res.best.period_m
    on_arc = (s > start) & (s < start + arcs[longest][1])
    assert 0.55 < float(np.mean(res.best.thrust_fraction[on_arc])) < 0.7
    assert abs(res.checks["reintegration"]["altitude_closure_m"]) < 5.0


@pytest.mark.slow
def test_f4pm_theta_0_the_same_answer_with_or_without_the_other_methods():
    """`plan --methods periodic` and a plan of every method give the same periodic optimum: its
    starts are made of the plan's curves only."""
    from aircraft.tables import load_model
    from planner.plan import METHODS, PlanRequest, compute_plan

    model = load_model("F4PM")
    alone = compute_plan(model, PlanRequest(theta_N_per_s=0.0, methods=("periodic",)), processes=2).periodic
    every = compute_plan(model, PlanRequest(theta_N_per_s=0.0, methods=METHODS), processes=2).periodic
    assert alone.checks_passed and every.checks_passed
    assert alone.best.cost_N_per_m == every.best.cost_N_per_m
    assert alone.best.period_m == every.best.period_m
    assert alone.best.cost_N_per_m * 1e3 == pytest.approx(PROTOTYPE_N_PER_KM[0.0], rel=1e-4)
