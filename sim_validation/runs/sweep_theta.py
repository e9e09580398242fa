"""The theta sweep: the fuel-time trade of every method, planned and flown (DESIGN 8).

theta (N/s) is the price of time: at each theta every method is planned and its flyable optimum
flown in both simulators. The trade is fuel per km against time per km (and against speed): the
planned points of each method joined over theta as a line, the flown ones as points; and cost
against theta per method.

The periodic method is planned over the whole family in one task (`periodic_family_task`:
`planner.periodic_theta`, each theta warm-started from its neighbours' cycles in both
directions, the best kept), which also brackets the crossover, the theta where the best cycle's
gain over steady flight reaches 0, to 0.1 N/s: a plan row of method "periodic-crossover" (theta
its bracket's middle), marked on both figures.
"""
from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from aircraft.registry import facts  # noqa: E402
from aircraft.units import G0_M_PER_S2  # noqa: E402
from planner.plots.figures import save_figure  # noqa: E402

from .sweep import (  # noqa: E402
    ResultsLog,
    SweepPlanJob,
    Task,
    TaskStream,
    _predicted_per_km,
    flights_per_profile,
    plan_then_fly,
    planned_then_fly,
    safe_name,
)

PERIODIC = "periodic"
CROSSOVER = "periodic-crossover"

METHOD_COLOURS = {"steady": "tab:blue", "chattering": "tab:gray", "relaxation": "tab:red",
                  "averaging": "tab:green", "periodic": "tab:purple"}
SIM_MARKERS = {"jsbsim": "o", "pointmass": "s"}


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
    from planner.periodic import periodic_profile
    from planner.periodic_theta import periodic_family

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
                       **_predicted_per_km(prof))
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


def _series(rows: list[dict], method: str, kind: str, sim: str | None = None) -> list[dict]:
    out = [r for r in rows if r.get("kind") == kind and r.get("method") == method and (sim is None or r["sim"] == sim)]
    return sorted(out, key=lambda r: r["theta_N_per_s"])


def _xy(rows: list[dict], x: str, y: str) -> tuple[np.ndarray, np.ndarray]:
    pts = [(r[x], r[y]) for r in rows if r.get(x) is not None and r.get(y) is not None]
    return (np.array([p[0] for p in pts]), np.array([p[1] for p in pts])) if pts else (np.zeros(0), np.zeros(0))


def trade_figure(path: Path, rows: list[dict], methods: tuple[str, ...], aircraft: str) -> Path:
    """Fuel per km against time per km and against speed, per method: planned lines (over theta),
    flown points (JSBSim circles, point mass squares; `ok` flights filled, others hollow)."""
    fig, ax = plt.subplots(1, 2, figsize=(13, 5.5))
    for m in methods:
        c = METHOD_COLOURS.get(m, "black")
        plan = _series(rows, m, "plan")
        for a, (x, scale) in zip(ax, (("time_pred_s_per_km", 1.0), ("speed_pred_m_s", 1.0)), strict=True):
            xs, ys = _xy(plan, x, "fuel_pred_N_per_km")
            a.plot(xs * scale, ys, color=c, lw=1.4, label=f"{m} planned",
                   ls="--" if m == "chattering" else "-")
        for sim, mk in SIM_MARKERS.items():
            fl = _series(rows, m, "flight", sim)
            for a, x in zip(ax, ("time_sim_s_per_km", "speed_sim_m_s"), strict=True):
                for ok in (True, False):
                    xs, ys = _xy([r for r in fl if (r["status"] == "ok") == ok], x, "fuel_sim_N_per_km")
                    if xs.size:
                        a.plot(xs, ys, mk, color=c, mfc=c if ok else "none", ms=6,
                               label=f"{m} {sim}{'' if ok else ' (not ok)'}" if a is ax[0] else None)
    x = _crossover_row(rows)
    if x is not None and x.get("fuel_pred_N_per_km") is not None:
        for a, key in zip(ax, ("time_pred_s_per_km", "speed_pred_m_s"), strict=True):
            a.plot(x[key], x["fuel_pred_N_per_km"], "*", color=METHOD_COLOURS[PERIODIC], ms=14, mec="k",
                   label=f"periodic crossover: theta {x['theta_N_per_s']:.2f} N/s" if a is ax[0] else None)
    ax[0].set_xlabel("time per km (s/km)")
    ax[1].set_xlabel("mean speed (m/s)")
    for a in ax:
        a.set_ylabel("fuel per km (N/km)")
        a.grid(alpha=0.3)
    ax[0].legend(fontsize=7, ncol=2)
    fig.suptitle(f"{aircraft}: the fuel-time trade over theta (lines planned, points flown)")
    return save_figure(fig, path)


def cost_figure(path: Path, rows: list[dict], methods: tuple[str, ...], aircraft: str) -> Path:
    """Cost (N/km) against theta (N/s) per method: planned lines, flown corrected costs as points;
    and each method's cost relative to steady state (planned), where it pays and where not."""
    fig, ax = plt.subplots(1, 2, figsize=(13, 5.5))
    steady = {r["theta_N_per_s"]: r["cost_pred_N_per_km"] for r in _series(rows, "steady", "plan")
              if r.get("cost_pred_N_per_km")}
    for m in methods:
        c = METHOD_COLOURS.get(m, "black")
        plan = _series(rows, m, "plan")
        xs, ys = _xy(plan, "theta_N_per_s", "cost_pred_N_per_km")
        ax[0].plot(xs, ys, color=c, lw=1.4, ls="--" if m == "chattering" else "-", label=f"{m} planned")
        rel = [(x, 100 * (y / steady[x] - 1)) for x, y in zip(xs, ys, strict=True) if x in steady]
        if rel:
            ax[1].plot(*zip(*rel, strict=True), color=c, ls="--" if m == "chattering" else "-", label=m)
        for sim, mk in SIM_MARKERS.items():
            fl = [r for r in _series(rows, m, "flight", sim) if r["status"] == "ok"]
            xs, ys = _xy(fl, "theta_N_per_s", "cost_sim_corrected_N_per_km")
            if xs.size:
                ax[0].plot(xs, ys, mk, color=c, ms=6, mfc="none" if sim == "pointmass" else c,
                           label=f"{m} {sim} (ok)")
    _mark_family(ax, rows)
    ax[0].set_ylabel("cost (N/km)")
    ax[1].set_ylabel("planned cost against steady state (%)")
    ax[1].axhline(0.0, color="black", lw=0.8)
    for a in ax:
        a.set_xlabel("theta (N/s)")
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    fig.suptitle(f"{aircraft}: cost against theta")
    return save_figure(fig, path)


def _crossover_row(rows: list[dict]) -> dict | None:
    return next((r for r in rows if r.get("method") == CROSSOVER), None)


def _mark_family(ax, rows: list[dict]) -> None:
    """On the cost figure: the periodic family's best cycle against steady state at every theta
    (a cycle that does not pay included: its points above 0 %), and the crossover's bracket."""
    fam = sorted((r for r in rows if r.get("method") == PERIODIC and r.get("kind") == "plan"
                  and r.get("gain_over_steady_pct") is not None), key=lambda r: r["theta_N_per_s"])
    if fam:
        ax[1].plot([r["theta_N_per_s"] for r in fam], [-r["gain_over_steady_pct"] for r in fam], "x",
                   color=METHOD_COLOURS[PERIODIC], ms=7, label="periodic: best cycle found")
    x = _crossover_row(rows)
    if x is None or not (x.get("crossover") or {}).get("estimate_N_per_s"):
        return
    c = x["crossover"]
    for a in ax:
        a.axvspan(c["low_N_per_s"], c["high_N_per_s"], color=METHOD_COLOURS[PERIODIC], alpha=0.25, lw=0)
        a.axvline(c["estimate_N_per_s"], color=METHOD_COLOURS[PERIODIC], ls=":", lw=1.2,
                  label=f"crossover {c['low_N_per_s']:.2f}-{c['high_N_per_s']:.2f} N/s" if a is ax[1] else None)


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
    x = _crossover_row(rows)
    if x is not None:
        c = x["crossover"]
        out.append({"method": CROSSOVER, "plan_status": x["status"], "theta_N_per_s": c["estimate_N_per_s"],
                    "bracket_N_per_s": [c["low_N_per_s"], c["high_N_per_s"]], "width_N_per_s": c["width_N_per_s"]})
    return out
