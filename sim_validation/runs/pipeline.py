"""The validate pipeline: plan every (aircraft, theta), fly every flyable profile in both
simulators, record each flight, and gather the rows of the report.

Work goes through the one executor interface (`sim_validation.runs.executor`: local processes by
default, a Dask cluster with `scheduler`, docs/design.md §12). Each worker writes its own recording and
closes it before returning, so no data are lost when the pool ends its processes.
"""
from __future__ import annotations

import shutil
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from aircraft.fileio import strict_json, write_atomic
from aircraft.model import AircraftModel
from aircraft.registry import facts
from aircraft.tables import load_model
from aircraft.units import G0_M_PER_S2
from planner.flight_brief import EnergyCost, profile_energy_costs
from planner.flyable import QUICK_STEADY_RANGE_M, FlyableProfile, refusal
from planner.methods.hodograph import hodographs
from planner.plan import DEFAULT_N_ENERGIES, METHODS, QUICK_N_ENERGIES, Plan
from planner.plan_cycles import reference_costs_N_per_m, relaxation_cycle_points, thrust_arcs
from planner.plots.plan_figures import plan_figures
from planner.profiles.cycle_energies import hold_energy_m, planned_energies
from planner.profiles.profile import Profile, ProfileError
from planner.profiles.steady_profile import DEFAULT_RANGE_M
from planner.theta import plan_tag, plan_title, theta_tag
from sim_validation.flight.conditions import FlightConditions, conditioned_model
from sim_validation.flight.envelope import planned_flight_time_s
from sim_validation.flight.simulators import SIMULATORS
from sim_validation.measure.measurement import measure, measured_switches
from sim_validation.measure.status import flight_status
from sim_validation.report.method_table import segment_breakdown
from sim_validation.report.recording import HodographCurves, PlanCurves, write_flight_recording

from .executor import open_pool
from .plan_cache import PlanKey, plan_cache
from .progress import StageFile, read_stages

# hodographs drawn into plan.rrd per plan, spread over the energy range
PLAN_RRD_HODOGRAPHS = 8
QUICK_PLAN_RRD_HODOGRAPHS = 6
HODOGRAPH_LINES = 12       # altitude lines drawn per hodograph


# how often the driver loops look up from waiting (s): Ctrl-C is seen within this
WAIT_TIMEOUT_S = 0.5


@dataclass
class PlanJob:
    """One (aircraft, theta) to plan: theta in N/s, energies in m."""

    aircraft: str
    theta_N_per_s: float
    energy_range_m: tuple[float, float]
    out_dir: str
    quick: bool
    figures: bool = True     # PNG figures of the plan (paper's figures); off for speed
    methods: tuple[str, ...] = METHODS   # the oscillation methods planned (planner.plan.METHODS)
    series: bool = True      # the arrays of plan.rrd (curves, periodic optimum); off where no plan.rrd is written
    hodographs: bool = True  # with them the hodographs, which plan.rrd draws for its first plan only
    use_cache: bool = True   # the plan cache (sim_validation.runs.plan_cache); False: plan afresh, store nothing
    stage_file: str | None = None   # where the job says which stage it is in (progress.StageFile)


@dataclass
class PlannedProfile:
    """A profile to fly, as plain data for the worker processes, with what the planner computed
    for its flights once per plan (`planned_profiles`): the check's outcome and k."""

    aircraft: str
    method: str          # steady | relaxation | averaging
    label: str           # e.g. "optimum", "paper (11.84, 3.155) km", "wavelength 80 km"
    theta_N_per_s: float
    profile: dict        # Profile.to_dict()
    cycles: int
    # `check_against` on this aircraft's model: None where the profile passes, else its one line
    # (the flights are refused with it)
    refusal: str | None
    energy_cost: EnergyCost | None   # k at the planned mean energy; None for a refused profile


def planned_profiles(model: AircraftModel, theta_N_per_s: float,
                     flights: Sequence[FlyableProfile]) -> list[PlannedProfile]:
    """The flyable profiles of one plan (each checked against `model`: `FlyableProfile.refusal`)
    with k at each one's planned mean energy, all in one hodograph computation."""
    flown = [f for f in flights if f.refusal is None]
    k = dict(zip((id(f) for f in flown), profile_energy_costs(model, theta_N_per_s, [f.profile for f in flown]),
                 strict=True))
    return [PlannedProfile(aircraft=model.name, method=f.method, label=f.label, theta_N_per_s=theta_N_per_s,
                           profile=f.profile.to_dict(), cycles=f.cycles, refusal=f.refusal,
                           energy_cost=k.get(id(f))) for f in flights]


def saved_planned_profile(model: AircraftModel, method: str, label: str, theta_N_per_s: float, profile: Profile,
                          cycles: int) -> PlannedProfile:
    """A profile from a file as a `PlannedProfile`: checked against `model` here, before it flies."""
    return planned_profiles(model, theta_N_per_s,
                            [FlyableProfile(method, label, profile, cycles, refusal=refusal(profile, model))])[0]


@dataclass
class PlanOutcome:
    """What one plan job returns: the plan JSON, the profiles to fly and what is not flown."""

    aircraft: str
    theta_N_per_s: float
    plan: dict                               # Plan.to_json()
    profiles: list[PlannedProfile]
    skipped: list[dict]                      # methods/pairs not flown, with the reason
    plan_series: dict                        # for plan.rrd (`plan_series`)
    figures: list[str]
    wall_s: float
    # (method, label) -> (energy drawn at in m, (E_lo, E_hi) span in m or None), for the figure
    flown_energies: dict = field(default_factory=dict)


def plan_one(job: PlanJob) -> PlanOutcome:
    """Plan one (aircraft, theta) with every method and make the profiles to fly.

    Only the planner's named errors become a "not flown" line; anything else propagates out of
    the worker and fails the run."""
    t0 = time.perf_counter()
    model = load_model(job.aircraft)
    key = PlanKey(job.theta_N_per_s, tuple(job.energy_range_m), QUICK_N_ENERGIES if job.quick else DEFAULT_N_ENERGIES,
                  tuple(job.methods), job.quick, steady_range_m=QUICK_STEADY_RANGE_M if job.quick else DEFAULT_RANGE_M)
    cache = plan_cache(not job.use_cache)
    sf = StageFile(job.stage_file) if job.stage_file else None
    plan, flights, not_flown = cache.plan_and_flights(
        model, key, progress=sf and sf.counter("relaxation transients"),
        averaging_progress=sf and sf.counter("averaging wavelengths"), stage=sf and sf.stage)
    if sf:
        sf.stage("figures and recordings' series")
    profiles = planned_profiles(model, job.theta_N_per_s, flights)
    skipped = [{"method": n.method, "label": n.label, "reason": n.reason} for n in not_flown]
    fig_dir = Path(job.out_dir) / "figures" / plan_tag(job.aircraft, job.theta_N_per_s)
    figures = []
    if job.figures:
        drawn = cache.figures(model, key, lambda folder: plan_figures(plan, model, folder))
        figures = [str(write_atomic(fig_dir / name, png)) for name, png in drawn]
    energies = {(f.method, f.label): flown_energy(model, f.profile) for f in flights}
    return PlanOutcome(job.aircraft, job.theta_N_per_s, plan.to_json(), profiles, skipped,
                       plan_series(model, plan, job.quick, job.hodographs) if job.series else {}, figures,
                       time.perf_counter() - t0,
                       {k: v for k, v in energies.items() if v is not None})


def plan_series(model, plan: Plan, quick: bool, with_hodographs: bool = True) -> dict:
    """What plan.rrd draws of one plan: its curves (`recording.PlanCurves`: costs in N/km,
    command altitudes in m, the relaxation cycle's and the periodic cycle's energy spans at their
    costs), with `with_hodographs` hodographs at a few energies (`rrd_hodographs`, about 1 s of
    work), and the periodic optimum (`periodic_series`)."""
    ch = plan.chattering.points
    periodic = periodic_series(model, plan)
    curves = PlanCurves(
        tag=plan_tag(plan.aircraft, plan.theta_N_per_s), title=plan_title(plan.aircraft, plan.theta_N_per_s),
        energy_m=np.asarray(plan.steady.energy_m, float),
        costs={"steady state": np.array([p.cost_N_per_m * 1e3 if p.feasible else np.nan for p in plan.steady.points]),
               "chattering bound": np.array([p.cost_N_per_m * 1e3 if p.feasible else np.nan for p in ch])},
        command_altitudes={
            "h_c0 (coast, A)": np.array([p.coast.altitude_m if p.feasible and p.coast else np.nan for p in ch]),
            "h_c1 (thrust, B)": np.array([p.thrust.altitude_m if p.feasible and p.thrust else np.nan for p in ch])},
        spans=energy_spans(plan, periodic))
    return {"curves": curves, "hodographs": rrd_hodographs(model, plan, quick) if with_hodographs else [],
            "periodic": periodic}


def energy_spans(plan: Plan, periodic: dict | None) -> dict[str, tuple[float, float, float]]:
    """The energy spans (E_lo m, E_hi m, cost N/km) drawn over the cost curves: the relaxation
    cycle's E1 to E2 at its zeroth-order cost, the periodic cycle's energy range at its cost."""
    out = {}
    rx = plan.relaxation
    if rx is not None and rx.feasible:
        out["relaxation cycle E1 to E2 (zeroth order)"] = (float(rx.E1_m), float(rx.E1_m + rx.dE_m),
                                                           float(rx.cost_N_per_m * 1e3))
    if periodic is not None:
        name = "periodic cycle" if periodic["beats_steady"] else "best non-steady cycle"
        e = periodic["energy_m"]
        out[f"{name}'s energy span"] = (float(np.min(e)), float(np.max(e)), periodic["cost_N_per_km"])
    return out


def rrd_hodographs(model, plan: Plan, quick: bool) -> list[HodographCurves]:
    """Hodographs at a few energies over the plan's range (`recording.HodographCurves`: the rate
    r = dE/dR in m/m, the cost c in N/km), a line per few grid altitudes."""
    out = []
    lo, hi = plan.energy_range_m
    energies = np.linspace(lo, hi, QUICK_PLAN_RRD_HODOGRAPHS if quick else PLAN_RRD_HODOGRAPHS)
    for E, hg in zip(energies, hodographs(model, energies, plan.theta_N_per_s), strict=True):
        lines = [np.column_stack([hg.energy_rate_m_per_m[i], hg.cost_N_per_m[i] * 1e3])
                 for i in range(0, len(hg.altitude_m), max(1, len(hg.altitude_m) // HODOGRAPH_LINES))]
        lines = [line[np.all(np.isfinite(line), axis=1)] for line in lines]
        hull = np.column_stack([hg.hull_energy_rate, hg.hull_cost_N_per_m * 1e3])
        cp = hg.chattering
        tangent = cp.feasible and not cp.convex
        out.append(HodographCurves(
            float(E), [line for line in lines if len(line) >= 2], hull,
            coast=(cp.coast.energy_rate_m_per_m, cp.coast.cost_N_per_m * 1e3) if tangent and cp.coast else None,
            thrust=(cp.thrust.energy_rate_m_per_m, cp.thrust.cost_N_per_m * 1e3) if tangent and cp.thrust else None))
    return out


def periodic_series(model, plan: Plan) -> dict | None:
    """The periodic optimum's arrays for plan.rrd (None where every start collapsed to steady
    flight): one period of the best cycle against range (m; Mach, altitude m, tau, gamma deg,
    E m, thrust arc mask), the relaxation cycle's segments as (Mach, altitude m) polylines, the
    steady point, the converged sweep (period m, J N/km) and the reference costs (N/km)."""
    per = plan.periodic
    if per is None or per.best is None:
        return None
    b = per.best
    ok = [w for w in per.sweep if w.converged]
    ss = plan.steady.best
    return {"beats_steady": bool(per.beats_steady), "period_m": float(b.period_m), "structure": b.structure,
            "cost_N_per_km": float(b.cost_N_per_m * 1e3),
            "range_m": np.asarray(b.range_m, float), "mach": np.asarray(b.mach, float),
            "altitude_m": np.asarray(b.altitude_m, float), "thrust_fraction": np.asarray(b.thrust_fraction, float),
            "gamma_deg": np.degrees(np.asarray(b.gamma_rad, float)), "energy_m": np.asarray(b.energy_m, float),
            "thrust": thrust_arcs(b)[0],
            "relaxation_cycle": relaxation_cycle_points(plan, model),
            "steady_point": None if ss is None else (float(ss.mach), float(ss.altitude_m)),
            "sweep_period_m": np.array([w.period_m for w in ok], float),
            "sweep_cost_N_per_km": np.array([w.cost_N_per_m * 1e3 for w in ok], float),
            "reference_N_per_km": {k: v * 1e3 for k, v in reference_costs_N_per_m(plan).items()}}


def flown_energy(model, profile: Profile) -> tuple[float, tuple[float, float] | None] | None:
    """Where a flown profile sits on the energy axis (m) and the span (m) it cycles over, if any:
    relaxation the mean of E1 and E2; a hold its energy in the model's atmosphere; a track its
    frozen energy; None for a profile with neither."""
    e1, e2 = profile.notes.get("E1_m"), profile.notes.get("E2_m")
    if profile.method == "relaxation" and e1 is not None and e2 is not None:
        return 0.5 * (e1 + e2), (e1, e2)
    s = profile.segments[0]
    if s.law == "hold":
        return hold_energy_m(model, s.altitude_m, s.mach), None
    return (s.energy_m, None) if s.energy_m is not None else None


# -- flights ------------------------------------------------------------------------------------
@dataclass
class FlightJob:
    """One profile to fly in one simulator, with where its recording and figure go."""

    planned: PlannedProfile
    sim: str
    rrd_path: str
    figure_path: str | None = None
    conditions: FlightConditions | None = None   # off-nominal weight, ISA offset, wind (None: nominal)
    profile_path: str | None = None   # where the JSBSim flight saves its profile (default: beside recordings)


def fly_one(job: FlightJob) -> dict:
    """Fly, measure and record one profile; the row of the report (no big arrays).

    The flight is handed what the planner computed once per plan (`planned_profiles`): whether
    the profile passed its check, and the energy correction's k at its planned mean energy. It
    loads the model once and computes no hodograph.
    """
    pp = job.planned
    row = {"aircraft": pp.aircraft, "method": pp.method, "label": pp.label, "theta_N_per_s": pp.theta_N_per_s,
           "theta_kg_per_s": pp.theta_N_per_s / G0_M_PER_S2, "sim": job.sim, "rrd": None}
    try:
        if pp.refusal is not None:
            raise ProfileError(pp.refusal)
        prof = Profile.from_dict(pp.profile)
        model = load_model(prof.aircraft)
        name = Path(job.rrd_path).name.replace(f"_{job.sim}.rrd", ".json")
        ppath = Path(job.profile_path) if job.profile_path else Path(job.rrd_path).parent.parent / "profiles" / name
        if job.sim == "jsbsim" and not job.profile_path:  # one file per profile, flown by both simulators
            prof.save(ppath)                                # (a given profile_path was saved by its caller)
        row["profile"] = str(ppath)
        row["cost_pred_N_per_km"] = prof.predicted_cost_N_per_m * 1e3
        row["cost_pred_finite_N_per_km"] = (prof.predicted_finite_cost_N_per_m * 1e3
                                            if prof.predicted_finite_cost_N_per_m is not None else None)
        if job.sim == "jsbsim":
            from sim_validation.flight.jsbsim_runner import fly_jsbsim
            res = fly_jsbsim(prof, cycles=pp.cycles, model=model, conditions=job.conditions)
        else:
            from sim_validation.flight.pointmass_runner import fly_pointmass
            res = fly_pointmass(prof, cycles=pp.cycles, model=model, conditions=job.conditions)
        # the plan's energies in the atmosphere flown: a hold at (h, M) under an ISA offset is another energy
        flown_in = conditioned_model(model, job.conditions)
        m = measure(res, pp.energy_cost, planned_energies(prof, flown_in))
        if pp.energy_cost.error:
            row["energy_cost_error"] = pp.energy_cost.error
        if "start_trim" in res.notes:      # JSBSim's start trim moved off a breakpoint of its tables
            row["start_trim"] = res.notes["start_trim"]
        row.update(status=res.status, failure_kind=res.failure_kind, failure_reason=res.failure_reason,
                   steps_per_s=res.steps_per_s,
                   cycles=res.cycles, cycles_completed=res.cycles_completed, flight_time_s=res.time_s)
        if m is not None:
            row.update(m.to_json())
            row["segments"] = strict_json(segment_breakdown(prof, res))   # where it loses, per segment
            first, last, _ = measured_switches(res)
            row["measured_from_s"], row["measured_to_s"] = first.time_s, last.time_s
        else:
            row.update(cost_sim_N_per_km=None, gap_pct=None)
        row["status"], row["status_reason"] = flight_status(row)
        write_flight_recording(Path(job.rrd_path), prof, res, model)
        row["rrd"] = job.rrd_path
        if job.figure_path:
            from sim_validation.report.flight_figures import planned_vs_flown

            row["figure"] = str(planned_vs_flown(Path(job.figure_path), prof, res, m, row["status"]))
    except ProfileError as e:  # the planner made a profile the model cannot fly: refused, not flown
        why = str(e).splitlines()[0]
        row.update(status="refused", failure_kind="refused", failure_reason=why, status_reason=why)
    # anything else is a programming error: it propagates and fails the run with its traceback
    return row


def rrd_name(pp: PlannedProfile, sim: str) -> str:
    """The recording's file name: aircraft, method, label, theta (`planner.theta.theta_tag`) and simulator."""
    label = "".join(c if c.isalnum() else "_" for c in pp.label).strip("_")
    return f"{pp.aircraft}_{pp.method}_{label}_{theta_tag(pp.theta_N_per_s)}_{sim}.rrd"


def _flight_jobs(plan: PlanOutcome, out_dir: Path, figures: bool = True) -> list[FlightJob]:
    """Every flight of one plan: each profile in each simulator, with its recording and (with
    `figures`) its planned-against-flown figure."""
    def figure(pp, sim):
        return str(out_dir / "figures" / "flights" / rrd_name(pp, sim).replace(".rrd", ".png")) if figures else None

    return [FlightJob(pp, sim, str(out_dir / "recordings" / rrd_name(pp, sim)), figure(pp, sim))
            for pp in plan.profiles for sim in SIMULATORS]


# a flight's work per simulated second against a JSBSim flight's: the point mass flies the main
# job's 18 profiles in 15 s, JSBSim in 50 s (serial, on this project's 2-core machine)
FLIGHT_WORK_SHARE = {"jsbsim": 1.0, "pointmass": 0.3}


def longest_first(fjobs: list[FlightJob]) -> list[FlightJob]:
    """The flights in the order to submit them: the most work first (the planned flight time,
    `envelope.planned_flight_time_s`, times the simulator's share), so that no long flight is
    left alone at the end of a run while the other workers idle."""
    def work(fj: FlightJob) -> float:
        pp = fj.planned
        t_s = planned_flight_time_s(Profile.from_dict(pp.profile), pp.cycles, load_model(pp.aircraft))
        return t_s * FLIGHT_WORK_SHARE[fj.sim]
    return sorted(fjobs, key=work, reverse=True)


STAGES_FOLDER = ".progress"   # under a run's folder: the plan jobs' stage files (removed at the end)


def run_pipeline(aircraft: list[str], thetas: list[float], out_dir: Path, quick: bool,
                 energy_range_m: tuple[float, float] | None = None, workers: int = 2, progress=None,
                 figures: bool = True, scheduler: str | None = None, engine: str = "processes",
                 use_cache: bool = True, methods: tuple[str, ...] = METHODS) -> dict:
    """Everything `validate` does short of writing the report files (`figures`: the PNG figures
    of the plans and flights; recordings and reports are always written; `use_cache`: plans
    from the plan cache; `methods`: the oscillation methods planned; `progress(text)`: a one-line
    status of the plans' stages and the flights, about every WAIT_TIMEOUT_S).
    The work goes through `executor.open_pool(workers, scheduler, engine)`:
    local processes unless asked."""
    t0 = time.perf_counter()

    def order(p) -> tuple:   # the report's order of the plans: aircraft as given, then theta
        return aircraft.index(p.aircraft), p.theta_N_per_s

    stages = Path(out_dir) / STAGES_FOLDER
    jobs = [PlanJob(a, th, energy_range_m or facts(a).energy_range_m, str(out_dir), quick, figures,
                    methods=tuple(methods), use_cache=use_cache, hodographs=False,
                    stage_file=str(stages / f"{plan_tag(a, th)}.json"))
            for a in aircraft for th in thetas]   # each aircraft's own range unless one is given
    if jobs:   # plan.rrd draws the first plan's hodographs (report.write_plan_recording)
        min(jobs, key=order).hodographs = True
    plans: list[PlanOutcome] = []
    rows: list[dict] = []
    try:
        with open_pool(workers, scheduler, engine) as pool:
            _run_plans_and_flights(pool, jobs, out_dir, figures, plans, rows, progress)
    except BaseException:
        for tmp in Path(out_dir).rglob(".*.tmp"):   # aircraft.fileio's temporary names a killed worker left
            tmp.unlink(missing_ok=True)
        raise
    finally:
        shutil.rmtree(stages, ignore_errors=True)
    plans.sort(key=order)
    fjobs = [fj for p in plans for fj in _flight_jobs(p, out_dir, figures)]
    key = {(j.planned.aircraft, j.planned.method, j.planned.label, j.planned.theta_N_per_s, j.sim): i
           for i, j in enumerate(fjobs)}
    rows.sort(key=lambda r: key.get((r["aircraft"], r["method"], r["label"], r["theta_N_per_s"], r["sim"]), 1e9))
    add_splits(rows)
    return {"plans": plans, "runs": rows, "wall_s": time.perf_counter() - t0, "figures": figures}


def _run_plans_and_flights(pool, jobs: list[PlanJob], out_dir: Path, figures: bool, plans: list, rows: list,
                           progress=None) -> None:
    """Plan every job and fly each plan's flights as soon as it is planned, beside the plans still
    running; appends to `plans` and `rows`, and gives `progress` the run's status each time it
    looks up from waiting."""
    pending = {pool.submit(plan_one, j): None for j in jobs}
    flights = 0
    while pending:
        for f in pool.wait_first(pending, WAIT_TIMEOUT_S):
            job = pending.pop(f)
            if job is None:
                plan = f.result()
                plans.append(plan)
                fjobs = longest_first(_flight_jobs(plan, out_dir, figures))
                pending.update({pool.submit(fly_one, fj): fj for fj in fjobs})
                flights += len(fjobs)
            else:
                rows.append(f.result())
        if progress:
            progress(run_status(jobs, plans, len(rows), flights, read_stages(Path(out_dir) / STAGES_FOLDER)))


def run_status(jobs: list[PlanJob], plans: list, flown: int, flights: int, stages: dict[str, dict]) -> str:
    """One line: the plans done and the stage each running plan is in, the flights flown of
    those known (a plan's flights are known once it is planned)."""
    done = {plan_tag(p.aircraft, p.theta_N_per_s) for p in plans}
    running = []
    for j in jobs:
        tag = plan_tag(j.aircraft, j.theta_N_per_s)
        if tag in done:
            continue
        st = stages.get(tag, {"stage": "waiting for a worker"})
        counts = f" {st['done']}/{st['total']}" if st.get("total") else ""
        running.append(f"{j.aircraft} θ {j.theta_N_per_s:.4g} N/s: {st['stage']}{counts}")
    text = f"plans {len(plans)}/{len(jobs)}" + (f" [{'; '.join(running)}]" if running else "")
    more = f" (and those of {len(jobs) - len(plans)} plan{'s' if len(jobs) - len(plans) > 1 else ''})" \
        if len(plans) < len(jobs) else ""
    return f"{text}, flights {flown}/{flights}{more}"


def add_splits(rows: list[dict]) -> None:
    """Point-mass vs JSBSim split of each JSBSim gap (in % of the prediction), on the corrected
    costs: pointmass_pct (the energy-state approximations, flown on the model) + sixdof_engine_pct
    (JSBSim against the point mass) = the JSBSim gap; the latter = fuel_lag_pct (JSBSim's lag
    share, headline - unlagged) + sixdof_rest_pct (airframe, spool, tracking, identification)."""
    by = {}
    for r in rows:
        by.setdefault((r["aircraft"], r["method"], r["label"], r["theta_N_per_s"]), {})[r["sim"]] = r
    for pair in by.values():
        j, p = pair.get("jsbsim"), pair.get("pointmass")
        key = "cost_sim_corrected_N_per_km"
        if not j or not p or j.get(key) is None or p.get(key) is None:
            continue
        jp = j["cost_pred_N_per_km"]
        split = {"pointmass_pct": 100 * (p[key] - jp) / jp, "sixdof_engine_pct": 100 * (j[key] - p[key]) / jp}
        if j.get("lag_share_pp") is not None:
            split["fuel_lag_pct"] = j["lag_share_pp"]
            split["sixdof_rest_pct"] = split["sixdof_engine_pct"] - split["fuel_lag_pct"]
        j["gap_split"] = split
