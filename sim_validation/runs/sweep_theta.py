"""The theta sweep: the fuel-time trade of every method, planned and flown (docs/design.md §12).

theta (N/s) is the price of time: at each theta every method is planned and its flyable optimum
flown in both simulators. The trade is fuel per km against time per km (and against speed): the
planned points of each method joined over theta as a line, the flown ones as points; and cost
against theta per method.

The periodic method is planned over the whole family in one task (`periodic_family_task`:
`planner.methods.periodic_theta`, each theta warm-started from its neighbours' cycles in both
directions, the best kept), which also brackets the crossover, the theta where the best cycle's
gain over steady flight reaches 0, to 0.1 N/s: a plan row of method "periodic-crossover" (theta
its bracket's middle), marked on both figures.
"""
from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass
from pathlib import Path

from aircraft.registry import facts
from aircraft.units import G0_M_PER_S2
from sim_validation.report.sweep_rows import CROSSOVER, PERIODIC, crossover_row

from .sweep import (
    ResultsLog,
    SweepPlanJob,
    Task,
    TaskStream,
    flights_per_profile,
    plan_then_fly,
    planned_then_fly,
    predicted_per_km,
    safe_name,
)


@dataclass(frozen=True)
class ThetaSweep:
    """theta values (N/s), aircraft, methods, simulators flown, quick plans, output folder."""

    thetas_N_per_s: tuple[float, ...]
    aircraft: str
    methods: tuple[str, ...]
    sims: tuple[str, ...]
    quick: bool
    out_dir: str


def plan_prefix(aircraft: str, quick: bool, theta_N_per_s: float) -> str:
    """The deterministic id prefix of one plan: aircraft, preset, theta in N/s (its unit in the
    name, as in every file name: planner.theta.theta_tag; six digits, so that ids stay distinct)."""
    return f"{aircraft}/{'quick' if quick else 'full'}/theta{theta_N_per_s:.6g}N_per_s"


def theta_tasks(sweep: ThetaSweep, log: ResultsLog) -> TaskStream:
    """Every plan and flight of the sweep that `log` has not finished: the periodic family's one
    task (module docstring) first, then a plan per theta of the methods but periodic. The family
    is the sweep's longest task: first, it starts at once instead of after every other plan has
    entered the bounded window (`sweep.run_tasks`)."""
    def flights(rows: list[dict]) -> TaskStream:
        return flights_per_profile(rows, sweep.sims, sweep.out_dir, [("", None, {})], log)

    streams = [_family_tasks(sweep, flights, log)] if PERIODIC in sweep.methods else []
    others = tuple(m for m in sweep.methods if m != PERIODIC)
    for th in sweep.thetas_N_per_s if others else ():
        job = SweepPlanJob(plan_prefix(sweep.aircraft, sweep.quick, th), sweep.aircraft, th, others,
                           sweep.quick, sweep.out_dir)
        streams.append(plan_then_fly(job, flights, log))
    return TaskStream.chain(streams)


@dataclass(frozen=True)
class PeriodicFamilyJob:
    """The periodic method over the sweep's thetas (N/s), its rows' ids and where profiles go."""

    task_id: str
    aircraft: str
    thetas_N_per_s: tuple[float, ...]
    quick: bool
    out_dir: str

    def row_id(self, theta_N_per_s: float) -> str:
        return f"{plan_prefix(self.aircraft, self.quick, theta_N_per_s)}/plan/{PERIODIC}"

    @property
    def crossover_id(self) -> str:
        """Under the lowest theta's prefix (the sweep's rows are those of its thetas), named by
        the theta list: another list has another crossover."""
        lowest = plan_prefix(self.aircraft, self.quick, min(self.thetas_N_per_s))
        return f"{lowest}/{CROSSOVER}-{_tag(self.thetas_N_per_s)}"


def _tag(thetas_N_per_s) -> str:
    """A short name of a theta list (its sorted values' hash)."""
    return hashlib.sha256(repr(sorted(thetas_N_per_s)).encode()).hexdigest()[:8]


def _family_job(sweep: ThetaSweep) -> PeriodicFamilyJob:
    return PeriodicFamilyJob(f"{sweep.aircraft}/{'quick' if sweep.quick else 'full'}/periodic-family-"
                             f"{_tag(sweep.thetas_N_per_s)}", sweep.aircraft, tuple(sweep.thetas_N_per_s),
                             sweep.quick, sweep.out_dir)


def _family_tasks(sweep: ThetaSweep, flights, log: ResultsLog) -> TaskStream:
    """The family task and its flights, or only the flights not finished when its rows are all
    there (their profiles on disk)."""
    job = _family_job(sweep)
    ids = [job.row_id(th) for th in job.thetas_N_per_s] + [job.crossover_id]
    return planned_then_fly(Task(job.task_id, periodic_family_task, job, None), ids, flights, log)


def periodic_family_task(job: PeriodicFamilyJob) -> list[dict]:
    """The periodic family's rows (runs in a worker): per theta a plan row of the method
    "periodic" (its profile saved where a cycle beats steady flight, else why not), and the
    crossover's row."""
    from aircraft.tables import load_model
    from planner.flyable import OSCILLATION_CYCLES, periodic_label
    from planner.methods.periodic import periodic_profile
    from planner.methods.periodic_theta import periodic_family

    t0 = time.perf_counter()
    model = load_model(job.aircraft)
    fam = periodic_family(model, job.thetas_N_per_s, facts(job.aircraft).energy_range_m, job.quick)
    wall = time.perf_counter() - t0
    rows = []
    for p in fam.points:
        row = {"task_id": job.row_id(p.theta_N_per_s), "kind": "plan", "aircraft": job.aircraft, "sim": "plan",
               "theta_N_per_s": p.theta_N_per_s, "theta_kg_per_s": p.theta_N_per_s / G0_M_PER_S2,
               "plan_wall_s": wall, "method": PERIODIC, **_family_fields(p)}
        if p.pays:
            prof = periodic_profile(model, p.result, OSCILLATION_CYCLES)
            path = Path(job.out_dir) / "profiles" / f"{safe_name(row['task_id'])}.json"
            prof.save(path)
            row.update(status="planned", label=periodic_label(p.result, prof), cycles=OSCILLATION_CYCLES,
                       profile=str(path), cost_pred_N_per_km=prof.predicted_cost_N_per_m * 1e3,
                       **predicted_per_km(prof))
        else:
            row.update(status="not-flown", cost_pred_N_per_km=None, reason=p.error or (
                "no cycle beats steady flight" + (f" (best cycle {p.cycle.cost_N_per_m * 1e3:.3f} N/km)"
                                                  if p.cycle is not None else "")))
        rows.append(row)
    c = fam.crossover
    low = next((p for p in fam.points + c.bisections if p.theta_N_per_s == c.low_N_per_s and p.pays), None)
    rows.append({"task_id": job.crossover_id, "kind": "plan", "aircraft": job.aircraft, "sim": "plan",
                 "method": CROSSOVER, "theta_N_per_s": c.estimate_N_per_s, "plan_wall_s": wall,
                 "status": c.status, "cost_pred_N_per_km": None, **(_cycle_per_km(low.cycle) if low else {}),
                 "reason": (f"the best cycle's gain over steady flight reaches 0 between {c.low_N_per_s:.3f} and "
                            f"{c.high_N_per_s:.3f} N/s" if c.estimate_N_per_s is not None else c.status),
                 "crossover": c.to_json(), "family": fam.to_json()["points"]})
    return rows


def _cycle_per_km(cycle) -> dict:
    """Fuel (N/km), time (s/km) and mean speed (m/s) of one period of a cycle."""
    return {"fuel_pred_N_per_km": 1e3 * cycle.fuel_N / cycle.period_m,
            "time_pred_s_per_km": 1e3 * cycle.time_s / cycle.period_m, "speed_pred_m_s": cycle.period_m / cycle.time_s}


def _family_fields(p) -> dict:
    """A family point's extra plan-row fields: where its cycle came from, its gain and checks."""
    j = p.to_json()
    return {"source": j["source"], "gain_over_steady_pct": None if j["gain_over_steady"] is None
            else 100.0 * j["gain_over_steady"], "checks_passed": j["checks_passed"],
            "failed_checks": j["failed_checks"], "cycle_cost_N_per_km": j["cycle_cost_N_per_km"],
            "throttle_arcs": j["throttle_arcs"],
            "steady_cost_N_per_km": j["steady_cost_N_per_km"]}


def theta_summary(rows: list[dict], methods: tuple[str, ...]) -> list[dict]:
    """Per theta and method: planned cost and its saving over steady state (%), flown corrected
    costs per simulator and the flown saving over the steady flight of the same simulator (%);
    last, the periodic crossover's entry where the sweep has one (its bracket in N/s)."""
    out = []
    thetas = sorted({r["theta_N_per_s"] for r in rows if r.get("kind") == "plan" and r.get("method") != CROSSOVER})
    for th in thetas:
        at = [r for r in rows if r.get("theta_N_per_s") == th]
        pl = {r["method"]: r for r in at if r.get("kind") == "plan"}
        fl = {(r["method"], r["sim"]): r for r in at if r.get("kind") == "flight"}
        ss = (pl.get("steady") or {}).get("cost_pred_N_per_km")
        for m in methods:
            p = pl.get(m, {})
            entry = {"theta_N_per_s": th, "method": m, "plan_status": p.get("status"), "label": p.get("label"),
                     "cost_pred_N_per_km": p.get("cost_pred_N_per_km"),
                     "saving_pred_pct": (100 * (1 - p["cost_pred_N_per_km"] / ss)
                                         if ss and p.get("cost_pred_N_per_km") else None)}
            if p.get("cost_zeroth_order_N_per_km") is not None:
                z = p["cost_zeroth_order_N_per_km"]
                entry.update(cost_zeroth_order_N_per_km=z, saving_zeroth_order_pct=100 * (1 - z / ss) if ss else None)
            for sim in ("jsbsim", "pointmass"):
                f, s = fl.get((m, sim)), fl.get(("steady", sim))
                ok = f is not None and f["status"] == "ok" and f.get("cost_sim_corrected_N_per_km") is not None
                entry[f"{sim}_status"] = f["status"] if f else None
                entry[f"{sim}_cost_N_per_km"] = f.get("cost_sim_corrected_N_per_km") if f else None
                entry[f"{sim}_saving_pct"] = (
                    100 * (1 - f["cost_sim_corrected_N_per_km"] / s["cost_sim_corrected_N_per_km"])
                    if ok and s and s["status"] == "ok" and s.get("cost_sim_corrected_N_per_km") else None)
            if m == PERIODIC:
                entry.update({k: p.get(k) for k in ("source", "gain_over_steady_pct", "checks_passed",
                                                      "failed_checks", "cycle_cost_N_per_km")})
            out.append(entry)
    x = crossover_row(rows)
    if x is not None:
        c = x["crossover"]
        out.append({"method": CROSSOVER, "plan_status": x["status"], "theta_N_per_s": c["estimate_N_per_s"],
                    "bracket_N_per_s": [c["low_N_per_s"], c["high_N_per_s"]], "width_N_per_s": c["width_N_per_s"]})
    return out
