"""Relaxation oscillations: the splice of A, B, C, D and its best cycle.

(docs/design.md §5.4, paper "The Best Relaxation Maneuver".) A zeroth-order relaxation cycle between two
specific energies E1 < E2 = E1 + dE (m) is four segments, flown in the order D, A, B, C:

- D, thrust: level flight along the thrusting command altitude h_c1(E) at tau_c1, E1 up to E2;
- A, constant-energy transient at E2 from h_c1(E2) to h_c0(E2);
- B, coast: level flight along the coasting command altitude h_c0(E) at tau_c0, E2 down to E1;
- C, constant-energy transient at E1 from h_c0(E1) to h_c1(E1) (A mirrored).

At zeroth order (the energy-state limit) the transients take no range but cost their
zero-range transition cost, so the average cost per metre of range is

    J(E1, dE) = (J_A(E2) + J_B(E2 -> E1) + J_C(E1) + J_D(E1 -> E2)) / (R_B + R_D)    (N/m)

with J_A = J_C the zero-range transient cost in N (`transients`), and the total costs
J_B, J_D (N, fuel + theta time) and ranges R_B, R_D (m) from the cumulative transition tables
(`transitions`). The cost map is evaluated on an (E1, dE) grid (NaN where infeasible); the
best cycle is the grid minimum polished by bounded Nelder-Mead from the three best grid points
(dE >= `MIN_DELTA_E_M`, the smallest swing a flight can tell from one energy:
`planner.tolerances`). An optimum that is not a relaxation cycle is named degenerate
(`degeneracy`) and not flown: on the dE bound, within DEGENERATE_REL of the chattering cost at
E1 (the splice's limit as dE -> 0 when the transients cost nothing: chattering in disguise), or
resting on a clipped transient intercept. The finite-transient prediction of the same cycle keeps A (at E2) and
C (at E1) at a finite final range R_f, with their range and total cost (N) in the average:

    J_fin = (J_A(E2; R_f) + J_B + J_C(E1; R_f) + J_D) / (R_B + R_D + 2 R_f)    (N/m)

It is what a flight of the profile should be compared with, since a flown transient has range.

`plan_relaxation` runs it all for one theta and returns a `RelaxationResult` (JSON for
`plan --json`, the flyable `Profile` D-A-B-C).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize

from aircraft.fileio import finite_or_none
from aircraft.model import tables_sha256
from aircraft.units import G0_M_PER_S2
from planner.errors import InfeasibleError, SolverError
from planner.methods.realisable import RealisableCycle, realisable_cycle
from planner.methods.transients import (
    DEFAULT_EXTRA_RANGES_M,
    DEFAULT_FIT_RANGES_M,
    DEFAULT_N_TRANSIENT_ENERGIES,
    TransientSolver,
    TransientTable,
    transient_table,
)
from planner.methods.transitions import Transitions, energy_transitions
from planner.ocp.collocation import CollocationSolution
from planner.profiles.profile import EndCondition, Prediction, Profile, Segment
from planner.tolerances import DEGENERATE_REL, MIN_DELTA_E_M, ON_BOUND_M

DEFAULT_FINITE_RANGE_M = 20e3   # R_f of each transient in the finite-transient prediction (m)
MAP_E1_STEP_M = 100.0           # cost-map grid steps (m)
MAP_DE_STEP_M = 50.0


def feasible_span(transitions: Transitions) -> tuple[float, float] | None:
    """(E_low, E_high) in m: the longest run of table energies where both transitions are
    possible, or None if it has fewer than two energies. Cycles are only sought inside it."""
    ok = transitions.coast.feasible & transitions.thrust.feasible
    e = transitions.coast.energy_m
    best, start = None, None
    for i, v in enumerate(np.append(ok, False)):
        if v and start is None:
            start = i
        elif not v and start is not None:
            if best is None or i - start > best[1] - best[0]:
                best = (start, i)
            start = None
    if best is None or best[1] - best[0] < 2:
        return None
    return float(e[best[0]]), float(e[best[1] - 1])


def splice_cost(transitions: Transitions, transients: TransientTable, E1, dE) -> np.ndarray:
    """Zeroth-order J(E1, dE) in N/m for E1, dE in m (broadcast); NaN where any part is
    infeasible or dE <= 0."""
    E1, dE = np.broadcast_arrays(np.asarray(E1, float), np.asarray(dE, float))
    E2 = E1 + dE
    b = transitions.coast.interval_arrays(E1, E2)
    d = transitions.thrust.interval_arrays(E1, E2)
    ja, jc = transients.cost_N(E2), transients.cost_N(E1)
    with np.errstate(invalid="ignore", divide="ignore"):
        j = (ja + b["cost_N"] + jc + d["cost_N"]) / (b["range_m"] + d["range_m"])
    return np.where(dE > 0, j, np.nan)


@dataclass
class CostMap:
    """The zeroth-order cost J(E1, dE) on a grid (paper figures 12, 13)."""
    E1_m: np.ndarray
    dE_m: np.ndarray
    cost_N_per_m: np.ndarray      # [len(E1), len(dE)], NaN where infeasible

    def to_json(self) -> dict:
        """JSON-safe dict, costs in N/km (null where infeasible)."""
        return {"E1_m": self.E1_m.tolist(), "dE_m": self.dE_m.tolist(),
                "cost_N_per_km": [[None if not np.isfinite(v) else float(v * 1e3) for v in row]
                                  for row in self.cost_N_per_m]}


def cost_map(transitions, transients, span, e1_step=MAP_E1_STEP_M, de_step=MAP_DE_STEP_M,
             dE_min=MIN_DELTA_E_M) -> CostMap:
    """J(E1, dE) on the grid E1 = lo, lo + e1_step, ... and dE = dE_min, dE_min + de_step, ... (m)
    inside `span` = (lo, hi); NaN where E2 = E1 + dE leaves the span."""
    lo, hi = span
    e1 = np.arange(lo, hi - dE_min + 1e-9, e1_step)
    de = np.arange(dE_min, hi - lo + 1e-9, de_step)
    E1, DE = np.meshgrid(e1, de, indexing="ij")
    J = splice_cost(transitions, transients, E1, DE)
    J = np.where(E1 + DE <= hi + 1e-9, J, np.nan)
    return CostMap(e1, de, J)


@dataclass
class CycleOptimum:
    """The best (E1, dE) found and how: the grid minimum, polished by a checked local search."""

    E1_m: float
    dE_m: float
    cost_N_per_m: float           # zeroth-order J at (E1, dE)
    grid_cost_N_per_m: float      # the cost map's own minimum, before polishing
    polish: str                   # what the local search reported (method, success, message)
    degenerate: list[str] = field(default_factory=list)   # why it is not a relaxation cycle (`degeneracy`)


def _fixed_cost_line(transitions, transients, cmap: CostMap, hi: float, E1_m, dE_m):
    """Grid of candidates (J, E1, dE) when one of E1 / dE is fixed, or the whole map."""
    if E1_m is not None:
        e1 = np.full_like(cmap.dE_m, float(E1_m))
        J, E1g, DEg = splice_cost(transitions, transients, e1, cmap.dE_m)[None, :], e1[None, :], cmap.dE_m[None, :]
    elif dE_m is not None:
        de = np.full_like(cmap.E1_m, float(dE_m))
        J, E1g, DEg = splice_cost(transitions, transients, cmap.E1_m, de)[:, None], cmap.E1_m[:, None], de[:, None]
    else:
        E1g, DEg = np.meshgrid(cmap.E1_m, cmap.dE_m, indexing="ij")
        return cmap.cost_N_per_m, E1g, DEg
    return np.where(E1g + DEg <= hi + 1e-9, J, np.nan), E1g, DEg


POLISH_XATOL_M = 1.0            # the polish resolves E1 and dE to 1 m
POLISH_FATOL_N_PER_KM = 1e-6
POLISH_STARTS = 3               # the best grid points the polish starts from


def best_cycle(transitions, transients, span, dE_min=MIN_DELTA_E_M, E1_m=None, dE_m=None,
               cmap=None) -> CycleOptimum | None:
    """(E1, dE) minimising the zeroth-order cost, E1 and/or dE optionally fixed; None if nothing
    is feasible.

    The map is piecewise smooth (PCHIP transient costs, interpolated transition tables) and
    infeasible outside a triangle, so the polish is bounded Nelder-Mead, derivative-free, with
    infeasible points at +inf (a simplex simply rejects them), in km so that its tolerances are
    1 m. A polish that reports failure is not used; if none succeeds that is a SolverError."""
    lo, hi = span
    if E1_m is not None and dE_m is not None:
        j = float(splice_cost(transitions, transients, E1_m, dE_m))
        return CycleOptimum(float(E1_m), float(dE_m), j, j, "fixed (E1, dE)") if np.isfinite(j) else None
    if cmap is None:
        cmap = cost_map(transitions, transients, span, dE_min=dE_min)
    J, E1g, DEg = _fixed_cost_line(transitions, transients, cmap, hi, E1_m, dE_m)
    if not np.any(np.isfinite(J)):
        return None
    free = (E1_m is None, dE_m is None)

    def pair(z_km):
        it = iter(z_km)
        return (next(it) * 1e3 if free[0] else float(E1_m)), (next(it) * 1e3 if free[1] else float(dE_m))

    def cost_N_per_km(z_km) -> float:
        e1, de = pair(z_km)
        if e1 + de > hi + 1e-9:
            return np.inf
        v = float(splice_cost(transitions, transients, e1, de)) * 1e3
        return v if np.isfinite(v) else np.inf

    bounds_km = [(b0 / 1e3, b1 / 1e3)
                 for (b0, b1), fr in zip(((lo, hi - dE_min), (dE_min, hi - lo)), free, strict=True) if fr]
    best, failures = None, []
    for k in np.argsort(np.where(np.isfinite(J), J, np.inf), axis=None)[:POLISH_STARTS]:
        if not np.isfinite(J.flat[k]):
            break
        z0 = [v / 1e3 for v, fr in zip((E1g.flat[k], DEg.flat[k]), free, strict=True) if fr]
        r = minimize(cost_N_per_km, z0, method="Nelder-Mead", bounds=bounds_km,
                     options={"xatol": POLISH_XATOL_M / 1e3, "fatol": POLISH_FATOL_N_PER_KM, "maxiter": 400})
        if not (r.success and np.isfinite(r.fun)):
            failures.append(f"from ({E1g.flat[k]:.0f}, {DEg.flat[k]:.0f}) m: {r.message}")
            continue
        if best is None or r.fun < best[1]:
            best = (pair(r.x), float(r.fun), r.nit)
    if best is None:
        raise SolverError("relaxation: the (E1, dE) polish failed from every start: " + "; ".join(failures))
    (e1, de), j_km, nit = best
    return CycleOptimum(e1, de, j_km / 1e3, float(np.nanmin(J)),
                        f"Nelder-Mead converged in {nit} iterations"
                        + (f"; {len(failures)} start(s) failed: {'; '.join(failures)}" if failures else ""),
                        degeneracy(transitions, transients, e1, de, j_km / 1e3, dE_min if free[1] else None))


def degeneracy(transitions: Transitions, transients: TransientTable, E1_m: float, dE_m: float,
               cost_N_per_m: float, dE_min_m: float | None) -> list[str]:
    """Why the optimum (E1, dE) (m) of zeroth-order cost J (N/m) is not a relaxation cycle, one
    line each (empty: it is one): on the dE bound `dE_min_m` (None: dE was given), J within
    DEGENERATE_REL of the chattering cost at E1, or J_A(E2) / J_C(E1) resting on a clipped
    intercept (`TransientTable.on_clipped`)."""
    out = []
    if dE_min_m is not None and dE_m - dE_min_m <= ON_BOUND_M:
        out.append(f"dE {dE_m:.0f} m rests on its lower bound {dE_min_m:.0f} m")
    c_ch = float(transitions.chattering_cost_N_per_m(np.array([E1_m]))[0])
    if np.isfinite(c_ch) and cost_N_per_m <= c_ch * (1.0 + DEGENERATE_REL):
        out.append(f"J {cost_N_per_m * 1e3:.4f} N/km is within {100 * DEGENERATE_REL:g} % of the chattering cost "
                   f"{c_ch * 1e3:.4f} N/km at E1: chattering, not a relaxation cycle")
    on = [f"E{k} {e / 1e3:.2f} km" for k, e in ((1, E1_m), (2, E1_m + dE_m)) if transients.on_clipped(e)[0]]
    if on:
        out.append(f"its transient cost at {', '.join(on)} rests on a clipped (negative) intercept: zero within "
                   "that fit's uncertainty")
    return out


# -- result -----------------------------------------------------------------------------------
@dataclass
class RelaxationResult:
    """The relaxation oscillation at one theta: its tables, cost map, best cycle and profile."""
    aircraft: str
    theta_N_per_s: float                  # time weight theta (N/s)
    span_m: tuple | None                  # feasible_span of the transitions (m), None if there is none
    E1_m: float                           # best cycle's lower energy (m), NaN when infeasible
    dE_m: float                           # its energy swing, E2 = E1 + dE (m)
    cost_N_per_m: float                   # zeroth order (NaN when infeasible)
    finite_range_m: float                 # R_f of each transient in the finite-transient prediction (m)
    finite_cost_N_per_m: float            # J_fin of the best cycle
    chattering_min_N_per_m: float         # min of the chattering cost over [E1, E2]
    transitions: Transitions = field(repr=False)
    transients: TransientTable = field(repr=False)
    cost_map: CostMap | None = field(repr=False, default=None)
    finite_A: CollocationSolution | None = field(repr=False, default=None)
    finite_C: CollocationSolution | None = field(repr=False, default=None)
    profile: Profile | None = field(repr=False, default=None)
    timings_s: dict = field(default_factory=dict)          # wall time per stage (s)
    solve_log: list = field(default_factory=list, repr=False)   # the collocation solver's log entries
    notes: list = field(default_factory=list)
    optimum_search: str = ""              # how the best (E1, dE) was found (CycleOptimum.polish)
    degenerate: list = field(default_factory=list)   # why the optimum is not a relaxation cycle (empty: it is)
    dE_min_m: float = MIN_DELTA_E_M       # the smallest dE sought (m)
    realisable: RealisableCycle | None = field(default=None, repr=False)   # the optimum on the full point mass

    @property
    def feasible(self) -> bool:
        """True when a best cycle with a finite zeroth-order cost was found."""
        return bool(np.isfinite(self.cost_N_per_m))

    def to_json(self) -> dict:
        """The result for `plan --json`: costs in N/km and kg/km, energies in m, the transient fits."""
        statuses = {}
        for s in self.solve_log:
            statuses[s["status"]] = statuses.get(s["status"], 0) + 1
        return {
            "aircraft": self.aircraft, "theta_N_per_s": self.theta_N_per_s,
            "feasible": self.feasible,
            "energy_span_m": list(self.span_m) if self.span_m else None,
            "best": {"E1_m": finite_or_none(self.E1_m), "dE_m": finite_or_none(self.dE_m),
                     "E2_m": finite_or_none(self.E1_m + self.dE_m),
                     "cost_N_per_km": finite_or_none(self.cost_N_per_m, 1e3),
                     "cost_kg_per_km": finite_or_none(self.cost_N_per_m, 1e3 / G0_M_PER_S2),
                     "degenerate": bool(self.degenerate), "degenerate_reasons": list(self.degenerate)},
            "dE_min_m": self.dE_min_m,
            "dE_min_reason": "twice the flown switch-energy tolerance (planner.tolerances): a smaller swing "
                             "cannot be told from an averaging oscillation at one energy",
            "finite_transient": {"final_range_m": finite_or_none(self.finite_range_m),
                                 "cost_N_per_km": finite_or_none(self.finite_cost_N_per_m, 1e3),
                                 "cost_kg_per_km": finite_or_none(self.finite_cost_N_per_m, 1e3 / G0_M_PER_S2),
                                 "A": self.finite_A.summary() if self.finite_A is not None else None,
                                 "C": self.finite_C.summary() if self.finite_C is not None else None},
            "chattering_min_over_cycle_N_per_km": finite_or_none(self.chattering_min_N_per_m, 1e3),
            "realisable": self.realisable.to_json() if self.realisable is not None else None,
            "transients": [_sweep_json(s, self.transients) for s in self.transients.sweeps],
            "transient_start_rounds": self.transients.grid.rounds if self.transients.grid is not None else None,
            "solve_statuses": statuses,
            "n_solves": len(self.solve_log),
            "optimum_search": self.optimum_search,
            "timings_s": self.timings_s,
            "notes": self.notes,
        }


def _sweep_json(s, table: TransientTable) -> dict:
    """One transient sweep for the plan JSON: its fit, whether the table uses it, and per range
    the kept solve's start and how many starts were solved and skipped."""
    per_range = []
    for sol, starts in zip(s.solutions, s.starts or [[] for _ in s.solutions], strict=True):
        kept = [t.source for t in starts
                if t.solved and sol.converged and abs(t.cost_N - sol.cost_N) <= 1e-9 * abs(sol.cost_N)]
        per_range.append({"final_range_m": float(sol.final_range_m), "cost_N": finite_or_none(sol.cost_N),
                          "status": sol.status, "kept_from": kept[0] if kept else None,
                          "starts_solved": sum(1 for t in starts if t.solved),
                          "starts_skipped": sum(1 for t in starts if not t.solved),
                          "start_costs_N": [finite_or_none(t.cost_N) for t in starts if t.solved]})
    return {"energy_m": s.energy_m, "zero_range_cost_N": finite_or_none(s.intercept_N),
            "clipped": any(abs(s.energy_m - c) < 1e-6 for c in table.clipped_energies_m),
            "excluded": s.excluded, "fit_residual_N": finite_or_none(s.residual_N),
            "fit_sensitivity_N": finite_or_none(s.sensitivity_N),
            "slope_N_per_km": finite_or_none(s.slope_N_per_m, 1e3), "converged": s.converged,
            "fit_ranges_m": list(s.fit_ranges_m), "statuses": s.statuses, "solves": per_range}


def _tau_mean(fn, e1, e2):
    return float(np.clip(np.mean(fn(np.linspace(e1, e2, 21))), 0.0, 1.0))


def _track_segment(label, sol: CollocationSolution) -> Segment:
    return Segment(label=label, law="track", end=EndCondition("range", range_m=float(sol.final_range_m)),
                   predicted=Prediction(float(sol.fuel_N), float(sol.time_s), float(sol.final_range_m)),
                   range_table_m=[float(v) for v in sol.range_m],
                   altitude_track_m=[float(v) for v in sol.altitude_m],
                   gamma_track_rad=[float(v) for v in sol.gamma_rad],
                   thrust_fraction_track=[float(v) for v in np.clip(sol.thrust_fraction, 0.0, 1.0)],
                   load_factor_track=[float(v) for v in sol.load_factor], energy_m=float(sol.energy_m))


def relaxation_profile(model, theta_N_per_s, command_altitudes, transitions: Transitions, E1_m, dE_m,
                       sol_A: CollocationSolution, sol_C: CollocationSolution, cost_N_per_m,
                       finite_cost_N_per_m, n_table: int = 41) -> Profile:
    """The best cycle as D (command, rising along h_c1), A (track at E2), B (command, falling along
    h_c0), C (track at E1), with predicted fuel, time and range per segment."""
    E1, E2 = float(E1_m), float(E1_m + dE_m)
    e = np.linspace(E1, E2, n_table)
    d = transitions.thrust.interval(E1, E2)
    b = transitions.coast.interval(E1, E2)
    if not (d.feasible and b.feasible):
        raise InfeasibleError(f"no relaxation profile: {d.reason or b.reason}")
    seg_d = Segment(label="D", law="command", end=EndCondition("energy", energy_m=E2, direction=1),
                    predicted=Prediction(d.fuel_N, d.time_s, d.range_m),
                    thrust_fraction=_tau_mean(command_altitudes.tau_c1, E1, E2),
                    energy_table_m=[float(v) for v in e],
                    altitude_table_m=[float(v) for v in command_altitudes.h_c1(e)])
    seg_b = Segment(label="B", law="command", end=EndCondition("energy", energy_m=E1, direction=-1),
                    predicted=Prediction(b.fuel_N, b.time_s, b.range_m),
                    thrust_fraction=_tau_mean(command_altitudes.tau_c0, E1, E2),
                    energy_table_m=[float(v) for v in e],
                    altitude_table_m=[float(v) for v in command_altitudes.h_c0(e)])
    h0 = float(command_altitudes.h_c1(E1))
    v0 = float(np.sqrt(2 * G0_M_PER_S2 * (E1 - h0)))
    prof = Profile(aircraft=model.name, method="relaxation", theta_N_per_s=float(theta_N_per_s),
                   weight_N=float(model.weight_N), initial_altitude_m=h0,
                   initial_mach=float(v0 / model.sound_speed_m_s(h0)),
                   segments=[seg_d, _track_segment("A", sol_A), seg_b, _track_segment("C", sol_C)],
                   predicted_cost_N_per_m=float(cost_N_per_m),
                   predicted_finite_cost_N_per_m=float(finite_cost_N_per_m),
                   notes={"E1_m": E1, "dE_m": float(dE_m), "E2_m": E2,
                          "finite_range_m": float(sol_A.final_range_m),
                          "zeroth_order": "transients A and C get no range and their zero-range cost",
                          "command_thrust_fraction": "mean of tau_c(E) over the segment's energies"},
                   tables_sha256=tables_sha256(model))
    return prof.validate()


@dataclass
class Cycle:
    """One relaxation cycle (E1, dE): zeroth-order and finite-transient costs and its profile."""

    E1_m: float
    dE_m: float
    cost_N_per_m: float              # zeroth order J (N/m)
    finite_cost_N_per_m: float       # J_fin (N/m)
    chattering_min_N_per_m: float    # least chattering cost over [E1, E2] (N/m), for comparison
    finite_A: CollocationSolution | None
    finite_C: CollocationSolution | None
    profile: Profile | None
    reason: str | None = None        # why there is no profile (None when there is one)
    realisable: RealisableCycle | None = None   # the same cycle on the full point mass (`cycle_at(realisable=True)`)


def _finite_transient(solver: TransientSolver, tt: TransientTable, energy_m: float, final_range_m: float,
                      command_altitudes, theta_N_per_s: float) -> CollocationSolution:
    """The transient A at E (m) over R_f (m): the lowest converged cost from the default guess and
    the table's solutions at the two energies around E, at the range nearest R_f."""
    e = tt.energies_m
    near = sorted(range(len(e)), key=lambda i: abs(e[i] - energy_m))[:2]
    guesses = {}
    for i in near:
        sols = [s for s in tt.sweeps[i].solutions if s.converged]
        if sols:
            g = min(sols, key=lambda s: abs(s.final_range_m - final_range_m))
            guesses[f"E {e[i]:.0f} m, R_f {g.final_range_m / 1e3:g} km"] = g
    return solver.best_of(energy_m, final_range_m, float(command_altitudes.h_c1(energy_m)),
                          float(command_altitudes.h_c0(energy_m)), theta_N_per_s, guesses).solution


def cycle_at(model, theta_N_per_s, command_altitudes, tr: Transitions, tt: TransientTable,
             solver: TransientSolver | None, E1_m: float, dE_m: float, finite_range_m: float,
             cost_N_per_m: float | None = None, realisable: bool = False) -> Cycle:
    """The cycle at a given (E1, dE) from the plan's tables: finite transients A at E2 and C at
    E1 (multi-started: `_finite_transient`), the finite-transient cost and the flyable profile,
    and, `realisable`, the same cycle on the full point mass (`planner.methods.realisable`). Infeasible
    parts give NaN costs with the reason, never a number. `solver` None (a plan from the plan
    cache keeps none) builds one."""
    nan = float("nan")
    solver = solver or TransientSolver(model)
    E1, dE = float(E1_m), float(dE_m)
    E2 = E1 + dE
    J = float(splice_cost(tr, tt, E1, dE)) if cost_N_per_m is None else float(cost_N_per_m)
    ech = np.linspace(E1, E2, 51)
    chat = float(np.nanmin(tr.chattering_cost_N_per_m(ech)))
    if not np.isfinite(J):
        return Cycle(E1, dE, nan, nan, chat, None, None, None,
                     f"(E1, dE) = ({E1:.0f}, {dE:.0f}) m: the splice has an infeasible part")

    sol_a = _finite_transient(solver, tt, E2, finite_range_m, command_altitudes, theta_N_per_s)
    sol_c = _finite_transient(solver, tt, E1, finite_range_m, command_altitudes, theta_N_per_s).mirrored()
    if not (sol_a.converged and sol_c.converged):
        return Cycle(E1, dE, J, nan, chat, sol_a, sol_c, None,
                     f"finite transients did not converge (A: {sol_a.status}; C: {sol_c.status}): no profile")
    b, d = tr.coast.interval(E1, E2), tr.thrust.interval(E1, E2)
    jf = (sol_a.cost_N + b.cost_N + sol_c.cost_N + d.cost_N) / (b.range_m + d.range_m + 2 * finite_range_m)
    prof = relaxation_profile(model, theta_N_per_s, command_altitudes, tr, E1, dE, sol_a, sol_c, J, jf)
    rc = realisable_cycle(model, theta_N_per_s, E1, dE, tr, command_altitudes) if realisable else None
    return Cycle(E1, dE, J, float(jf), chat, sol_a, sol_c, prof, realisable=rc)


def plan_relaxation(model, theta_N_per_s: float, energy_range_m, command_altitudes, E1_m=None, dE_m=None,
                    n_transient_energies: int = DEFAULT_N_TRANSIENT_ENERGIES, fit_ranges_m=DEFAULT_FIT_RANGES_M,
                    extra_ranges_m=DEFAULT_EXTRA_RANGES_M, finite_range_m: float = DEFAULT_FINITE_RANGE_M,
                    dE_min_m: float = MIN_DELTA_E_M, solver: TransientSolver | None = None,
                    progress=None, processes: int = 1) -> RelaxationResult:
    """Relaxation oscillation at one theta: transitions, transients (on `processes` forked
    processes: `transients.transient_table`), cost map, best cycle, finite prediction and profile.
    Infeasible everywhere -> a result with NaN costs and a note, no profile."""
    t0 = time.perf_counter()
    timings = {}
    solver = solver or TransientSolver(model)
    n_log0 = len(solver.collocation.log)
    tr = energy_transitions(model, theta_N_per_s, command_altitudes, energy_range_m)
    timings["transitions"] = time.perf_counter() - t0
    span = feasible_span(tr)
    nan = float("nan")
    notes = []
    if span is None:
        notes.append("no energy interval where both transitions are possible")
        return RelaxationResult(model.name, float(theta_N_per_s), None, nan, nan, nan, float(finite_range_m), nan,
                                nan, tr, TransientTable(float(theta_N_per_s), []), timings_s=timings, notes=notes)
    if span != tr.energy_range_m:
        notes.append(f"transitions possible only on {span[0]:.0f}..{span[1]:.0f} m of "
                     f"{tr.energy_range_m[0]:.0f}..{tr.energy_range_m[1]:.0f} m")
    t1 = time.perf_counter()
    energies = np.linspace(span[0], span[1], n_transient_energies)
    tt = transient_table(model, theta_N_per_s, command_altitudes, energies, fit_ranges_m, extra_ranges_m,
                         solver, progress, processes)
    timings["transients"] = time.perf_counter() - t1
    notes += tt.notes
    t2 = time.perf_counter()
    cmap = cost_map(tr, tt, span, dE_min=dE_min_m)
    best = best_cycle(tr, tt, span, dE_min_m, E1_m, dE_m, cmap)
    timings["splice"] = time.perf_counter() - t2
    res = RelaxationResult(model.name, float(theta_N_per_s), span, nan, nan, nan, float(finite_range_m), nan, nan,
                           tr, tt, cmap, timings_s=timings, notes=notes)
    if best is None:
        notes.append("no feasible (E1, dE): every splice has an infeasible part")
        res.solve_log = solver.collocation.log[n_log0:]
        timings["total"] = time.perf_counter() - t0
        return res
    E1, dE, J = best.E1_m, best.dE_m, best.cost_N_per_m
    res.E1_m, res.dE_m, res.cost_N_per_m = E1, dE, J
    res.optimum_search, res.degenerate, res.dE_min_m = best.polish, list(best.degenerate), float(dE_min_m)
    t3 = time.perf_counter()
    cyc = cycle_at(model, theta_N_per_s, command_altitudes, tr, tt, solver, E1, dE, finite_range_m, J,
                   realisable=not res.degenerate)
    timings["finite"] = time.perf_counter() - t3
    res.chattering_min_N_per_m = cyc.chattering_min_N_per_m
    res.finite_A, res.finite_C = cyc.finite_A, cyc.finite_C
    res.finite_cost_N_per_m = cyc.finite_cost_N_per_m
    res.profile = cyc.profile
    if cyc.reason:
        notes.append(cyc.reason)
    if res.degenerate:
        res.profile = None
        notes.append("degenerate optimum, not flown: " + "; ".join(res.degenerate))
    res.realisable = cyc.realisable
    if cyc.realisable is not None and cyc.realisable.reason:
        notes.append(f"realisable cycle: {cyc.realisable.reason}")
    res.solve_log = solver.collocation.log[n_log0:]
    timings["total"] = time.perf_counter() - t0
    return res
