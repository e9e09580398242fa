"""Sweeps over many plans and flights on the executor (docs/design.md §12): the tasks, the results stream, resume.

A sweep is plan tasks and flight tasks with deterministic ids:
- a plan task plans one (aircraft, theta) with the methods asked for (`pipeline.plan_one`, so the
  plan cache and every planner rule apply), saves each method's flyable optimum under
  `DIR/profiles/`, and gives one row per method (`kind` "plan": its prediction, its fuel and
  time per km, or why it is not flown);
- a flight task flies one saved profile in one simulator under optional `FlightConditions`
  (`pipeline.fly_one`, the recording as `validate` makes it) and gives one row (`kind`
  "flight").
The driver's memory does not grow with the sweep: tasks are made one at a time from lazy streams
(`TaskStream`) as a bounded window of them is in flight (`run_tasks`, `window` tasks: two per
worker by default), and the rows are not kept: every finished task's rows are appended to
`DIR/results.jsonl` as they arrive (one strict-JSON line each, flushed and fsynced), by the driver
only, so a task Dask reruns after a worker died is written once; the log keeps only the rows' ids
(8 bytes each, `TaskIds`) and the few plan rows. `--resume` reads the file back: a task whose id
is there is not run again, and a plan whose rows and profiles are there is not re-planned; a
resume whose inputs differ from the sweep's recorded ones (`DIR/sweep.json`, `check_resume`) is
refused, naming the field. A torn last line (the process killed mid-write) is dropped on reading.
A task whose worker died more often than Dask allows is a failed row naming that; a flight that
fails is `fly_one`'s failed row; a method the planner cannot plan is a plan row with its named
error. Anything else is a programming error and stops the sweep (what finished is on disk:
resume it).
"""
from __future__ import annotations

import hashlib
import json
import os
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from aircraft.fileio import strict_json, write_json_atomic
from aircraft.registry import facts
from aircraft.tables import load_model
from aircraft.units import G0_M_PER_S2
from planner.flight_brief import EnergyCost
from planner.plan import METHODS
from planner.profiles.profile import Profile
from sim_validation.flight.conditions import FlightConditions

from .pipeline import WAIT_TIMEOUT_S, FlightJob, PlanJob, PlannedProfile, fly_one, plan_one, saved_planned_profile

RESULTS_NAME = "results.jsonl"
# The fields of a row the sweeps' summaries and figures read (sweep_mc, sweep_theta): the report
# holds these of every row, not the whole rows (tests/test_sweep.py checks the summaries agree)
REPORT_FIELDS = ("task_id", "kind", "status", "method", "sim", "theta_N_per_s", "sample",
                 "cost_pred_N_per_km", "cost_sim_corrected_N_per_km", "gap_pct", "weight_factor", "isa_offset_K",
                 "tailwind_m_s", "fuel_pred_N_per_km", "time_pred_s_per_km", "speed_pred_m_s", "fuel_sim_N_per_km",
                 "time_sim_s_per_km", "speed_sim_m_s",
                 # the periodic family's plan rows and the crossover's (sweep_theta.theta_summary, _mark_family)
                 "source", "gain_over_steady_pct", "checks_passed", "failed_checks", "cycle_cost_N_per_km",
                 "crossover",
                 # the flown profile's label, and relaxation's zeroth-order prediction beside its realisable cycle's
                 "label", "cost_zeroth_order_N_per_km")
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


class TaskIds:
    """A set of task ids held as 8-byte blake2b digests: a sorted array, with the ids added since
    the last merge in a small Python set (merged every MERGE_EVERY). A 100,000-sample Monte Carlo
    of 8 flights each holds 6.4 MB of them instead of ~130 MB of strings; two of 10^6 ids share a
    digest with probability ~3e-8."""

    MERGE_EVERY = 50_000

    def __init__(self) -> None:
        self._sorted = np.zeros(0, np.uint64)
        self._new: set[int] = set()

    @staticmethod
    def _digest(task_id: str) -> int:
        return int.from_bytes(hashlib.blake2b(task_id.encode(), digest_size=8).digest(), "little")

    def add(self, task_id: str) -> None:
        self._new.add(self._digest(task_id))
        if len(self._new) >= self.MERGE_EVERY:
            self._sorted = np.union1d(self._sorted, np.fromiter(self._new, np.uint64, len(self._new)))
            self._new.clear()

    def __contains__(self, task_id: str) -> bool:
        d = self._digest(task_id)
        if d in self._new:
            return True
        i = int(np.searchsorted(self._sorted, np.uint64(d)))
        return i < len(self._sorted) and int(self._sorted[i]) == d

    def __len__(self) -> int:
        return len(self._sorted) + len(self._new)


class ResultsLog:
    """DIR/results.jsonl: one JSON line per finished task row, appended and synced as they come.
    Only the rows' ids (`ids`) and the plan rows (`plan_rows`, a few per sweep: a finished plan's
    flights are made from them) stay in memory; `rows()` reads the file again."""

    def __init__(self, out_dir: Path) -> None:
        self.path = Path(out_dir) / RESULTS_NAME
        self.ids = TaskIds()
        self.plan_rows: dict[str, dict] = {}

    def load(self) -> ResultsLog:
        """Read the ids and plan rows on disk, line by line. A torn LAST line (a kill mid-write)
        is cut off the file; a bad line anywhere else is a corrupt file (ValueError naming the
        line), never a silent cut of the finished rows after it."""
        self.ids, self.plan_rows = TaskIds(), {}
        if not self.path.exists():
            return self
        good, torn = 0, None
        with open(self.path, "rb") as f:
            for k, line in enumerate(f, start=1):
                if torn is not None:
                    raise ValueError(f"{self.path}: line {torn} is not a result row; only the last line may be "
                                     "torn (by a kill); mend or remove the file")
                row = _row(line)
                if row is None:
                    torn = k
                    continue
                self._remember(row)
                good += len(line)
        if torn is not None:
            with open(self.path, "r+b") as f:
                f.truncate(good)
        return self

    def append(self, row: dict) -> None:
        """Write one row as a line, flushed and fsynced; a task id already written is not rewritten."""
        if row["task_id"] in self.ids:
            return
        line = json.dumps(strict_json(row), allow_nan=False) + "\n"
        with open(self.path, "a") as f:
            f.write(line)
            f.flush()
            os.fsync(f.fileno())
        self._remember(row)

    def _remember(self, row: dict) -> None:
        self.ids.add(row["task_id"])
        if row.get("kind") == "plan":
            self.plan_rows[row["task_id"]] = row

    def rows(self, keys: tuple[str, ...] | None = None) -> Iterator[dict]:
        """Every row on disk, read one line at a time (a torn last line skipped); with `keys`,
        only those fields of each (the summaries' REPORT_FIELDS: a tenth of a row's size)."""
        if not self.path.exists():
            return
        with open(self.path, "rb") as f:
            for line in f:
                row = _row(line)
                if row is not None:
                    yield row if keys is None else {k: row[k] for k in keys if k in row}

    def by_task_id(self) -> RowsByTaskId:
        """The rows on disk in task-id order, read again from the file at each iteration."""
        return RowsByTaskId(self.path)


class RowsByTaskId:
    """The rows of a results file in task-id order without holding them: (task id, offset) of each
    line (~200 bytes a row), each row read back from its offset as it is iterated; re-iterable."""

    def __init__(self, path: Path) -> None:
        self.path = path
        index = []
        if path.exists():
            with open(path, "rb") as f:
                offset = 0
                for line in f:
                    row = _row(line)
                    if row is not None:
                        index.append((row["task_id"], offset))
                    offset += len(line)
        self._offsets = [off for _, off in sorted(index)]

    def __len__(self) -> int:
        return len(self._offsets)

    def __iter__(self) -> Iterator[dict]:
        with open(self.path, "rb") as f:
            for off in self._offsets:
                f.seek(off)
                yield json.loads(f.readline())


def _row(line: bytes) -> dict | None:
    """The result row a line holds, or None if it is torn or not a row."""
    try:
        row = json.loads(line) if line.endswith(b"\n") else None
    except json.JSONDecodeError:
        return None
    return row if isinstance(row, dict) and "task_id" in row else None


# -- the inputs a sweep was started with, for --resume ---------------------------------------------
INPUTS_NAME = "sweep.json"


def record_inputs(out_dir: Path, inputs: dict) -> None:
    """DIR/sweep.json: the inputs a new sweep was started with (atomically)."""
    write_json_atomic(Path(out_dir) / INPUTS_NAME, {"inputs": inputs})


def check_resume(out_dir: Path, inputs: dict) -> None:
    """ValueError naming the first field (in `inputs`' order) in which `inputs` differ from the
    recorded ones, and the others that differ (a resume must run the sweep that was started, or it
    mixes two sweeps' rows in one file)."""
    path = Path(out_dir) / INPUTS_NAME
    try:
        recorded = json.loads(path.read_text())["inputs"]
    except FileNotFoundError:
        raise ValueError(f"--resume: {out_dir} has no {INPUTS_NAME} (the inputs of its sweep, written since "
                         "cruise-dash checks them); its rows cannot be matched to these inputs: start a new "
                         "--out") from None
    except (json.JSONDecodeError, KeyError, TypeError):
        raise ValueError(f"--resume: {path} is not a sweep's inputs record; start a new --out") from None
    differ = [k for k in [*inputs, *(k for k in recorded if k not in inputs)] if recorded.get(k) != inputs.get(k)]
    if differ:
        k = differ[0]
        also = f"; {', '.join(differ[1:])} differ too" if differ[1:] else ""
        raise ValueError(f"--resume: {k} {_short(inputs.get(k))} differs from the sweep in {out_dir} "
                         f"({k} {_short(recorded.get(k))}, {path}){also}; allowed: the same inputs, or another --out")


def _short(v) -> str:
    """A recorded input as a message shows it (a hash by its first 12 digits)."""
    if isinstance(v, str) and len(v) > 16:
        return json.dumps(v[:12] + "...")
    text = json.dumps(v)
    return text if len(text) <= 60 else text[:57] + "..."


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
# it (the realisable cycle, planner.methods.realisable); its command-altitude flight leaves its plan by
# hundreds of metres (validate flies both), so its cost would not be the method's
FLOWN_OPTIMUM = {"relaxation": "optimum, realisable"}


def swept_optimum(outcome, method: str) -> tuple[PlannedProfile | None, str | None]:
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


def predicted_per_km(profile: Profile) -> dict:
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
        pp, why = swept_optimum(outcome, method)
        if pp is None:
            row.update(status="not-flown", reason=why, cost_pred_N_per_km=None)
            rows.append(row)
            continue
        prof = Profile.from_dict(pp.profile)
        path = Path(job.out_dir) / "profiles" / f"{safe_name(row['task_id'])}.json"
        prof.save(path)
        row.update(status="planned", label=pp.label, cycles=pp.cycles, profile=str(path), refusal=pp.refusal,
                   energy_cost=pp.energy_cost.to_json() if pp.energy_cost else None,
                   cost_pred_N_per_km=prof.predicted_cost_N_per_m * 1e3, **predicted_per_km(prof))
        if method == "relaxation":   # the paper's prediction of the same cycle beside the flown one's
            row["cost_zeroth_order_N_per_km"] = ((outcome.plan.get("relaxation") or {}).get("best") or {}).get(
                "cost_N_per_km")
        rows.append(row)
    return rows


def planned_from_row(row: dict) -> PlannedProfile:
    """The PlannedProfile of a plan row whose profile was saved (resume: no re-planning), with the
    check's outcome and k its plan task computed; a row without them (written by a version that
    did not store them) has its profile checked and its k computed here."""
    prof = Profile.load(row["profile"])
    if "refusal" not in row:
        return saved_planned_profile(load_model(row["aircraft"]), row["method"], row["label"], row["theta_N_per_s"],
                                     prof, int(row["cycles"]))
    k = row.get("energy_cost")
    return PlannedProfile(aircraft=row["aircraft"], method=row["method"], label=row["label"],
                          theta_N_per_s=row["theta_N_per_s"], profile=prof.to_dict(), cycles=int(row["cycles"]),
                          refusal=row["refusal"], energy_cost=EnergyCost.from_json(k) if k else None)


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
    log and the follow-up tasks (a TaskStream, or None)."""

    task_id: str
    fn: Callable
    arg: object
    done: Callable[[object], tuple[list[dict], "TaskStream | None"]]


class TaskStream:
    """`count` tasks made one at a time by `make` (an iterable, usually a generator: a sweep's
    tasks are never all in memory); those whose id `finished` knows are passed over and counted
    in `skipped`, with the skipped tasks of the streams it is made of (`parts`)."""

    def __init__(self, count: int, make: Iterable[Task], finished: Callable[[str], bool] | None = None,
                 skipped: int = 0, parts: Iterable[TaskStream] = ()) -> None:
        self.count = count
        self._make = make
        self._finished = finished
        self._skipped = skipped
        self.parts = list(parts)

    @property
    def skipped(self) -> int:
        return self._skipped + sum(p.skipped for p in self.parts)

    def __iter__(self) -> Iterator[Task]:
        for t in self._make:
            if self._finished is not None and self._finished(t.task_id):
                self._skipped += 1
                continue
            yield t

    @classmethod
    def chain(cls, streams: list[TaskStream]) -> TaskStream:
        """One stream of several, in order."""
        return cls(sum(st.count for st in streams), (t for st in streams for t in st), parts=streams)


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


# Tasks in flight per worker: one running and one queued behind it, so that no worker waits for
# the driver between tasks; the window bounds the driver's and the scheduler's memory
TASKS_PER_WORKER = 2


def run_tasks(pool, tasks: TaskStream, log: ResultsLog, progress=None, window: int | None = None) -> SweepRun:
    """Run `tasks` and their follow-ups on `pool`, at most `window` at a time (default
    TASKS_PER_WORKER per worker), logging every row as its task finishes; progress(done, total,
    note) counts the tasks run of those to run (the ones passed over as finished are in neither,
    so the ETA is that of the work left)."""
    t0 = time.perf_counter()
    window = max(1, window or TASKS_PER_WORKER * pool.workers)
    killed = _killed_worker_errors()
    streams = [tasks]
    queue = deque([iter(tasks)])       # follow-ups first: a plan's flights before the next plan
    pending: dict = {}
    total, n = tasks.count, 0
    while True:
        while len(pending) < window and queue:
            t = next(queue[0], None)
            if t is None:
                queue.popleft()
                continue
            pending[pool.submit(t.fn, t.arg, key=t.task_id)] = t
        if not pending:
            break
        for f in pool.wait_first(pending, WAIT_TIMEOUT_S):
            t = pending.pop(f)
            try:
                rows, new = t.done(f.result())
            except killed as e:   # Dask gave up after its allowed reruns on dying workers
                rows, new = [{"task_id": t.task_id, "kind": "failed-task", "status": "failed",
                              "failure_kind": "worker-died", "failure_reason": str(e).splitlines()[0]}], None
            for r in rows:
                log.append(r)
            if new is not None:
                streams.append(new)
                queue.appendleft(iter(new))
                total += new.count
            n += 1
            if progress:
                progress(n, total - sum(st.skipped for st in streams), t.task_id)
    return SweepRun(n, sum(st.skipped for st in streams), time.perf_counter() - t0)


def plan_then_fly(job: SweepPlanJob, flights_of: Callable[[list[dict]], TaskStream], log: ResultsLog) -> TaskStream:
    """The tasks of one plan and its flights, less what `log` has finished (`planned_then_fly`)."""
    return planned_then_fly(Task(job.task_prefix + "/plan", plan_task, job, None),
                            [job.row_id(m) for m in job.methods], flights_of, log)


def planned_then_fly(plan: Task, row_ids: list[str], flights_of: Callable[[list[dict]], TaskStream],
                     log: ResultsLog) -> TaskStream:
    """A planning task (`plan`: its `done` is set here) whose rows are `row_ids`, then the flights
    `flights_of` its rows, less what `log` has finished: the saved plan is reused (counted as one
    skipped task) when all its rows and profiles are on disk."""
    plan_rows = [log.plan_rows.get(i) for i in row_ids]
    if all(r is not None for r in plan_rows) and all(Path(r["profile"]).exists() for r in plan_rows
                                                     if r.get("profile")):
        flights = flights_of(plan_rows)
        return TaskStream(flights.count + 1, flights, skipped=1, parts=[flights])

    def planned(rows: list[dict]) -> tuple[list[dict], TaskStream]:
        return rows, flights_of(rows)

    return TaskStream(1, [Task(plan.task_id, plan.fn, plan.arg, planned)])


def flights_per_profile(plan_rows: list[dict], sims: tuple[str, ...], out_dir: str, variants,
                        log: ResultsLog) -> TaskStream:
    """Every variant (id suffix, conditions, extra row fields) x flyable plan row x simulator, as
    flight tasks made one at a time, a variant's flights together (an interrupted Monte Carlo has
    whole samples); `variants` is a sequence (len, and iterated afresh each time)."""
    flyable = [r for r in plan_rows if r.get("status") == "planned" and r.get("profile")]

    def make() -> Iterator[Task]:
        planned = [(row["task_id"].replace("/plan/", "/"), row["profile"], planned_from_row(row)) for row in flyable]
        for suffix, cond, extra in variants:
            for prefix, path, pp in planned:
                for sim in sims:
                    fj = SweepFlightJob(f"{prefix}{suffix}/{sim}", pp, sim, out_dir, path, cond, dict(extra))
                    yield Task(fj.task_id, flight_task, fj, _flight_done)

    return TaskStream(len(flyable) * len(variants) * len(sims), make(), finished=log.ids.__contains__)


def _flight_done(row: dict) -> tuple[list[dict], None]:
    return [row], None
