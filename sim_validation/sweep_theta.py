"""The theta sweep: the fuel-time trade of every method, planned and flown (DESIGN 8).

theta (N/s) is the price of time: at each theta every method is planned and its flyable optimum
flown in both simulators. The trade is fuel per km against time per km (and against speed): the
planned points of each method joined over theta as a line, the flown ones as points; and cost
against theta per method.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from planner.figures import save_figure  # noqa: E402

from .sweep import ResultsLog, SweepPlanJob, TaskStream, flights_per_profile, plan_then_fly  # noqa: E402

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
    """The deterministic id prefix of one plan: aircraft, preset, theta in N/s."""
    return f"{aircraft}/{'quick' if quick else 'full'}/theta{theta_N_per_s:.6g}"


def theta_tasks(sweep: ThetaSweep, log: ResultsLog) -> TaskStream:
    """Every plan and flight of the sweep that `log` has not finished."""
    streams = []
    for th in sweep.thetas_N_per_s:
        job = SweepPlanJob(plan_prefix(sweep.aircraft, sweep.quick, th), sweep.aircraft, th, sweep.methods,
                           sweep.quick, sweep.out_dir)
        streams.append(plan_then_fly(
            job, lambda rows: flights_per_profile(rows, sweep.sims, sweep.out_dir, [("", None, {})], log), log))
    return TaskStream.chain(streams)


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
    ax[0].set_ylabel("cost (N/km)")
    ax[1].set_ylabel("planned cost against steady state (%)")
    ax[1].axhline(0.0, color="black", lw=0.8)
    for a in ax:
        a.set_xlabel("theta (N/s)")
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    fig.suptitle(f"{aircraft}: cost against theta")
    return save_figure(fig, path)


def theta_summary(rows: list[dict], methods: tuple[str, ...]) -> list[dict]:
    """Per theta and method: planned cost and its saving over steady state (%), flown corrected
    costs per simulator and the flown saving over the steady flight of the same simulator (%)."""
    out = []
    thetas = sorted({r["theta_N_per_s"] for r in rows if r.get("kind") == "plan"})
    for th in thetas:
        at = [r for r in rows if r.get("theta_N_per_s") == th]
        pl = {r["method"]: r for r in at if r.get("kind") == "plan"}
        fl = {(r["method"], r["sim"]): r for r in at if r.get("kind") == "flight"}
        ss = (pl.get("steady") or {}).get("cost_pred_N_per_km")
        for m in methods:
            p = pl.get(m, {})
            entry = {"theta_N_per_s": th, "method": m, "plan_status": p.get("status"),
                     "cost_pred_N_per_km": p.get("cost_pred_N_per_km"),
                     "saving_pred_pct": (100 * (1 - p["cost_pred_N_per_km"] / ss)
                                         if ss and p.get("cost_pred_N_per_km") else None)}
            for sim in ("jsbsim", "pointmass"):
                f, s = fl.get((m, sim)), fl.get(("steady", sim))
                ok = f is not None and f["status"] == "ok" and f.get("cost_sim_corrected_N_per_km") is not None
                entry[f"{sim}_status"] = f["status"] if f else None
                entry[f"{sim}_cost_N_per_km"] = f.get("cost_sim_corrected_N_per_km") if f else None
                entry[f"{sim}_saving_pct"] = (
                    100 * (1 - f["cost_sim_corrected_N_per_km"] / s["cost_sim_corrected_N_per_km"])
                    if ok and s and s["status"] == "ok" and s.get("cost_sim_corrected_N_per_km") else None)
            out.append(entry)
    return out
