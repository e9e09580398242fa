"""The relaxation cycle made dynamically consistent on the full point mass (docs/design.md §5.4, "Flying it").

The zeroth-order cycle (E1, dE) of `planner.methods.relaxation` splices level-flight transitions along
the command altitudes with constant-energy transients of zero range: it has corners (C_L jumps
at the switches, the paper's figure 14), and its finite transients swing 1-2 km of energy inside
a "constant-energy" climb, so a flight of its command altitudes leaves it. The realisable cycle
is the same cycle as the point mass can fly it: the periodic NLP of `planner.ocp.periodic_ocp`
(states h, V, gamma; controls n, tau; the exact ODE of the flights), started from the
zeroth-order cycle and kept on its structure and its energies:

- one thrust arc and one coast arc (phases coast - thrust - coast, the period beginning inside
  the coast arc, where gamma = 0 fixes the phase), each at the hull's throttle of the cycle's
  energies (`arc_throttle`: full and idle thrust on F4PM);
- E = E1 where the thrust arc begins and E = E2 where it ends, and every energy within the flown
  switch-energy tolerance of [E1, E2] (`energy_window`): the cheapest point-mass cycle a flight
  would count as this one;
- the period free.

Why this choice, rather than re-integrating the finite-transient cycle and closing it: the
re-integrated zeroth-order controls do not close (the frozen transients are not flyable), and
closing them is itself this NLP without its optimality; this one closes by construction, keeps
what the paper's cycle is (its energies, one thrust and one coast arc) and asks only what the
point mass can do inside it. Being the periodic problem with constraints added, its cost is at
least the periodic optimum J*: the step from the zeroth-order prediction to it is what the
energy-state approximation promises beyond the dynamics. It is flown with the track law, like
the periodic optimum, and checked the same way: DOP853 re-integration of its controls (closure
and cost) and every phase's mesh doubled.

Units: SI inside (m, m/s, rad, N, s); costs per metre N/m, in the JSON N/km.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from aircraft.fileio import finite_or_none
from planner.errors import InfeasibleError
from planner.methods.transitions import Transitions
from planner.ocp import switching
from planner.ocp.collocation import Phase
from planner.ocp.cycle_checks import reintegration_check
from planner.ocp.periodic_ocp import CycleSolution, PeriodicOCP, consistent_guess, cycle_intervals
from planner.ocp.switching import THRUST_SPLIT
from planner.tolerances import MESH_TOL, switch_energy_tolerance_m

RELAXATION_TRANSIENT_SHARE = 0.12   # the guess's climb and dive each over this share of the period
MESH_STEP_M = 1500.0                # about one interval per so many metres of period ...
MIN_INTERVALS, MAX_INTERVALS = 48, 144
SHARE_POWER = 0.75                  # the short thrust arc gets more than its share of the intervals
THROTTLE_LATITUDE = 0.01           # each arc flies the hull's throttle within this (`arc_throttle`)
MAX_REFINEMENTS = 2                # mesh doublings adopted before the mesh check's verdict ...
MAX_REFINED_INTERVALS = 600        # ... within this many intervals


def relaxation_guess(model, theta_N_per_s: float, E1_m: float, E2_m: float, transitions: Transitions, command,
                     origin: str = "thrust", n_points: int = 801) -> tuple[CycleSolution, float]:
    """(guess, period [m]) of the zeroth-order cycle E1 -> E2 (m): thrust along h_c1(E) from E1 to
    E2, climb at E2, coast along h_c0(E) down to E1, dive at E1, each transient over
    RELAXATION_TRANSIENT_SHARE of the period P = (R_B + R_D) / (1 - 2 share); R = 0 in the middle
    of the thrust arc (`origin` "thrust") or of the coast arc ("coast")."""
    b = transitions.coast.interval(E1_m, E2_m)
    d = transitions.thrust.interval(E1_m, E2_m)
    if not (b.feasible and d.feasible):
        raise InfeasibleError(f"relaxation cycle: no energy transition between {E1_m / 1e3:.2f} and "
                              f"{E2_m / 1e3:.2f} km ({b.reason or d.reason})")
    share_t = RELAXATION_TRANSIENT_SHARE
    period = (b.range_m + d.range_m) / (1.0 - 2.0 * share_t)
    sD = (1.0 - 2 * share_t) * d.range_m / (b.range_m + d.range_m)
    sB = (1.0 - 2 * share_t) * b.range_m / (b.range_m + d.range_m)
    u0 = 0.5 * sD if origin == "thrust" else sD + share_t + 0.5 * sB
    u = (np.linspace(0.0, 1.0, n_points) + u0) % 1.0
    k = np.array([0.0, sD, sD + share_t, sD + share_t + sB, 1.0])
    e = np.interp(u, k, [E1_m, E2_m, E2_m, E1_m, E1_m])
    w = np.interp(u, k, [0.0, 0.0, 1.0, 1.0, 0.0])
    w = w * w * (3.0 - 2.0 * w)
    h = (1.0 - w) * command.h_c1(e) + w * command.h_c0(e)
    tau = np.where(w < 0.5, command.tau_c1(e), command.tau_c0(e))
    return consistent_guess(theta_N_per_s, period, h, e, tau, model), float(period)


def intervals(period_m: float) -> int:
    """The mesh size for a period (m) at this cycle's MESH_STEP_M and bounds."""
    return cycle_intervals(period_m, MESH_STEP_M, MIN_INTERVALS, MAX_INTERVALS)


@dataclass
class RealisableCycle:
    """The relaxation cycle (E1, dE) on the full point mass: its solution and checks."""

    E1_m: float
    dE_m: float
    theta_N_per_s: float
    solution: CycleSolution | None = field(repr=False)
    checks: dict = field(default_factory=dict)
    attempts: list[str] = field(default_factory=list)
    reason: str | None = None          # why there is no cycle (None when there is one)

    @property
    def converged(self) -> bool:
        """A converged solution whose checks pass."""
        return self.solution is not None and self.solution.converged and self.reason is None

    @property
    def cost_N_per_m(self) -> float:
        """Its average cost J (N/m), NaN unless converged."""
        return self.solution.cost_N_per_m if self.converged else float("nan")

    def to_json(self) -> dict:
        """JSON-safe dict (costs in N/km, energies in m)."""
        s = self.solution if self.converged else None
        e = s.energy_m if s is not None else None
        return {"E1_m": self.E1_m, "dE_m": self.dE_m, "converged": self.converged, "reason": self.reason,
                "cost_N_per_km": finite_or_none(self.cost_N_per_m, 1e3),
                "period_m": float(s.period_m) if s is not None else None,
                "throttle_structure": s.structure if s is not None else None,
                "phase_shares": [float(v) for v in s.phase_shares] if s is not None else None,
                "energy_range_m": [float(e.min()), float(e.max())] if e is not None else None,
                "altitude_range_m": [float(s.altitude_m.min()), float(s.altitude_m.max())] if s is not None else None,
                "n_intervals": int(s.n_intervals) if s is not None else None,
                "checks": self.checks, "attempts": list(self.attempts)}


def energy_window(ocp: PeriodicOCP, E1_m: float, E2_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Per-point energy bounds (m) on a coast-thrust-coast mesh: E1 where the thrust arc begins,
    E2 where it ends, and everywhere within the flown switch-energy tolerance of [E1, E2]
    (`planner.tolerances`: what a flight of it may deviate by and still be this cycle). A window
    of exactly [E1, E2] is degenerate for IPOPT (the energy touches its bound at the pinned
    switch, where the dive still loses energy after the throttle opens) and does not converge."""
    tol = switch_energy_tolerance_m(E2_m - E1_m)
    lo, hi = np.full(ocp.P, float(E1_m) - tol), np.full(ocp.P, float(E2_m) + tol)
    for i, e in ((ocp.phase_points[1].start, E1_m), (ocp.phase_points[2].start, E2_m)):
        lo[i] = hi[i] = float(e)
    return lo, hi


def arc_phases(structure: switching.Structure, n_intervals: int, throttle: dict[str, tuple[float, float]],
               factor: int = 1) -> tuple[Phase, ...]:
    """The structure's phases on about `n_intervals` (times `factor`), each arc's throttle inside
    its `throttle` bounds."""
    sized = switching.phases(structure, n_intervals, THRUST_SPLIT, share_power=SHARE_POWER)
    return tuple(Phase(factor * ph.n_intervals, throttle[ph.label], ph.label, ph.grading) for ph in sized)


def arc_throttle(command, E1_m: float, E2_m: float) -> dict[str, tuple[float, float]]:
    """The thrust fraction bounds of the two arcs: the hull's throttle at the cycle's energies
    (the command altitudes' tau_c1 and tau_c0 over [E1, E2]), within THROTTLE_LATITUDE. A free
    throttle in either arc would let the coast arc cruise at part throttle, and the cycle
    dissolve into steady flight with a long period where cycles do not pay (theta = 1.6 kg/s)."""
    e = np.linspace(E1_m, E2_m, 21)
    t1, t0 = np.clip(command.tau_c1(e), 0.0, 1.0), np.clip(command.tau_c0(e), 0.0, 1.0)
    return {switching.THRUST: (max(0.0, float(t1.min()) - THROTTLE_LATITUDE), 1.0),
            switching.COAST: (0.0, min(1.0, float(t0.max()) + THROTTLE_LATITUDE))}


def _solve_on(model, guess: CycleSolution, phases: tuple[Phase, ...], theta: float, E1: float, E2: float,
              period_m: float, shares) -> CycleSolution:
    ocp = PeriodicOCP(model, phases=phases)
    return ocp.solve(guess, period_m, theta, (E1, E2), period_free=True, shares=shares,
                     energy_bounds_m=energy_window(ocp, E1, E2))


def _mesh_doubled(model, sol: CycleSolution, phases: tuple[Phase, ...], theta: float, E1: float,
                  E2: float) -> tuple[dict, CycleSolution]:
    """(check, the doubled solution): the cycle re-solved on `phases` (its own with every phase's
    intervals doubled): J must move < MESH_TOL."""
    fine = _solve_on(model, sol, phases, theta, E1, E2, sol.period_m, sol.phase_shares)
    if not fine.converged:
        return {"ok": False, "status": fine.status}, fine
    rel = (fine.cost_N_per_m - sol.cost_N_per_m) / sol.cost_N_per_m
    return ({"ok": bool(abs(rel) <= MESH_TOL), "n_intervals": int(sol.n_intervals),
             "n_intervals_doubled": int(fine.n_intervals), "cost_doubled_N_per_km": float(fine.cost_N_per_m * 1e3),
             "cost_rel_diff": float(rel), "limit_rel": MESH_TOL}, fine)


def _doubled(sol: CycleSolution, throttle: dict) -> tuple[Phase, ...]:
    return tuple(Phase(2 * n, throttle[k], k, switching.PHASE_GRADING)
                 for n, k in zip(sol.phase_intervals, sol.phase_labels, strict=True))


def realisable_cycle(model, theta_N_per_s: float, E1_m: float, dE_m: float, transitions: Transitions,
                     command) -> RealisableCycle:
    """The realisable cycle of (E1, dE) (m) at theta (N/s) (module docstring), its checks run; a
    solve that fails or a check that fails is its `reason`, never a number."""

    E1, E2 = float(E1_m), float(E1_m + dE_m)
    out = RealisableCycle(E1, float(dE_m), float(theta_N_per_s), None)
    try:
        guess, period = relaxation_guess(model, theta_N_per_s, E1, E2, transitions, command, origin="coast")
    except InfeasibleError as e:
        out.reason = str(e)
        return out
    structure = switching.from_guess(guess, THRUST_SPLIT, coast_first=True)
    throttle = arc_throttle(command, E1, E2)
    n = intervals(period)
    sol = _solve_on(model, guess, arc_phases(structure, n, throttle), theta_N_per_s, E1, E2, period, structure.shares)
    out.attempts.append(f"N={sol.n_intervals} {structure.name}, P {period / 1e3:.1f} km start: " + (
        f"J {sol.cost_N_per_m * 1e3:.4f} N/km, P {sol.period_m / 1e3:.1f} km" if sol.converged else sol.status))
    if sol.converged and intervals(sol.period_m) > n:
        # the period grew past the mesh's resolution: once more on the mesh its period asks for
        st = switching.from_guess(sol, THRUST_SPLIT, True)
        finer = _solve_on(model, sol, arc_phases(st, intervals(sol.period_m), throttle), theta_N_per_s, E1, E2,
                          sol.period_m, st.shares)
        out.attempts.append(f"N={finer.n_intervals}: " + (
            f"J {finer.cost_N_per_m * 1e3:.4f} N/km, P {finer.period_m / 1e3:.1f} km" if finer.converged
            else finer.status))
        if finer.converged:
            sol, n = finer, intervals(sol.period_m)
    out.solution = sol
    if not sol.converged:
        out.reason = f"the periodic NLP from the relaxation cycle did not converge ({sol.status})"
        return out
    # refined while mesh doubling moves J by more than MESH_TOL: the doubled solution is the more
    # accurate one, and its own doubling is its check
    for _ in range(MAX_REFINEMENTS + 1):
        mesh, fine = _mesh_doubled(model, sol, _doubled(sol, throttle), theta_N_per_s, E1, E2)
        if mesh["ok"] or not fine.converged or fine.n_intervals > MAX_REFINED_INTERVALS:
            break
        out.attempts.append(f"mesh doubling moved J by {mesh['cost_rel_diff']:+.1e}: refined to N={fine.n_intervals}, "
                            f"J {fine.cost_N_per_m * 1e3:.4f} N/km")
        sol = fine
    out.solution = sol
    out.checks = {"reintegration": reintegration_check(model, sol), "mesh": mesh,
                  "throttle_bounds": {k: list(v) for k, v in throttle.items()}}
    failed = [k for k in ("reintegration", "mesh") if not out.checks[k].get("ok")]
    if failed:
        out.reason = f"checks failed: {', '.join(failed)}"
    return out
