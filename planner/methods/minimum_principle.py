"""The minimum-principle check of a solved cycle of the periodic problem (docs/design.md §5.5, step
4): the Hamiltonian from the NLP's multipliers and what the minimum principle asks of it.

H = c + lambda_h dh/dR + lambda_V dV/dR + lambda_gamma dgamma/dR at the interval midpoints, the
states and n held, must be flat over the period (H = J at a free period), the solved throttle
must minimise it over tau in [0, 1] pointwise (checked on a grid of TAU_CHECK_POINTS), and the
switching function (least H above THRUST_SPLIT minus least H at or below it) must be ~0 at the
bang-bang switches and along the singular (partial-throttle) arcs. The limits are in
`planner.tolerances`. `intervals_to_bisect` and `bisected` turn a failing check into the mesh the
polish (`planner.methods.periodic.PeriodicSolver.polish`) solves next.

Shared by the exact periodic optimum and its period sweep; units: H and the switching function
in N/m, shares of |mean H| in %.
"""
from __future__ import annotations

import math

import numpy as np

from aircraft.fileio import finite_or_none
from planner.methods.averaging import HamiltonianEstimate
from planner.ocp import switching
from planner.ocp.collocation import Phase
from planner.ocp.dynamics import PointMass
from planner.ocp.periodic_ocp import CycleSolution
from planner.ocp.switching import THRUST_SPLIT
from planner.tolerances import (
    H_MINUS_J_LIMIT_PCT,
    H_SPREAD_LIMIT_PCT,
    SINGULAR_LIMIT_PCT,
    SWITCH_LIMIT,
    TAU_CHECK_POINTS,
    TAU_VIOLATION_LIMIT_PCT,
)

REFINE_SHARE_OF_LIMIT = 0.5    # an interval is bisected where its H or tau is off by this share of a limit


def _at_midpoints(model, sol: CycleSolution, tau=None) -> PointMass:
    mid = np.asarray(sol.interval_start) + 1
    t = sol.thrust_fraction[mid] if tau is None else np.full(len(mid), float(tau))
    return PointMass(model, sol.altitude_m[mid], sol.speed_m_s[mid], sol.gamma_rad[mid], sol.load_factor[mid], t,
                     sol.theta_N_per_s)


def _hamiltonian_on_tau_grid(model, sol: CycleSolution) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(H at the solved throttle per midpoint, the tau grid, H over it per midpoint) [N/m]: H =
    c + lambda_h dh/dR + lambda_V dV/dR + lambda_gamma dgamma/dR, the states and n held."""
    def h_of(pm):
        return (pm.cost_N_per_m + sol.lambda_h * pm.altitude_rate + sol.lambda_V * pm.speed_rate_per_s
                + sol.lambda_gamma * pm.gamma_rate_rad_per_m)
    grid = np.linspace(0.0, 1.0, TAU_CHECK_POINTS)
    return h_of(_at_midpoints(model, sol)), grid, np.array([h_of(_at_midpoints(model, sol, t)) for t in grid])


def hamiltonian(model, sol: CycleSolution, split: float = THRUST_SPLIT) -> HamiltonianEstimate:
    """H at the interval midpoints (N/m, `_hamiltonian_on_tau_grid`) from the costates of the
    total-cost problem; the throttle checked against it over a tau grid, and the switching
    function (least H above `split` minus least H below it: < 0 where thrust minimises H). At a
    free period H = J."""
    if not sol.converged or sol.lambda_h is None:
        return HamiltonianEstimate.nan()
    Hm, grid, h_grid = _hamiltonian_on_tau_grid(model, sol)
    mean = float(np.mean(Hm))
    sw = np.min(h_grid[grid > split], axis=0) - np.min(h_grid[grid <= split], axis=0)
    mid = np.asarray(sol.interval_start) + 1
    return HamiltonianEstimate(sol.range_m[mid], Hm, sol.lambda_h, sol.lambda_gamma, math.nan, mean,
                               float(np.ptp(Hm) / abs(mean) * 100.0), float(np.std(Hm) / abs(mean) * 100.0),
                               switching_N_per_m=sw,
                               tau_violation_pct=float(np.max(_tau_violation(Hm, h_grid)) / abs(mean) * 100.0))


def _tau_violation(Hm: np.ndarray, h_grid: np.ndarray) -> np.ndarray:
    """H at the solved throttle less its least value over the grid (the solved one included) [N/m]."""
    return Hm - np.minimum(h_grid.min(axis=0), Hm)


def tau_violation_pct(model, sol: CycleSolution, H: HamiltonianEstimate) -> np.ndarray:
    """Per interval midpoint: H at the solved tau less its least value over tau in [0, 1], in %
    of |mean H| (`hamiltonian`'s tau_violation_pct is the largest)."""
    Hm, _, h_grid = _hamiltonian_on_tau_grid(model, sol)
    return _tau_violation(Hm, h_grid) / abs(H.mean_N_per_m) * 100.0


def switching_at_switches(sol: CycleSolution, H: HamiltonianEstimate) -> float:
    """Largest, over the bang-bang switches, of the smaller |switching function| at the two
    midpoints beside the switch, as a share of its largest |value| on the period (0 if there is
    no switch; a junction with a singular arc is checked along the arc, `singular_switching_pct`)."""
    if len(sol.phase_intervals) < 2 or H.switching_N_per_m.size == 0:
        return 0.0
    sw = np.abs(H.switching_N_per_m)
    first = np.cumsum([0] + list(sol.phase_intervals))
    labels = sol.phase_labels
    vals = [min(sw[first[p] - 1], sw[first[p]]) for p in range(1, len(sol.phase_intervals))
            if switching.SINGULAR not in (labels[p - 1], labels[p])]
    return float(max(vals) / max(sw.max(), 1e-300)) if vals else 0.0


def singular_switching_pct(sol: CycleSolution, H: HamiltonianEstimate) -> float:
    """Largest |switching function| along the singular arcs, % of |mean H| (0 if none): at the
    midpoints whose throttle is partial, inside its phase's bounds (at a bound, the split of a
    thrust or coast phase included, the throttle must minimise H instead: `tau_violation_pct`)."""
    on = singular_midpoints(sol)
    if not np.any(on) or H.switching_N_per_m.size == 0:
        return 0.0
    return float(np.max(np.abs(H.switching_N_per_m[on])) / abs(H.mean_N_per_m) * 100.0)


def singular_midpoints(sol: CycleSolution) -> np.ndarray:
    """Per interval: its midpoint's throttle is partial (switching.BANG_TOL from 0 and 1) and
    inside its phase's bounds by as much."""
    mid = np.asarray(sol.thrust_fraction)[np.asarray(sol.interval_start) + 1]
    lo = np.repeat([ph.tau_range[0] for ph in sol.mesh], sol.phase_intervals)
    hi = np.repeat([ph.tau_range[1] for ph in sol.mesh], sol.phase_intervals)
    tol = switching.BANG_TOL
    return (mid > np.maximum(lo, 0.0) + tol) & (mid < np.minimum(hi, 1.0) - tol)


def minimum_principle(sol: CycleSolution, H: HamiltonianEstimate) -> dict:
    """The minimum-principle check as JSON: H flat (spread within H_SPREAD_LIMIT_PCT), tau
    minimising H at every midpoint (within TAU_VIOLATION_LIMIT_PCT), the switching function ~0
    at the bang-bang switches (SWITCH_LIMIT) and along the singular arcs (SINGULAR_LIMIT_PCT),
    and, at a free period, H = J (H_MINUS_J_LIMIT_PCT)."""
    J = sol.cost_N_per_m
    h_minus_j = (H.mean_N_per_m - J) / J * 100.0
    parts = {"hamiltonian_flat": H.spread_pct <= H_SPREAD_LIMIT_PCT,
             "tau_minimises_hamiltonian": H.tau_violation_pct <= TAU_VIOLATION_LIMIT_PCT,
             "switching_zero_at_switches": switching_at_switches(sol, H) <= SWITCH_LIMIT,
             "switching_zero_on_singular_arcs": singular_switching_pct(sol, H) <= SINGULAR_LIMIT_PCT,
             "hamiltonian_equals_cost": (not sol.period_free) or abs(h_minus_j) <= H_MINUS_J_LIMIT_PCT}
    return {"ok": bool(all(parts.values())), "failed": [k for k, v in parts.items() if not v],
            "evaluated_on_n_intervals": int(sol.n_intervals),
            "hamiltonian_mean_N_per_km": finite_or_none(H.mean_N_per_m, 1e3),
            "hamiltonian_spread_pct": finite_or_none(H.spread_pct),
            "hamiltonian_minus_cost_pct": finite_or_none(h_minus_j),
            "tau_violation_pct": finite_or_none(H.tau_violation_pct),
            "switching_at_switches_rel": finite_or_none(switching_at_switches(sol, H)),
            "singular_switching_pct": finite_or_none(singular_switching_pct(sol, H)),
            "limits": {"spread_pct": H_SPREAD_LIMIT_PCT, "tau_violation_pct": TAU_VIOLATION_LIMIT_PCT,
                       "switching_at_switches_rel": SWITCH_LIMIT, "singular_switching_pct": SINGULAR_LIMIT_PCT,
                       "hamiltonian_minus_cost_pct": H_MINUS_J_LIMIT_PCT}}


def minimum_principle_holds(sol: CycleSolution, H: HamiltonianEstimate) -> bool:
    """A converged cycle whose minimum-principle check passes."""
    return bool(sol.converged and minimum_principle(sol, H)["ok"])


def intervals_to_bisect(model, sol: CycleSolution, H: HamiltonianEstimate) -> np.ndarray:
    """The intervals where the minimum-principle check is off by REFINE_SHARE_OF_LIMIT of a
    limit: tau further from minimising H than that, H that far from its median, or a switching
    function that far from 0 on a singular arc."""
    tol = REFINE_SHARE_OF_LIMIT
    scale = 100.0 / abs(H.mean_N_per_m)
    off_h = np.abs(H.value_N_per_m - np.median(H.value_N_per_m)) * scale
    off_singular = np.where(singular_midpoints(sol), np.abs(H.switching_N_per_m) * scale, 0.0)
    bad = ((tau_violation_pct(model, sol, H) > tol * TAU_VIOLATION_LIMIT_PCT) | (off_h > tol * H_SPREAD_LIMIT_PCT)
           | (off_singular > tol * SINGULAR_LIMIT_PCT))
    return np.nonzero(bad)[0]


def bisected(phases: tuple[Phase, ...], intervals, pad: int = 1) -> tuple[Phase, ...]:
    """The mesh with the given intervals (indices over all phases) and `pad` neighbours either
    side (within their phase) cut in two; `intervals` "all" cuts every one (the mesh check)."""
    out, first = [], 0
    for ph in phases:
        u = ph.node_positions()
        n = ph.n_intervals
        if isinstance(intervals, str):
            marked = set(range(n))
        else:
            marked = {j for i in intervals if first <= i < first + n
                      for j in range(i - first - pad, i - first + pad + 1) if 0 <= j < n}
        nodes = [0.0]
        for j in range(n):
            if j in marked:
                nodes.append(0.5 * (u[j] + u[j + 1]))
            nodes.append(float(u[j + 1]))
        nodes[-1] = 1.0
        out.append(Phase(len(nodes) - 1, ph.tau_range, ph.label, ph.grading, tuple(float(v) for v in nodes)))
        first += n
    return tuple(out)
