"""Relaxation oscillations: transitions, transients (collocation), splice, profile (docs/design.md §5.4)."""
import json
import math

import numpy as np
import pytest

from aircraft.tables import load_model
from planner.methods.command_altitudes import command_altitudes
from planner.methods.relaxation import plan_relaxation, splice_cost
from planner.methods.transients import TransientSolver
from planner.methods.transitions import energy_transitions
from planner.ocp.collocation import reintegrate
from planner.profiles.profile import Profile

E_TEST = 10000.0


# one xdist worker for the module: its plan and solver fixtures are computed once
pytestmark = pytest.mark.xdist_group("relaxation")


@pytest.fixture(scope="module")
def f4pm():
    return load_model("F4PM")


@pytest.fixture(scope="module")
def cmd0(f4pm):
    return command_altitudes(f4pm, 0.0)


@pytest.fixture(scope="module")
def solver(f4pm):
    return TransientSolver(f4pm)


@pytest.fixture(scope="module")
def transient_a(solver, cmd0):
    return solver.solve_a(E_TEST, 20e3, cmd0, 0.0)


@pytest.fixture(scope="module")
def plan(f4pm, cmd0, solver):
    return plan_relaxation(f4pm, 0.0, (6000.0, 17000.0), cmd0, n_transient_energies=5, solver=solver)


def test_transition_tables_are_additive(f4pm, cmd0):
    tr = energy_transitions(f4pm, 0.0, cmd0)
    for table in (tr.coast, tr.thrust):
        e0, e1, e2 = 6543.0, 10321.0, 15876.0
        a, b, c = table.interval(e0, e1), table.interval(e1, e2), table.interval(e0, e2)
        assert a.feasible and b.feasible and c.feasible
        for k in ("range_m", "cost_N", "fuel_N", "time_s"):
            whole, parts = getattr(c, k), getattr(a, k) + getattr(b, k)
            assert abs(whole - parts) <= 1e-6 * abs(whole) + 1e-12, (table.kind, k, whole, parts)
        assert c.range_m > 0 and c.time_s > 0
    # the thrust transition costs fuel, the coast at theta = 0 (nearly idle) almost nothing
    d, b = tr.thrust.interval(8000.0, 12000.0), tr.coast.interval(8000.0, 12000.0)
    assert d.cost_N > 10 * b.cost_N


@pytest.mark.slow
def test_infeasible_transition_is_no_number():
    m = load_model("F4N")
    tr = energy_transitions(m, 0.0, command_altitudes(m, 0.0))
    bad = tr.thrust.interval(6000.0, 17000.0)
    assert not bad.feasible and math.isnan(bad.cost_N) and math.isnan(bad.range_m)
    assert "infeasible" in bad.reason
    assert np.isnan(tr.thrust.interval_arrays(np.array([6000.0]), np.array([17000.0]))["cost_N"]).all()


def test_transient_converges_and_reintegrates(f4pm, transient_a):
    s = transient_a
    assert s.converged and s.status == "Solve_Succeeded", s.status
    assert np.isfinite(s.cost_N) and s.cost_N > 0
    ri = reintegrate(f4pm, s)
    assert abs(ri.final_altitude_m - s.h_end_m) < 1.0
    assert abs(ri.final_gamma_rad) < 1e-3
    assert abs(ri.energy_balance_m) <= 1e-3 * ri.abs_excess_integral_m
    assert abs(ri.cost_N - s.cost_N) <= 1e-3 * s.cost_N


def test_mirror_c_equals_a(f4pm, solver, cmd0, transient_a):
    a = transient_a
    c = solver.solve_c_direct(E_TEST, 20e3, cmd0, 0.0, guess=a.mirrored())
    assert c.converged, c.status
    assert abs(c.cost_N - a.cost_N) <= 1e-4 * a.cost_N
    m = a.mirrored()
    # the mirror flown forward under its own (reversed) controls: it must descend from A's top to
    # A's bottom and cost what A costs, by the symmetry R -> R_f - R, gamma -> -gamma of the ODE
    ri = reintegrate(f4pm, m)
    assert abs(ri.final_altitude_m - a.h_start_m) < 1.0
    assert abs(ri.cost_N - a.cost_N) <= 1e-3 * a.cost_N
    assert np.max(np.abs(m.altitude_m - c.altitude_m)) < 20.0
    assert m.h_start_m == pytest.approx(c.h_start_m) and m.h_end_m == pytest.approx(c.h_end_m)


def test_failed_solve_is_reported_not_a_number(solver, cmd0):
    s = solver.solve_a(E_TEST, 1000.0, cmd0, 0.0)    # 1.8 km of climb in 1 km of range: impossible
    assert not s.converged
    assert s.status and s.status != "Solve_Succeeded"
    assert math.isnan(s.cost_N) and math.isnan(s.fuel_N)
    assert solver.collocation.log[-1]["status"] == s.status
    assert solver.collocation.log[-1]["cost_N"] is None


@pytest.mark.slow
def test_relaxation_not_below_chattering(plan):
    assert plan.feasible
    assert all(s.converged for s in plan.transients.sweeps)
    assert set(x["status"] for x in plan.solve_log) == {"Solve_Succeeded"}
    tr = plan.transitions
    assert plan.cost_N_per_m >= plan.chattering_min_N_per_m
    # every finite cost-map entry is above the lowest chattering cost over its energies
    cm = plan.cost_map
    e = tr.coast.energy_m
    cch = tr.chattering_cost_N_per_m()
    for i, e1 in enumerate(cm.E1_m[::5]):
        for j, de in enumerate(cm.dE_m[::5]):
            v = cm.cost_N_per_m[5 * i, 5 * j]
            if np.isfinite(v):
                sel = (e >= e1 - 10) & (e <= e1 + de + 10)
                assert v >= np.nanmin(cch[sel]) - 1e-9
    # the best pair is the minimum of the map (up to the polish)
    assert plan.cost_N_per_m <= np.nanmin(cm.cost_N_per_m) + 1e-12
    assert float(splice_cost(tr, plan.transients, plan.E1_m, plan.dE_m)) == pytest.approx(plan.cost_N_per_m)


@pytest.mark.slow
def test_transients_on_two_processes_are_the_serial_ones(f4pm, cmd0, plan):
    # the sweeps are independent: forked, they are the same solves, so the same numbers to the bit
    two = plan_relaxation(f4pm, 0.0, (6000.0, 17000.0), cmd0, n_transient_energies=5, processes=2)
    np.testing.assert_array_equal(two.transients.intercepts_N, plan.transients.intercepts_N)
    for a, b in zip(plan.transients.sweeps, two.transients.sweeps, strict=True):
        np.testing.assert_array_equal([s.cost_N for s in b.solutions], [s.cost_N for s in a.solutions])
    assert (two.E1_m, two.dE_m, two.cost_N_per_m, two.finite_cost_N_per_m) == \
        (plan.E1_m, plan.dE_m, plan.cost_N_per_m, plan.finite_cost_N_per_m)
    # every solve of the child is in the log, in the serial order
    keys = ("energy_m", "final_range_m", "iterations", "cost_N")
    assert [[e[k] for k in keys] for e in two.solve_log] == [[e[k] for k in keys] for e in plan.solve_log]


@pytest.mark.slow
def test_profile_round_trip_and_json(plan):
    p = plan.profile
    assert p is not None
    assert [s.label for s in p.segments] == ["D", "A", "B", "C"]
    q = Profile.from_json(p.to_json())
    assert q == p
    assert p.cycle_cost_N_per_m() == pytest.approx(plan.finite_cost_N_per_m, rel=1e-9)
    assert p.predicted_cost_N_per_m == plan.cost_N_per_m
    j = plan.to_json()
    json.dumps(j, allow_nan=False)
    assert set(j["best"]) >= {"E1_m", "dE_m", "cost_N_per_km"}
    assert set(j["finite_transient"]) >= {"final_range_m", "cost_N_per_km"}
    assert all({"energy_m", "zero_range_cost_N", "fit_residual_N", "converged"} <= set(t) for t in j["transients"])
