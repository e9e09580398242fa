"""The validate pipeline: plan every (aircraft, theta), fly every flyable profile in both
simulators, record each flight, and gather the rows of the report.

Work goes through one executor interface (`executor(workers)`, local processes by default,
DESIGN 8). Each worker writes its own recording and closes it before returning, so no data are
lost when the pool ends its processes.
"""
from __future__ import annotations

import math
import os
import time
import traceback
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from aircraft.units import G0_M_PER_S2

SIMULATORS = ("jsbsim", "pointmass")
# the paper's Table 1 (costs read as kg/km, DESIGN 3) and its (E1, dE) pairs
PAPER_TABLE1 = [
    {"theta_kg_per_s": 0.0, "E1_km": 11.8425, "dE_km": 3.155, "cost_kg_per_km": 2.3545},
    {"theta_kg_per_s": 1.6, "E1_km": 15.5376, "dE_km": 0.8274, "cost_kg_per_km": 8.3775},
]
PAPER_PAIRS_M = [(11840.0, 3155.0), (15540.0, 830.0)]


def executor(workers: int):
    """Local processes; the one place a distributed engine would plug in."""
    return ProcessPoolExecutor(max_workers=max(1, workers))


@dataclass
class PlanJob:
    aircraft: str
    theta_N_per_s: float
    energy_range_m: tuple[float, float]
    out_dir: str
    quick: bool


@dataclass
class PlannedProfile:
    aircraft: str
    method: str          # steady | relaxation | averaging
    label: str           # e.g. "optimum", "paper (11.84, 3.155) km", "wavelength 80 km"
    theta_N_per_s: float
    profile: dict        # Profile.to_dict()
    cycles: int


@dataclass
class PlanOutcome:
    aircraft: str
    theta_N_per_s: float
    plan: dict                               # plan_to_json(...) with the method sections
    profiles: list[PlannedProfile]
    skipped: list[dict]                      # methods/pairs not flown, with the reason
    plan_series: dict                        # for plan.rrd (energies, curves, hodographs)
    figures: list[str]
    wall_s: float


def plan_one(job: PlanJob) -> PlanOutcome:
    """Plan one (aircraft, theta) with every method and make the profiles to fly."""
    from aircraft.tables import load_model
    from planner.figures import write_figures
    from planner.hodograph import hodograph
    from planner.steady_profile import flyable_steady_point, steady_profile
    from sim_validation.plan_command import (METHODS, PlanInputs, compute_oscillations, compute_plan,
                                             method_figures, plan_to_json)

    t0 = time.perf_counter()
    model = load_model(job.aircraft)
    inp = PlanInputs(job.aircraft, job.theta_N_per_s, tuple(job.energy_range_m),
                     45 if job.quick else 111, None, None, None)
    res = compute_plan(inp, model)
    compute_oscillations(res, METHODS, job.quick)
    profiles: list[PlannedProfile] = []
    skipped: list[dict] = []
    b = res.steady.best
    if b is not None:
        h, m, note = flyable_steady_point(model, job.theta_N_per_s, b.energy_m, b.altitude_m, b.mach)
        p = steady_profile(model, job.theta_N_per_s, h, m, range_m=60e3 if job.quick else 150e3)
        if note:
            p.notes["thrust_margin"] = note
        profiles.append(PlannedProfile(job.aircraft, "steady", "best energy", job.theta_N_per_s, p.to_dict(), 1))
    else:
        skipped.append({"method": "steady", "label": "best energy", "reason": "no feasible steady state"})
    for method in (relaxation_profiles, averaging_profiles):
        try:
            method(res, model, job, profiles, skipped)
        except Exception as e:  # a method's failure is a named outcome in the report
            skipped.append({"method": method.__name__.split("_")[0], "label": "all",
                            "reason": f"{type(e).__name__}: {e}".splitlines()[0]})
    tag = f"{job.aircraft}_theta{job.theta_N_per_s:.2f}"
    fig_dir = Path(job.out_dir) / "figures" / tag
    figures = [str(p) for p in write_figures(fig_dir, model, res.steady, res.chattering)]
    figures += [str(p) for p in method_figures(res, fig_dir)]
    doc = plan_to_json(res)
    # plan.rrd data: cost curves, command altitudes, hodographs at a few energies
    e = res.steady.energy_m
    ch = res.chattering.points
    hods = []
    for E in np.linspace(job.energy_range_m[0], job.energy_range_m[1], 6 if job.quick else 12):
        hg = hodograph(model, float(E), job.theta_N_per_s)
        lines = [np.column_stack([hg.energy_rate[i], hg.cost_N_per_m[i] * 1e3])
                 for i in range(0, len(hg.altitude_m), max(1, len(hg.altitude_m) // 24))]
        lines = [l[np.all(np.isfinite(l), axis=1)] for l in lines]
        hull = np.column_stack([hg.hull_energy_rate, hg.hull_cost_N_per_m * 1e3])
        hods.append((float(E), [l for l in lines if len(l) >= 2], hull))
    series = {
        "energy_m": np.asarray(e, float),
        "curves": {"steady_state": np.array([p.cost_N_per_m * 1e3 if p.feasible else np.nan for p in res.steady.points]),
                   "chattering": np.array([p.cost_N_per_m * 1e3 if p.feasible else np.nan for p in ch])},
        "command_altitudes": {
            "h_c0_coast": np.array([p.coast.altitude_m if p.feasible and p.coast else np.nan for p in ch]),
            "h_c1_thrust": np.array([p.thrust.altitude_m if p.feasible and p.thrust else np.nan for p in ch])},
        "hodographs": hods,
    }
    return PlanOutcome(job.aircraft, job.theta_N_per_s, doc, profiles, skipped, series, figures,
                       time.perf_counter() - t0)


def relaxation_profiles(res, model, job: PlanJob, profiles: list, skipped: list) -> None:
    """The planner's optimum cycle and the paper's (E1, dE) pairs where they lie in the envelope."""
    from planner.relaxation import DEFAULT_FINITE_RANGE_M, cycle_at

    rel = res.relaxation
    if rel is None:
        skipped.append({"method": "relaxation", "label": "all",
                        "reason": (res.extras.get("relaxation") or {}).get("error", "not planned")})
        return
    if rel.profile is not None:
        profiles.append(PlannedProfile(job.aircraft, "relaxation", "optimum", job.theta_N_per_s,
                                       rel.profile.to_dict(), 3))
    else:
        skipped.append({"method": "relaxation", "label": "optimum", "reason": "; ".join(rel.notes) or "infeasible"})
    span = rel.span_m
    for e1, de in PAPER_PAIRS_M:
        label = f"paper ({e1 / 1e3:.2f}, {de / 1e3:.3f}) km"
        if span is None or e1 < span[0] or e1 + de > span[1]:
            skipped.append({"method": "relaxation", "label": label,
                            "reason": f"outside the energies where both transitions exist "
                                      f"({'none' if span is None else f'{span[0] / 1e3:.2f}-{span[1] / 1e3:.2f} km'})"})
            continue
        cyc = cycle_at(model, job.theta_N_per_s, res.command, rel.transitions, rel.transients,
                       res.relaxation_solver, e1, de, DEFAULT_FINITE_RANGE_M)
        if cyc.profile is None:
            skipped.append({"method": "relaxation", "label": label, "reason": cyc.reason})
            continue
        profiles.append(PlannedProfile(job.aircraft, "relaxation", label, job.theta_N_per_s,
                                       cyc.profile.to_dict(), 3))


def averaging_profiles(res, model, job: PlanJob, profiles: list, skipped: list) -> None:
    """One averaging profile: three periods at the longest wavelength whose frozen-energy
    excursion is flyable (see plan_command.flown_wavelength)."""
    from planner.averaging import averaging_profile
    from sim_validation.plan_command import energy_excursion_m, flown_wavelength

    avg = res.averaging
    if avg is None or not avg.converged():
        skipped.append({"method": "averaging", "label": "all",
                        "reason": (res.extras.get("averaging") or {}).get("error", "no converged wavelength")})
        return
    wl = flown_wavelength(avg, model)
    p = averaging_profile(model, avg, wl, periods=3)
    w = min(avg.converged(), key=lambda x: abs(x.wavelength_m - wl))
    p.notes["energy_excursion_m"] = energy_excursion_m(model, w.solution)
    profiles.append(PlannedProfile(job.aircraft, "averaging", f"wavelength {wl / 1e3:.0f} km", job.theta_N_per_s,
                                   p.to_dict(), 3))


# -- flights ------------------------------------------------------------------------------------
@dataclass
class FlightJob:
    planned: PlannedProfile
    sim: str
    rrd_path: str
    quick: bool
    figure_path: str | None = None


def fly_one(job: FlightJob) -> dict:
    """Fly, measure and record one profile; the row of the report (no big arrays)."""
    from planner.profile import Profile
    from sim_validation.measurement import measure

    pp = job.planned
    row = {"aircraft": pp.aircraft, "method": pp.method, "label": pp.label, "theta_N_per_s": pp.theta_N_per_s,
           "theta_kg_per_s": pp.theta_N_per_s / G0_M_PER_S2, "sim": job.sim, "rrd": None}
    try:
        prof = Profile.from_dict(pp.profile)
        ppath = Path(job.rrd_path).parent.parent / "profiles" / Path(job.rrd_path).name.replace(f"_{job.sim}.rrd", ".json")
        if job.sim == "jsbsim":  # one file per profile, flown by both simulators
            prof.save(ppath)
        row["profile"] = str(ppath)
        row["cost_pred_N_per_km"] = prof.predicted_cost_N_per_m * 1e3
        row["cost_pred_finite_N_per_km"] = (prof.predicted_finite_cost_N_per_m * 1e3
                                            if prof.predicted_finite_cost_N_per_m else None)
        if job.sim == "jsbsim":
            from sim_validation.jsbsim_runner import fly_jsbsim
            res = fly_jsbsim(prof, cycles=pp.cycles)
        else:
            from sim_validation.pointmass_runner import fly_pointmass
            res = fly_pointmass(prof, cycles=pp.cycles)
        m = measure(res)
        row.update(status=res.status, failure_reason=res.failure_reason, steps_per_s=res.steps_per_s,
                   cycles=res.cycles, cycles_completed=res.cycles_completed, flight_time_s=res.time_s)
        if m is not None:
            row.update({k: v for k, v in m.to_json().items()})
            starts = [w for w in res.switches if w.segment == 0 and w.cycle >= 1]
            row["measured_from_s"], row["measured_to_s"] = starts[0].time_s, starts[m.cycles].time_s
        else:
            row.update(cost_sim_N_per_km=None, gap_pct=None)
            if res.ok:
                row.update(status="failed", failure_reason="no measured cycle completed")
        write_flight_recording(Path(job.rrd_path), prof, res, m)
        row["rrd"] = job.rrd_path
        if job.figure_path:
            from sim_validation.flight_figures import planned_vs_flown

            row["figure"] = str(planned_vs_flown(Path(job.figure_path), prof, res, m))
    except Exception as e:  # a crash is a named failure in the report, never a number
        row.update(status="failed", failure_reason=f"{type(e).__name__}: {e}".splitlines()[0],
                   traceback=traceback.format_exc(limit=3))
    return row


def planned_energy(profile, history) -> np.ndarray:
    """The energy the profile plans at each recorded row (NaN on command segments: there the
    law follows the flown energy down or up its table)."""
    seg = np.nan_to_num(history["segment"], nan=-1).astype(int)
    out = np.full(len(seg), np.nan)
    for i, s in enumerate(profile.segments):
        if s.law == "hold":
            v = s.mach * _sound_speed_guess(history, seg == i)
            out[seg == i] = s.altitude_m + v**2 / (2 * G0_M_PER_S2)
        elif s.law == "track" and s.energy_m is not None:
            out[seg == i] = s.energy_m
    return out


def _sound_speed_guess(history, mask):
    """Speed of sound where the aircraft flew (V / M of the record)."""
    v, m = history["speed_m_s"][mask], history["mach"][mask]
    ok = np.isfinite(v) & np.isfinite(m) & (m > 0)
    return float(np.median(v[ok] / m[ok])) if ok.any() else np.nan


def write_flight_recording(path: Path, profile, res, meas) -> None:
    from sim_validation.recording import PLANNED_COLOUR, Event, Series, write_flight

    h = res.history
    t = h["time_s"]
    if len(t) < 2:  # failed before it flew: a recording that says why
        t = np.zeros(0)
        h = {k: np.zeros(0) for k in h}
    th = res.theta_N_per_s
    cost = h["fuel_N"] + th * t
    planned = {"altitude": h["altitude_cmd_m"], "flight_path_angle": np.degrees(h["gamma_cmd_rad"]),
               "thrust_fraction": h["thrust_fraction_cmd"], "mach": h["mach_cmd"],
               "energy": planned_energy(profile, h)}
    series = [
        Series("altitude/flown", "flown altitude (m)", h["altitude_m"]),
        Series("altitude/planned", "planned altitude (m)", planned["altitude"], PLANNED_COLOUR),
        Series("energy/flown", "flown energy (m)", h["energy_m"]),
        Series("energy/planned", "planned energy (m)", planned["energy"], PLANNED_COLOUR),
        Series("mach/flown", "flown Mach", h["mach"]),
        Series("mach/planned", "held Mach (hold segments)", planned["mach"], PLANNED_COLOUR),
        Series("flight_path_angle/flown", "flown gamma (deg)", np.degrees(h["gamma_rad"])),
        Series("flight_path_angle/planned", "commanded gamma (deg)", planned["flight_path_angle"], PLANNED_COLOUR),
        Series("thrust_fraction/flown", "produced thrust fraction", h["thrust_fraction"]),
        Series("thrust_fraction/planned", "commanded thrust fraction", planned["thrust_fraction"], PLANNED_COLOUR),
        Series("lever/flown", "JSBSim lever" if res.simulator == "jsbsim" else "lever (model map)", h["lever"]),
        Series("fuel_flow/flown", "simulator fuel flow (N/s)", h["fuel_flow_N_per_s"]),
        Series("fuel_flow/model_steady", "model steady fuel flow (N/s)", h["model_fuel_flow_N_per_s"], PLANNED_COLOUR),
        Series("speed/flown", "true airspeed (m/s)", h["speed_m_s"]),
        Series("cumulative_cost/flown", "fuel + theta t (N)", cost),
        Series("tracking_error/altitude", "altitude - command (m)", h["altitude_m"] - h["altitude_cmd_m"]),
    ]
    pos = np.column_stack([h["range_m"], np.zeros_like(t), h["altitude_m"]])
    events = [Event(s.time_s, s.range_m, f"cycle {s.cycle} segment {s.segment} "
                    f"({profile.segments[s.segment].label}) at E {s.energy_m:.0f} m, h {s.altitude_m:.0f} m")
              for s in res.switches if 0 <= s.segment < len(profile.segments)]
    if res.status != "ok":
        events.append(Event(float(t[-1]) if len(t) else 0.0, float(h["range_m"][-1]) if len(t) else 0.0,
                            f"FAILED: {res.failure_reason}"))
    rid = f"{profile.aircraft}-{profile.method}-{res.simulator}-{os.getpid()}-{time.time_ns()}"
    write_flight(path, rid, t, h["range_m"], pos, series, events)


def rrd_name(pp: PlannedProfile, sim: str) -> str:
    label = "".join(c if c.isalnum() else "_" for c in pp.label).strip("_")
    return f"{pp.aircraft}_{pp.method}_{label}_theta{pp.theta_N_per_s:.2f}_{sim}.rrd"


def run_pipeline(aircraft: list[str], thetas: list[float], out_dir: Path, quick: bool,
                 energy_range_m=(6000.0, 17000.0), workers: int = 2, progress=None) -> dict:
    """Everything `validate` does short of writing the report files."""
    t0 = time.perf_counter()
    jobs = [PlanJob(a, th, energy_range_m, str(out_dir), quick) for a in aircraft for th in thetas]
    plans: list[PlanOutcome] = []
    n_steps = [0, len(jobs)]
    ex = executor(workers)
    try:
        futs = [ex.submit(plan_one, j) for j in jobs]
        for f in as_completed(futs):
            plans.append(f.result())
            n_steps[0] += 1
            if progress:
                progress(n_steps[0], n_steps[1], "planning")
        plans.sort(key=lambda p: (aircraft.index(p.aircraft), p.theta_N_per_s))
        fjobs = [FlightJob(pp, sim, str(out_dir / "recordings" / rrd_name(pp, sim)), quick,
                           str(out_dir / "figures" / "flights" / rrd_name(pp, sim).replace(".rrd", ".png")))
                 for p in plans for pp in p.profiles for sim in SIMULATORS]
        n_steps[1] += len(fjobs)
        if progress:
            progress(n_steps[0], n_steps[1], "flying")
        rows = []
        futs = {ex.submit(fly_one, j): j for j in fjobs}
        for f in as_completed(futs):
            rows.append(f.result())
            n_steps[0] += 1
            if progress:
                progress(n_steps[0], n_steps[1], f"flew {rows[-1]['method']} {rows[-1]['sim']}")
    except BaseException:
        # Ctrl-C (or a crash): drop queued work and stop the workers. Ctrl-C reaches the workers
        # too; each unwinds its recording's temporary file. Give them a moment, then terminate.
        procs = list((getattr(ex, "_processes", None) or {}).values())
        ex.shutdown(wait=False, cancel_futures=True)
        deadline = time.time() + 10.0
        for proc in procs:
            proc.join(max(0.0, deadline - time.time()))
            if proc.is_alive():
                proc.terminate()
        for tmp in Path(out_dir).rglob("*.tmp*"):   # whatever a terminated worker left behind
            tmp.unlink(missing_ok=True)
        raise
    ex.shutdown(wait=True)
    key = {(j.planned.aircraft, j.planned.method, j.planned.label, j.planned.theta_N_per_s, j.sim): i
           for i, j in enumerate(fjobs)}
    rows.sort(key=lambda r: key.get((r["aircraft"], r["method"], r["label"], r["theta_N_per_s"], r["sim"]), 1e9))
    add_splits(rows)
    return {"plans": plans, "runs": rows, "wall_s": time.perf_counter() - t0}


def add_splits(rows: list[dict]) -> None:
    """Point-mass vs JSBSim split of each JSBSim gap (in % of the prediction)."""
    by = {}
    for r in rows:
        by.setdefault((r["aircraft"], r["method"], r["label"], r["theta_N_per_s"]), {})[r["sim"]] = r
    for pair in by.values():
        j, p = pair.get("jsbsim"), pair.get("pointmass")
        if not j or not p or j.get("cost_sim_N_per_km") is None or p.get("cost_sim_N_per_km") is None:
            continue
        jp = j["cost_pred_N_per_km"]
        split = {"pointmass_pct": 100 * (p["cost_sim_N_per_km"] - jp) / jp,
                 "sixdof_engine_pct": 100 * (j["cost_sim_N_per_km"] - p["cost_sim_N_per_km"]) / jp}
        if j.get("cost_sim_steady_fuel_N_per_km") is not None:
            split["fuel_lag_pct"] = 100 * (j["cost_sim_N_per_km"] - j["cost_sim_steady_fuel_N_per_km"]) / jp
            split["sixdof_rest_pct"] = split["sixdof_engine_pct"] - split["fuel_lag_pct"]
        j["gap_split"] = split


def flown_energies(plan: PlanOutcome) -> dict:
    """(method, label) -> (energy drawn at, (E_lo, E_hi) span or None) for the cost figure."""
    from planner.profile import Profile

    out = {}
    for pp in plan.profiles:
        prof = Profile.from_dict(pp.profile)
        if pp.method == "relaxation":
            e1, e2 = prof.notes.get("E1_m"), prof.notes.get("E2_m")
            if e1 is not None and e2 is not None:
                out[(pp.method, pp.label)] = (0.5 * (e1 + e2), (e1, e2))
                continue
        s = prof.segments[0]
        if s.law == "hold":
            a = prof.initial_mach and (s.mach * _isa_sound_speed(s.altitude_m))
            out[(pp.method, pp.label)] = (s.altitude_m + a**2 / (2 * G0_M_PER_S2), None)
        elif s.energy_m is not None:
            out[(pp.method, pp.label)] = (s.energy_m, None)
    return out


def _isa_sound_speed(h_m: float) -> float:
    """ISA speed of sound (m/s), for placing a point on the energy axis only."""
    t = 288.15 - 0.0065 * min(h_m, 11000.0)
    return math.sqrt(1.4 * 287.05287 * t)
