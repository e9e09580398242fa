"""A whole plan at one theta: steady state, chattering, command altitudes, the oscillations, and
its JSON (docs/design.md §5, §11).

`compute_plan` runs every method from explicit inputs; it is what `cruise-dash plan` prints and
what `validate` flies (through `planner.flyable`). A method that cannot be planned raises one of
the planner's named errors (`planner.errors.PlanningError`); the plan records it as that method's
outcome (`Plan.failures`, and in the JSON an "error" in the method's section, never a number).
Any other exception is a programming error and propagates.

Units: SI inside (energies and altitudes in m, theta in N/s, costs in N/m); the JSON gives costs
in N/km with kg/km (= N/km / g0) beside them.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from aircraft import bspline_c
from aircraft.fileio import finite_or_none, strict_json
from aircraft.model import AircraftModel
from aircraft.registry import DEFAULT_ENERGY_RANGE_M
from aircraft.units import G0_M_PER_S2
from planner import stages
from planner.methods.averaging import AveragingResult
from planner.methods.command_altitudes import CommandAltitudes, command_altitudes_from_curve
from planner.methods.hodograph import (
    ChatteringCurve,
    GlobalBound,
)
from planner.methods.periodic import (
    PeriodicBest,
    PeriodicResult,
    start_inputs,
)
from planner.methods.relaxation import RelaxationResult
from planner.methods.steady_state import SteadyStateCurve
from planner.methods.transients import TransientSolver
from planner.ocp.collocation import MESH_STEP_M
from planner.ocp.dynamics import specific_energy_m
from planner.parallel import beside
from planner.stages import MethodFailure

METHODS = ("relaxation", "averaging", "periodic")
DEFAULT_N_ENERGIES = 111
# The quick preset (tests, `validate --quick`): a coarser energy grid for validate; the methods'
# quick presets are `planner.stages`'.
QUICK_N_ENERGIES = 45


@dataclass
class Plan:
    """Every method's result at one theta (N/s) over one energy range (m)."""

    aircraft: str
    theta_N_per_s: float
    weight_N: float
    energy_range_m: tuple[float, float]
    steady: SteadyStateCurve
    chattering: ChatteringCurve
    command: CommandAltitudes
    methods: tuple[str, ...] = ()                     # the oscillation methods asked for
    relaxation: RelaxationResult | None = None
    averaging: AveragingResult | None = None
    periodic: PeriodicResult | None = None
    global_bound: GlobalBound | None = None           # lower hull at r = 0 of all energies' hodographs
    failures: dict[str, MethodFailure] = field(default_factory=dict)
    timings_s: dict[str, float] = field(default_factory=dict)
    model_warnings: list[str] = field(default_factory=list)
    table_evaluation: str = ""                        # how the NLPs evaluated the tables (aircraft.bspline_c)
    # the transient solver of the relaxation tables, kept to solve further cycles (the paper's);
    # a cached plan keeps none, and `transient_solver` builds one on the same mesh
    relaxation_solver: TransientSolver | None = field(default=None, repr=False)
    transient_mesh_step_m: float = MESH_STEP_M

    def transient_solver(self, model: AircraftModel) -> TransientSolver:
        """The relaxation tables' transient solver, or a new one on their mesh."""
        return self.relaxation_solver or TransientSolver(model, mesh_step_m=self.transient_mesh_step_m)

    def failure_reason(self, method: str) -> str:
        """One line: why `method` has no result ("not planned" if it was not asked for)."""
        f = self.failures.get(method)
        if f is not None:
            return f.message
        return "not planned" if method not in self.methods else "no result"

    def to_json(self) -> dict:
        """The whole plan as one strict-JSON dict (costs in N/km with kg/km beside them)."""
        ss, ch, cmd = self.steady, self.chattering, self.command
        doc = {
            "aircraft": self.aircraft,
            "theta_N_per_s": self.theta_N_per_s,
            "theta_kg_per_s": self.theta_N_per_s / G0_M_PER_S2,
            "weight_N": float(self.weight_N),
            "energy_range_m": [float(self.energy_range_m[0]), float(self.energy_range_m[1])],
            "units": "SI; costs in N/km (fuel weight + theta * time per km) and kg/km (= N/km / g0)",
            "steady_state": {"best": ss.best.to_json() if ss.best else None,
                             "curve": [_steady_row(p) for p in ss.points], "notes": ss.notes},
            "chattering": {"best": ch.best.to_json() if ch.best else None,
                           "curve": [_chattering_row(p) for p in ch.points],
                           "max_gain": _max_gain(ch), "notes": ch.notes,
                           "global_relaxed_bound": (self.global_bound.to_json() if self.global_bound is not None
                                                    else {"error": self.failure_reason("global_bound")})},
            "command_altitudes": {"points": cmd.raw_points(),
                                  "max_spline_deviation_m": finite_or_none(cmd.max_spline_error_m())},
            "model_warnings": list(self.model_warnings),
            "table_evaluation": self.table_evaluation,
            "timing_s": self.timings_s,
        }
        if "relaxation" in self.methods:
            doc["relaxation"] = (self.relaxation.to_json() if self.relaxation is not None else
                                 {"feasible": False, "error": self.failure_reason("relaxation")})
        if "averaging" in self.methods:
            doc["averaging"] = (self.averaging.to_json() if self.averaging is not None else
                                {"error": self.failure_reason("averaging"), "wavelengths": []})
        if "periodic" in self.methods:
            doc["periodic"] = (self.periodic.to_json() if self.periodic is not None else
                               {"error": self.failure_reason("periodic"), "sweep": [], "starts": []})
        return strict_json(doc)


def _steady_row(p) -> dict:
    f = finite_or_none
    return {"energy_m": p.energy_m, "feasible": p.feasible, "cost_N_per_km": f(p.cost_N_per_km),
            "cost_kg_per_km": f(p.cost_kg_per_km), "altitude_m": f(p.altitude_m), "mach": f(p.mach),
            "thrust_fraction": f(p.thrust_fraction), "fuel_flow_N_per_s": f(p.fuel_flow_N_per_s)}


def _chattering_row(p) -> dict:
    f = finite_or_none
    a, b = p.coast, p.thrust
    return {"energy_m": p.energy_m, "feasible": p.feasible, "convex": p.convex,
            "cost_N_per_km": f(p.cost_N_per_km), "cost_kg_per_km": f(p.cost_kg_per_km),
            "steady_cost_N_per_km": f(p.steady_cost_N_per_m, 1e3), "gain_fraction": f(p.gain_fraction),
            "coast_altitude_m": f(a.altitude_m) if a else None, "thrust_altitude_m": f(b.altitude_m) if b else None,
            "coast_mach": f(a.mach) if a else None, "thrust_mach": f(b.mach) if b else None,
            "coast_thrust_fraction": f(a.thrust_fraction) if a else None,
            "thrust_thrust_fraction": f(b.thrust_fraction) if b else None,
            "thrust_share": f(p.thrust_share), "lambda_E_N_per_m": f(p.lambda_E)}


def _max_gain(ch: ChatteringCurve) -> dict | None:
    """Where chattering gains most over steady state (gain as a fraction of the steady cost)."""
    gains = np.array([p.gain_fraction if p.feasible else np.nan for p in ch.points], float)
    if not np.any(np.isfinite(gains)):
        return None
    p = ch.points[int(np.nanargmax(gains))]
    return {"energy_m": p.energy_m, "gain_fraction": float(p.gain_fraction),
            "cost_N_per_km": finite_or_none(p.cost_N_per_km),
            "steady_cost_N_per_km": finite_or_none(p.steady_cost_N_per_m, 1e3)}


def model_energy_range_m(model: AircraftModel) -> tuple[float, float]:
    """Energies (m) at which the model's tables hold any state (lowest and highest Mach)."""
    lo, hi = model.altitude_range_m
    mlo, mhi = model.mach_range
    e_lo = float(specific_energy_m(lo, mlo * float(model.sound_speed_m_s(lo))))
    e_hi = float(specific_energy_m(hi, mhi * float(model.sound_speed_m_s(hi))))
    return e_lo, e_hi


@dataclass(frozen=True)
class PlanRequest:
    """What a plan is asked: its inputs, the whole of its cache key with the model. How it is
    computed (`processes`, the progress callbacks) is not here: it changes the time, not the plan.

    `methods`: the oscillations beside steady state and chattering (a subset of METHODS).
    `quick`: the quick preset (`planner.stages`: QUICK_RELAXATION, QUICK_WAVELENGTHS_M, ...).
    Relaxation: E1_m and dE_m (m) evaluate that cycle instead of the optimum. Averaging: the
    frozen energy (m; default where chattering gains most) and an extra wavelength (m) added to
    the sweep."""

    theta_N_per_s: float
    energy_range_m: tuple[float, float] = DEFAULT_ENERGY_RANGE_M
    n_energies: int = DEFAULT_N_ENERGIES
    methods: tuple[str, ...] = METHODS
    quick: bool = False
    E1_m: float | None = None
    dE_m: float | None = None
    averaging_energy_m: float | None = None
    wavelength_m: float | None = None

    def __post_init__(self):
        unknown = [m for m in self.methods if m not in METHODS]
        if unknown:
            raise ValueError(f"methods {unknown} unknown; allowed: {', '.join(METHODS)}")
        object.__setattr__(self, "methods", tuple(self.methods))
        object.__setattr__(self, "energy_range_m", (float(self.energy_range_m[0]), float(self.energy_range_m[1])))


@dataclass(frozen=True)
class PlanProgress:
    """A progress display's callbacks, each optional: `transients(done, total)` as the
    relaxation's transients are solved (the long part of a plan), `averaging(done, total)` as the
    averaging wavelengths are, `stage(name)` as each stage starts."""

    transients: Callable[[int, int], None] | None = None
    averaging: Callable[[int, int], None] | None = None
    stage: Callable[[str], None] | None = None

    def begin(self, name: str) -> None:
        if self.stage:
            self.stage(name)


def compute_plan(model: AircraftModel, request: PlanRequest, processes: int = 1,
                 progress: PlanProgress = PlanProgress()) -> Plan:
    """Plan `request` on `model`: the schedule of the stages (`planner.stages`) on `processes`
    (`planner.parallel`; the same plan for any number; more than 1 only where the caller is not
    itself a pool's worker):

    1. the curves: steady state and chattering, most energies' chattering points in a forked
       process while this one builds the relaxation's transient NLPs;
    2. the relaxation, its transient sweeps on `processes`, beside the averaging sweep and then
       the periodic method up to its best cycle (the starts, the polish) in one more forked
       process (neither needs the relaxation);
    3. the global relaxed bound;
    4. the periodic optimum: the best cycle of 2 checked beside the period sweep, on
       `processes`.

    Each stage's timing is its own wall time, so on more than one process those overlap
    (`periodic_<class>_start`, `periodic_polish`: the parts found beside the relaxation)."""
    r = request
    tp = time.perf_counter()
    progress.begin("steady state and chattering")
    transients = stages.relaxation_solver(model, r.quick) if "relaxation" in r.methods else None
    cv = stages.curves(model, r.theta_N_per_s, r.energy_range_m, r.n_energies, bool(r.methods), processes,
                       transients.build_all if transients else None)
    plan = _plan_of_curves(model, r, cv, tp)
    if {"relaxation", "averaging"} & set(r.methods):
        progress.begin(" and ".join(m for m in ("relaxation", "averaging") if m in r.methods))
    inputs = (start_inputs(model, r.theta_N_per_s, plan.energy_range_m, cv.steady.best, cv.chattering, plan.command)
              if "periodic" in r.methods and cv.steady.best is not None else None)
    # the averaging sweep, then the periodic method up to its best cycle, on a process of their
    # own beside the relaxation; the periodic checks and sweep after both, on every process
    beside_relaxation = "relaxation" in r.methods and "averaging" in r.methods and processes > 1
    periodic_beside = beside_relaxation and "periodic" in r.methods
    with beside(lambda prog: (stages.averaging(model, r.theta_N_per_s, r.quick, r.averaging_energy_m, r.wavelength_m,
                                               plan.steady.energy_m, plan.chattering, prog),
                              stages.periodic_best(model, r.theta_N_per_s, plan.energy_range_m, r.quick, inputs)
                              if periodic_beside else None),
                processes if beside_relaxation else 1) as side:
        if "relaxation" in r.methods:
            plan.transient_mesh_step_m = transients.solver.collocation.mesh_step_m
            _record(plan, "relaxation", stages.relaxation(model, r.theta_N_per_s, plan.energy_range_m, plan.command,
                                                          transients, r.E1_m, r.dE_m, progress.transients,
                                                          processes))
            plan.relaxation_solver = transients.solver if plan.relaxation is not None else None
        best = None
        if "averaging" in r.methods:
            averaging, best = side.result(_then_periodic_starts(progress) if periodic_beside else progress.averaging)
            _record(plan, "averaging", averaging)
    if isinstance(best, PeriodicBest):
        for o in best.outcomes:
            plan.timings_s[f"periodic_{o.start}_start"] = o.solve_time_s
        if "polish" in best.timings:
            plan.timings_s["periodic_polish"] = best.timings["polish"]
    _record(plan, "global_bound", stages.global_bound(model, r.theta_N_per_s, plan.steady.energy_m, plan.chattering))
    if "periodic" in r.methods:
        progress.begin("periodic optimum")
        _record(plan, "periodic", stages.periodic(model, r.theta_N_per_s, plan.energy_range_m, r.quick, inputs,
                                                  processes, best))
    return plan


def _then_periodic_starts(progress: PlanProgress) -> Callable[[int, int], None]:
    """The averaging counter of the process beside the relaxation, which goes on from the
    averaging sweep to the periodic method's starts and polish: once the sweep's count is complete
    the display says where the process is (its starts report no count)."""
    entered = []

    def update(done: int, total: int) -> None:
        if progress.averaging:
            progress.averaging(done, total)
        if done >= total > 0 and not entered:
            entered.append(True)
            progress.begin("periodic optimum: starts and polish (beside)")
    return update


def _plan_of_curves(model: AircraftModel, r: PlanRequest, cv: stages.Curves, tp: float) -> Plan:
    """The plan of the curves alone (steady state, chattering, command altitudes), with their
    timings and edge notes; `tp` is when the plan began (perf_counter)."""
    t2 = time.perf_counter()
    cmd = command_altitudes_from_curve(cv.chattering)
    _note_edge_optimum("steady state", cv.steady, r.energy_range_m, r.n_energies)
    _note_edge_optimum("chattering", cv.chattering, r.energy_range_m, r.n_energies)
    return Plan(aircraft=model.name, theta_N_per_s=r.theta_N_per_s, weight_N=float(model.weight_N),
                energy_range_m=r.energy_range_m, steady=cv.steady, chattering=cv.chattering, command=cmd,
                methods=r.methods,
                timings_s={"table_derivatives": cv.derivatives_done - tp, "steady_state": cv.steady_s,
                           "chattering": cv.chattering_s, "command_altitudes": time.perf_counter() - t2},
                model_warnings=list(getattr(model, "warnings", [])),
                table_evaluation=bspline_c.backend() if r.methods else "no NLP (no method planned)")


def _record(plan: Plan, name: str, st: stages.Stage) -> None:
    """A stage's outcome into the plan: its result (attribute `name`), failure and time."""
    setattr(plan, name, st.result)
    if st.failure is not None:
        plan.failures[name] = st.failure
    plan.timings_s[name] = st.seconds


def _note_edge_optimum(what: str, curve, energy_range_m: tuple[float, float], n_energies: int) -> None:
    """A best energy within half a sample of either end of the range is noted in the curve's
    notes: the optimum may lie outside the range asked for, and the plan cannot tell."""
    if curve.best is None:
        return
    lo, hi = energy_range_m
    half = 0.5 * (hi - lo) / max(n_energies - 1, 1)
    e = float(curve.best.energy_m)
    if e - lo <= half or hi - e <= half:
        end = "lower" if e - lo <= half else "upper"
        curve.notes.append(f"{what}: best energy {e / 1e3:.3f} km is at the {end} edge of the range "
                           f"{lo / 1e3:g} to {hi / 1e3:g} km; the optimum may lie beyond it (widen "
                           "--energy-range-km)")
