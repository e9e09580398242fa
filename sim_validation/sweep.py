"""Sweeps over many plans and flights on the executor (DESIGN 8): the tasks, the results stream, resume.

A sweep is plan tasks and flight tasks with deterministic ids:
- a plan task plans one (aircraft, theta) with the methods asked for (`pipeline.plan_one`, so the
  plan cache and every planner rule apply), saves each method's flyable optimum under
  `DIR/profiles/`, and gives one row per method (`kind` "plan": its prediction, its fuel and
  time per km, or why it is not flown);
- a flight task flies one saved profile in one simulator under optional `FlightConditions`
  (`pipeline.fly_one`, the recording as `validate` makes it) and gives one row (`kind`
  "flight").
Every finished task's rows are appended to `DIR/results.jsonl` as they arrive (one strict-JSON
line each, flushed and fsynced), by the driver only, so a task Dask reruns after a worker died is
written once. `--resume` reads the file back: a task whose id is there is not run again, and a
plan whose rows and profiles are there is not re-planned. A torn last line (the process killed
mid-write) is dropped on reading. A task whose worker died more often than Dask allows is a
failed row naming that; a flight that fails is `fly_one`'s failed row; a method the planner
cannot plan is a plan row with its named error. Anything else is a programming error and stops
the sweep (what finished is on disk: resume it).
"""
from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from aircraft.fileio import strict_json
from aircraft.registry import facts
from aircraft.units import G0_M_PER_S2
from planner.plan import METHODS
from planner.profile import Profile

from .conditions import FlightConditions
from .pipeline import WAIT_TIMEOUT_S, FlightJob, PlanJob, PlannedProfile, fly_one, plan_one

RESULTS_NAME = "results.jsonl"
SIMULATORS = ("jsbsim", "pointmass")
# methods a sweep can ask for: steady state, the chattering bound (planned only: no profile),
# and the planner's oscillation methods (periodic joins when the planner has it)
ALWAYS_PLANNED = ("steady", "chattering")
FLIGHT_KEYS_FIRST = ("task_id", "kind", "status", "aircraft", "method", "sim", "theta_N_per_s")


def sweep_methods() -> tuple[str, ...]:
    """Every method a sweep may ask for (`--methods`)."""
    return ALWAYS_PLANNED + tuple(METHODS)


def safe_name(task_id: str) -> str:
    """A file name for a task id."""
    return "".join(c if c.isalnum() or c in "-." else "_" for c in task_id)


class ResultsLog:
    """DIR/results.jsonl: one JSON line per finished task row, appended and synced as they come."""

    def __init__(self, out_dir: Path) -> None:
        self.path = Path(out_dir) / RESULTS_NAME
        self.rows: dict[str, dict] = {}

    def load(self) -> dict[str, dict]:
        """The rows on disk by task id. A torn LAST line (a kill mid-write) is cut off the file; a
        bad line anywhere else is a corrupt file (ValueError naming the line), never a silent cut
        of the finished rows after it."""
        self.rows = {}
        if not self.path.exists():
            return self.rows
        text = self.path.read_bytes()
        lines = text.splitlines(keepends=True)
        good = 0
        for k, line in enumerate(lines, start=1):
            try:
                row = json.loads(line) if line.endswith(b"\n") else None
            except json.JSONDecodeError:
                row = None
            if row is None or not isinstance(row, dict) or "task_id" not in row:
                if k == len(lines):
                    break
                raise ValueError(f"{self.path}: line {k} is not a result row; only the last line may be "
                                 "torn (by a kill); mend or remove the file")
            self.rows[row["task_id"]] = row
            good += len(line)
        if good < len(text):
            with open(self.path, "r+b") as f:
                f.truncate(good)
        return self.rows

    def append(self, row: dict) -> None:
        """Write one row as a line, flushed and fsynced; a task id already written is not rewritten."""
        if row["task_id"] in self.rows:
            return
        line = json.dumps(strict_json(row), allow_nan=False) + "\n"
        with open(self.path, "a") as f:
            f.write(line)
            f.flush()
            os.fsync(f.fileno())
        self.rows[row["task_id"]] = row


# -- plan tasks ---------------------------------------------------------------------------------
@dataclass
class SweepPlanJob:
    """Plan one (aircraft, theta in N/s) with `methods`; profiles saved under out_dir/profiles."""

    task_prefix: str
    aircraft: str
    theta_N_per_s: float
    methods: tuple[str, ...]
    quick: bool
    out_dir: str

    def row_id(self, method: str) -> str:
        return f"{self.task_prefix}/plan/{method}"


# The profile a sweep flies for a method, by label: relaxation's optimum as the point mass can fly
# it (the realisable cycle, planner.realisable); its command-altitude flight leaves its plan by
# hundreds of metres (validate flies both), so its cost would not be the method's
FLOWN_OPTIMUM = {"relaxation": "optimum, realisable"}


def _optimum(outcome, method: str) -> tuple[PlannedProfile | None, str | None]:
    """A method's flyable optimum from a plan outcome: its FLOWN_OPTIMUM or "optimum" profile
    where it has one (relaxation also flies the paper's cycles and its command-altitude flight in
    validate: not here), else its first profile; or None and why it is not flown."""
    mine = [p for p in outcome.profiles if p.method == method]
    wanted = FLOWN_OPTIMUM.get(method, "optimum")
    best = [p for p in mine if p.label == wanted]
    not_optimum = [s for s in outcome.skipped if s["method"] == method and s["label"] in (wanted, "optimum", "all")]
    if best or (mine and not not_optimum and method not in FLOWN_OPTIMUM):
        return (best or mine)[0], None
    reasons = [s["reason"] for s in outcome.skipped if s["method"] == method]
    return None, "; ".join(reasons) or f"no flyable profile{f' labelled {wanted!r}' if method in FLOWN_OPTIMUM else ''}"


def _predicted_per_km(profile: Profile) -> dict:
    """Planned fuel (N/km), time (s/km) and mean speed (m/s) of one cycle of a profile."""
    p = profile.cycle_prediction()
    return {"fuel_pred_N_per_km": 1e3 * p.fuel_N / p.range_m, "time_pred_s_per_km": 1e3 * p.time_s / p.range_m,
            "speed_pred_m_s": p.range_m / p.time_s}


def _chattering_per_km(best: dict | None, theta_N_per_s: float) -> dict:
    """The chattering bound's fuel (N/km), time (s/km) and speed (m/s) at its best energy: the
    range shares s at B (thrust) and 1 - s at A (coast), fuel per m = c - theta / V at each."""
    if not best:
        return {}
    a, b, s = best.get("coast"), best.get("thrust"), best.get("thrust_share")
    if not a or not b or s is None:
        return {}
    pts = [(1.0 - s, a), (s, b)]
    fuel = sum(w * (p["cost_N_per_km"] - 1e3 * theta_N_per_s / p["speed_m_s"]) for w, p in pts)
    time_s = sum(w * 1e3 / p["speed_m_s"] for w, p in pts)
    return {"fuel_pred_N_per_km": fuel, "time_pred_s_per_km": time_s, "speed_pred_m_s": 1e3 / time_s}


def plan_task(job: SweepPlanJob) -> list[dict]:
    """The plan rows of one (aircraft, theta) (module docstring); runs in a worker."""
    osc = tuple(m for m in METHODS if m in job.methods)
    outcome = plan_one(PlanJob(job.aircraft, job.theta_N_per_s, facts(job.aircraft).energy_range_m, job.out_dir,
                               job.quick, figures=False, methods=osc, series=False))
    base = {"kind": "plan", "aircraft": job.aircraft, "sim": "plan", "theta_N_per_s": job.theta_N_per_s,
            "theta_kg_per_s": job.theta_N_per_s / G0_M_PER_S2, "plan_wall_s": outcome.wall_s}
    rows = []
    for method in job.methods:
        row = dict(base, task_id=job.row_id(method), method=method)
        if method == "chattering":
            best = outcome.plan["chattering"]["best"]
            row.update(status="planned" if best else "failed", label="best energy",
                       cost_pred_N_per_km=best["cost_N_per_km"] if best else None,
                       reason=None if best else "no feasible chattering point",
                       **_chattering_per_km(best, job.theta_N_per_s))
            rows.append(row)
            continue
        pp, why = _optimum(outcome, method)
        if pp is None:
            row.update(status="not-flown", reason=why, cost_pred_N_per_km=None)
            rows.append(row)
            continue
        prof = Profile.from_dict(pp.profile)
        path = Path(job.out_dir) / "profiles" / f"{safe_name(row['task_id'])}.json"
        prof.save(path)
        row.update(status="planned", label=pp.label, cycles=pp.cycles, profile=str(path),
                   cost_pred_N_per_km=prof.predicted_cost_N_per_m * 1e3, **_predicted_per_km(prof))
        if method == "relaxation":   # the paper's prediction of the same cycle beside the flown one's
            row["cost_zeroth_order_N_per_km"] = ((outcome.plan.get("relaxation") or {}).get("best") or {}).get(
                "cost_N_per_km")
        rows.append(row)
    return rows


def planned_from_row(row: dict) -> PlannedProfile:
    """The PlannedProfile of a plan row whose profile was saved (resume: no re-planning)."""
    prof = Profile.load(row["profile"])
    return PlannedProfile(row["aircraft"], row["method"], row["label"], row["theta_N_per_s"], prof.to_dict(),
                          int(row["cycles"]))


# -- flight tasks -------------------------------------------------------------------------------
@dataclass
class SweepFlightJob:
    """One saved profile flown in one simulator under `conditions`; `extra` goes into its row
    (the Monte Carlo sample, its seed and perturbation)."""

    task_id: str
    planned: PlannedProfile
    sim: str
    out_dir: str
    profile_path: str
    conditions: FlightConditions | None = None
    extra: dict = field(default_factory=dict)


def flight_task(job: SweepFlightJob) -> dict:
    """Fly one task; its row: the ids first, then `fly_one`'s row and per-km measures."""
    rrd = Path(job.out_dir) / "recordings" / f"{safe_name(job.task_id)}.rrd"
    r = fly_one(FlightJob(job.planned, job.sim, str(rrd), None, job.conditions, job.profile_path))
    row = {"task_id": job.task_id, "kind": "flight", "status": r["status"], "aircraft": r["aircraft"],
           "method": r["method"], "sim": r["sim"], "theta_N_per_s": r["theta_N_per_s"], **job.extra}
    row.update({k: v for k, v in r.items() if k not in row})
    rng, fuel, t = r.get("range_m"), r.get("fuel_N"), r.get("time_s")
    if rng and fuel is not None and t:
        wind = job.conditions.tailwind_m_s if job.conditions else 0.0
        row.update(fuel_sim_N_per_km=1e3 * fuel / rng, time_sim_s_per_km=1e3 * t / rng, speed_sim_m_s=rng / t,
                   # the same headline per km of air range: ground range less the wind's share
                   cost_sim_air_N_per_km=1e3 * (fuel + r["theta_N_per_s"] * t) / (rng - wind * t))
    return row


# -- the driver ---------------------------------------------------------------------------------
@dataclass
class Task:
    """One unit of work: `fn(arg)` in a worker; `done(result)` in the driver gives the rows to
    log and the follow-up tasks."""

    task_id: str
    fn: Callable
    arg: object
    done: Callable[[object], tuple[list[dict], list["Task"]]]


def _killed_worker_errors() -> tuple[type, ...]:
    try:
        from distributed.scheduler import KilledWorker
    except ImportError:
        return ()
    return (KilledWorker,)


@dataclass
class SweepRun:
    """What a run did: tasks run now, tasks skipped as finished, wall time (s)."""

    ran: int = 0
    skipped: int = 0
    wall_s: float = 0.0


def run_tasks(pool, tasks: list[Task], log: ResultsLog, progress=None, skipped: int = 0) -> SweepRun:
    """Run `tasks` and their follow-ups on `pool`, logging every row as its task finishes."""
    t0 = time.perf_counter()
    killed = _killed_worker_errors()
    pending = {}
    for t in tasks:
        pending[pool.submit(t.fn, t.arg, key=t.task_id)] = t
    total, n = len(tasks), 0
    while pending:
        for f in pool.wait_first(pending, WAIT_TIMEOUT_S):
            t = pending.pop(f)
            try:
                rows, new = t.done(f.result())
            except killed as e:   # Dask gave up after its allowed reruns on dying workers
                rows, new = [{"task_id": t.task_id, "kind": "failed-task", "status": "failed",
                              "failure_kind": "worker-died", "failure_reason": str(e).splitlines()[0]}], []
            for r in rows:
                log.append(r)
            for nt in new:
                pending[pool.submit(nt.fn, nt.arg, key=nt.task_id)] = nt
            n += 1
            total += len(new)
            if progress:
                progress(n, total, t.task_id)
    return SweepRun(n, skipped, time.perf_counter() - t0)


def plan_then_fly(job: SweepPlanJob, flights_of: Callable[[list[dict]], list[SweepFlightJob]],
                  finished: dict[str, dict]) -> tuple[list[Task], int]:
    """The tasks of one plan and its flights, less what is finished: the saved plan is reused
    when all its rows and profiles are on disk. Returns (tasks, number skipped)."""
    def fly(flights: list[SweepFlightJob]) -> list[Task]:
        return [Task(fj.task_id, flight_task, fj, lambda row: ([row], [])) for fj in flights
                if fj.task_id not in finished]

    plan_rows = [finished.get(job.row_id(m)) for m in job.methods]
    if all(r is not None for r in plan_rows) and all(Path(r["profile"]).exists() for r in plan_rows
                                                     if r.get("profile")):
        flights = flights_of(plan_rows)
        tasks = fly(flights)
        return tasks, len(plan_rows) + len(flights) - len(tasks)

    def planned(rows: list[dict]) -> tuple[list[dict], list[Task]]:
        return rows, fly(flights_of(rows))

    return [Task(job.task_prefix + "/plan", plan_task, job, planned)], 0


def flights_per_profile(plan_rows: list[dict], sims: tuple[str, ...], out_dir: str,
                        variants: list[tuple[str, FlightConditions | None, dict]]) -> list[SweepFlightJob]:
    """Every flyable plan row x variant (id suffix, conditions, extra row fields) x simulator."""
    out = []
    for row in plan_rows:
        if row.get("status") != "planned" or not row.get("profile"):
            continue
        pp = planned_from_row(row)
        prefix = row["task_id"].replace("/plan/", "/")
        for suffix, cond, extra in variants:
            for sim in sims:
                out.append(SweepFlightJob(f"{prefix}{suffix}/{sim}", pp, sim, out_dir, row["profile"], cond,
                                          dict(extra)))
    return out
