"""The exact periodic optimum on the point mass (docs/design.md §5.5; method `periodic`).

The NLP is `planner.ocp.periodic_ocp.PeriodicOCP` (states h, V, gamma over range, controls n, tau,
period P fixed or free, minimise (fuel + theta time) / P) on the one transcription. This module
finds its optimum:

1. starts (`make_start`; `explore_starts` runs step 2 on each), made only of what every plan
   computes (the steady optimum, the chattering bound, the command altitudes and the energy
   transitions along them), so the answer does not depend on which other methods ran: the
   steady-state optimum with an altitude cosine at constant energy ("steady"); a zeroth-order
   relaxation cycle about the best chattering energy ("relaxation": energy rising along h_c1(E)
   over the thrust arc's share of the period, falling along h_c0(E), smoothstep climbs and dives
   between); the long-wavelength averaging wave at that energy ("averaging": dwells at the hull's
   two altitudes in their range shares); and, in a theta continuation (`planner.methods.periodic_theta`),
   the cycles of neighbouring thetas ("seeds");
2. per start (`PeriodicSolver.optimise`, on the coarser exploration mesh EXPLORE_*): one
   single-phase solve at the start's period (phase condition gamma(0) = 0), cut to its
   fundamental period if it repeats, its phases read off its throttle
   (`planner.ocp.switching.cycle_phases`: thrust and coast phases split at its bang-bang switches,
   a partial throttle -- a singular arc -- free inside them), then one solve on those phases
   with the period free, the period starting at the switch onto thrust (that fixes the phase:
   gamma(0) = 0 held where the solver had to add a level-off in mid-glide cost F4PM's theta 0
   cycle 0.05 %). A cycle whose throttle never switches is one free phase, turned so that R = 0
   is an extremum of h: a singular cycle, or steady flight where it has collapsed (no span).
   Where no start beats steady flight, one more (CONTINUATION): a start explored at
   CONTINUATION_FROM * theta and carried up in theta (`PeriodicSolver.continued`);
3. the best start's cycle is polished (`PeriodicSolver.polish`) on the answer's mesh (MESH_*,
   phases ~ share^SHARE_POWER) and refined until its minimum-principle check passes or nothing
   more can be done: its phases re-read after each solve, the intervals where the check fails
   bisected (`planner.methods.minimum_principle.bisected`), the arcs its switching function
   still asks for inserted (kept where J falls or the check improves), up to MAX_REFINEMENTS
   solves and MAX_ANSWER_INTERVALS. The
   answer's arcs (`planner.ocp.switching.cycle_arcs`: full, partial, idle) are reported beside its
   phases;
4. its checks (`checks`): DOP853 re-integration of the full ODE under its controls (closure of h,
   V, gamma and the cost against the NLP's), every interval bisected (J must move < MESH_TOL), the
   minimum principle (`planner.methods.minimum_principle`: H flat, tau minimising H pointwise,
   the switching function ~0 at the switches and along the singular arcs, H = J at the free
   period). An answer
   that fails one is reported with `checks_passed` false and the failing checks: the best found,
   never "the optimum";
5. the period sweep: fixed periods from the best one outward, each warm-started from its
   neighbour (`rescaled`: h(s), V(s) kept, their excursions grown with the period, tan(gamma) and
   n - 1 rescaled; IPOPT's WARM_START_OPTIONS), on the best's arcs, on the coarser SWEEP_* mesh.

The NLP's exact Hessian is most of a solve (the tables' second derivatives), so the midpoint
controls are variables (`PeriodicOCP`: 6 colours, not 10), the starts explore coarse and only the
best is polished, refined and checked.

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
from planner.errors import InfeasibleError
from planner.methods.averaging import HamiltonianEstimate
from planner.methods.minimum_principle import (
    bisected,
    hamiltonian,
    intervals_to_bisect,
    minimum_principle,
    minimum_principle_holds,
)
from planner.methods.realisable import relaxation_guess
from planner.methods.transitions import energy_transitions
from planner.ocp import switching
from planner.ocp.collocation import Phase
from planner.ocp.cycle_checks import reintegration_check
from planner.ocp.periodic_ocp import CycleSolution, PeriodicOCP, consistent_guess, cycle_intervals, guess_solution
from planner.ocp.switching import THRUST_SPLIT
from planner.parallel import map_forked
from planner.profiles.cycle_profile import cycle_profile
from planner.profiles.profile import Profile
from planner.tolerances import BEAT_REL_TOL, MESH_TOL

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
# where none of those beats steady flight, one more: the first of them that can be made, explored
# at CONTINUATION_FROM * theta and carried up in theta (`PeriodicSolver.continued`): F4PM's cycles
# pay up to ~15.9 N/s, but above ~14 N/s every start at the plan's own theta collapses
CONTINUATION = "continuation"
CONTINUATION_FROM = 0.6
CONTINUATION_STEP_N_PER_S = 2.0
CONTINUATION_MIN_STEP_N_PER_S = 0.1
STEADY_START_PERIOD_M = 80e3
STEADY_START_AMPLITUDE_M = 1000.0   # F4PM at theta 12.5 N/s: 300 and 500 m collapse to steady flight
# relaxation start: E1 = E_ch - the first, E2 = E_ch + the second, of the first pair whose energy
# transitions exist (F4PM's cycles reach further above the best chattering energy E_ch than below:
# 7.5-14.1 km about 9.9 at theta 0, 10.2-13.5 about 11.5 at 12.5 N/s, where E_ch -/+ 1.5 km
# collapses to steady flight)
RELAXATION_START_SPANS_M = ((1000.0, 2500.0), (1000.0, 1500.0), (500.0, 500.0))
AVERAGING_START_PERIOD_M = 80e3
AVERAGING_TRANSIENT_SHARE = 0.1     # averaging start: each change of altitude over this share of P
# IPOPT in the period sweep, each solve from its neighbour's solution stretched: the interior point
# starts near the guess (bound push) with a small barrier, monotone, instead of re-centring a
# bang-bang throttle that already sits on its bounds (150 km from the 92 km optimum: 26 to 44
# iterations, not 123 to 149). A solve from the same cycle on a coarser mesh (polish, mesh check)
# converges in ~10 adaptive iterations and is slower this way.
WARM_START_OPTIONS = {"mu_strategy": "monotone", "mu_init": 1e-4, "bound_push": 1e-6, "bound_frac": 1e-6}
MIN_CYCLE_SPAN_M = 5.0         # below this energy + altitude span a "cycle" is steady flight
MAX_REFINEMENTS = 8            # solves of the polish after its first (phases re-read, arcs inserted, mesh bisected)
GAIN_REL_TOL = 1e-6            # inserted arcs that lower J by this (relative) are kept
MAX_ANSWER_INTERVALS = 320     # the bisection stops short of this many intervals
STALLED_SHARE = 0.7            # a bisection that leaves this share of the tau violation has stalled
MIN_INSERT_RUN = 3             # midpoints of wrong sign in a row before an arc is inserted there


# -- results ----------------------------------------------------------------------------------
@dataclass
class StartOutcome:
    """One start: where it began, every attempt, and what it converged to."""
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
    best_start: str | None = None         # the start whose cycle was polished into `best`
    best_attempts: list[str] = field(default_factory=list)   # the polish's solves on the answer's mesh

    @property
    def cost_N_per_m(self) -> float:
        """The periodic optimum's cost [N/m]: the best cycle's, or the steady state's if none wins."""
        return self.best.cost_N_per_m if self.beats_steady else self.steady_cost_N_per_m

    @property
    def failed_checks(self) -> list[str]:
        """The names of the best cycle's checks that did not pass, a skipped one as "name
        (skipped)"."""
        return [k + (" (skipped)" if c.get("skipped") else "") for k, c in self.checks.items()
                if c.get("ok") is not True]

    @property
    def checks_passed(self) -> bool:
        """Every check of the best cycle ran and passed."""
        return bool(self.best is not None and self.checks and not self.failed_checks)

    def to_json(self) -> dict:
        """The `periodic` section of the plan JSON."""
        b = self.best
        cycle = _cycle_json(b, self.checks, self.failed_checks) if b is not None else None
        if self.beats_steady:
            best = cycle
        else:
            best = {"period_m": None, "cost_N_per_km": finite_or_none(self.steady_cost_N_per_m, 1e3),
                    "energy_span_m": 0.0, "altitude_span_m": 0.0, "throttle_structure": "steady",
                    "energy_m": finite_or_none(self.steady_energy_m), "checks": {}, "checks_passed": None,
                    "failed_checks": []}
        return {"aircraft": self.aircraft, "theta_N_per_s": self.theta_N_per_s,
                "beats_steady": bool(self.beats_steady), "best": best, "best_cycle": cycle,
                "steady_cost_N_per_km": finite_or_none(self.steady_cost_N_per_m, 1e3),
                "gain_over_steady": finite_or_none(1.0 - b.cost_N_per_m / self.steady_cost_N_per_m)
                if b is not None else None,
                "sweep": [p.to_json() for p in self.sweep], "starts": [s.to_json() for s in self.starts],
                "best_start": self.best_start, "best_attempts": list(self.best_attempts),
                "timings_s": self.timings_s, "notes": self.notes}


def _cycle_json(b: CycleSolution, checks: dict, failed: list[str]) -> dict:
    e, arcs = b.energy_m, switching.cycle_arcs(b)
    return {"period_m": float(b.period_m), "cost_N_per_km": finite_or_none(b.cost_N_per_m, 1e3),
            "energy_span_m": float(np.ptp(e)), "altitude_span_m": float(np.ptp(b.altitude_m)),
            "energy_range_m": [float(e.min()), float(e.max())],
            "altitude_range_m": [float(b.altitude_m.min()), float(b.altitude_m.max())],
            "mach_range": [float(b.mach.min()), float(b.mach.max())],
            "throttle_structure": b.structure,
            "phase_shares": [float(v) for v in b.phase_shares] if b.phase_shares is not None else None,
            "n_intervals": int(b.n_intervals), "throttle_arcs": arcs.name,
            "arc_shares": [float(v) for v in arcs.shares], "checks": checks,
            "checks_passed": bool(checks) and not failed, "failed_checks": list(failed)}


def cycle_span_m(sol: CycleSolution) -> float:
    """Peak-to-peak energy plus altitude along a solution [m]: ~0 for steady flight."""
    return float(np.ptp(sol.energy_m) + np.ptp(sol.altitude_m))


# -- starts ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class StartInputs:
    """What the starts are made of, all computed by every plan: the steady-state optimum
    (`SteadyStatePoint`), the chattering bound's best point (`ChatteringPoint`, None where there
    is none), the command altitudes and the energy transitions along them."""
    steady_point: object
    chattering_point: object | None
    command: object | None
    transitions: object | None


def start_inputs(model, theta_N_per_s: float, energy_range_m, steady_point, chattering=None,
                 command=None) -> StartInputs:
    """StartInputs from a plan's curves (`chattering` the ChatteringCurve, `command` its
    CommandAltitudes); the energy transitions are tabulated here (a few hundredths of a second)."""
    best = getattr(chattering, "best", None)
    transitions = None
    if command is not None and len(command.energy_m) > 1:
        transitions = energy_transitions(model, theta_N_per_s, command, energy_range_m)
    return StartInputs(steady_point, best if best is not None and not best.convex else None, command, transitions)


def steady_start(model, theta_N_per_s: float, steady_point, period_m: float = STEADY_START_PERIOD_M,
                 amplitude_m: float = STEADY_START_AMPLITUDE_M, n_points: int = 401) -> CycleSolution:
    """The steady-state optimum with an altitude cosine of `amplitude_m` at its energy, lowest
    (gamma = 0) at R = 0."""
    s = np.linspace(0.0, 1.0, n_points)
    h = steady_point.altitude_m - amplitude_m * np.cos(2.0 * np.pi * s)
    e = np.full_like(s, steady_point.energy_m)
    return consistent_guess(theta_N_per_s, period_m, h, e, np.full_like(s, steady_point.thrust_fraction), model)




def relaxation_start(model, theta_N_per_s: float, relaxation, command) -> tuple:
    """(guess, period [m]) of a relaxation method's cycle (`E1_m`, `dE_m`, its `transitions`):
    `planner.methods.realisable.relaxation_guess` at its energies, R = 0 mid-thrust."""
    return relaxation_guess(model, theta_N_per_s, relaxation.E1_m, relaxation.E1_m + relaxation.dE_m,
                            relaxation.transitions, command)


def _smoothstep(w):
    return w * w * (3.0 - 2.0 * w)


def chattering_relaxation_start(model, theta_N_per_s: float, inputs: StartInputs) -> tuple[CycleSolution, float]:
    """The relaxation-shaped start about the best chattering energy E_ch: E1, E2 from the first of
    RELAXATION_START_SPANS_M whose transitions exist inside the tables."""
    cp, cmd, tr = inputs.chattering_point, inputs.command, inputs.transitions
    if cp is None or cmd is None or tr is None:
        raise InfeasibleError("relaxation start: the chattering bound gains nothing at its best energy")
    lo, hi = tr.energy_range_m
    why = ""
    for below, above in RELAXATION_START_SPANS_M:
        E1, E2 = max(cp.energy_m - below, lo), min(cp.energy_m + above, hi)
        try:
            return relaxation_guess(model, theta_N_per_s, E1, E2, tr, cmd)
        except InfeasibleError as e:
            why = str(e)
    raise InfeasibleError(why)


def averaging_start(model, theta_N_per_s: float, inputs: StartInputs, period_m: float = AVERAGING_START_PERIOD_M,
                    n_points: int = 801) -> tuple[CycleSolution, float]:
    """(guess, period [m]) of the long-wavelength averaging wave at the best chattering energy:
    at constant energy, the thrust point's altitude h_c1 and thrust over its range share, the
    coast point's h_c0 and throttle over the rest, smoothstep changes of altitude over
    AVERAGING_TRANSIENT_SHARE of the period each; R = 0 mid-thrust (the wave's lowest part)."""
    cp = inputs.chattering_point
    if cp is None or cp.thrust is None or cp.coast is None:
        raise InfeasibleError("averaging start: the chattering bound gains nothing at its best energy")
    s_b, share_t = float(cp.thrust_share), AVERAGING_TRANSIENT_SHARE
    dwell_b, dwell_a = s_b * (1.0 - 2 * share_t), (1.0 - s_b) * (1.0 - 2 * share_t)
    u = (np.linspace(0.0, 1.0, n_points) + 0.5 * dwell_b) % 1.0
    k = np.array([0.0, dwell_b, dwell_b + share_t, dwell_b + share_t + dwell_a, 1.0])
    w = _smoothstep(np.interp(u, k, [0.0, 0.0, 1.0, 1.0, 0.0]))
    h = (1.0 - w) * cp.thrust.altitude_m + w * cp.coast.altitude_m
    tau = np.where(w < 0.5, cp.thrust.thrust_fraction, cp.coast.thrust_fraction)
    return consistent_guess(theta_N_per_s, period_m, h, np.full_like(u, cp.energy_m), tau, model), float(period_m)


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


def turned(sol: CycleSolution, share: float) -> CycleSolution:
    """A solution turned (a guess, its phases dropped) so that the point `share` of its period
    becomes R = 0."""
    P = sol.period_m
    r = (np.asarray(sol.range_m, float)[:-1] - share * P) % P
    order = np.argsort(r, kind="stable")
    cols = [np.asarray(getattr(sol, f), float)[:-1][order] for f in
            ("altitude_m", "speed_m_s", "gamma_rad", "load_factor", "thrust_fraction")]
    return guess_solution(sol.theta_N_per_s, P, np.append(r[order], P), *(np.append(c, c[0]) for c in cols))


def turned_to_extremum(sol: CycleSolution) -> CycleSolution:
    """A single-phase solution turned (a guess) so that R = 0 is its lowest or its highest node,
    whichever lies further from a switch (tau crossing THRUST_SPLIT): gamma = 0 there at a true
    extremum of h, so the phase condition gamma(0) = 0 costs nothing (held at a level-off in
    mid-glide it cost F4PM's theta = 0 cycle 0.05 %), and the arc holding R = 0 is no sliver (a
    switch pinned at R = 0 spoilt the theta = 14 N/s cycle's minimum principle)."""
    r, P = np.asarray(sol.range_m, float)[:-1], sol.period_m
    h_nodes = np.asarray(sol.altitude_m, float)[:-1:2]
    switches = r[::2][np.nonzero(np.diff((np.asarray(sol.thrust_fraction)[::2] > THRUST_SPLIT).astype(int)))[0]]

    def clearance(i: int) -> float:
        d = np.abs(switches - r[i]) if switches.size else np.array([P])
        return float(np.min(np.minimum(d, P - d)))
    i = max((2 * int(np.argmin(h_nodes)), 2 * int(np.argmax(h_nodes))), key=clearance)
    order = np.concatenate([np.arange(i, len(r)), np.arange(0, i), [i]])
    rr = np.concatenate([(r[order[:-1]] - r[i]) % P, [P]])
    cols = [np.asarray(getattr(sol, f), float)[order] for f in
            ("altitude_m", "speed_m_s", "gamma_rad", "load_factor", "thrust_fraction")]
    g = guess_solution(sol.theta_N_per_s, P, rr, *cols)
    g.interval_start = np.arange(0, len(rr) - 1, 2)
    return g


def mesh_phases(structure: switching.Structure, n_intervals: int) -> tuple[Phase, ...]:
    """The transcription's phases of a structure (`switching.cycle_phases`), about `n_intervals`
    in all, intervals ~ share^SHARE_POWER."""
    return switching.phases(structure, n_intervals, THRUST_SPLIT, share_power=SHARE_POWER)


def structure_of(sol: CycleSolution) -> switching.Structure:
    """A solved cycle's own phases (one unlabelled phase: read off its throttle)."""
    labels = tuple(sol.phase_labels)
    if len(labels) > 1 or (labels and labels[0]):
        return switching.Structure(labels, tuple(float(v) for v in sol.phase_shares), wraps=labels[0] == labels[-1])
    return switching.cycle_phases(sol, THRUST_SPLIT)[0]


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
        """The cached NLP for a mesh (built on first use): on several phases the period starts at
        the first switch, on one gamma(0) = 0; `warm`: its IPOPT takes WARM_START_OPTIONS (the
        sweep's solves, each from its neighbour)."""
        key = (phases, bool(warm))
        if key not in self._ocps:
            opts = {**(WARM_START_OPTIONS if warm else {}), **self.ipopt_options}
            self._ocps[key] = PeriodicOCP(self.model, phases=phases, ipopt_options=opts,
                                          phase_condition="switch" if len(phases) > 1 else "gamma")
        return self._ocps[key]

    def solve(self, guess: CycleSolution, period_m: float, theta_N_per_s: float, phases: tuple[Phase, ...],
              period_free: bool, shares=None, warm: bool = False) -> CycleSolution:
        """One solve on `phases` from `guess`; logged."""
        sol = self.ocp(phases, warm).solve(guess, period_m, theta_N_per_s, self.energy_range_m, period_free, shares)
        self.log.append(sol.summary())
        return sol

    def solve_arcs(self, guess: CycleSolution, structure: switching.Structure, n_intervals: int,
                   theta_N_per_s: float, period_m: float, period_free: bool, warm: bool = False) -> CycleSolution:
        """One solve on the phases of `structure` (about `n_intervals`, SHARE_POWER)."""
        return self.solve(guess, period_m, theta_N_per_s, mesh_phases(structure, n_intervals), period_free,
                          structure.shares, warm)

    def optimise(self, name: str, guess: CycleSolution, period_m: float, theta_N_per_s: float) -> StartOutcome:
        """One start on the exploration mesh (EXPLORE_*, the module docstring's step 2): a
        single-phase solve at its period, its fundamental period, an extremum first, its phases,
        then one solve on them with the period free."""
        attempts: list[str] = []
        n1 = cycle_intervals(period_m, EXPLORE_STEP_M, EXPLORE_MIN_INTERVALS, EXPLORE_MAX_INTERVALS)
        t0 = time.perf_counter()
        sol1 = self.solve(guess, period_m, theta_N_per_s, (Phase(n1),), False)
        attempts.append(f"N={n1} single phase, P {period_m / 1e3:.1f} km: " + _said(sol1))
        if not sol1.converged:
            return StartOutcome(name, period_m, False, sol1.status, math.nan, math.nan, "none", attempts,
                                time.perf_counter() - t0)
        k = thrust_arcs(sol1)
        if k > 1:
            sol1, period_m = self.fundamental(sol1, k, theta_N_per_s, attempts)
        best = self.explored(sol1, theta_N_per_s, attempts)
        return StartOutcome(name, period_m, True, best.status, best.cost_N_per_m, best.period_m, best.structure,
                            attempts, time.perf_counter() - t0, best)

    def explored(self, sol1: CycleSolution, theta_N_per_s: float, attempts: list[str]) -> CycleSolution:
        """A solved single-phase cycle, an extremum first (`turned_to_extremum`), re-solved on its
        phases with the period free (no switch: one free phase); the cheaper of the two."""
        structure, turn = switching.cycle_phases(sol1, THRUST_SPLIT)
        guess = turned(sol1, turn) if len(structure.kinds) > 1 else turned_to_extremum(sol1)
        n = cycle_intervals(sol1.period_m, EXPLORE_STEP_M, EXPLORE_MIN_INTERVALS, EXPLORE_MAX_INTERVALS)
        sol = self.solve_arcs(guess, structure, n, theta_N_per_s, sol1.period_m, True)
        attempts.append(f"N={sol.n_intervals} {structure.name}, period free: " + _said(sol))
        return sol if sol.converged and sol.cost_N_per_m <= sol1.cost_N_per_m * (1 + 1e-9) else sol1

    def seeded(self, name: str, cycle: CycleSolution, theta_N_per_s: float) -> StartOutcome:
        """A start from another theta's solved cycle (a continuation in theta): one solve on its
        arcs at this theta, period free, on the exploration mesh."""
        t0 = time.perf_counter()
        n = cycle_intervals(cycle.period_m, EXPLORE_STEP_M, EXPLORE_MIN_INTERVALS, EXPLORE_MAX_INTERVALS)
        structure = structure_of(cycle)
        attempts = []
        for warm in (True, False):     # near its solution first (as the period sweep); cold if that fails
            sol = self.solve_arcs(cycle, structure, n, theta_N_per_s, cycle.period_m, True, warm=warm)
            attempts.append(f"from the cycle at theta {cycle.theta_N_per_s:.4g} N/s ({cycle.structure}, "
                            f"P {cycle.period_m / 1e3:.1f} km), N={sol.n_intervals}, period free"
                            f"{', warm' if warm else ''}: " + _said(sol))
            if sol.converged:
                break
        if not sol.converged:
            return StartOutcome(name, cycle.period_m, False, sol.status, math.nan, math.nan, "none", attempts,
                                time.perf_counter() - t0)
        return StartOutcome(name, cycle.period_m, True, sol.status, sol.cost_N_per_m, sol.period_m, sol.structure,
                            attempts, time.perf_counter() - t0, sol)

    def continued(self, name: str, guess: CycleSolution, period_m: float, theta_from_N_per_s: float,
                  theta_N_per_s: float) -> StartOutcome:
        """A start explored at a lower theta, where a cycle's basin is wide (`optimise`), then
        carried up to `theta_N_per_s` by continuation (`seeded`) in steps of at most
        CONTINUATION_STEP_N_PER_S, halved where the carried cycle collapses or fails, down to
        CONTINUATION_MIN_STEP_N_PER_S; not converged where no cycle arrives."""
        t0 = time.perf_counter()
        first = self.optimise(name, guess, period_m, theta_from_N_per_s)
        attempts = [f"at theta {theta_from_N_per_s:.4g} N/s: {a}" for a in first.attempts]
        cycle, at, step = first.solution, theta_from_N_per_s, CONTINUATION_STEP_N_PER_S
        while first.is_cycle and at < theta_N_per_s and step >= CONTINUATION_MIN_STEP_N_PER_S:
            nxt = min(theta_N_per_s, at + step)
            o = self.seeded(name, cycle, nxt)
            attempts.append(f"to theta {nxt:.4g} N/s: {o.attempts[-1]}" + ("" if o.is_cycle else ": collapsed"))
            if o.is_cycle:
                cycle, at = o.solution, nxt
            else:
                step /= 2.0
        if not first.is_cycle or at < theta_N_per_s:
            why = "no cycle to carry" if not first.is_cycle else f"the cycle collapsed beyond theta {at:.4g} N/s"
            return StartOutcome(name, period_m, False, why, math.nan, math.nan, "none", attempts,
                                time.perf_counter() - t0)
        return StartOutcome(name, period_m, True, cycle.status, cycle.cost_N_per_m, cycle.period_m, cycle.structure,
                            attempts, time.perf_counter() - t0, cycle)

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
        n = cycle_intervals(P, EXPLORE_STEP_M, EXPLORE_MIN_INTERVALS, EXPLORE_MAX_INTERVALS)
        sol = self.solve(g, P, theta_N_per_s, (Phase(n),), False)
        ok = sol.converged and sol.cost_N_per_m <= sol1.cost_N_per_m * (1.0 + MESH_TOL)
        attempts.append(f"{k} thrust arcs: fundamental period {P / 1e3:.1f} km, N={n}: " + _said(sol)
                        + ("" if ok else " -- kept the multi-arc cycle"))
        return (sol, P) if ok else (sol1, sol1.period_m)

    def polish(self, sol: CycleSolution, theta_N_per_s: float, refine: bool = True):
        """The best start's cycle re-solved on its phases (`switching.cycle_phases`: a phase it
        squeezed to nothing merged away) on the answer's mesh (MESH_*, period free) and, with
        `refine`, refined while its minimum-principle check fails (`_next_step`, at most
        MAX_REFINEMENTS more solves). Returns (solution, H or None if the first solve failed,
        attempts)."""
        attempts: list[str] = []
        structure, turn = switching.cycle_phases(sol, THRUST_SPLIT)
        step = ("phases", structure, self._answer_mesh(structure, sol.period_m), turn)
        cur, H, inserted, stalled = None, None, set(), False
        for _ in range(1 + (MAX_REFINEMENTS if refine else 0)):
            kind, structure, phases, turn = step
            src = turned(cur or sol, turn) if turn else (cur or sol)
            new = self.from_solution(src, theta_N_per_s, phases, structure.shares)
            attempts.append(f"N={new.n_intervals} {structure.name}: " + _said(new))
            if cur is None and not new.converged:
                return new, None, attempts
            new_H = hamiltonian(self.model, new) if new.converged else None
            if cur is None or _kept(kind, new, new_H, cur, H):
                stalled = kind == "mesh" and new_H.tau_violation_pct > STALLED_SHARE * H.tau_violation_pct
                cur, H = new, new_H
            else:
                attempts.append(f"not kept ({kind}): the cycle on {cur.structure} stays")
                if kind == "mesh":
                    break
            if not refine:
                break
            step = self._next_step(cur, H, inserted, attempts, stalled)
            if step is None:
                break
            if step[0] == "inserted":
                inserted.add(step[1].name)
        return cur, H, attempts

    @staticmethod
    def _answer_mesh(structure: switching.Structure, period_m: float) -> tuple[Phase, ...]:
        return mesh_phases(structure, cycle_intervals(period_m, MESH_STEP_M, MIN_INTERVALS, MAX_INTERVALS))

    def _next_step(self, sol: CycleSolution, H, inserted: set, attempts: list[str], stalled: bool = False):
        """(kind, structure, phases, turn of the guess) of the polish's next solve, or None when
        the minimum principle holds or nothing is left to try: "phases", the phases read off the
        solution's throttle where they differ from the ones solved (one squeezed to nothing, a
        throttle held at the split); "inserted", the arcs its switching function asks for
        (`switching.refine`, each structure once), when a bisection has `stalled` and the wrong
        sign holds over MIN_INSERT_RUN midpoints or more (over fewer it is mostly the mesh:
        F4PM's climb touches the switching function at the drag-rise Mach); "mesh", the
        intervals where the check fails bisected (while the mesh stays under
        MAX_ANSWER_INTERVALS)."""
        read, turn = switching.cycle_phases(sol, THRUST_SPLIT)
        if read.kinds != sol.phase_labels:
            attempts.append(f"phases read off the throttle: {sol.structure} -> {read.name}")
            return "phases", read, self._answer_mesh(read, sol.period_m), turn
        if minimum_principle_holds(sol, H):
            return None
        asks = stalled and switching.longest_wrong_run(sol, H.switching_N_per_m, H.mean_N_per_m) >= MIN_INSERT_RUN
        ins = switching.refine(sol, H.switching_N_per_m, H.mean_N_per_m) if asks and len(sol.phase_labels) > 1 else None
        if ins is not None and ins.name not in inserted:
            attempts.append(f"arcs the switching function asks for: {sol.structure} -> {ins.name}")
            return "inserted", ins, self._answer_mesh(ins, sol.period_m), 0.0
        bad = intervals_to_bisect(self.model, sol, H)
        if bad.size == 0 or sol.n_intervals + 3 * bad.size > MAX_ANSWER_INTERVALS:
            if bad.size:
                attempts.append(f"{bad.size} intervals fail the minimum principle; bisecting them would pass "
                                f"{MAX_ANSWER_INTERVALS} intervals")
            return None
        attempts.append(f"{bad.size} intervals bisected where the minimum principle fails")
        return "mesh", structure_of(sol), bisected(sol.mesh, bad), 0.0

    def mesh_doubled(self, sol: CycleSolution, theta_N_per_s: float) -> tuple[CycleSolution, list[str]]:
        """The solution re-solved on its own mesh with every interval bisected, period free (no
        refinement: the structure is the one checked); returns (solution, attempts)."""
        out = self.from_solution(sol, theta_N_per_s, bisected(sol.mesh, "all"))
        return out, [f"N={out.n_intervals} {out.structure}: " + _said(out)]

    def from_solution(self, sol: CycleSolution, theta_N_per_s: float, phases: tuple[Phase, ...],
                      shares=None) -> CycleSolution:
        """A solve from a solved cycle at the same theta, period free: IPOPT's defaults (~10
        iterations from a cycle), and again with WARM_START_OPTIONS where they stop short of
        Solve_Succeeded (a flat optimum: F4PM's cycles near the crossover end at
        Solved_To_Acceptable_Level) or leave the cycle (J up by more than MESH_TOL, or collapsed
        to steady flight: the barrier re-centres a bang-bang throttle, and a cycle that gains
        0.04 % at 1.6 kg/s does not survive it)."""
        shares = sol.phase_shares if shares is None else shares
        out = self.solve(sol, sol.period_m, theta_N_per_s, phases, True, shares)
        if not _stayed(out, sol):
            again = self.solve(sol, sol.period_m, theta_N_per_s, phases, True, shares, warm=True)
            if again.converged or not out.converged:
                again.status = again.status if again.converged else f"{out.status}; warm: {again.status}"
                out = again if not out.converged or again.cost_N_per_m < out.cost_N_per_m else out
        return out

    def chains(self, best: CycleSolution, periods_m) -> tuple[list[float], list[float]]:
        """The period sweep's two chains (periods in m, each in the order solved): up from the
        best's period and down from it. They are independent (`chain`): fixed periods outward
        from the best, on the coarser SWEEP_STEP_M mesh (J(P) is a figure, not the answer)."""
        periods = sorted(float(p) for p in periods_m)
        return ([p for p in periods if p >= best.period_m], [p for p in reversed(periods) if p < best.period_m])

    def chain(self, best: CycleSolution, periods_m: list[float], theta_N_per_s: float) -> list[SweepPoint]:
        """The sweep's points at fixed periods `periods_m` in order, each from the last converged one
        (or `best`), rescaled (`rescaled`), on its arcs, with IPOPT's WARM_START_OPTIONS."""
        out, last = [], best
        for p in periods_m:
            n = cycle_intervals(p, SWEEP_STEP_M, SWEEP_MIN_INTERVALS, SWEEP_MAX_INTERVALS)
            sol = self.solve_arcs(rescaled(last, p, self.energy_range_m), structure_of(last), n, theta_N_per_s, p,
                                  False, warm=True)
            H = hamiltonian(self.model, sol) if sol.converged else None
            ok = sol.converged
            out.append(SweepPoint(p, ok, sol.status, sol.cost_N_per_m if ok else math.nan,
                                  sol.structure if ok else "none", bool(ok and minimum_principle_holds(sol, H)),
                                  sol if ok else None))
            if ok:
                last = sol
        return out


def _stayed(out: CycleSolution, src: CycleSolution) -> bool:
    """A solve from a solved cycle converged on it: not collapsed, J not up by MESH_TOL (a guess
    without a cost, `turned`, counts by its span alone)."""
    if not out.converged or (cycle_span_m(src) > MIN_CYCLE_SPAN_M and cycle_span_m(out) <= MIN_CYCLE_SPAN_M):
        return False
    return not (src.converged and out.cost_N_per_m > src.cost_N_per_m * (1.0 + MESH_TOL))


def _kept(kind: str, new: CycleSolution, new_H, cur: CycleSolution, cur_H) -> bool:
    """Whether a refinement's solve replaces the current cycle: a bisected mesh whenever it
    converges (it is the more accurate); phases re-read if J does not rise by more than MESH_TOL
    (the same cycle, its phases where its throttle says); inserted arcs where J falls by
    GAIN_REL_TOL (a phase the solver squeezed to nothing is merged away by the next step), or
    where the solver kept them (none squeezed) and the throttle's violation of the minimum
    principle shrinks (otherwise the switching function's wrong sign was no missing arc)."""
    if not new.converged:
        return False
    if kind == "mesh":
        return True
    if new.cost_N_per_m > cur.cost_N_per_m * (1.0 + MESH_TOL):
        return False
    if kind == "phases" or new.cost_N_per_m < cur.cost_N_per_m * (1.0 - GAIN_REL_TOL):
        return True
    squeezed = np.min(new.phase_shares) <= switching.SQUEEZED_SHARE     # the solver gave the arc up
    return not squeezed and new_H.tau_violation_pct < cur_H.tau_violation_pct


def _said(sol: CycleSolution) -> str:
    """One solve in an attempt line: J and P, or its status."""
    return f"J {sol.cost_N_per_m * 1e3:.4f} N/km, P {sol.period_m / 1e3:.1f} km" if sol.converged else sol.status


# -- checks ------------------------------------------------------------------------------------
def thrust_arcs(sol: CycleSolution, split: float = THRUST_SPLIT) -> int:
    """How many thrust arcs (tau above `split`) one period holds, counted cyclically."""
    above = np.asarray(sol.thrust_fraction, float) > split
    return int(np.count_nonzero(above & ~np.roll(above, 1)))


def mesh_check(solver: PeriodicSolver, sol: CycleSolution, theta_N_per_s: float):
    """The best re-solved on its arcs with every interval bisected (period free): J must move
    < MESH_TOL. Returns (check JSON, the doubled solution or None)."""
    fine, attempts = solver.mesh_doubled(sol, theta_N_per_s)
    if not fine.converged:
        return {"ok": False, "status": fine.status, "attempts": attempts}, None
    rel = (fine.cost_N_per_m - sol.cost_N_per_m) / sol.cost_N_per_m
    return ({"ok": bool(abs(rel) <= MESH_TOL), "n_intervals": int(sol.n_intervals),
             "n_intervals_doubled": int(fine.n_intervals), "cost_doubled_N_per_km": float(fine.cost_N_per_m * 1e3),
             "period_doubled_m": float(fine.period_m), "cost_rel_diff": float(rel), "limit_rel": MESH_TOL,
             "attempts": attempts}, fine)


# -- the method --------------------------------------------------------------------------------
def make_start(model, theta_N_per_s: float, start_class: str, inputs: StartInputs) -> tuple[CycleSolution, float]:
    """(guess, period [m]) of one start class; InfeasibleError where the plan cannot make it."""
    if start_class == "steady":
        return steady_start(model, theta_N_per_s, inputs.steady_point), STEADY_START_PERIOD_M
    if start_class == "relaxation":
        return chattering_relaxation_start(model, theta_N_per_s, inputs)
    if start_class == "averaging":
        return averaging_start(model, theta_N_per_s, inputs)
    raise ValueError(f"start class {start_class!r} unknown; allowed: {', '.join(START_CLASSES)}")


def explore_starts(model, theta_N_per_s: float, energy_range_m, inputs: StartInputs, classes=START_CLASSES,
                   solver: PeriodicSolver | None = None, processes: int = 1,
                   seeds: dict[str, CycleSolution] | None = None) -> dict[str, StartOutcome | str]:
    """Each start class's outcome on the exploration mesh (`PeriodicSolver.optimise`), or why it
    cannot be made (a note), and each seed's (`PeriodicSolver.seeded`, by its name). The starts
    are independent: they run on `processes` forked processes."""
    solver = solver or PeriodicSolver(model, energy_range_m)
    out: dict[str, StartOutcome | str] = {}
    jobs = []
    for c in classes:
        try:
            guess, period = make_start(model, theta_N_per_s, c, inputs)
            jobs.append(lambda c=c, g=guess, p=period: solver.optimise(c, g, p, theta_N_per_s))
        except InfeasibleError as e:
            out[c] = f"start {c}: {e}"
    for name, cycle in (seeds or {}).items():
        jobs.append(lambda name=name, cycle=cycle: solver.seeded(name, cycle, theta_N_per_s))
    for o in map_forked(lambda job: job(), jobs, processes):
        out[o.start] = o
    return out


@dataclass
class PeriodicBest:
    """The periodic method up to its best cycle (`best_periodic`): every start's outcome, the
    best cycle polished on the answer's mesh and its Hamiltonian estimate (None where every
    start collapsed to steady flight), the notes and timings (s) so far, and when it began
    (perf_counter: the same clock in a forked process)."""

    outcomes: list[StartOutcome]
    notes: list[str]
    timings: dict[str, float]
    best_start: StartOutcome | None
    best: CycleSolution | None
    H: HamiltonianEstimate | None
    best_attempts: list[str]
    began: float


def best_periodic(model, theta_N_per_s: float, energy_range_m, inputs: StartInputs, start_classes=START_CLASSES,
                  solver: PeriodicSolver | None = None, mesh_check_on: bool = True, processes: int = 1,
                  seeds: dict[str, CycleSolution] | None = None, continuation: bool = True) -> PeriodicBest:
    """Steps 1-3 of the method (module docstring): the starts, the continuation start where
    none beats steady flight, and the best cycle polished (refined where `mesh_check_on`).
    Arguments as `plan_periodic`'s. Raises InfeasibleError if no start converges."""
    t0 = time.perf_counter()
    solver = solver or PeriodicSolver(model, energy_range_m)
    explored = explore_starts(model, theta_N_per_s, energy_range_m, inputs, start_classes, solver, processes, seeds)
    names = list(start_classes) + list(seeds or {})
    outcomes = [explored[c] for c in names if isinstance(explored[c], StartOutcome)]
    notes = [explored[c] for c in names if isinstance(explored[c], str)]
    timings = {"starts": time.perf_counter() - t0}
    if not any(o.converged for o in outcomes):
        raise InfeasibleError("periodic: no start converged: " + "; ".join(f"{o.start}: {o.status}" for o in outcomes))
    ss_cost = float(inputs.steady_point.cost_N_per_m)
    if continuation and theta_N_per_s > 0.0 and not any(o.is_cycle and o.cost_N_per_m < ss_cost * (1.0 - BEAT_REL_TOL)
                                                         for o in outcomes):
        outcomes.append(_continuation_start(model, theta_N_per_s, inputs, solver))
        timings["continuation"] = outcomes[-1].solve_time_s
    cycles = [o for o in outcomes if o.is_cycle]
    best_start = min(cycles, key=lambda o: o.cost_N_per_m) if cycles else None
    best, H, best_attempts = None, None, []
    if best_start is not None:
        t1 = time.perf_counter()
        best, H, best_attempts = solver.polish(best_start.solution, theta_N_per_s, refine=mesh_check_on)
        if H is None:
            notes.append(f"the best start's cycle ({best_start.start}) did not converge on the answer's mesh "
                         f"({best.status}): its exploration solution is reported and checked")
            best, H = best_start.solution, hamiltonian(model, best_start.solution)
        timings["polish"] = time.perf_counter() - t1
    else:
        notes.append("every start collapsed to steady flight: no cycle to check")
    timings["build"] = solver.build_time_s
    return PeriodicBest(outcomes=outcomes, notes=notes, timings=timings, best_start=best_start, best=best, H=H,
                        best_attempts=best_attempts, began=t0)


def checked_periodic(model, theta_N_per_s: float, inputs: StartInputs, pb: PeriodicBest,
                     solver: PeriodicSolver, periods_m=DEFAULT_PERIODS_M, mesh_check_on: bool = True,
                     processes: int = 1) -> PeriodicResult:
    """Steps 4 and 5 (module docstring): the best cycle of `pb` checked beside the period sweep,
    on `processes`, and the result."""
    best, H, notes, timings = pb.best, pb.H, list(pb.notes), dict(pb.timings)
    checks, sweep = {}, []
    built_before = solver.build_time_s
    if best is not None:
        checks, sweep = _checks_beside_sweep(model, solver, best, H, theta_N_per_s, periods_m, mesh_check_on,
                                             processes, timings)
    timings["build"] += solver.build_time_s - built_before
    ss_cost = float(inputs.steady_point.cost_N_per_m)
    beats = bool(best is not None and best.cost_N_per_m < ss_cost * (1.0 - BEAT_REL_TOL))
    if best is not None and not beats:
        notes.append(f"the best cycle ({best.cost_N_per_m * 1e3:.4f} N/km) does not beat steady flight "
                     f"({ss_cost * 1e3:.4f} N/km): the optimum is the steady state")
    timings["total"] = time.perf_counter() - pb.began
    return PeriodicResult(model.name, float(theta_N_per_s), ss_cost, float(inputs.steady_point.energy_m), best, beats,
                          checks, H, pb.outcomes, sweep, timings, notes,
                          pb.best_start.start if pb.best_start is not None else None, pb.best_attempts)


def plan_periodic(model, theta_N_per_s: float, energy_range_m, inputs: StartInputs, periods_m=DEFAULT_PERIODS_M,
                  start_classes=START_CLASSES, solver: PeriodicSolver | None = None, mesh_check_on: bool = True,
                  processes: int = 1, seeds: dict[str, CycleSolution] | None = None,
                  continuation: bool = True) -> PeriodicResult:
    """The periodic optimum at theta [N/s] (module docstring) from `inputs` (`start_inputs`):
    `best_periodic`, then `checked_periodic`. `mesh_check_on` False (the quick preset): no
    refinement of the best and no mesh doubling (the mesh check is then reported as skipped and
    the checks as not passed). `seeds`: cycles of other thetas to start from too, by name
    (`planner.methods.periodic_theta`); `continuation`: where none of the starts beats steady
    flight, the CONTINUATION start as well (at theta > 0). The starts are independent and run
    on `processes` forked processes (`planner.parallel`; the same outcomes), and so do the
    period sweep's two chains beside the checks. `planner.plan` runs the two halves on
    different processes (`best_periodic` beside the relaxation). Raises InfeasibleError if no
    start converges."""
    solver = solver or PeriodicSolver(model, energy_range_m)
    pb = best_periodic(model, theta_N_per_s, energy_range_m, inputs, start_classes, solver, mesh_check_on, processes,
                       seeds, continuation)
    return checked_periodic(model, theta_N_per_s, inputs, pb, solver, periods_m, mesh_check_on, processes)


def _continuation_start(model, theta_N_per_s: float, inputs: StartInputs, solver: PeriodicSolver) -> StartOutcome:
    """The CONTINUATION start: the first start class that can be made, carried from
    CONTINUATION_FROM * theta to theta."""
    for c in START_CLASSES:
        try:
            guess, period = make_start(model, theta_N_per_s, c, inputs)
        except InfeasibleError:
            continue
        out = solver.continued(CONTINUATION, guess, period, CONTINUATION_FROM * theta_N_per_s, theta_N_per_s)
        out.attempts.insert(0, f"the {c} start at theta {CONTINUATION_FROM * theta_N_per_s:.4g} N/s, carried up")
        return out
    return StartOutcome(CONTINUATION, math.nan, False, "no start can be made", math.nan, math.nan, "none")


def _checks_beside_sweep(model, solver: PeriodicSolver, best: CycleSolution, H, theta_N_per_s: float,
                         periods_m, mesh_check_on: bool, processes: int, timings: dict) -> tuple[dict, list]:
    """(the best's checks, the period sweep): three independent jobs, the sweep's two chains
    (`PeriodicSolver.chains`, the longer first) and the checks (whose mesh doubling is a solve
    too), on `processes` forked processes; `timings` gets the checks' and the longer chain's own
    wall times (s)."""
    def checks_job() -> dict:
        return {"reintegration": reintegration_check(model, best),
                "mesh": mesh_check(solver, best, theta_N_per_s)[0] if mesh_check_on else {
                    "ok": None, "skipped": "quick preset: no mesh doubling"},
                "minimum_principle": minimum_principle(best, H)}

    jobs = [lambda c=c: solver.chain(best, c, theta_N_per_s)
            for c in sorted(solver.chains(best, periods_m), key=len, reverse=True) if c] + [checks_job]
    *chains, (checks, timings["checks"]) = map_forked(_timed, jobs, processes)
    timings["sweep"] = max((t for _, t in chains), default=0.0)
    return checks, sorted((w for points, _ in chains for w in points), key=lambda w: w.period_m)


def _timed(job) -> tuple:
    """(job(), its wall time in s)."""
    t0 = time.perf_counter()
    return job(), time.perf_counter() - t0


# -- the flyable profile -------------------------------------------------------------------------
def periodic_profile(model, result: PeriodicResult, cycles: int = 3) -> Profile:
    """One "track" period of the best cycle (`planner.profiles.cycle_profile`) flown `cycles` times after
    a settling period. InfeasibleError where no cycle beats steady flight: the optimum is then
    the steady profile, flown as such."""
    if not result.beats_steady or result.best is None:
        raise InfeasibleError("periodic: no cycle beats steady flight; the optimum is the steady state "
                              "(fly --profile steady)")
    return cycle_profile(model, result.best, "periodic", cycles,
                         {"steady_cost_N_per_km": float(result.steady_cost_N_per_m * 1e3)})
