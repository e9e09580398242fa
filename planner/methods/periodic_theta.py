"""The periodic optimum over theta (docs/design.md §5.5): continuation in theta and the crossover.

A cycle found at one theta is a start at its neighbours: the same arcs, costed at the other
theta, usually converge to that theta's cycle where its own starts collapse to steady flight
(F4PM above ~12 N/s: the basin of the cycle shrinks as the gain does). `periodic_family`:

1. upward: each theta in increasing order planned by the periodic method (its own starts from
   the theta's curves, `planner.methods.periodic.plan_periodic`) plus a seed, the best cycle of the
   theta below it. Where a theta's cycle does not pay but the one below it does, the pass
   marches (`march`): continuation from the paying cycle in steps halved where the continued
   cycle stops paying, each step retried from nearer once the one below it pays. Either the
   cycle reaches the theta (it pays there after all) or the march brackets the crossover, the
   theta where the best cycle's gain over steady flight reaches 0: between a theta whose cycle
   pays and one at most CROSSOVER_TOL_N_PER_S above it to which that cycle, continued, does not
   (each step's steady state from its own steady-state curve);
2. downward: each theta from the top seeded with the best cycle of the theta above it; where that
   seed explores (one solve) cheaper than the theta's best by BEAT_REL_TOL, the theta is planned
   again from it (polish, checks) and the cheaper answer kept.

So a cycle does not blink out at one theta for want of a start, nor a crossover mark a jump too
long for continuation (F4PM: the cycle continued from 14 to 15.69 N/s in one step collapsed;
from 15.64 N/s it pays at 15.8). Where no bracket exists (cycles pay over the whole range, or
nowhere) the family says so, with no number.

Units: theta in N/s, costs in N/m (N/km in the JSON), gains as fractions of the steady cost.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from aircraft.fileio import finite_or_none
from aircraft.registry import DEFAULT_ENERGY_RANGE_M
from planner.errors import PlanningError
from planner.methods.command_altitudes import command_altitudes_from_curve
from planner.methods.hodograph import chattering_curve
from planner.methods.periodic import (
    BEAT_REL_TOL,
    START_CLASSES,
    PeriodicResult,
    PeriodicSolver,
    StartInputs,
    plan_periodic,
    start_inputs,
)
from planner.methods.steady_state import steady_state_curve
from planner.ocp.periodic_ocp import CycleSolution
from planner.ocp.switching import cycle_arcs

CROSSOVER_TOL_N_PER_S = 0.1
MAX_BISECTIONS = 12


@dataclass
class ThetaPoint:
    """The periodic answer at one theta [N/s]: the result kept and where its cycle came from."""
    theta_N_per_s: float
    result: PeriodicResult | None
    source: str                   # "own starts", "continued from theta X N/s", or why there is none
    error: str | None = None

    @property
    def gain(self) -> float | None:
        """(J_ss - J_cycle) / J_ss of the best cycle (None without one; < 0 where it does not pay)."""
        r = self.result
        if r is None or r.best is None:
            return None
        return 1.0 - r.best.cost_N_per_m / r.steady_cost_N_per_m

    @property
    def pays(self) -> bool:
        """The best cycle beats steady flight (`PeriodicResult.beats_steady`)."""
        return bool(self.result is not None and self.result.beats_steady)

    @property
    def cycle(self) -> CycleSolution | None:
        """The best cycle, None where every start collapsed."""
        return self.result.best if self.result is not None else None

    def to_json(self) -> dict:
        """JSON-ready (costs in N/km)."""
        r = self.result
        b = r.best if r is not None else None
        return {"theta_N_per_s": self.theta_N_per_s, "source": self.source, "error": self.error,
                "beats_steady": self.pays, "gain_over_steady": finite_or_none(self.gain),
                "steady_cost_N_per_km": finite_or_none(r.steady_cost_N_per_m, 1e3) if r is not None else None,
                "cycle_cost_N_per_km": finite_or_none(b.cost_N_per_m, 1e3) if b is not None else None,
                "period_m": finite_or_none(b.period_m) if b is not None else None,
                "throttle_structure": b.structure if b is not None else None,
                "throttle_arcs": cycle_arcs(b).name if b is not None else None,
                "checks_passed": r.checks_passed if r is not None and b is not None else None,
                "failed_checks": r.failed_checks if r is not None and b is not None else []}


@dataclass
class Crossover:
    """Where the best cycle's gain over steady flight reaches 0: inside [low, high] N/s (the
    cycle pays at `low`, not at `high`), or why there is no bracket (`status`)."""
    status: str                   # "bracketed", "cycles pay over the whole range", "no cycle pays", ...
    low_N_per_s: float | None = None
    high_N_per_s: float | None = None
    bisections: list[ThetaPoint] = field(default_factory=list)

    @property
    def estimate_N_per_s(self) -> float | None:
        """The bracket's middle (None without a bracket)."""
        if self.low_N_per_s is None or self.high_N_per_s is None:
            return None
        return 0.5 * (self.low_N_per_s + self.high_N_per_s)

    def to_json(self) -> dict:
        """JSON-ready."""
        return {"status": self.status, "low_N_per_s": self.low_N_per_s, "high_N_per_s": self.high_N_per_s,
                "estimate_N_per_s": self.estimate_N_per_s,
                "width_N_per_s": (self.high_N_per_s - self.low_N_per_s) if self.estimate_N_per_s is not None else None,
                "tolerance_N_per_s": CROSSOVER_TOL_N_PER_S, "bisections": [p.to_json() for p in self.bisections]}


@dataclass
class PeriodicFamily:
    """The periodic answers over theta and their crossover."""
    aircraft: str
    points: list[ThetaPoint]
    crossover: Crossover

    def to_json(self) -> dict:
        """JSON-ready."""
        return {"aircraft": self.aircraft, "points": [p.to_json() for p in self.points],
                "crossover": self.crossover.to_json()}


def theta_inputs(model, theta_N_per_s: float, energy_range_m, with_curves: bool = True) -> StartInputs:
    """The periodic starts' inputs at one theta: its steady-state optimum and, `with_curves`, its
    chattering curve and command altitudes (without them, only a steady start and seeds)."""
    ss = steady_state_curve(model, theta_N_per_s, energy_range_m=energy_range_m)
    if ss.best is None:
        raise PlanningError(f"no steady state at theta {theta_N_per_s:g} N/s")
    if not with_curves:
        return StartInputs(ss.best, None, None, None)
    ch = chattering_curve(model, theta_N_per_s, energies_m=ss.energy_m, steady=ss.points)
    return start_inputs(model, theta_N_per_s, energy_range_m, ss.best, ch, command_altitudes_from_curve(ch))


def _planned(model, theta: float, energy_range_m, inputs: StartInputs, classes, seeds: dict,
             source: str, quick: bool) -> ThetaPoint:
    """One theta planned by the periodic method from `classes` and `seeds` (no period sweep: the
    family is about the answer, not J(P))."""
    try:
        res = plan_periodic(model, theta, energy_range_m, inputs, periods_m=(), start_classes=classes,
                            mesh_check_on=not quick, seeds=seeds)
    except PlanningError as e:
        return ThetaPoint(theta, None, "none", (str(e).splitlines() or [type(e).__name__])[0])
    src = source if res.best_start in seeds else ("own starts" if res.best_start is not None else "no cycle")
    return ThetaPoint(theta, res, src)


def _seed(point: ThetaPoint | None) -> dict[str, CycleSolution]:
    """The seed a neighbour gives: its best cycle, where it beats steady flight."""
    if point is None or not point.pays:
        return {}
    return {f"theta {point.theta_N_per_s:g} N/s": point.cycle}


def _better(a: ThetaPoint, b: ThetaPoint) -> ThetaPoint:
    """The point whose best cycle is cheaper (one that pays before one that does not)."""
    if b.cycle is None:
        return a
    if a.cycle is None:
        return b
    return b if b.cycle.cost_N_per_m < a.cycle.cost_N_per_m * (1.0 - BEAT_REL_TOL) else a


def periodic_family(model, thetas_N_per_s, energy_range_m=DEFAULT_ENERGY_RANGE_M, quick: bool = False,
                    start_classes=START_CLASSES, progress=None) -> PeriodicFamily:
    """The periodic answers at `thetas_N_per_s` (module docstring: own starts, continued up and
    down) and their crossover; `progress(done, total)` after each theta of the upward pass and
    each of the downward one."""
    thetas = sorted(float(t) for t in thetas_N_per_s)
    total = 2 * len(thetas) - 1
    points: list[ThetaPoint] = []
    found: Crossover | None = None
    for i, t in enumerate(thetas):
        below = points[-1] if points else None
        p = _planned(model, t, energy_range_m, theta_inputs(model, t, energy_range_m), start_classes, _seed(below),
                     f"continued from theta {below.theta_N_per_s:g} N/s" if below else "", quick)
        if below is not None and below.pays and not p.pays and found is None:
            reached, found = march(model, below, t, energy_range_m, quick)
            if reached is not None:
                p, found = _better(p, reached), None
        points.append(p)
        if progress:
            progress(i + 1, total)
    for i in range(len(thetas) - 2, -1, -1):
        seed = _seed(points[i + 1])
        if seed and _seed_pays_more(model, energy_range_m, points[i], seed):
            again = _planned(model, thetas[i], energy_range_m, theta_inputs(model, thetas[i], energy_range_m), (),
                             seed, f"continued from theta {thetas[i + 1]:g} N/s", quick)
            points[i] = _better(points[i], again)
        if progress:
            progress(total - i, total)
    return PeriodicFamily(model.name, points, found or _no_bracket(points))


def _seed_pays_more(model, energy_range_m, point: ThetaPoint, seed: dict) -> bool:
    """Whether a neighbour's cycle, explored at this point's theta, is cheaper than its best."""
    ((name, cycle),) = seed.items()
    out = PeriodicSolver(model, energy_range_m).seeded(name, cycle, point.theta_N_per_s)
    if not out.is_cycle:
        return False
    return point.cycle is None or out.cost_N_per_m < point.cycle.cost_N_per_m * (1.0 - BEAT_REL_TOL)


def march(model, low: ThetaPoint, target_N_per_s: float, energy_range_m, quick: bool = False
          ) -> tuple[ThetaPoint | None, Crossover | None]:
    """From a theta whose cycle pays (`low`) toward `target_N_per_s` above it, by continuation:
    (the target's point, None) where the cycle reaches it paying; else (None, the crossover)
    bracketed by the last paying theta and a theta at most CROSSOVER_TOL_N_PER_S above it whose
    cycle, continued from it, does not pay. A step whose cycle stops paying is halved; once a
    nearer theta pays, the nearest failure is retried from there (it may have been a jump too long
    for continuation, not the crossover), and where it then pays the march heads for the target
    again."""
    tried: list[ThetaPoint] = []
    high = nearest_fail = target_N_per_s
    for _ in range(3 * MAX_BISECTIONS):
        p = _planned(model, high, energy_range_m, theta_inputs(model, high, energy_range_m, with_curves=False), (),
                     _seed(low), f"continued from theta {low.theta_N_per_s:g} N/s", quick)
        tried.append(p)
        if p.pays:
            if high == target_N_per_s:
                return p, None
            low = p
            if high == nearest_fail:           # a failure retried from nearer pays: on to the target
                nearest_fail = target_N_per_s
            high = nearest_fail
        else:
            nearest_fail = high
            if high - low.theta_N_per_s <= CROSSOVER_TOL_N_PER_S + 1e-12:
                return None, Crossover("bracketed", low.theta_N_per_s, high, tried)
            high = 0.5 * (low.theta_N_per_s + high)
    return None, Crossover(f"not bracketed within {3 * MAX_BISECTIONS} continuation steps", low.theta_N_per_s,
                           None, tried)


def _no_bracket(points: list[ThetaPoint]) -> Crossover:
    """The crossover's status where the sweep holds no bracket."""
    if not any(p.pays for p in points):
        return Crossover("no cycle beats steady flight at any theta swept")
    if all(p.pays for p in points):
        return Crossover("cycles beat steady flight at every theta swept: the crossover lies above them")
    return Crossover("no cycle beats steady flight at the lowest theta swept: the crossover lies below it")
