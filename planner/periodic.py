"""The exact periodic optimum on the point mass (DESIGN 5.5; method `periodic`).

The NLP is `planner.periodic_ocp.PeriodicOCP` (states h, V, gamma over range, controls n, tau,
period P fixed or free, minimise (fuel + theta time) / P) on the one transcription. This module
finds its optimum the way `planner.averaging` finds the frozen-energy one:

1. starts (`make_start`; `explore_starts` runs step 2 on each): the steady-state optimum with an
   altitude sinusoid at constant energy, the zeroth-order relaxation cycle of the same plan
   (energy rising along h_c1(E) over the thrust arc's share of the period, falling along h_c0(E),
   smoothstep climbs and dives between), the longest converged averaging wave the exploration
   mesh resolves (its h, gamma, n, tau at its frozen energy);
2. per start (`PeriodicSolver.optimise`, on the coarser exploration mesh EXPLORE_*): one
   single-phase solve at the start's period, the throttle structure read off it
   (`planner.switching.from_guess`: where tau crosses SPLIT; the period starts on the arc holding
   gamma = 0), then one multi-phase solve with the switches on free phase boundaries and the
   period free; a start whose single-phase solution has no throttle switch collapsed to one arc
   (steady flight, or a singular cycle): that solution is its outcome;
3. the best start's cycle is polished (`PeriodicSolver.polish`) on the answer's mesh (MESH_*,
   phases ~ share^SHARE_POWER), checked against the minimum principle (`hamiltonian`) and refined
   from the switching function (`planner.switching.refine`) while it fails; phases squeezed to
   nothing are merged away (`without_squeezed`);
4. its checks (`checks`): DOP853 re-integration of the full ODE under its controls (closure of h,
   V, gamma and the cost against the NLP's), every phase's intervals doubled (J must move
   < MESH_TOL), the minimum principle on it (H flat, tau minimising H pointwise or the refinement
   it asks for rejected, the switching function ~0 at the switches);
5. the period sweep: fixed periods from the best one outward, each warm-started from its
   neighbour (`rescaled`: h(s), V(s) kept, their excursions grown with the period, tan(gamma) and
   n - 1 rescaled; IPOPT's WARM_START_OPTIONS), on the best's structure, on the coarser SWEEP_* mesh.

Speed (issues 14, 17): the NLP's exact Hessian is most of a solve (the tables' second derivatives),
so the midpoint controls are variables (`PeriodicOCP`: 6 colours, not 10); the meshes are as coarse
as the checks allow (the answer's mesh check moves J by ~1e-6 against a limit of 5e-4); the
starts explore coarse and only the best is polished, refined and checked.

Where no cycle beats steady flight by BEAT_REL_TOL, the answer is the steady state
(`beats_steady` False) and the best non-steady cycle is reported beside it.

Units: SI inside (m, m/s, rad, N, s); costs per metre N/m, in the JSON N/km.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from aircraft.fileio import finite_or_none
from aircraft.units import G0_M_PER_S2

from . import switching
from .averaging import HamiltonianEstimate
from .collocation import MIN_PHASE_SHARE, Phase, integrate_controls
from .cycle_profile import cycle_profile
from .dynamics import PointMass
from .errors import InfeasibleError, SolverError
from .parallel import map_forked
from .periodic_ocp import CycleSolution, PeriodicOCP, consistent_guess, guess_solution
from .profile import Profile
from .realisable import relaxation_guess

SPLIT = 0.5                    # tau above it: a thrust arc, below: a coast arc
MESH_STEP_M = 1500.0           # about one interval per MESH_STEP_M of period ...
MIN_INTERVALS = 48             # ... between these
MAX_INTERVALS = 120
EXPLORE_STEP_M = 2500.0        # the starts' solves (structure detection, their own optimum): coarser
EXPLORE_MIN_INTERVALS = 32
EXPLORE_MAX_INTERVALS = 96
SHARE_POWER = 0.75              # intervals per phase ~ share^SHARE_POWER: the short thrust arc, where H
                               # and the costates change fastest, gets more than its share
SWEEP_STEP_M = 4000.0          # the period sweep's coarser mesh (J(P) for the figure) ...
SWEEP_MIN_INTERVALS = 24
SWEEP_MAX_INTERVALS = 64
DEFAULT_PERIODS_M = (20e3, 40e3, 80e3, 150e3, 300e3)
QUICK_PERIODS_M = (40e3,)
START_CLASSES = ("steady", "relaxation", "averaging")
QUICK_START_CLASSES = ("steady",)
STEADY_START_PERIOD_M = 80e3
STEADY_START_AMPLITUDE_M = 500.0
# IPOPT in the period sweep, each solve from its neighbour's solution stretched: the interior point
# starts near the guess (bound push) with a small barrier, monotone, instead of re-centring a
# bang-bang throttle that already sits on its bounds (150 km from the 92 km optimum: 26 to 44
# iterations, not 123 to 149). A solve from the same cycle on a coarser mesh (polish, mesh check)
# converges in ~10 adaptive iterations and is slower this way.
WARM_START_OPTIONS = {"mu_strategy": "monotone", "mu_init": 1e-4, "bound_push": 1e-6, "bound_frac": 1e-6}
BEAT_REL_TOL = 1e-4            # a cycle beats steady flight when it is this much cheaper
MIN_CYCLE_SPAN_M = 5.0         # below this energy + altitude span a "cycle" is steady flight
MAX_STRUCTURE_CHANGES = 3
TAU_CHECK_POINTS = 51
TAU_VIOLATION_LIMIT_PCT = 0.1  # tau minimises H within this (% of |mean H|)
H_SPREAD_LIMIT_PCT = 1.0       # H flat within this (max - min, % of |mean H|)
SWITCH_LIMIT = 0.05            # |switching function| at a switch, of its largest |value| on the period
MESH_TOL = 5e-4                # mesh doubling moves J by less than this (relative)
REINTEGRATION_TOL = 5e-4       # re-integrated cost within this of the NLP's (relative)


def periodic_intervals(period_m: float, step_m: float = MESH_STEP_M, min_intervals: int = MIN_INTERVALS,
                       max_intervals: int = MAX_INTERVALS) -> int:
    """Mesh size for a period [m]: one interval per `step_m`, multiple of 4, bounded."""
    n = int(math.ceil(period_m / step_m / 4.0) * 4)
    return int(min(max(n, min_intervals), max_intervals))


# -- results ----------------------------------------------------------------------------------
@dataclass
class StartOutcome:
    """One start class: where it began, every attempt, and what it converged to."""
    start: str
    period_start_m: float
    converged: bool
    status: str
    cost_N_per_m: float
    period_m: float
    structure: str
    attempts: list[str] = field(default_factory=list)
    solve_time_s: float = 0.0
    solution: CycleSolution | None = field(default=None, repr=False)

    @property
    def is_cycle(self) -> bool:
        """Converged to a real oscillation (not collapsed to steady flight)."""
        return self.converged and self.solution is not None and cycle_span_m(self.solution) > MIN_CYCLE_SPAN_M

    def to_json(self) -> dict:
        """JSON-ready (costs in N/km)."""
        return {"start": self.start, "period_start_m": float(self.period_start_m), "converged": self.converged,
                "status": self.status, "cost_N_per_km": finite_or_none(self.cost_N_per_m, 1e3),
                "period_m": finite_or_none(self.period_m), "structure": self.structure,
                "collapsed_to_steady": bool(self.converged and not self.is_cycle),
                "attempts": list(self.attempts), "solve_time_s": float(self.solve_time_s)}


@dataclass
class SweepPoint:
    """The cycle at one fixed period P [m]."""
    period_m: float
    converged: bool
    status: str
    cost_N_per_m: float
    structure: str
    minimum_principle_ok: bool
    solution: CycleSolution | None = field(default=None, repr=False)

    def to_json(self) -> dict:
        """JSON-ready (costs in N/km)."""
        s = self.solution
        return {"period_m": float(self.period_m), "converged": self.converged, "status": self.status,
                "cost_N_per_km": finite_or_none(self.cost_N_per_m, 1e3), "structure": self.structure,
                "minimum_principle_ok": bool(self.minimum_principle_ok),
                "energy_span_m": float(np.ptp(s.energy_m)) if s is not None else None,
                "altitude_span_m": float(np.ptp(s.altitude_m)) if s is not None else None}


@dataclass
class PeriodicResult:
    """The periodic optimum at one theta [N/s]: best cycle, its checks, the starts and the sweep."""
    aircraft: str
    theta_N_per_s: float
    steady_cost_N_per_m: float
    steady_energy_m: float
    best: CycleSolution | None            # best non-steady cycle (None if every start collapsed)
    beats_steady: bool
    checks: dict
    hamiltonian: HamiltonianEstimate | None
    starts: list[StartOutcome]
    sweep: list[SweepPoint]
    timings_s: dict = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    best_start: str | None = None         # the start class whose cycle was polished into `best`
    best_attempts: list[str] = field(default_factory=list)   # the polish's solves on the answer's mesh

    @property
    def cost_N_per_m(self) -> float:
        """The periodic optimum's cost [N/m]: the best cycle's, or the steady state's if none wins."""
        return self.best.cost_N_per_m if self.beats_steady else self.steady_cost_N_per_m

    def to_json(self) -> dict:
        """The `periodic` section of the plan JSON."""
        b = self.best
        cycle = _cycle_json(b, self.checks) if b is not None else None
        if self.beats_steady:
            best = cycle
        else:
            best = {"period_m": None, "cost_N_per_km": finite_or_none(self.steady_cost_N_per_m, 1e3),
                    "energy_span_m": 0.0, "altitude_span_m": 0.0, "throttle_structure": "steady",
                    "energy_m": finite_or_none(self.steady_energy_m), "checks": {}}
        return {"aircraft": self.aircraft, "theta_N_per_s": self.theta_N_per_s,
                "beats_steady": bool(self.beats_steady), "best": best, "best_cycle": cycle,
                "steady_cost_N_per_km": finite_or_none(self.steady_cost_N_per_m, 1e3),
                "sweep": [p.to_json() for p in self.sweep], "starts": [s.to_json() for s in self.starts],
                "best_start": self.best_start, "best_attempts": list(self.best_attempts),
                "timings_s": self.timings_s, "notes": self.notes}


def _cycle_json(b: CycleSolution, checks: dict) -> dict:
    e = b.energy_m
    return {"period_m": float(b.period_m), "cost_N_per_km": finite_or_none(b.cost_N_per_m, 1e3),
            "energy_span_m": float(np.ptp(e)), "altitude_span_m": float(np.ptp(b.altitude_m)),
            "energy_range_m": [float(e.min()), float(e.max())],
            "altitude_range_m": [float(b.altitude_m.min()), float(b.altitude_m.max())],
            "mach_range": [float(b.mach.min()), float(b.mach.max())],
            "throttle_structure": b.structure,
            "phase_shares": [float(v) for v in b.phase_shares] if b.phase_shares is not None else None,
            "n_intervals": int(b.n_intervals), "checks": checks}


def cycle_span_m(sol: CycleSolution) -> float:
    """Peak-to-peak energy plus altitude along a solution [m]: ~0 for steady flight."""
    return float(np.ptp(sol.energy_m) + np.ptp(sol.altitude_m))


# -- the Hamiltonian from the multipliers --------------------------------------------------------
def _at_midpoints(model, sol: CycleSolution, tau=None) -> PointMass:
    mid = np.asarray(sol.interval_start) + 1
    t = sol.thrust_fraction[mid] if tau is None else np.full(len(mid), float(tau))
    return PointMass(model, sol.altitude_m[mid], sol.speed_m_s[mid], sol.gamma_rad[mid], sol.load_factor[mid], t,
                     sol.theta_N_per_s)


def hamiltonian(model, sol: CycleSolution, split: float = SPLIT) -> HamiltonianEstimate:
    """H = c + lambda_h dh/dR + lambda_V dV/dR + lambda_gamma dgamma/dR at the interval midpoints
    (N/m), from the costates of the total-cost problem; the throttle checked against it over a
    tau grid (n and the states held), and the switching function (least H above `split` minus
    least H below it: < 0 where thrust minimises H). At a free period H = J."""
    if not sol.converged or sol.lambda_h is None:
        return HamiltonianEstimate.nan()

    def h_of(pm):
        return (pm.cost_N_per_m + sol.lambda_h * pm.altitude_rate + sol.lambda_V * pm.speed_rate_per_s
                + sol.lambda_gamma * pm.gamma_rate_rad_per_m)
    Hm = h_of(_at_midpoints(model, sol))
    mean = float(np.mean(Hm))
    grid = np.linspace(0.0, 1.0, TAU_CHECK_POINTS)
    h_grid = np.array([h_of(_at_midpoints(model, sol, t)) for t in grid])
    h_min = np.min(np.vstack([h_grid, Hm]), axis=0)
    sw = np.min(h_grid[grid > split], axis=0) - np.min(h_grid[grid <= split], axis=0)
    mid = np.asarray(sol.interval_start) + 1
    return HamiltonianEstimate(sol.range_m[mid], Hm, sol.lambda_h, sol.lambda_gamma, math.nan, mean,
                               float(np.ptp(Hm) / abs(mean) * 100.0), float(np.std(Hm) / abs(mean) * 100.0),
                               switching_N_per_m=sw, tau_violation_pct=float(np.max(Hm - h_min) / abs(mean) * 100.0))


def switching_at_switches(sol: CycleSolution, H: HamiltonianEstimate) -> float:
    """Largest, over the switches, of the smaller |switching function| at the two midpoints beside
    the switch, as a share of its largest |value| on the period (0 if there is no switch)."""
    if len(sol.phase_intervals) < 2 or H.switching_N_per_m.size == 0:
        return 0.0
    sw = np.abs(H.switching_N_per_m)
    first = np.cumsum([0] + list(sol.phase_intervals))
    vals = [min(sw[first[p] - 1], sw[first[p]]) for p in range(1, len(sol.phase_intervals))]
    return float(max(vals) / max(sw.max(), 1e-300))


def minimum_principle(sol: CycleSolution, H: HamiltonianEstimate, rejected_rises=()) -> dict:
    """The minimum-principle check as JSON: H flat, tau minimising H, switching ~0 at switches.

    A tau violation above its limit still passes when the refinement it suggests was solved and
    raised J (`rejected_rises`): inserting the arc the switching function asks for does not pay,
    so the wrong-signed midpoints are a touch of the switching function at zero, resolved only
    to the costates' accuracy; the JSON says which applied."""
    at_sw = switching_at_switches(sol, H)
    tau_ok = H.tau_violation_pct <= TAU_VIOLATION_LIMIT_PCT
    ok = bool(H.spread_pct <= H_SPREAD_LIMIT_PCT and (tau_ok or len(rejected_rises) > 0)
              and at_sw <= SWITCH_LIMIT)
    J = sol.cost_N_per_m
    return {"ok": ok, "evaluated_on_n_intervals": int(sol.n_intervals),
            "tau_check": "pointwise" if tau_ok else (
                "refinement rejected (J rose by " + ", ".join(f"{r:.2e}" for r in rejected_rises) + ")"
                if rejected_rises else "failed"),
            "hamiltonian_mean_N_per_km": finite_or_none(H.mean_N_per_m, 1e3),
            "hamiltonian_spread_pct": finite_or_none(H.spread_pct),
            "hamiltonian_minus_cost_pct": finite_or_none((H.mean_N_per_m - J) / J * 100.0),
            "tau_violation_pct": finite_or_none(H.tau_violation_pct),
            "switching_at_switches_rel": finite_or_none(at_sw),
            "limits": {"spread_pct": H_SPREAD_LIMIT_PCT, "tau_violation_pct": TAU_VIOLATION_LIMIT_PCT,
                       "switching_at_switches_rel": SWITCH_LIMIT}}


def _mp_ok(sol: CycleSolution, H: HamiltonianEstimate) -> bool:
    return bool(sol.converged and minimum_principle(sol, H)["ok"])


# -- starts ------------------------------------------------------------------------------------
def steady_start(model, theta_N_per_s: float, steady_point, period_m: float = STEADY_START_PERIOD_M,
                 amplitude_m: float = STEADY_START_AMPLITUDE_M, n_points: int = 401) -> CycleSolution:
    """The steady-state optimum with an altitude sinusoid of `amplitude_m` at its energy."""
    s = np.linspace(0.0, 1.0, n_points)
    h = steady_point.altitude_m + amplitude_m * np.sin(2.0 * np.pi * s)
    e = np.full_like(s, steady_point.energy_m)
    return consistent_guess(theta_N_per_s, period_m, h, e, np.full_like(s, steady_point.thrust_fraction), model)


def relaxation_start(model, theta_N_per_s: float, relaxation, command) -> tuple:
    """(guess, period [m]) of the zeroth-order relaxation cycle (E1, dE) (`planner.realisable.
    relaxation_guess`, R = 0 mid-thrust)."""
    return relaxation_guess(model, theta_N_per_s, relaxation.E1_m, relaxation.E1_m + relaxation.dE_m,
                            relaxation.transitions, command)


def averaging_start(model, theta_N_per_s: float, averaging,
                    max_period_m: float = EXPLORE_MAX_INTERVALS * EXPLORE_STEP_M) -> tuple:
    """(guess, period [m]) of the longest converged averaging wave the exploration mesh resolves
    (wavelength <= `max_period_m`, m: EXPLORE_STEP_M per interval at most; the shortest converged
    wave where none does): its h, gamma, n, tau with V from its frozen energy.

    A longer wave is squeezed onto EXPLORE_MAX_INTERVALS: F4PM's 500 km wave at theta = 0, 5.2 km
    an interval, took 307 IPOPT iterations to break into 7 thrust arcs, whose fundamental then
    polished to J 39.9926 N/km; its 160 km wave takes 126 and leads to a lower cycle, 39.9741."""
    ok = averaging.converged()
    if not ok:
        raise InfeasibleError("averaging start: no converged averaging wavelength")
    fit = [x for x in ok if x.wavelength_m <= max_period_m * (1.0 + 1e-9)]
    w = max(fit, key=lambda x: x.wavelength_m) if fit else min(ok, key=lambda x: x.wavelength_m)
    s = w.solution
    V = np.asarray(model.speed_from_energy_m_s(s.energy_m, s.altitude_m), float)
    g = guess_solution(theta_N_per_s, s.final_range_m, s.range_m, s.altitude_m, V, s.gamma_rad, s.load_factor,
                       s.thrust_fraction)
    return g, float(s.final_range_m)


def rescaled(sol: CycleSolution, period_m: float, energy_range_m=None) -> CycleSolution:
    """A solution stretched to another period, its phases kept.

    Without `energy_range_m`: h(s), V(s), tau(s) kept, tan(gamma) * k, n - 1 * k^2 (k = P_old /
    P_new). With it [m]: the excursions of h and E about their means grow with the period too,
    by q = P_new / P_old (the energy a thrust arc gains is its excess times its length), as far as
    the energy range and a kinetic height of half the solution's least allow; the slopes then
    scale by q k and n - 1 by q k^2. Either way a guess, not a solution."""
    k = sol.period_m / period_m
    q = _excursion_growth(sol, 1.0 / k, energy_range_m) if energy_range_m is not None else 1.0
    h, e = sol.altitude_m, sol.energy_m
    h2 = h.mean() + q * (h - h.mean())
    v2 = np.sqrt(2.0 * G0_M_PER_S2 * (e.mean() + q * (e - e.mean()) - h2))
    g = guess_solution(sol.theta_N_per_s, period_m, sol.range_m * (1.0 / k), h2, v2,
                       np.arctan(np.tan(sol.gamma_rad) * q * k), 1.0 + (sol.load_factor - 1.0) * q * k * k,
                       sol.thrust_fraction)
    g.phase_shares, g.phase_intervals, g.phase_labels = sol.phase_shares, sol.phase_intervals, sol.phase_labels
    return g


def _excursion_growth(sol: CycleSolution, ratio: float, energy_range_m) -> float:
    """`ratio`, capped so that E stays inside `energy_range_m` [m] and E - h above half its least."""
    e, h = sol.energy_m, sol.altitude_m
    de, dkin = e - e.mean(), (e - h) - (e.mean() - h.mean())
    caps = [ratio]
    if de.max() > 0:
        caps.append((energy_range_m[1] - e.mean()) / de.max())
    if de.min() < 0:
        caps.append((energy_range_m[0] - e.mean()) / de.min())
    if dkin.min() < 0:
        caps.append(((e.mean() - h.mean()) - 0.5 * (e - h).min()) / -dkin.min())
    return float(max(min(caps), 0.0))


def without_squeezed(structure: switching.Structure) -> switching.Structure:
    """`structure` with every inner phase squeezed to <= 2 MIN_PHASE_SHARE merged with its two
    neighbours (a phase the solver shrank to nothing is no arc; at a free period it is often a
    second cycle given up), unless fewer than three phases would be left."""
    kinds, shares = list(structure.kinds), list(structure.shares)
    p = 1
    while p < len(kinds) - 1 and len(kinds) > 3:
        if shares[p] <= 2.0 * MIN_PHASE_SHARE:
            shares[p - 1:p + 2] = [shares[p - 1] + shares[p] + shares[p + 1]]
            kinds[p - 1:p + 2] = [kinds[p - 1]]
            p = max(p - 1, 1)
        else:
            p += 1
    return switching.Structure(tuple(kinds), tuple(shares))


# -- the solver --------------------------------------------------------------------------------
class PeriodicSolver:
    """Cache of periodic NLPs by mesh (phases) and the per-start optimisation."""

    def __init__(self, model, energy_range_m, ipopt_options: dict | None = None):
        self.model = model
        self.energy_range_m = (float(energy_range_m[0]), float(energy_range_m[1]))
        self.ipopt_options = ipopt_options or {}
        self._ocps: dict[tuple, PeriodicOCP] = {}
        self.log: list[dict] = []

    @property
    def build_time_s(self) -> float:
        """Wall time spent building NLPs so far [s]."""
        return sum(o.build_time_s for o in self._ocps.values())

    def ocp(self, phases: tuple[Phase, ...], warm: bool = False) -> PeriodicOCP:
        """The cached NLP for a mesh (built on first use); `warm`: its IPOPT takes
        WARM_START_OPTIONS (the sweep's solves, each from its neighbour)."""
        key = (phases, bool(warm))
        if key not in self._ocps:
            opts = {**(WARM_START_OPTIONS if warm else {}), **self.ipopt_options}
            self._ocps[key] = PeriodicOCP(self.model, phases=phases, ipopt_options=opts)
        return self._ocps[key]

    def solve(self, guess: CycleSolution, period_m: float, theta_N_per_s: float, phases: tuple[Phase, ...],
              period_free: bool, shares=None, warm: bool = False) -> CycleSolution:
        """One solve on `phases` from `guess`; logged."""
        sol = self.ocp(phases, warm).solve(guess, period_m, theta_N_per_s, self.energy_range_m, period_free, shares)
        self.log.append(sol.summary())
        return sol

    def on_structure(self, guess: CycleSolution, structure: switching.Structure, n_intervals: int,
                     theta_N_per_s: float, period_m: float, period_free: bool, attempts: list[str],
                     max_changes: int = MAX_STRUCTURE_CHANGES, warm: bool = False):
        """Solve on `structure`; while the minimum principle fails, refine the structure from the
        switching function (`planner.switching.refine`, at most `max_changes`, never one already
        tried). A refinement that raises J is rejected: the wrong-signed stretch is then a touch
        of the switching function, not a missing arc (noted in `attempts` and returned).
        Returns (best solution, its H or None if it failed, J rises of the rejected refinements)."""
        results, tried, rises = [], set(), []
        for _ in range(max_changes + 1):
            tried.add(structure.name)
            ph = switching.phases(structure, n_intervals, SPLIT, share_power=SHARE_POWER)
            sol = self.solve(guess, period_m, theta_N_per_s, ph, period_free, structure.shares, warm)
            if not sol.converged:
                attempts.append(f"N={sol.n_intervals} {structure.name}: {sol.status}")
                break
            H = hamiltonian(self.model, sol)
            attempts.append(f"N={sol.n_intervals} {structure.name}: J {sol.cost_N_per_m * 1e3:.4f} N/km, "
                            f"P {sol.period_m / 1e3:.1f} km, tau violation {H.tau_violation_pct:.3g} %")
            if results and sol.cost_N_per_m > results[0][0].cost_N_per_m:
                rises.append(float(sol.cost_N_per_m / results[0][0].cost_N_per_m - 1.0))
                attempts.append(f"refinement rejected: J rose by {rises[-1]:.2e} (a touch of the switching "
                                "function, not a missing arc)")
                break
            results.insert(0, (sol, H))
            if _mp_ok(sol, H):
                break
            better = switching.refine(sol, H.switching_N_per_m, H.mean_N_per_m)
            if better is None or better.name in tried:
                break
            structure, guess = better, sol
        if not results:
            return sol, None, rises
        return results[0][0], results[0][1], rises

    def optimise(self, name: str, guess: CycleSolution, period_m: float, theta_N_per_s: float) -> StartOutcome:
        """One start, on the exploration mesh (EXPLORE_*): single-phase solve at its period,
        structure detected, one multi-phase solve with the period free (see the module docstring;
        the minimum-principle check and the refinement it asks for are the best start's, `polish`)."""
        attempts: list[str] = []
        n1 = periodic_intervals(period_m, EXPLORE_STEP_M, EXPLORE_MIN_INTERVALS, EXPLORE_MAX_INTERVALS)
        t0 = time.perf_counter()
        sol1 = self.solve(guess, period_m, theta_N_per_s, (Phase(n1),), False)
        attempts.append(f"N={n1} single phase, P {period_m / 1e3:.1f} km: " + (
            f"J {sol1.cost_N_per_m * 1e3:.4f} N/km" if sol1.converged else sol1.status))
        if not sol1.converged:
            return StartOutcome(name, period_m, False, sol1.status, math.nan, math.nan, "none", attempts,
                                time.perf_counter() - t0)
        k = thrust_arcs(sol1)
        if k > 1:
            sol1, period_m = self.fundamental(sol1, k, theta_N_per_s, attempts)
        try:
            structure = switching.from_guess(sol1, SPLIT, coast_first=True)
        except ValueError:
            attempts.append("no throttle switch: one arc (steady flight or a singular cycle)")
            return StartOutcome(name, period_m, True, sol1.status, sol1.cost_N_per_m, sol1.period_m, "single",
                                attempts, time.perf_counter() - t0, sol1)
        sol, _, _ = self.on_structure(sol1, structure, n1, theta_N_per_s, period_m, True, attempts, max_changes=0)
        best = sol if sol.converged and sol.cost_N_per_m <= sol1.cost_N_per_m * (1 + 1e-9) else sol1
        return StartOutcome(name, period_m, True, best.status, best.cost_N_per_m, best.period_m, best.structure,
                            attempts, time.perf_counter() - t0, best)

    def fundamental(self, sol1: CycleSolution, k: int, theta_N_per_s: float, attempts: list[str]):
        """(solution, period [m]): a single-phase solution holding k thrust arcs re-solved on its
        first k-th (from gamma = 0). A cycle repeated k times costs the same per metre, but the
        minimal period is the cycle to fly and to check (over k periods the open-loop
        re-integration diverges: the phugoid is unstable under fixed controls). Kept if it costs no
        more than MESH_TOL more per metre than the k-fold one; otherwise the k arcs are a real
        multi-arc cycle and stay."""
        P = sol1.period_m / k
        keep = sol1.range_m <= P * (1.0 + 1e-9)
        g = guess_solution(theta_N_per_s, P, sol1.range_m[keep], sol1.altitude_m[keep], sol1.speed_m_s[keep],
                           sol1.gamma_rad[keep], sol1.load_factor[keep], sol1.thrust_fraction[keep])
        n = periodic_intervals(P, EXPLORE_STEP_M, EXPLORE_MIN_INTERVALS, EXPLORE_MAX_INTERVALS)
        sol = self.solve(g, P, theta_N_per_s, (Phase(n),), False)
        ok = sol.converged and sol.cost_N_per_m <= sol1.cost_N_per_m * (1.0 + MESH_TOL)
        attempts.append(f"{k} thrust arcs: fundamental period {P / 1e3:.1f} km, N={n}: " + (
            f"J {sol.cost_N_per_m * 1e3:.4f} N/km" if sol.converged else sol.status)
            + ("" if ok else " -- kept the multi-arc cycle"))
        return (sol, P) if ok else (sol1, sol1.period_m)

    def polish(self, sol: CycleSolution, theta_N_per_s: float, max_changes: int = 1):
        """The best start's cycle re-solved on the answer's mesh (MESH_*, period free), checked
        against the minimum principle and refined while it asks (`on_structure`, `max_changes`);
        phases the solver squeezed to nothing are merged away and the cycle solved again (kept if
        J does not rise by more than MESH_TOL: the same cycle without its empty phases).
        Returns (solution, H or None, attempts, J rises of rejected refinements)."""
        attempts: list[str] = []
        out, H, rises = sol, None, []
        structure = without_squeezed(switching.from_guess(sol, SPLIT, coast_first=True))
        for _ in range(2):
            n = periodic_intervals(out.period_m)
            if out is not sol and structure.kinds == out.phase_labels:
                break
            if out is not sol:
                attempts.append(f"phases squeezed to nothing: {out.structure} -> {structure.name}")
            new, new_H, new_rises = self.on_structure(out, structure, n, theta_N_per_s, out.period_m, True, attempts,
                                                      max_changes=max_changes)
            if out is not sol and not (new.converged and new.cost_N_per_m <= out.cost_N_per_m * (1 + MESH_TOL)):
                attempts.append("merged structure rejected: " + (
                    f"J rose by {new.cost_N_per_m / out.cost_N_per_m - 1:.2e}" if new.converged else new.status))
                break
            out, H, rises = new, new_H, new_rises
            if not out.converged:
                break
            structure = without_squeezed(switching.from_guess(out, SPLIT, coast_first=True))
        return out, H, attempts, rises

    def refined_mesh(self, sol: CycleSolution, theta_N_per_s: float, factor: float = 2.0):
        """A multi-phase solution re-solved on its structure, period free, with every phase's
        intervals times `factor` (no refinement: the structure is the one checked); returns
        (solution, attempts)."""
        phases = tuple(switching.phase(k, int(round(factor * n)), SPLIT)
                       for n, k in zip(sol.phase_intervals, sol.phase_labels, strict=True))
        out = self.solve(sol, sol.period_m, theta_N_per_s, phases, True)
        attempts = [f"N={out.n_intervals} {out.structure}: " + (
            f"J {out.cost_N_per_m * 1e3:.4f} N/km, P {out.period_m / 1e3:.1f} km" if out.converged else out.status)]
        return out, attempts

    def chains(self, best: CycleSolution, periods_m) -> tuple[list[float], list[float]]:
        """The period sweep's two chains (periods in m, each in the order solved): up from the
        best's period and down from it. They are independent (`chain`): fixed periods outward
        from the best, on the coarser SWEEP_STEP_M mesh (J(P) is a figure, not the answer)."""
        periods = sorted(float(p) for p in periods_m)
        return ([p for p in periods if p >= best.period_m], [p for p in reversed(periods) if p < best.period_m])

    def chain(self, best: CycleSolution, periods_m: list[float], theta_N_per_s: float) -> list[SweepPoint]:
        """The sweep's points at fixed periods `periods_m` in order, each from the last converged one
        (or `best`), rescaled (`rescaled`), on its structure, with IPOPT's WARM_START_OPTIONS."""
        out, last = [], best
        for p in periods_m:
            n = periodic_intervals(p, SWEEP_STEP_M, SWEEP_MIN_INTERVALS, SWEEP_MAX_INTERVALS)
            sol, H, _ = self.on_structure(rescaled(last, p, self.energy_range_m),
                                          switching.from_guess(last, SPLIT, True), n, theta_N_per_s, p, False,
                                          [], max_changes=0, warm=True)
            ok = sol.converged and H is not None
            out.append(SweepPoint(p, ok, sol.status, sol.cost_N_per_m if ok else math.nan,
                                  sol.structure if ok else "none", bool(ok and _mp_ok(sol, H)),
                                  sol if ok else None))
            if ok:
                last = sol
        return out


# -- checks ------------------------------------------------------------------------------------
def _full_rhs(model, theta_N_per_s: float):
    """(h, V, gamma, n, tau) -> (dh, dV, dgamma, cost, fuel, time per metre) as one CasADi
    function: `planner.dynamics.PointMass`, the NLP's ODE, for the re-integration."""
    import casadi as ca

    h, v, gam, n, tau = (ca.MX.sym(s) for s in ("h", "V", "gamma", "n", "tau"))
    pm = PointMass(model, h, v, gam, n, tau, theta_N_per_s)
    out = ca.vertcat(*pm.derivatives(), pm.cost_N_per_m, pm.fuel_N_per_m, pm.time_s_per_m)
    return ca.Function("point_mass_rhs", [h, v, gam, n, tau], [out])


def thrust_arcs(sol: CycleSolution, split: float = SPLIT) -> int:
    """How many thrust arcs (tau above `split`) one period holds, counted cyclically."""
    above = np.asarray(sol.thrust_fraction, float) > split
    return int(np.count_nonzero(above & ~np.roll(above, 1)))


def reintegration_check(model, sol: CycleSolution, rtol: float = 1e-9, atol: float = 1e-9) -> dict:
    """The solved controls flown through the ODE by DOP853 from the solved initial state: the
    closure of h [m], V [m/s], gamma [rad] after one period and the cost against the NLP's. An
    integration that fails is a failed check with its reason."""
    f = _full_rhs(model, sol.theta_N_per_s)
    y0 = np.array([sol.altitude_m[0], sol.speed_m_s[0], sol.gamma_rad[0], 0.0, 0.0, 0.0])
    try:
        y = integrate_controls(lambda z, n, tau: f(z[0], z[1], z[2], n, tau), y0, sol, rtol, atol)
    except SolverError as e:
        return {"ok": False, "method": "scipy solve_ivp DOP853, rtol 1e-9", "error": str(e),
                "limit_rel": REINTEGRATION_TOL}
    j_ri = y[3] / sol.period_m
    rel = (j_ri - sol.cost_N_per_m) / sol.cost_N_per_m
    e0 = sol.altitude_m[0] + sol.speed_m_s[0] ** 2 / (2 * 9.80665)
    e1 = y[0] + y[1] ** 2 / (2 * 9.80665)
    return {"ok": bool(abs(rel) <= REINTEGRATION_TOL), "method": "scipy solve_ivp DOP853, rtol 1e-9",
            "altitude_closure_m": float(y[0] - sol.altitude_m[0]), "speed_closure_m_s": float(y[1] - sol.speed_m_s[0]),
            "gamma_closure_rad": float(y[2] - sol.gamma_rad[0]), "energy_closure_m": float(e1 - e0),
            "reintegrated_cost_N_per_km": float(j_ri * 1e3), "nlp_cost_N_per_km": float(sol.cost_N_per_m * 1e3),
            "cost_rel_diff": float(rel), "limit_rel": REINTEGRATION_TOL}


def mesh_check(solver: PeriodicSolver, sol: CycleSolution, theta_N_per_s: float):
    """The best re-solved on its structure with every phase's intervals doubled (period free): J
    must move < MESH_TOL. Returns (check JSON, the doubled solution or None)."""
    fine, attempts = solver.refined_mesh(sol, theta_N_per_s, 2.0)
    if not fine.converged:
        return {"ok": False, "status": fine.status, "attempts": attempts}, None
    rel = (fine.cost_N_per_m - sol.cost_N_per_m) / sol.cost_N_per_m
    return ({"ok": bool(abs(rel) <= MESH_TOL), "n_intervals": int(sol.n_intervals),
             "n_intervals_doubled": int(fine.n_intervals), "cost_doubled_N_per_km": float(fine.cost_N_per_m * 1e3),
             "period_doubled_m": float(fine.period_m), "cost_rel_diff": float(rel), "limit_rel": MESH_TOL,
             "attempts": attempts}, fine)


# -- the method --------------------------------------------------------------------------------
def make_start(model, theta_N_per_s: float, start_class: str, steady_point, relaxation, averaging,
               command) -> tuple[CycleSolution, float]:
    """(guess, period [m]) of one start class; InfeasibleError where the plan cannot make it."""
    if start_class == "steady":
        return steady_start(model, theta_N_per_s, steady_point), STEADY_START_PERIOD_M
    if start_class == "relaxation":
        if relaxation is None or not relaxation.feasible:
            raise InfeasibleError("no feasible relaxation cycle in the plan")
        return relaxation_start(model, theta_N_per_s, relaxation, command)
    if start_class == "averaging":
        if averaging is None:
            raise InfeasibleError("no averaging result in the plan")
        return averaging_start(model, theta_N_per_s, averaging)
    raise ValueError(f"start class {start_class!r} unknown; allowed: {', '.join(START_CLASSES)}")


def explore_starts(model, theta_N_per_s: float, energy_range_m, steady_point, relaxation=None, averaging=None,
                   command=None, classes=START_CLASSES, solver: PeriodicSolver | None = None,
                   processes: int = 1) -> dict[str, StartOutcome | str]:
    """Each start class's outcome on the exploration mesh (`PeriodicSolver.optimise`), or why the
    plan cannot make it (a note). The starts are independent: they run on `processes` forked
    processes, and a plan may explore one before the others (`planner.plan` explores the
    averaging start beside the relaxation, as soon as the averaging sweep is done)."""
    solver = solver or PeriodicSolver(model, energy_range_m)
    out: dict[str, StartOutcome | str] = {}
    starts = []
    for c in classes:
        try:
            starts.append((c, *make_start(model, theta_N_per_s, c, steady_point, relaxation, averaging, command)))
        except InfeasibleError as e:
            out[c] = f"start {c}: {e}"
    for o in map_forked(lambda start: solver.optimise(*start, theta_N_per_s), starts, processes):
        out[o.start] = o
    return out


def plan_periodic(model, theta_N_per_s: float, energy_range_m, steady_point, relaxation=None, averaging=None,
                  command=None, periods_m=DEFAULT_PERIODS_M, start_classes=START_CLASSES,
                  solver: PeriodicSolver | None = None, mesh_check_on: bool = True,
                  processes: int = 1, explored: dict[str, StartOutcome | str] | None = None) -> PeriodicResult:
    """The periodic optimum at theta [N/s] (module docstring). `steady_point` is the plan's steady
    optimum; `relaxation`, `averaging`, `command` the plan's results for their starts (None: that
    start is not made, and a note says so). `mesh_check_on` False (the quick preset): no mesh
    doubling and no structure refinement of the best (its minimum-principle check is still
    reported). The starts are independent and run on `processes` forked processes
    (`planner.parallel`; the same outcomes), and so do the period sweep's two chains; `explored`
    holds start classes already explored (`explore_starts`), which are not explored again. Raises
    InfeasibleError if no start converges."""
    t0 = time.perf_counter()
    solver = solver or PeriodicSolver(model, energy_range_m)
    explored = dict(explored or {})
    explored.update(explore_starts(model, theta_N_per_s, energy_range_m, steady_point, relaxation, averaging,
                                   command, [c for c in start_classes if c not in explored], solver, processes))
    outcomes = [explored[c] for c in start_classes if isinstance(explored[c], StartOutcome)]
    notes = [explored[c] for c in start_classes if isinstance(explored[c], str)]
    timings = {"starts": time.perf_counter() - t0}
    cycles = [o for o in outcomes if o.is_cycle and o.solution.phase_shares is not None
              and len(o.solution.phase_shares) > 1]
    if not any(o.converged for o in outcomes):
        raise InfeasibleError("periodic: no start converged: " + "; ".join(f"{o.start}: {o.status}" for o in outcomes))
    ss_cost = float(steady_point.cost_N_per_m)
    best_start = min(cycles, key=lambda o: o.cost_N_per_m) if cycles else None
    best, checks, H, sweep, best_attempts = None, {}, None, [], []
    if best_start is not None:
        t1 = time.perf_counter()
        best, H, best_attempts, rises = solver.polish(best_start.solution, theta_N_per_s, 1 if mesh_check_on else 0)
        if not best.converged or H is None:
            notes.append(f"the best start's cycle ({best_start.start}) did not converge on the answer's mesh "
                         f"({best.status}): its exploration solution is reported and checked")
            best, H, rises = best_start.solution, hamiltonian(model, best_start.solution), []
        timings["polish"] = time.perf_counter() - t1
        checks, sweep = _checks_beside_sweep(model, solver, best, H, rises, theta_N_per_s, periods_m,
                                             mesh_check_on, processes, timings)
    else:
        notes.append("every start collapsed to steady flight (one throttle arc): no cycle to check")
    beats = bool(best is not None and best.cost_N_per_m < ss_cost * (1.0 - BEAT_REL_TOL))
    if best is not None and not beats:
        notes.append(f"the best cycle ({best.cost_N_per_m * 1e3:.4f} N/km) does not beat steady flight "
                     f"({ss_cost * 1e3:.4f} N/km): the optimum is the steady state")
    timings["build"] = solver.build_time_s
    timings["total"] = time.perf_counter() - t0
    return PeriodicResult(model.name, float(theta_N_per_s), ss_cost, float(steady_point.energy_m), best, beats,
                          checks, H, outcomes, sweep, timings, notes,
                          best_start.start if best_start is not None else None, best_attempts)


def _checks_beside_sweep(model, solver: PeriodicSolver, best: CycleSolution, H, rises, theta_N_per_s: float,
                         periods_m, mesh_check_on: bool, processes: int, timings: dict) -> tuple[dict, list]:
    """(the best's checks, the period sweep): three independent jobs, the sweep's two chains
    (`PeriodicSolver.chains`, the longer first) and the checks (whose mesh doubling is a solve
    too), on `processes` forked processes; `timings` gets the checks' and the longer chain's own
    wall times (s)."""
    def checks_job() -> dict:
        return {"reintegration": reintegration_check(model, best),
                "mesh": mesh_check(solver, best, theta_N_per_s)[0] if mesh_check_on else {
                    "ok": None, "skipped": "quick preset"},
                "minimum_principle": minimum_principle(best, H, rises)}

    jobs = [lambda c=c: solver.chain(best, c, theta_N_per_s)
            for c in sorted(solver.chains(best, periods_m), key=len, reverse=True)] + [checks_job]
    *chains, (checks, timings["checks"]) = map_forked(_timed, jobs, processes)
    timings["sweep"] = max(t for _, t in chains)
    return checks, sorted((w for points, _ in chains for w in points), key=lambda w: w.period_m)


def _timed(job) -> tuple:
    """(job(), its wall time in s)."""
    t0 = time.perf_counter()
    return job(), time.perf_counter() - t0


# -- the flyable profile -------------------------------------------------------------------------
def periodic_profile(model, result: PeriodicResult, cycles: int = 3) -> Profile:
    """One "track" period of the best cycle (`planner.cycle_profile`) flown `cycles` times after
    a settling period. InfeasibleError where no cycle beats steady flight: the optimum is then
    the steady profile, flown as such."""
    if not result.beats_steady or result.best is None:
        raise InfeasibleError("periodic: no cycle beats steady flight; the optimum is the steady state "
                              "(fly --profile steady)")
    return cycle_profile(model, result.best, "periodic", cycles,
                         {"steady_cost_N_per_km": float(result.steady_cost_N_per_m * 1e3)})
