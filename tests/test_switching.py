"""planner.switching: switching structures and their repair from a switching function (synthetic
solutions: the cases the real sweeps rarely produce)."""
import numpy as np
import pytest

from planner.collocation import CollocationSolution, Phase
from planner.switching import COAST, THRUST, Structure, from_guess, phases, refine


def _solution(kinds, shares, n_per_phase=10, tau=None):
    """A CollocationSolution skeleton on the phase points of `kinds` / `shares` (range 1000 m)."""
    ph = [Phase(n_per_phase, (0.5, 1.0) if k == THRUST else (0.0, 0.5), k) for k in kinds]
    edges = np.concatenate([[0.0], np.cumsum(shares)])
    s = np.concatenate([edges[i] + (edges[i + 1] - edges[i]) * p.local_points() for i, p in enumerate(ph)])
    starts, po = [], 0
    for p in ph:
        starts += list(range(po, po + 2 * p.n_intervals, 2))
        po += 2 * p.n_intervals + 1
    if tau is None:
        tau = np.concatenate([np.full(2 * p.n_intervals + 1, 1.0 if p.label == THRUST else 0.0) for p in ph])
    nan = float("nan")
    return CollocationSolution(
        converged=True, status="Solve_Succeeded", boundary="periodic", energy_m=6000.0, final_range_m=1000.0,
        theta_N_per_s=0.0, h_start_m=0.0, h_end_m=0.0, n_intervals=len(starts), iterations=0, solve_time_s=0.0,
        cost_N=nan, fuel_N=nan, time_s=nan, energy_balance_m=nan, abs_excess_integral_m=nan, energy_multiplier=nan,
        range_m=s * 1000.0, altitude_m=np.zeros_like(s), gamma_rad=np.zeros_like(s), load_factor=np.ones_like(s),
        thrust_fraction=tau, interval_start=np.array(starts), phase_labels=tuple(kinds),
        phase_shares=np.array(shares, float), phase_intervals=tuple(p.n_intervals for p in ph))


def _switching(sol, wrong=()):
    """Correct signs everywhere (thrust < 0, coast > 0) except on the interval indices in `wrong`."""
    kinds = np.repeat(sol.phase_labels, sol.phase_intervals)
    S = np.where(kinds == THRUST, -1.0, 1.0)
    S[list(wrong)] *= -1.0
    return S


def test_structure_rules():
    assert Structure((THRUST, COAST, THRUST), (0.1, 0.8, 0.1)).name == "thrust-coast-thrust"
    assert Structure((COAST, THRUST, COAST), (0.4, 0.2, 0.4)).name == "coast-thrust-coast"   # a periodic cycle's
    for kinds in [(THRUST, THRUST, THRUST), (THRUST, COAST), (COAST, THRUST)]:
        with pytest.raises(ValueError):
            Structure(kinds, (1.0,) * len(kinds))


def test_from_guess_reads_crossings():
    s = np.linspace(0.0, 1.0, 101)
    tau = np.where((s > 0.2) & (s < 0.7), 0.0, 1.0)
    g = _solution([THRUST], [1.0], n_per_phase=50, tau=tau)
    st = from_guess(g, 0.5)
    assert st.kinds == (THRUST, COAST, THRUST)
    np.testing.assert_allclose(st.shares, [0.2, 0.5, 0.3], atol=0.011)


def test_correct_signs_need_nothing():
    sol = _solution([THRUST, COAST, THRUST], [0.1, 0.8, 0.1])
    assert refine(sol, _switching(sol), 1.0) is None


def test_wrong_run_inside_a_phase_becomes_a_phase():
    sol = _solution([THRUST, COAST, THRUST], [0.1, 0.8, 0.1])
    st = refine(sol, _switching(sol, wrong=range(14, 17)), 1.0)   # intervals 4..6 of the coast phase
    assert st.kinds == (THRUST, COAST, THRUST, COAST, THRUST)
    edges = np.cumsum(st.shares)
    i0, i1 = sol.interval_start[14], sol.interval_start[16] + 2
    np.testing.assert_allclose(edges[1:3], sol.range_m[[i0, i1]] / 1000.0, rtol=1e-12)


def test_wrong_run_at_a_phase_end_is_left_to_the_solver():
    sol = _solution([THRUST, COAST, THRUST], [0.1, 0.8, 0.1])
    assert refine(sol, _switching(sol, wrong=[9]), 1.0) is None        # last thrust interval


def test_squeezed_or_wrong_inner_phase_is_merged():
    sol = _solution([THRUST, COAST, THRUST, COAST, THRUST], [0.1, 0.4, 0.001, 0.4, 0.099])
    st = refine(sol, _switching(sol), 1.0)
    assert st.kinds == (THRUST, COAST, THRUST)
    np.testing.assert_allclose(st.shares, [0.1, 0.801, 0.099], atol=1e-12)
    sol = _solution([THRUST, COAST, THRUST, COAST, THRUST], [0.1, 0.35, 0.1, 0.35, 0.1])
    st = refine(sol, _switching(sol, wrong=range(20, 30)), 1.0)        # the middle thrust phase, all of it
    assert st.kinds == (THRUST, COAST, THRUST)


def test_phases_follow_shares():
    ph = phases(Structure((THRUST, COAST, THRUST), (0.1, 0.8, 0.1)), 200, 0.5)
    assert [p.label for p in ph] == [THRUST, COAST, THRUST]
    assert [p.tau_range for p in ph] == [(0.5, 1.0), (0.0, 0.5), (0.5, 1.0)]
    assert ph[1].n_intervals == 160 and ph[0].n_intervals == 20
    w = ph[1].interval_weights()
    assert w.sum() == pytest.approx(1.0) and w[0] < w[len(w) // 2]        # graded toward the ends
