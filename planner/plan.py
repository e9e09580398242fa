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
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from aircraft import bspline_c
from aircraft.fileio import finite_or_none, strict_json
from aircraft.model import AircraftModel
from aircraft.registry import DEFAULT_ENERGY_RANGE_M
from aircraft.units import G0_M_PER_S2
from planner.errors import InfeasibleError, PlanningError
from planner.methods.averaging import DEFAULT_WAVELENGTHS_M, AveragingResult, plan_averaging
from planner.methods.command_altitudes import CommandAltitudes, command_altitudes_from_curve
from planner.methods.hodograph import (
    ChatteringCurve,
    GlobalBound,
    chattering_curve,
    chattering_points,
    global_relaxed_bound,
    joined_points,
)
from planner.methods.periodic import (
    DEFAULT_PERIODS_M,
    QUICK_PERIODS_M,
    QUICK_START_CLASSES,
    START_CLASSES,
    PeriodicResult,
    StartInputs,
    explore_starts,
    plan_periodic,
    start_inputs,
)
from planner.methods.relaxation import RelaxationResult, plan_relaxation
from planner.methods.steady_state import SteadyStateCurve, default_energies, steady_state_curve, steady_state_points
from planner.methods.transients import DEFAULT_EXTRA_RANGES_M, DEFAULT_FIT_RANGES_M, TransientSolver
from planner.ocp.collocation import MESH_STEP_M
from planner.ocp.dynamics import specific_energy_m
from planner.parallel import beside

METHODS = ("relaxation", "averaging", "periodic")
DEFAULT_N_ENERGIES = 111
# the share of the energies whose chattering points a forked process computes while this one
# polishes the steady-state optimum, computes the rest and builds the transient NLPs
CHATTERING_SPLIT = 0.7
# The quick preset (tests, `validate --quick`): a coarser energy grid for validate, coarser
# transient tables on a 1 km mesh (the full plan's is 500 m), a short wavelength sweep; the
# periodic optimum from the steady start only, a two-period sweep and no mesh-doubling check
# (planner.methods.periodic.QUICK_*). The coarser transient mesh moves the quick relaxation costs by
# 0.003-0.02 % (F4PM, F4N at both theta) and takes 30-65 % off their planning time.
QUICK_N_ENERGIES = 45
QUICK_RELAXATION = {"n_transient_energies": 6, "fit_ranges_m": (20e3, 30e3, 40e3, 60e3)}
QUICK_TRANSIENT_MESH_STEP_M = 1000.0
QUICK_WAVELENGTHS_M = (5e3, 10e3, 20e3, 40e3, 80e3)


@dataclass(frozen=True)
class MethodFailure:
    """Why a method has no result: the planner's named error and its first line."""

    error: str       # class name: InfeasibleError, SolverError, ...
    message: str

    @classmethod
    def of(cls, e: PlanningError) -> MethodFailure:
        """The failure recorded for a raised planning error."""
        return cls(error=type(e).__name__, message=(str(e).splitlines() or [""])[0])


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


def compute_plan(model: AircraftModel, theta_N_per_s: float,
                 energy_range_m: tuple[float, float] = DEFAULT_ENERGY_RANGE_M,
                 n_energies: int = DEFAULT_N_ENERGIES, methods: Sequence[str] = METHODS, quick: bool = False,
                 E1_m: float | None = None, dE_m: float | None = None,
                 averaging_energy_m: float | None = None, wavelength_m: float | None = None,
                 progress=None, averaging_progress=None, processes: int = 1, stage=None) -> Plan:
    """Plan every method at theta (N/s) over `energy_range_m` (m) sampled at `n_energies`.

    `methods`: the oscillations beside steady state and chattering (a subset of METHODS).
    `quick`: the quick preset (QUICK_RELAXATION, QUICK_WAVELENGTHS_M). Relaxation: E1_m and dE_m
    (m) evaluate that cycle instead of the optimum. Averaging: the frozen energy (m; default
    where chattering gains most) and an extra wavelength (m) added to the sweep. `progress(done,
    total)`: called as the relaxation transients are solved (the long part of a plan);
    `averaging_progress(done, total)`: as the averaging wavelengths are solved. `processes`
    (`planner.parallel`; the same plan for any number; more than 1 only where the caller is not
    itself a pool's worker): the relaxation's transient sweeps, the periodic starts and the two
    chains of its period sweep run on this many forked processes; most energies' chattering
    points beside the rest and the transient NLPs' builds, and the averaging sweep and the
    periodic starts beside the relaxation, in one more. Each stage's timing
    is its own wall time, so on more than one process those overlap (`periodic_<class>_start`:
    the starts explored beside the relaxation). `stage(name)`: called as each stage starts
    ("steady state and chattering", then the methods' stages), for a progress display."""
    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        raise ValueError(f"methods {unknown} unknown; allowed: {', '.join(METHODS)}")
    tp = time.perf_counter()
    if stage:
        stage("steady state and chattering")
    transients = _transient_solver(model, quick) if "relaxation" in methods else None
    ss, ch, t0, ss_s, ch_s = _curves(model, theta_N_per_s, energy_range_m, n_energies, bool(methods), processes,
                                     transients.build_all if transients else None)
    t2 = time.perf_counter()
    cmd = command_altitudes_from_curve(ch)
    _note_edge_optimum("steady state", ss, energy_range_m, n_energies)
    _note_edge_optimum("chattering", ch, energy_range_m, n_energies)
    plan = Plan(aircraft=model.name, theta_N_per_s=theta_N_per_s, weight_N=float(model.weight_N),
                energy_range_m=(float(energy_range_m[0]), float(energy_range_m[1])), steady=ss,
                chattering=ch, command=cmd, methods=tuple(methods),
                timings_s={"table_derivatives": t0 - tp, "steady_state": ss_s, "chattering": ch_s,
                           "command_altitudes": time.perf_counter() - t2},
                model_warnings=list(getattr(model, "warnings", [])),
                table_evaluation=bspline_c.backend() if methods else "no NLP (no method planned)")
    if stage and {"relaxation", "averaging"} & set(methods):
        stage(" and ".join(m for m in ("relaxation", "averaging") if m in methods))
    inputs = (start_inputs(model, theta_N_per_s, plan.energy_range_m, ss.best, ch, cmd)
              if "periodic" in methods and ss.best is not None else None)
    explored = _relaxation_beside_averaging(model, plan, methods, quick, E1_m, dE_m, averaging_energy_m,
                                            wavelength_m, progress, averaging_progress, processes, transients,
                                            inputs)
    _plan_global_bound(model, plan)
    if "periodic" in methods:
        if stage:
            stage("periodic optimum")
        _plan_periodic(model, plan, quick, processes, explored, inputs)
    return plan


def _curves(model: AircraftModel, theta_N_per_s: float, energy_range_m: tuple[float, float],
            n_energies: int, symbolic: bool, processes: int, prepare=None) -> tuple:
    """(steady-state curve, chattering curve, the time the tables' derivatives were done, the
    curves' wall times in s). The tables' CasADi derivatives, which the NLPs of the plan need in
    this process, are prepared first (where `symbolic`); the curves are numpy, vectorised energy
    by energy: on more than one process the upper CHATTERING_SPLIT of the energies' chattering
    points are computed in a forked process while this one polishes the steady-state optimum,
    computes the lower energies' points and calls `prepare()` (the NLP builds the methods will
    need), and the curves are those of one process (`hodograph.joined_points`)."""
    if symbolic:     # the methods' NLPs differentiate the tables
        model.prepare_symbolic()
    t0 = time.perf_counter()
    e = default_energies(energy_range_m, n_energies)
    steady_points = steady_state_points(model, e, theta_N_per_s)
    k = max(1, int(round(len(e) * (1.0 - CHATTERING_SPLIT)))) if processes > 1 else len(e)
    with beside(lambda _: chattering_points(model, e[k:], theta_N_per_s, steady=steady_points[k:],
                                            return_grid=True), processes if k < len(e) else 1) as upper:
        ss = steady_state_curve(model, theta_N_per_s, energies_m=e, points=steady_points)
        t1 = time.perf_counter()
        parts = [chattering_points(model, e[:k], theta_N_per_s, steady=steady_points[:k], return_grid=True)]
        if prepare is not None:
            prepare()
        if k < len(e):
            parts.append(upper.result())
        ch = chattering_curve(model, theta_N_per_s, energies_m=e, steady=steady_points, points=joined_points(parts))
    return ss, ch, t0, t1 - t0, time.perf_counter() - t1


def _relaxation_beside_averaging(model: AircraftModel, plan: Plan, methods, quick: bool, E1_m, dE_m,
                                 averaging_energy_m, wavelength_m, progress, averaging_progress, processes: int,
                                 transients: _RelaxationSolver | None = None,
                                 periodic_inputs: StartInputs | None = None):
    """The relaxation and the averaging into `plan`; returns the periodic starts explored on the
    way (`_averaging`) or None. The averaging sweep needs nothing of the relaxation, and the
    periodic starts need neither (`periodic_inputs`, None where periodic is not planned): on more
    than one process they are solved beside the relaxation's transients, in a forked process of
    their own, the averaging sweep first."""
    beside_relaxation = "relaxation" in methods and "averaging" in methods and processes > 1
    explore = _start_classes(quick) if beside_relaxation and periodic_inputs is not None else ()
    with beside(lambda prog: _averaging(model, plan, quick, averaging_energy_m, wavelength_m, prog, explore,
                                        periodic_inputs),
                processes if beside_relaxation else 1) as averaging:
        if "relaxation" in methods:
            _plan_relaxation(model, plan, quick, E1_m, dE_m, progress, processes, transients)
        if "averaging" not in methods:
            return None
        plan.averaging, failure, plan.timings_s["averaging"], explored = averaging.result(averaging_progress)
    if failure is not None:
        plan.failures["averaging"] = failure
    for c, outcome in (explored.items() if isinstance(explored, dict) else ()):
        if not isinstance(outcome, str):
            plan.timings_s[f"periodic_{c}_start"] = outcome.solve_time_s
    return explored


def _plan_global_bound(model: AircraftModel, plan: Plan) -> None:
    t0 = time.perf_counter()
    try:
        plan.global_bound = global_relaxed_bound(model, plan.theta_N_per_s, plan.steady.energy_m,
                                                 chattering=plan.chattering)
    except PlanningError as e:
        plan.failures["global_bound"] = MethodFailure.of(e)
    plan.timings_s["global_bound"] = time.perf_counter() - t0


def _start_classes(quick: bool) -> tuple[str, ...]:
    """The periodic method's start classes of the quick or the full preset."""
    return QUICK_START_CLASSES if quick else START_CLASSES


def _plan_periodic(model: AircraftModel, plan: Plan, quick: bool, processes: int = 1, explored=None,
                   inputs: StartInputs | None = None) -> None:
    """The periodic optimum, started from this plan's curves only (`inputs`: its steady optimum,
    chattering bound and command altitudes), never from the other methods' results, so that the
    answer is the same whichever of them ran; `explored`: starts explored already (`_averaging`),
    or the PlanningError exploring raised."""
    t0 = time.perf_counter()
    try:
        if inputs is None:
            raise InfeasibleError("periodic: no steady state to start from")
        if isinstance(explored, PlanningError):
            raise explored
        plan.periodic = plan_periodic(model, plan.theta_N_per_s, plan.energy_range_m, inputs,
                                      periods_m=QUICK_PERIODS_M if quick else DEFAULT_PERIODS_M,
                                      start_classes=_start_classes(quick),
                                      mesh_check_on=not quick, processes=processes, explored=explored)
    except PlanningError as e:
        plan.failures["periodic"] = MethodFailure.of(e)
    plan.timings_s["periodic"] = time.perf_counter() - t0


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


@dataclass
class _RelaxationSolver:
    """The relaxation's transient solver on its preset's mesh, and the keyword arguments of
    `plan_relaxation` that preset takes."""

    solver: TransientSolver
    options: dict

    def build_all(self) -> None:
        """Build the NLPs of every final range the transient sweeps solve (before they start)."""
        self.solver.build((*self.options.get("fit_ranges_m", DEFAULT_FIT_RANGES_M),
                           *self.options.get("extra_ranges_m", DEFAULT_EXTRA_RANGES_M)))


def _transient_solver(model: AircraftModel, quick: bool) -> _RelaxationSolver:
    """The relaxation's transient solver of the quick or the full preset."""
    step = QUICK_TRANSIENT_MESH_STEP_M if quick else MESH_STEP_M
    return _RelaxationSolver(TransientSolver(model, mesh_step_m=step), dict(QUICK_RELAXATION if quick else {}))


def _plan_relaxation(model: AircraftModel, plan: Plan, quick: bool, E1_m: float | None,
                     dE_m: float | None, progress=None, processes: int = 1,
                     transients: _RelaxationSolver | None = None) -> None:
    t0 = time.perf_counter()
    rs = transients or _transient_solver(model, quick)
    plan.transient_mesh_step_m = rs.solver.collocation.mesh_step_m
    try:
        plan.relaxation = plan_relaxation(model, plan.theta_N_per_s, plan.energy_range_m, plan.command,
                                          E1_m=E1_m, dE_m=dE_m, solver=rs.solver, progress=progress,
                                          processes=processes, **rs.options)
        plan.relaxation_solver = rs.solver
    except PlanningError as e:
        plan.failures["relaxation"] = MethodFailure.of(e)
    plan.timings_s["relaxation"] = time.perf_counter() - t0


def averaging_wavelengths_m(quick: bool, wavelength_m: float | None = None) -> tuple[float, ...] | None:
    """The wavelength sweep (m): the quick preset or None (the planner's default), with
    `wavelength_m` added when given."""
    wl = QUICK_WAVELENGTHS_M if quick else None
    if wavelength_m is not None:
        wl = tuple(sorted(set((wl or DEFAULT_WAVELENGTHS_M) + (float(wavelength_m),))))
    return wl


def _averaging(model: AircraftModel, plan: Plan, quick: bool, energy_m: float | None, wavelength_m: float | None,
               progress=None, explore_starts_of: tuple[str, ...] = (),
               periodic_inputs: StartInputs | None = None) -> tuple:
    """(the averaging sweep or None, its failure or None, its wall time in s, the periodic starts
    of the classes `explore_starts_of` explored after it from `periodic_inputs`: `explore_starts`'
    dict, the PlanningError it raised, or None where there are none) at this plan's theta."""
    t0 = time.perf_counter()
    # on the default energy grid the plan's chattering curve is the one plan_averaging would
    # compute to choose its energy (the same candidates): reuse it, a hodograph sweep less
    curve = plan.chattering if np.array_equal(plan.steady.energy_m, default_energies()) else None
    try:
        result = plan_averaging(model, plan.theta_N_per_s, energy_m=energy_m,
                                wavelengths_m=averaging_wavelengths_m(quick, wavelength_m),
                                curve=curve, progress=progress)
    except PlanningError as e:
        result, failure = None, MethodFailure.of(e)
    else:
        failure = None
    t_s = time.perf_counter() - t0
    explored = None
    if explore_starts_of:
        try:
            explored = explore_starts(model, plan.theta_N_per_s, plan.energy_range_m, periodic_inputs,
                                      classes=explore_starts_of)
        except PlanningError as e:     # the periodic method's failure, raised where it is planned
            explored = e
    return result, failure, t_s, explored
