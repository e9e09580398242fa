"""Figures of a sweep (PNG): the theta sweep's fuel-time trade and cost against theta, the Monte
Carlo's cost and gap distributions and the gap against each perturbation.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from planner.plots.canvas import save_figure

from .sweep_rows import PERIODIC, PERTURBATIONS, crossover_row, ok_flights

METHOD_COLOURS = {"steady": "tab:blue", "chattering": "tab:gray", "relaxation": "tab:red",
                  "averaging": "tab:green", "periodic": "tab:purple"}
SIM_MARKERS = {"jsbsim": "o", "pointmass": "s"}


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
    x = crossover_row(rows)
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


def _mark_family(ax, rows: list[dict]) -> None:
    """On the cost figure: the periodic family's best cycle against steady state at every theta
    (a cycle that does not pay included: its points above 0 %), and the crossover's bracket."""
    fam = sorted((r for r in rows if r.get("method") == PERIODIC and r.get("kind") == "plan"
                  and r.get("gain_over_steady_pct") is not None), key=lambda r: r["theta_N_per_s"])
    if fam:
        ax[1].plot([r["theta_N_per_s"] for r in fam], [-r["gain_over_steady_pct"] for r in fam], "x",
                   color=METHOD_COLOURS[PERIODIC], ms=7, label="periodic: best cycle found")
    x = crossover_row(rows)
    if x is None or not (x.get("crossover") or {}).get("estimate_N_per_s"):
        return
    c = x["crossover"]
    for a in ax:
        a.axvspan(c["low_N_per_s"], c["high_N_per_s"], color=METHOD_COLOURS[PERIODIC], alpha=0.25, lw=0)
        a.axvline(c["estimate_N_per_s"], color=METHOD_COLOURS[PERIODIC], ls=":", lw=1.2,
                  label=f"crossover {c['low_N_per_s']:.2f}-{c['high_N_per_s']:.2f} N/s" if a is ax[1] else None)


def distribution_figure(path: Path, rows: list[dict], methods: tuple[str, ...], sims: tuple[str, ...],
                        aircraft: str) -> Path:
    """Box plots per method and simulator of the flown corrected cost (N/km) and of the gap (%)."""
    ok = ok_flights(rows)
    fig, ax = plt.subplots(1, 2, figsize=(13, 5.5))
    labels, costs, gaps, colours = [], [], [], []
    for m in methods:
        for sim in sims:
            mine = [r for r in ok if r["method"] == m and r["sim"] == sim]
            if mine:
                labels.append(f"{m}\n{sim}")
                costs.append([r["cost_sim_corrected_N_per_km"] for r in mine])
                gaps.append([r["gap_pct"] for r in mine if r.get("gap_pct") is not None] or [np.nan])
                colours.append(METHOD_COLOURS.get(m, "black"))
    for a, data, what in ((ax[0], costs, "flown corrected cost (N/km)"), (ax[1], gaps, "gap to nominal plan (%)")):
        if data:
            b = a.boxplot(data, patch_artist=True)
            a.set_xticks(range(1, len(labels) + 1), labels, fontsize=7)
            for patch, c in zip(b["boxes"], colours, strict=True):
                patch.set_facecolor(c)
                patch.set_alpha(0.4)
        a.set_ylabel(what)
        a.grid(alpha=0.3)
    ax[1].axhline(0.0, color="black", lw=0.8)
    fig.suptitle(f"{aircraft}: Monte Carlo, ok flights only (weight +-10 %, ISA +-15 K, wind +-20 m/s)")
    return save_figure(fig, path)


def scatter_figure(path: Path, rows: list[dict], methods: tuple[str, ...], aircraft: str) -> Path:
    """The gap (%) against each perturbation, per method (JSBSim filled, point mass hollow)."""
    ok = ok_flights(rows)
    fig, ax = plt.subplots(1, len(PERTURBATIONS), figsize=(15, 4.8), sharey=True)
    for a, (key, label) in zip(ax, PERTURBATIONS, strict=True):
        for m in methods:
            for sim in ("jsbsim", "pointmass"):
                mine = [r for r in ok if r["method"] == m and r["sim"] == sim and r.get("gap_pct") is not None]
                if mine:
                    c = METHOD_COLOURS.get(m, "black")
                    a.plot([r[key] for r in mine], [r["gap_pct"] for r in mine], "o" if sim == "jsbsim" else "s",
                           color=c, mfc=c if sim == "jsbsim" else "none", ms=4, label=f"{m} {sim}")
        a.set_xlabel(label)
        a.grid(alpha=0.3)
    ax[0].set_ylabel("gap to nominal plan (%)")
    ax[0].legend(fontsize=7)
    fig.suptitle(f"{aircraft}: gap against each perturbation")
    return save_figure(fig, path)
