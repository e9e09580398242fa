"""The idle fuel floor in the frozen-energy NLP as an epigraph (planner.ocp.collocation,
docs/design.md §4): F4PM given a floor a third of its cruise burn, one transient solved with it
and, as the reference, the fuel of the solution's own points recomputed with numpy's exact max.
(The same transient on the smooth maximum does not converge in 3000 IPOPT iterations.)"""
from dataclasses import replace

import numpy as np
import pytest

from aircraft.tables import load_model
from planner.ocp.collocation import CollocationSolver
from planner.ocp.dynamics import FrozenEnergyPointMass

E_M, RANGE_M, H0_M, HF_M = 12000.0, 40e3, 9000.0, 11000.0


@pytest.fixture(scope="module")
def floored():
    model = load_model("F4PM")
    cruise = float(model.level_flight(10000.0, 0.85).fuel_flow_N_per_s)
    return model, replace(model, fuel_floor_N_per_s=cruise / 3.0)


def _simpson(sol, f):
    k = sol.interval_start
    dR = sol.range_m[k + 2] - sol.range_m[k]
    return float(np.sum(dR / 6.0 * (f[k] + 4.0 * f[k + 1] + f[k + 2])))


def test_the_nlp_burns_the_exact_max_of_the_rising_part_and_the_floor(floored):
    plain, model = floored
    floor = model.fuel_floor_N_per_s
    sol = CollocationSolver(model).solve(E_M, RANGE_M, H0_M, HF_M, 0.0)
    assert sol.converged
    pm = FrozenEnergyPointMass(plain, E_M, sol.altitude_m, sol.gamma_rad, sol.load_factor, sol.thrust_fraction)
    rising = np.asarray(pm.fuel_flow_N_per_s, float)
    # the transient flies on the corner itself, where the smooth maximum is w / 2 = 5e-4 of the
    # floor above the max: the 1e-6 below tells the two apart
    assert np.mean(np.abs(rising - floor) < 1e-3 * floor) > 0.5
    exact = np.maximum(rising, floor) / (np.asarray(pm.speed_m_s) * np.cos(sol.gamma_rad))
    assert sol.fuel_N == pytest.approx(_simpson(sol, exact), rel=1e-6)
    slack = sol.x_raw[-sol.altitude_m.size:]
    np.testing.assert_allclose(slack, np.maximum(rising - floor, 0.0), atol=1e-6 * floor)


def test_an_aircraft_without_a_floor_builds_the_nlp_it_always_had(floored):
    plain, _ = floored
    ocp = CollocationSolver(plain).ocp(n_intervals=80)
    assert ocp.n_slack == 0 and ocp.solver.size_in(0)[0] == ocp.n_plain
    assert plain.without_fuel_floor is plain
