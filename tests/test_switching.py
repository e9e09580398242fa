"""planner.ocp.switching: switching structures and their repair from a switching function (synthetic
solutions: the cases the real sweeps rarely produce)."""
import numpy as np
import pytest

from planner.ocp.collocation import CollocationSolution, Phase
from planner.ocp.switching import COAST, THRUST, Structure, from_guess, phases, refine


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


# -- periodic cycles: phases from a switch onto thrust, and the throttle's arcs -------------------
def _cycle(tau_of_s, n=200, period_m=1000.0):
    """A single-phase periodic solution skeleton: nodes and midpoints over one period, tau given
    as a function of the normalised range."""
    from types import SimpleNamespace

    s = np.linspace(0.0, 1.0, 2 * n + 1)
    return SimpleNamespace(range_m=s * period_m, final_range_m=period_m, thrust_fraction=tau_of_s(s),
                           interval_start=np.arange(0, 2 * n, 2))


def test_cycle_phases_start_at_the_switch_onto_thrust():
    from planner.ocp.switching import cycle_phases

    # coast 0-0.3, thrust 0.3-0.5, coast 0.5-1: the coast at R = 0 wraps round the period's end
    sol = _cycle(lambda s: np.where((s > 0.3) & (s < 0.5), 1.0, 0.0))
    st, turn = cycle_phases(sol, 0.5)
    assert st.kinds == (THRUST, COAST) and not st.wraps
    np.testing.assert_allclose(st.shares, [0.2, 0.8], atol=0.006)
    assert turn == pytest.approx(0.3, abs=0.006)          # the switch onto thrust becomes R = 0
    # a partial throttle above the split stays inside the thrust phase (no phase of its own)
    sol = _cycle(lambda s: np.where(s < 0.1, 1.0, np.where(s < 0.4, 0.63, 0.0)))
    st, turn = cycle_phases(sol, 0.5)
    assert st.kinds == (THRUST, COAST) and turn == 0.0
    np.testing.assert_allclose(st.shares, [0.4, 0.6], atol=0.006)
    # never crossing the split: one free phase
    st, turn = cycle_phases(_cycle(lambda s: 0.3 + 0.1 * np.sin(2 * np.pi * s)), 0.5)
    assert st.kinds == ("singular",) and turn == 0.0


def test_cycle_phases_merge_a_phase_squeezed_to_nothing():
    from planner.ocp.switching import SQUEEZED_SHARE, cycle_phases

    # thrust 0-0.2, a coast sliver of 0.002, thrust again to 0.3, coast to the end
    sol = _cycle(lambda s: np.where((s < 0.2) | ((s > 0.202) & (s < 0.3)), 1.0, 0.0), n=2000)
    st, _ = cycle_phases(sol, 0.5)
    assert st.kinds == (THRUST, COAST)
    np.testing.assert_allclose(st.shares, [0.3, 0.7], atol=2 * SQUEEZED_SHARE)


def test_cycle_arcs_read_full_partial_and_idle_throttle():
    from planner.ocp.switching import SINGULAR, cycle_arcs

    # full 0-0.1, partial 0.63 over 0.1-0.38 (28 %: the F4PM theta 12.5 N/s arc), idle to 0.95, full
    sol = _cycle(lambda s: np.where(s < 0.1, 1.0, np.where(s < 0.38, 0.63, np.where(s < 0.95, 0.0, 1.0))))
    arcs = cycle_arcs(sol)
    assert arcs.kinds == (THRUST, SINGULAR, COAST, THRUST) and arcs.wraps
    np.testing.assert_allclose(arcs.shares, [0.1, 0.28, 0.57, 0.05], atol=0.006)
    # a switch smeared over one node (tau 0.5 between full and idle) is no singular arc
    sol = _cycle(lambda s: np.where(s < 0.3, 1.0, np.where(s < 0.302, 0.5, 0.0)))
    assert cycle_arcs(sol).kinds == (THRUST, COAST)


def test_structure_that_starts_at_a_switch():
    assert Structure((THRUST, COAST), (0.2, 0.8), wraps=False).name == "thrust-coast"
    with pytest.raises(ValueError):
        Structure((THRUST, COAST, THRUST), (0.2, 0.7, 0.1), wraps=False)   # first = last: it wraps
