"""The stages of a plan, each a function of its inputs that returns its outcome (docs/design.md §5).

`planner.plan.compute_plan` is the one place that says which stage runs when and on which
process; the stages here know nothing of each other. Each method's stage returns a `Stage`: its
result or the planner's named error it raised (`MethodFailure`), and its wall time. Only the
planner's named errors (`planner.errors.PlanningError`) become failures; anything else propagates.

Units: SI (energies and altitudes in m, theta in N/s, costs in N/m).
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from aircraft.model import AircraftModel
from planner.errors import InfeasibleError, PlanningError
from planner.methods.averaging import DEFAULT_WAVELENGTHS_M, plan_averaging
from planner.methods.hodograph import chattering_curve, chattering_points, global_relaxed_bound, joined_points
from planner.methods.periodic import (
    DEFAULT_PERIODS_M,
    QUICK_PERIODS_M,
    QUICK_START_CLASSES,
    START_CLASSES,
    PeriodicBest,
    PeriodicSolver,
    StartInputs,
    best_periodic,
    checked_periodic,
)
from planner.methods.relaxation import plan_relaxation
from planner.methods.steady_state import default_energies, steady_state_curve, steady_state_points
from planner.methods.transients import DEFAULT_EXTRA_RANGES_M, DEFAULT_FIT_RANGES_M, TransientSolver
from planner.ocp.collocation import MESH_STEP_M
from planner.parallel import beside

# the share of the energies whose chattering points a forked process computes while this one
# polishes the steady-state optimum, computes the rest and builds the transient NLPs
CHATTERING_SPLIT = 0.7
# The quick preset's methods (tests, `validate --quick`): coarser transient tables on a 1 km mesh
# (the full plan's is 500 m), a short wavelength sweep; the periodic optimum from the steady start
# only, a two-period sweep and no mesh-doubling check (planner.methods.periodic.QUICK_*). The
# coarser transient mesh moves the quick relaxation costs by 0.003-0.02 % (F4PM, F4N at both
# theta) and takes 30-65 % off their planning time.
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


@dataclass(frozen=True)
class Stage:
    """A stage's outcome: its result or its failure (one of them None), and its wall time (s)."""

    result: Any
    failure: MethodFailure | None
    seconds: float


def run_stage(fn: Callable[[], Any]) -> Stage:
    """`fn()` timed, its PlanningError recorded as the stage's failure."""
    t0 = time.perf_counter()
    try:
        return Stage(fn(), None, time.perf_counter() - t0)
    except PlanningError as e:
        return Stage(None, MethodFailure.of(e), time.perf_counter() - t0)


@dataclass(frozen=True)
class Curves:
    """The steady-state and chattering curves, with the stage's timings (s)."""

    steady: Any
    chattering: Any
    derivatives_done: float      # perf_counter when the tables' derivatives were ready
    steady_s: float
    chattering_s: float


def curves(model: AircraftModel, theta_N_per_s: float, energy_range_m: tuple[float, float], n_energies: int,
           symbolic: bool, processes: int, prepare: Callable[[], None] | None = None) -> Curves:
    """The steady-state and chattering curves. The tables' CasADi derivatives, which the NLPs of
    the plan need in this process, are prepared first (where `symbolic`); the curves are numpy,
    vectorised energy by energy: on more than one process the upper CHATTERING_SPLIT of the
    energies' chattering points are computed in a forked process while this one polishes the
    steady-state optimum, computes the lower energies' points and calls `prepare()` (the NLP
    builds the methods will need), and the curves are those of one process
    (`hodograph.joined_points`)."""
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
    return Curves(ss, ch, t0, t1 - t0, time.perf_counter() - t1)


@dataclass
class RelaxationSolver:
    """The relaxation's transient solver on its preset's mesh, and the keyword arguments of
    `plan_relaxation` that preset takes."""

    solver: TransientSolver
    options: dict

    def build_all(self) -> None:
        """Build the NLPs of every final range the transient sweeps solve (before they start)."""
        self.solver.build((*self.options.get("fit_ranges_m", DEFAULT_FIT_RANGES_M),
                           *self.options.get("extra_ranges_m", DEFAULT_EXTRA_RANGES_M)))


def relaxation_solver(model: AircraftModel, quick: bool) -> RelaxationSolver:
    """The relaxation's transient solver of the quick or the full preset."""
    step = QUICK_TRANSIENT_MESH_STEP_M if quick else MESH_STEP_M
    return RelaxationSolver(TransientSolver(model, mesh_step_m=step), dict(QUICK_RELAXATION if quick else {}))


def relaxation(model: AircraftModel, theta_N_per_s: float, energy_range_m, command, rs: RelaxationSolver,
               E1_m: float | None, dE_m: float | None, progress=None, processes: int = 1) -> Stage:
    """The relaxation optimum (or the cycle E1_m, dE_m in m) on the command altitudes `command`,
    its transient sweeps on `processes`."""
    return run_stage(lambda: plan_relaxation(model, theta_N_per_s, energy_range_m, command, E1_m=E1_m, dE_m=dE_m,
                                             solver=rs.solver, progress=progress, processes=processes,
                                             **rs.options))


def averaging_wavelengths_m(quick: bool, wavelength_m: float | None = None) -> tuple[float, ...] | None:
    """The wavelength sweep (m): the quick preset or None (the planner's default), with
    `wavelength_m` added when given."""
    wl = QUICK_WAVELENGTHS_M if quick else None
    if wavelength_m is not None:
        wl = tuple(sorted(set((wl or DEFAULT_WAVELENGTHS_M) + (float(wavelength_m),))))
    return wl


def averaging(model: AircraftModel, theta_N_per_s: float, quick: bool, energy_m: float | None,
              wavelength_m: float | None, energies_m, chattering, progress=None) -> Stage:
    """The averaging sweep at `energy_m` (m; None: where chattering gains most). On the default
    energy grid (`energies_m`, the plan's) the plan's `chattering` curve is the one plan_averaging
    would compute to choose its energy (the same candidates): it is reused, a hodograph sweep less."""
    curve = chattering if np.array_equal(energies_m, default_energies()) else None
    return run_stage(lambda: plan_averaging(model, theta_N_per_s, energy_m=energy_m,
                                            wavelengths_m=averaging_wavelengths_m(quick, wavelength_m),
                                            curve=curve, progress=progress))


def start_classes(quick: bool) -> tuple[str, ...]:
    """The periodic method's start classes of the quick or the full preset."""
    return QUICK_START_CLASSES if quick else START_CLASSES


def _best_periodic(model: AircraftModel, theta_N_per_s: float, energy_range_m, quick: bool, inputs: StartInputs,
                   solver: PeriodicSolver | None = None, processes: int = 1) -> PeriodicBest:
    """`best_periodic` on the quick or the full preset (its start classes; refined unless quick)."""
    return best_periodic(model, theta_N_per_s, energy_range_m, inputs, start_classes(quick), solver,
                         mesh_check_on=not quick, processes=processes)


def periodic_best(model: AircraftModel, theta_N_per_s: float, energy_range_m, quick: bool,
                  inputs: StartInputs | None):
    """The periodic method up to its best cycle polished (`planner.methods.periodic.best_periodic`,
    its starts on this process), started from the plan's curves only (`inputs`): a PeriodicBest,
    the PlanningError it raised (the periodic method's failure, raised where it is recorded), or
    None where there is no steady state to start from."""
    if inputs is None:
        return None
    try:
        return _best_periodic(model, theta_N_per_s, energy_range_m, quick, inputs)
    except PlanningError as e:
        return e


def global_bound(model: AircraftModel, theta_N_per_s: float, energies_m, chattering) -> Stage:
    """The lower hull at r = 0 of every energy's hodograph."""
    return run_stage(lambda: global_relaxed_bound(model, theta_N_per_s, energies_m, chattering=chattering))


def periodic(model: AircraftModel, theta_N_per_s: float, energy_range_m, quick: bool, inputs: StartInputs | None,
             processes: int = 1, best: PeriodicBest | PlanningError | None = None) -> Stage:
    """The periodic optimum, started from the plan's curves only (`inputs`: its steady optimum,
    chattering bound and command altitudes), never from the other methods' results, so that the
    answer is the same whichever of them ran; `best`: its best cycle found already
    (`periodic_best`, beside other work), or the PlanningError finding it raised; else found
    here, its starts on `processes`. The checks and the period sweep run on `processes`."""
    def solve():
        if inputs is None:
            raise InfeasibleError("periodic: no steady state to start from")
        if isinstance(best, PlanningError):
            raise best
        solver = PeriodicSolver(model, energy_range_m)
        pb = best if best is not None else _best_periodic(model, theta_N_per_s, energy_range_m, quick, inputs,
                                                          solver, processes)
        return checked_periodic(model, theta_N_per_s, inputs, pb, solver,
                                periods_m=QUICK_PERIODS_M if quick else DEFAULT_PERIODS_M,
                                mesh_check_on=not quick, processes=processes)
    return run_stage(solve)
