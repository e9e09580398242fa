"""What is flown: every decision that turns a plan into the profiles the simulators fly.

A plan says what each method predicts; not all of it can be flown as planned. Three decisions
live here and nowhere else:

- the steady state is flown with a thrust margin (`flyable_steady_point`): an autothrottle needs
  room above the level-flight thrust to hold Mach, and JSBSim cannot trim a point that needs all
  of the thrust;
- an averaging oscillation is flown at the longest converged wavelength whose energy excursion
  stays under `MAX_FLOWN_EXCURSION_M` (`flown_wavelength`): the averaging problem freezes the
  energy and balances it only over a period, a flight cannot;
- a relaxation oscillation is flown at the planner's optimum cycle and at the paper's (E1, dE)
  pairs where both transitions exist (`relaxation_flights`).

`flyable_profiles` applies all three to a plan and says, for what is not flown, why (the
planner's named errors, `planner.errors`), and checks each profile it makes as `simulate`
checks a profile file (`FlyableProfile.refusal`); the CLI's `plan --profile` uses the single-method
functions and turns the same errors into its one-line message.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from aircraft.model import AircraftModel
from planner.errors import InfeasibleError, PlanningError
from planner.methods.averaging import AveragingResult, averaging_profile
from planner.methods.periodic import periodic_profile
from planner.methods.realisable import RealisableCycle
from planner.methods.relaxation import DEFAULT_FINITE_RANGE_M, Cycle, cycle_at
from planner.ocp.dynamics import energy_rate_per_m
from planner.paper import PAPER_PAIRS_M
from planner.plan import Plan
from planner.profile_check import check_against
from planner.profiles.cycle_profile import cycle_profile
from planner.profiles.profile import Profile, ProfileError
from planner.profiles.steady_profile import DEFAULT_RANGE_M, steady_profile

# Peak-to-peak energy (m) a flown averaging period may gain and lose. The frozen-energy solution
# is only a prediction of the flight while the energy stays near the frozen one: at 1.5 km the
# speed at the command altitudes moves by a few percent (E = 6-17 km), beyond it the flight
# tracks a different hodograph than the one planned (F4PM at 80 km wavelength, theta = 0: a
# 70 km coast at tau = 0 loses about 6 km of energy).
MAX_FLOWN_EXCURSION_M = 1500.0

# Thrust margin of a flown steady state (thrust fraction, dimensionless): the autothrottle needs
# room above the level-flight thrust to hold Mach through disturbances, and JSBSim cannot trim a
# point that needs all of the dry thrust (F4N at theta = 1.6 kg/s: the cost optimum sits on tau = 1).
FLYABLE_TAU_MAX = 0.97
# altitudes searched at the planned energy for the cheapest point under the margin
STEADY_SEARCH_ALTITUDES = 801

# Measured cycles of an oscillating profile (the runners fly one settling cycle before them), and
# of a steady profile (one pass of its range).
OSCILLATION_CYCLES = 3
STEADY_CYCLES = 1
# Measured range of the steady profile in quick validations (m); the full one is DEFAULT_RANGE_M.
QUICK_STEADY_RANGE_M = 60e3


@dataclass(frozen=True)
class FlyableProfile:
    """A profile to fly, with the method and label the report names it by."""

    method: str          # steady | relaxation | averaging | periodic
    label: str           # e.g. "best energy", "optimum", "paper (11.84, 3.155) km", "wavelength 80 km"
    profile: Profile
    cycles: int          # measured cycles to fly
    # `profile_check.check_against` on the model it was planned on: None where the profile passes,
    # else the check's one line (the flight is refused with it). Checked once here, where the
    # plan cache keeps the outcome, rather than before each simulator's flight
    refusal: str | None = None


@dataclass(frozen=True)
class NotFlown:
    """A method (or one cycle of it) that has no flyable profile, and why."""

    method: str
    label: str
    reason: str


def energy_excursion_m(model, sol) -> float:
    """Peak-to-peak of the energy a real flight would gain and lose along a frozen-energy period:
    the cumulative integral of excess / (W cos gamma) dR. The averaging problem freezes E and
    balances it only over the period; a flight cannot, so a long coast arc (70 km at tau = 0 on
    F4PM at 80 km wavelength loses ~6 km of energy) is not flyable as planned."""
    h, gam, tau, n = (np.asarray(a, float) for a in (sol.altitude_m, sol.gamma_rad, sol.thrust_fraction,
                                                        sol.load_factor))
    rate = energy_rate_per_m(model, sol.energy_m, h, gam, n, np.clip(tau, 0, 1))
    r = np.asarray(sol.range_m, float)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(r))])
    return float(cum.max() - cum.min())


def flown_wavelength(avg: AveragingResult, model: AircraftModel) -> float:
    """The wavelength flown by default (m): the longest converged one whose energy excursion stays
    under MAX_FLOWN_EXCURSION_M (the frozen-energy assumption holds there), else the shortest.
    Raises InfeasibleError when no wavelength converged."""
    ok = sorted(avg.converged(), key=lambda w: w.wavelength_m)
    if not ok:
        raise InfeasibleError("averaging: no converged wavelength")
    good = [w for w in ok if energy_excursion_m(model, w.solution) <= MAX_FLOWN_EXCURSION_M]
    return (good[-1] if good else ok[0]).wavelength_m


def flyable_steady_point(model: AircraftModel, theta_N_per_s: float, energy_m: float,
                         altitude_m: float, mach: float, tau_max: float = FLYABLE_TAU_MAX,
                         n_altitudes: int = STEADY_SEARCH_ALTITUDES) -> tuple[float, float, str | None]:
    """(altitude m, Mach, note): the planned point if its thrust fraction is <= tau_max, else the
    cheapest level flight at the same energy (m) with tau <= tau_max (the note says how much that
    costs). theta in N/s. Raises InfeasibleError if no such point exists."""
    lf = model.level_flight(altitude_m, mach)
    if float(lf.thrust_fraction) <= tau_max:
        return altitude_m, mach, None
    h0, h1 = model.altitude_range_m
    hs = np.linspace(h0, min(h1, energy_m - 1.0), n_altitudes)
    v = model.speed_from_energy_m_s(energy_m, hs)
    m = v / model.sound_speed_m_s(hs)
    lo, hi = model.plan_mach_range
    ok = (m >= lo) & (m <= hi)
    hs, v, m = hs[ok], v[ok], m[ok]
    cand = model.level_flight(hs, m)
    good = cand.feasible & (cand.thrust_fraction <= tau_max)
    if not good.any():
        raise InfeasibleError(f"no level flight with thrust fraction <= {tau_max} at E = {energy_m:.0f} m")
    cost = np.where(good, (cand.fuel_flow_N_per_s + theta_N_per_s) / v, np.inf)
    i = int(np.argmin(cost))
    base = (float(lf.fuel_flow_N_per_s) + theta_N_per_s) / float(lf.speed_m_s)
    note = (f"planned optimum needs thrust fraction {float(lf.thrust_fraction):.3f}; flown at the best "
            f"point with <= {tau_max} at the same energy (h {hs[i]:.0f} m, M {m[i]:.3f}), "
            f"{100 * (cost[i] / base - 1):+.2f} % cost")
    return float(hs[i]), float(m[i]), note


def steady_flyable(model: AircraftModel, plan: Plan, range_m: float = DEFAULT_RANGE_M) -> Profile:
    """The steady-state profile at the plan's best energy with the thrust margin, `range_m` (m)
    measured; a moved point is noted in `notes["thrust_margin"]`. Raises InfeasibleError."""
    b = plan.steady.best
    if b is None:
        raise InfeasibleError("no feasible steady state in the energy range")
    h, m, note = flyable_steady_point(model, plan.theta_N_per_s, b.energy_m, b.altitude_m, b.mach)
    prof = steady_profile(model, plan.theta_N_per_s, h, m, range_m=range_m)
    if note:
        prof.notes["thrust_margin"] = note
    return prof


REALISABLE = "realisable"      # the label suffix and law name of a realisable relaxation flight
RELAXATION_LAWS = ("command", REALISABLE)


def relaxation_flyable(model: AircraftModel, plan: Plan, law: str = "command",
                       cycles: int = OSCILLATION_CYCLES) -> Profile:
    """The profile of the planner's optimum relaxation cycle, flown by `law`: "command" (the
    paper's command altitudes with the transients between them) or REALISABLE (the same cycle on
    the full point mass, `planner.methods.realisable`, tracked). Raises InfeasibleError naming why there
    is none (the planning failure, a degenerate optimum, the cycle's notes)."""
    rel = plan.relaxation
    if rel is None:
        raise InfeasibleError(plan.failure_reason("relaxation"))
    if rel.degenerate:
        raise InfeasibleError("degenerate optimum: " + "; ".join(rel.degenerate))
    if law == REALISABLE:
        return realisable_profile(model, rel.realisable, rel.cost_N_per_m, rel.finite_cost_N_per_m, cycles)
    if rel.profile is None:
        raise InfeasibleError("; ".join(rel.notes) or "infeasible")
    return dataclasses.replace(rel.profile, cycles_default=int(cycles))


def realisable_profile(model: AircraftModel, rc: RealisableCycle | None, cost_N_per_m: float,
                       finite_cost_N_per_m: float, cycles: int = OSCILLATION_CYCLES) -> Profile:
    """The realisable cycle's profile (`planner.profiles.cycle_profile`), the zeroth-order and
    finite-transient costs (N/m) of its relaxation cycle in its notes; InfeasibleError where
    it did not converge or failed a check."""
    if rc is None:
        raise InfeasibleError("no realisable cycle was solved for this relaxation cycle")
    if not rc.converged:
        raise InfeasibleError(f"realisable cycle: {rc.reason}")
    return cycle_profile(model, rc.solution, "relaxation", cycles,
                         {"relaxation_law": REALISABLE, "E1_m": rc.E1_m, "dE_m": rc.dE_m, "E2_m": rc.E1_m + rc.dE_m,
                          "zeroth_order_cost_N_per_km": float(cost_N_per_m * 1e3),
                          "finite_cost_N_per_km": float(finite_cost_N_per_m * 1e3)})


def paper_cycle(model: AircraftModel, plan: Plan, E1_m: float, dE_m: float,
                finite_range_m: float = DEFAULT_FINITE_RANGE_M, realisable: bool = True) -> Cycle:
    """The relaxation cycle (E1, dE in m) from the plan's tables, with finite transients of
    `finite_range_m` (m) and, `realisable`, its realisable cycle. Raises InfeasibleError outside
    the energies where both transitions exist or when the cycle has no profile."""
    rel = plan.relaxation
    if rel is None:
        raise InfeasibleError(plan.failure_reason("relaxation"))
    span = rel.span_m
    if span is None or E1_m < span[0] or E1_m + dE_m > span[1]:
        where = "none" if span is None else f"{span[0] / 1e3:.2f}-{span[1] / 1e3:.2f} km"
        raise InfeasibleError(f"outside the energies where both transitions exist ({where})")
    cyc = cycle_at(model, plan.theta_N_per_s, plan.command, rel.transitions, rel.transients,
                   plan.transient_solver(model), E1_m, dE_m, finite_range_m, realisable=realisable)
    if cyc.profile is None:
        raise InfeasibleError(cyc.reason)
    return cyc


def relaxation_flights(model: AircraftModel, plan: Plan,
                       pairs_m=PAPER_PAIRS_M) -> tuple[list[FlyableProfile], list[NotFlown]]:
    """The optimum cycle and the given (E1, dE) pairs (m; default the paper's), each flown by both
    laws (the command altitudes, label as the cycle's; the realisable cycle, label + ", realisable"),
    or named as not flown."""
    rel = plan.relaxation
    if rel is None:
        return [], [NotFlown("relaxation", "all", plan.failure_reason("relaxation"))]
    flights, skipped = [], []

    def optimum():
        if rel.degenerate:
            raise InfeasibleError("degenerate optimum: " + "; ".join(rel.degenerate))
        if rel.profile is None:
            raise InfeasibleError("; ".join(rel.notes) or "infeasible")
        return Cycle(rel.E1_m, rel.dE_m, rel.cost_N_per_m, rel.finite_cost_N_per_m, rel.chattering_min_N_per_m,
                     rel.finite_A, rel.finite_C, rel.profile, realisable=rel.realisable)

    cycles = [("optimum", optimum)]
    cycles += [(f"paper ({e1 / 1e3:.2f}, {de / 1e3:.3f}) km",
                lambda e1=e1, de=de: paper_cycle(model, plan, e1, de)) for e1, de in pairs_m]
    for label, make in cycles:
        try:
            cyc = make()
        except PlanningError as e:
            skipped += [NotFlown("relaxation", label, _first_line(e)),
                        NotFlown("relaxation", f"{label}, {REALISABLE}", _first_line(e))]
            continue
        flights.append(FlyableProfile("relaxation", label, cyc.profile, OSCILLATION_CYCLES))
        try:
            prof = realisable_profile(model, cyc.realisable, cyc.cost_N_per_m, cyc.finite_cost_N_per_m)
            flights.append(FlyableProfile("relaxation", f"{label}, {REALISABLE}", prof, OSCILLATION_CYCLES))
        except PlanningError as e:
            skipped.append(NotFlown("relaxation", f"{label}, {REALISABLE}", _first_line(e)))
    return flights, skipped


def averaging_flyable(model: AircraftModel, plan: Plan, wavelength_m: float | None = None,
                      cycles: int = OSCILLATION_CYCLES) -> Profile:
    """`cycles` periods of the plan's averaging oscillation at `wavelength_m` (m; default
    `flown_wavelength`), its energy excursion (m) in `notes["energy_excursion_m"]`."""
    avg = plan.averaging
    if avg is None:
        raise InfeasibleError(f"no averaging oscillation: {plan.failure_reason('averaging')}")
    wl = wavelength_m if wavelength_m is not None else flown_wavelength(avg, model)
    prof = averaging_profile(model, avg, wl, cycles)
    w = min(avg.converged(), key=lambda x: abs(x.wavelength_m - prof.notes["wavelength_m"]))
    prof.notes["energy_excursion_m"] = energy_excursion_m(model, w.solution)
    return prof


def flyable_profiles(model: AircraftModel, plan: Plan, steady_range_m: float = DEFAULT_RANGE_M
                     ) -> tuple[list[FlyableProfile], list[NotFlown]]:
    """Every profile `validate` flies from one plan (steady, relaxation optimum and paper pairs,
    averaging, the periodic optimum) and, for the rest, why not. Only the planner's named errors become a NotFlown;
    anything else propagates."""
    flights: list[FlyableProfile] = []
    skipped: list[NotFlown] = []

    def one(method: str, make, label, cycles: int, label_if_not: str) -> None:
        try:
            prof = make()
            flights.append(FlyableProfile(method, label(prof), prof, cycles))
        except PlanningError as e:
            skipped.append(NotFlown(method, label_if_not, _first_line(e)))

    one("steady", lambda: steady_flyable(model, plan, steady_range_m), lambda _: "best energy", STEADY_CYCLES,
        "best energy")
    f, s = relaxation_flights(model, plan)
    flights += f
    skipped += s
    one("averaging", lambda: averaging_flyable(model, plan),
        lambda p: f"wavelength {p.notes['wavelength_m'] / 1e3:.0f} km", OSCILLATION_CYCLES, "all")
    one("periodic", lambda: periodic_flyable(model, plan), lambda p: periodic_label(plan.periodic, p),
        OSCILLATION_CYCLES, "optimum")
    return [dataclasses.replace(f, refusal=refusal(f.profile, model)) for f in flights], skipped


def refusal(profile: Profile, model: AircraftModel) -> str | None:
    """Why `profile_check.check_against` refuses `profile` on `model` (its one line), None if it passes."""
    try:
        check_against(profile, model)
    except ProfileError as e:
        return _first_line(e)
    return None


def periodic_flyable(model: AircraftModel, plan: Plan, cycles: int = OSCILLATION_CYCLES) -> Profile:
    """`cycles` periods of the plan's exact periodic optimum (after a settling period): flown as
    planned, it is dynamically exact. InfeasibleError where it is not planned or no cycle beats
    steady flight (the steady profile is then the optimum, flown as "steady")."""
    if plan.periodic is None:
        raise InfeasibleError(f"no periodic optimum: {plan.failure_reason('periodic')}")
    return periodic_profile(model, plan.periodic, cycles)


def periodic_label(result, profile: Profile) -> str:
    """The flown periodic cycle's name: "optimum" only where every check of it passed
    (`PeriodicResult.checks_passed`), else "best found"; and its period."""
    what = "optimum" if result.checks_passed else "best found"
    return f"{what}, period {profile.notes['period_m'] / 1e3:.0f} km"


def _first_line(e: Exception) -> str:
    return (str(e).splitlines() or [type(e).__name__])[0]
