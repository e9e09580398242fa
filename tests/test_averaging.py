"""Averaging oscillations at frozen energy (planner.methods.averaging on planner.ocp.collocation).

F4PM at theta = 0 and E = 6 km (the largest chattering gain, 23.8 %): one sweep shared by the tests.
"""
import json
import math

import numpy as np
import pytest

from aircraft.tables import TABLES_DIR

# one xdist worker for the module: its sweep fixture is computed once, not once per worker
pytestmark = [pytest.mark.skipif(not (TABLES_DIR / "F4PM.npz").is_file(), reason="F4PM tables missing"),
              pytest.mark.xdist_group("averaging")]

E_M = 6000.0
SOLVER_TOL_N_PER_M = 1e-6      # 1e-3 N/km: what "does not increase within solver tolerance" allows


@pytest.fixture(scope="module")
def f4pm():
    from aircraft.tables import load_model
    return load_model("F4PM")


@pytest.fixture(scope="module")
def solver(f4pm):
    from planner.methods.averaging import AveragingSolver
    return AveragingSolver(f4pm)


@pytest.fixture(scope="module")
def result(f4pm, solver):
    from planner.methods.averaging import plan_averaging
    return plan_averaging(f4pm, 0.0, energy_m=E_M, solver=solver)


def test_one_wave_converges_reintegrates_and_lies_between_the_bounds(f4pm, solver):
    """The fast tier's averaging check (the sweep's tests are slow): one 40 km wave at E = 6 km
    converges, the re-integrated ODE closes it, keeps its balance and gives its cost, and the cost
    lies between the hodograph's chattering bound and its steady state (both without collocation)."""
    from planner.methods.averaging import plan_averaging
    res = plan_averaging(f4pm, 0.0, energy_m=E_M, wavelengths_m=(40e3,), solver=solver)
    (w,) = res.wavelengths
    assert w.converged, w.status
    _assert_reintegrates(f4pm, w)
    assert res.chattering_cost_N_per_m * (1 - 1e-6) <= w.cost_N_per_m <= res.steady_cost_N_per_m * (1 + 1e-6)


@pytest.mark.slow
def test_all_converged(result):
    assert len(result.wavelengths) >= 8
    bad = [(w.wavelength_m, w.status) for w in result.wavelengths if not w.converged]
    assert not bad, bad


@pytest.mark.slow
def test_cost_monotone_and_above_chattering(result):
    j = np.array([w.cost_N_per_m for w in result.wavelengths])
    assert np.all(np.diff(j) <= SOLVER_TOL_N_PER_M), j * 1e3
    c_ch, c_ss = result.chattering_cost_N_per_m, result.steady_cost_N_per_m
    assert np.all(j >= c_ch * (1 - 1e-6)), (j * 1e3, c_ch * 1e3)
    assert np.all(j <= c_ss * (1 + 1e-6))
    assert j[-1] <= c_ch * 1.01, f"longest wavelength {j[-1] * 1e3:.3f} N/km vs c_ch {c_ch * 1e3:.3f}"


@pytest.mark.slow
def test_dwell_at_chattering_altitudes(result):
    w = result.wavelengths[-1]
    assert w.share_near_h_c0 + w.share_near_h_c1 > 0.8
    # shares approach the hull's split: thrust share at B
    assert abs(w.share_near_h_c1 - result.chattering.thrust_share) < 0.05


@pytest.mark.slow
def test_hamiltonian_consistent(result):
    """mu -> lambda_E of the hull; H < J; H - J = R_f dJ/dR_f across the sweep; H -> J at long waves."""
    for w in result.wavelengths[3:]:       # from 40 km on: the oscillation reaches the hull's altitudes
        assert w.hamiltonian.mu == pytest.approx(result.chattering.lambda_E, rel=0.05)
        assert w.hamiltonian.mean_N_per_m < w.cost_N_per_m
        fd = w.wavelength_m * w.dJ_dR_finite_difference
        assert (w.hamiltonian.mean_N_per_m - w.cost_N_per_m) == pytest.approx(fd, rel=0.5, abs=2e-4)
    gaps = [abs(w.free_wavelength_gap) for w in result.wavelengths[2:]]
    assert gaps[-1] < 0.01 and gaps[-1] == min(gaps)
    assert result.free_wavelength()["holds"] is False


@pytest.mark.slow
def test_hamiltonian_spread(result):
    """H is constant along an optimal arc of this autonomous problem: <= 1 % of its mean."""
    for w in result.wavelengths:
        assert w.hamiltonian.spread_pct <= 1.0, (w.wavelength_m, w.hamiltonian.spread_pct)


@pytest.mark.slow
def test_throttle_minimum_principle(result):
    """The thrust-coast-thrust structure the phase mesh imposes is the optimal one: at every midpoint
    the solved tau minimises H over tau in [0, 1] (costates from the multipliers), the switching
    function is < 0 on the thrust phases and > 0 on the coast, and it vanishes at the switches
    (linear interpolation between the midpoints either side puts its zero within a quarter of
    the adjacent interval of the phase boundary)."""
    for w in result.wavelengths:
        H, sol = w.hamiltonian, w.solution
        assert w.minimum_principle_ok and w.structure == "thrust-coast-thrust", (w.wavelength_m, w.attempts)
        assert H.tau_violation_pct <= 0.01, (w.wavelength_m, H.tau_violation_pct)
        mid = sol.interval_start + 1
        thrust = sol.thrust_fraction[mid] > 0.5
        assert thrust.sum() > 0 and (~thrust).sum() > 0
        assert np.all(H.switching_N_per_m[thrust] < 0) and np.all(H.switching_N_per_m[~thrust] > 0), w.wavelength_m
        for r_sw in sol.switch_ranges_m:
            j = int(np.searchsorted(H.range_m, r_sw))
            r0, r1 = H.range_m[j - 1], H.range_m[j]
            s0, s1 = H.switching_N_per_m[j - 1], H.switching_N_per_m[j]
            zero = r0 - s0 * (r1 - r0) / (s1 - s0)
            assert abs(zero - r_sw) <= 0.25 * (r1 - r0), (w.wavelength_m, zero, r_sw)


@pytest.mark.slow
def test_mesh_converged(f4pm, result, solver):
    """Doubling the mesh at 40 km moves the cost by < 1e-4 of itself and keeps H flat."""
    w40 = next(w for w in result.wavelengths if w.wavelength_m == 40e3)
    fine = solver.solve(result.chattering, 40e3, 0.0, w40.solution, n_intervals=2 * w40.n_intervals)
    assert fine.converged and fine.n_intervals > w40.n_intervals
    assert fine.cost_N_per_m == pytest.approx(w40.cost_N_per_m, rel=1e-4)
    assert fine.hamiltonian.spread_pct <= 1.0


@pytest.mark.slow
def test_profile_steps_at_switches(f4pm, result):
    """The flown table increases strictly and the throttle steps at the planned switches."""
    from planner.methods.averaging import averaging_profile
    w = result.wavelengths[3]
    seg = averaging_profile(f4pm, result, w.wavelength_m).segments[0]
    r = np.array(seg.range_table_m)
    assert np.all(np.diff(r) > 0)
    tau = np.array(seg.thrust_fraction_track)
    steps = np.nonzero(np.abs(np.diff(tau)) > 0.5)[0]
    assert len(steps) == 2
    np.testing.assert_allclose(r[steps], w.solution.switch_ranges_m, atol=0.02)


@pytest.mark.slow
@pytest.mark.parametrize("index", [0, 2, 4, 7])
def test_reintegration(f4pm, result, index):
    _assert_reintegrates(f4pm, result.wavelengths[index])


def _assert_reintegrates(f4pm, w):
    """The wave re-integrated by the ODE closes (altitude, gamma), keeps its energy balance and
    gives the collocation's cost."""
    from planner.methods.averaging import check_solution
    c = check_solution(f4pm, w)
    assert abs(c["altitude_closure_m"]) <= 1.0, c
    assert abs(c["gamma_closure_rad"]) <= 1e-3, c
    assert c["balance_ratio"] <= 1e-3, c
    assert c["reintegrated_cost_N_per_km"] == pytest.approx(c["collocation_cost_N_per_km"], rel=1e-3)


@pytest.mark.slow
def test_failed_solve_reported(f4pm, result):
    from planner.methods.averaging import AveragingSolver
    s = AveragingSolver(f4pm, ipopt_options={"max_iter": 2})
    w = s.solve(result.chattering, 20e3, 0.0, None)
    assert not w.converged
    assert "Maximum_Iterations_Exceeded" in w.status
    assert math.isnan(w.cost_N_per_m)
    d = w.to_json()
    assert d["converged"] is False and d["cost_N_per_km"] is None and d["hamiltonian_N_per_km"] is None
    assert d["status"] == w.status


@pytest.mark.slow
def test_json(result):
    d = result.to_json()
    text = json.dumps(d, allow_nan=False)
    back = json.loads(text)
    assert back["energy_m"] == E_M
    keys = {"wavelength_m", "cost_N_per_km", "hamiltonian_N_per_km", "hamiltonian_spread_pct", "converged",
            "status", "share_near_h_c0", "share_near_h_c1", "tau_minimum_principle_violation_pct",
            "minimum_principle_ok", "structure", "switch_ranges_m", "attempts"}
    assert all(keys <= set(w) for w in back["wavelengths"])
    assert back["chattering_cost_N_per_km"] < back["steady_cost_N_per_km"]


@pytest.mark.slow
def test_profile_round_trip(f4pm, result, tmp_path):
    from planner.methods.averaging import averaging_profile
    from planner.profiles.profile import Profile
    w = result.wavelengths[3]
    p = averaging_profile(f4pm, result, w.wavelength_m, cycles=4)
    assert p.cycles_default == 4 and p.method == "averaging" and len(p.segments) == 1
    seg = p.segments[0]
    assert seg.law == "track" and seg.end.range_m == w.wavelength_m
    assert p.predicted_cost_N_per_m == pytest.approx(w.cost_N_per_m)
    assert p.cycle_cost_N_per_m() == pytest.approx(w.cost_N_per_m, rel=1e-9)
    back = Profile.from_json(p.to_json())
    assert back == p
    p.save(tmp_path / "avg.json")
    assert Profile.load(tmp_path / "avg.json") == p


@pytest.mark.slow
def test_figures(result, tmp_path):
    from planner.plots.averaging_figures import averaging_figures
    out = averaging_figures(result, tmp_path)
    for path in out.values():
        assert path.is_file() and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
