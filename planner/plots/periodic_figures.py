"""Figures of the exact periodic optimum (docs/design.md §5.5; matplotlib Agg, PNG):

- the cycle in (Mach, altitude) over the zeroth-order relaxation cycle of the paper's figure 14,
  the command-altitude loci, lines of constant energy and the steady-state point;
- J against the period (the sweep and the free-period optimum) with the steady-state, chattering,
  global-relaxed-bound and relaxation costs as lines;
- thrust fraction, flight-path angle, specific energy and altitude against range over one period.

Thrust arcs (tau above `planner.ocp.switching.THRUST_SPLIT`) are drawn red, coast arcs blue, on every figure.
Where no cycle beats steady flight the best non-steady cycle is drawn, and the titles say so.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import matplotlib.ticker
import numpy as np

from planner.methods.level_eval import envelope_mask
from planner.ocp.switching import THRUST_SPLIT
from planner.plan_cycles import mach_at, reference_costs_N_per_m, relaxation_cycle_points, thrust_arcs

from .canvas import kg_axis, save_figure

THRUST_COLOUR, COAST_COLOUR = "tab:red", "tab:blue"
ENERGY_LINES_M = 1000.0       # spacing of the constant-energy lines on the (Mach, altitude) chart


def _title(plan, what: str) -> str:
    per = plan.periodic
    head = "periodic optimum" if per.beats_steady else "best non-steady cycle (steady flight is the optimum)"
    return f"{plan.aircraft}: {head}, {what}\nθ = {plan.theta_N_per_s:.3g} N/s"


def _plot_arcs(ax, x, y, sol, lw=2.2, labels=True):
    """x, y drawn arc by arc (thrust red, coast blue); each run is joined to the next point so the
    curve stays closed."""
    _, runs = thrust_arcs(sol)
    seen = set()
    for a, b, th in runs:
        stop = min(b + 1, len(x))
        lab = None
        if labels and th not in seen:
            lab = f"periodic: thrust (τ > {THRUST_SPLIT})" if th else f"periodic: coast (τ ≤ {THRUST_SPLIT})"
            seen.add(th)
        ax.plot(x[a:stop], y[a:stop], "-", color=THRUST_COLOUR if th else COAST_COLOUR, lw=lw, label=lab)


def _energy_lines(ax, model, e_lo: float, e_hi: float) -> None:
    lo, hi = model.altitude_range_m
    for ee in np.arange(np.floor(e_lo / ENERGY_LINES_M), np.ceil(e_hi / ENERGY_LINES_M) + 1) * ENERGY_LINES_M:
        h = np.linspace(lo, min(hi, ee - 1.0), 200)
        ok, mach, _ = envelope_mask(model, ee, h)
        if np.any(ok):
            ax.plot(mach[ok], h[ok] / 1e3, "-", color="0.8", lw=0.7, zorder=0)
            (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
            inside = np.flatnonzero(ok & (mach >= x0) & (mach <= x1) & (h / 1e3 >= y0) & (h / 1e3 <= y1))
            if inside.size:   # the label where the line leaves the plot at its top
                j = inside[-1]
                ax.annotate(f"E {ee / 1e3:.0f} km", (mach[j], h[j] / 1e3), fontsize=7, color="0.45",
                            xytext=(2, -8), textcoords="offset points")


def _zoom_to_data(ax, pad: float = 0.12) -> None:
    """Axis limits fixed to what is drawn so far plus `pad` of its span on each side (the
    constant-energy lines drawn after it are clipped, not zoomed out to)."""
    xs, ys = [], []
    for line in ax.get_lines():
        x, y = (np.asarray(a, float) for a in line.get_data())
        ok = np.isfinite(x) & np.isfinite(y)
        xs.append(x[ok])
        ys.append(y[ok])
    x, y = np.concatenate(xs), np.concatenate(ys)
    dx, dy = max(np.ptp(x), 0.02), max(np.ptp(y), 0.2)
    ax.set_xlim(x.min() - pad * dx, x.max() + pad * dx)
    ax.set_ylim(y.min() - pad * dy, y.max() + pad * dy)
    ax.autoscale(False)


def figure_cycle(plan, model, path) -> Path:
    """The periodic cycle in (Mach, altitude km) over the zeroth-order relaxation cycle (paper
    figure 14: its segments dashed), the command altitudes h_c0(E), h_c1(E) over the cycle's
    energies and the steady-state point; the cycle's start (R = 0) and direction marked."""
    sol, rel = plan.periodic.best, plan.relaxation
    fig, ax = plt.subplots(figsize=(8, 5.8))
    e = sol.energy_m
    e_lo, e_hi = float(e.min()), float(e.max())
    if rel is not None and rel.feasible:
        e_lo, e_hi = min(e_lo, rel.E1_m), max(e_hi, rel.E1_m + rel.dE_m)
    ee = np.linspace(e_lo, e_hi, 100)
    for fn, name, col in ((plan.command.h_c0, "h_c0(E): coast", COAST_COLOUR),
                          (plan.command.h_c1, "h_c1(E): thrust", THRUST_COLOUR)):
        h = np.asarray(fn(ee), float)
        ax.plot(mach_at(model, ee, h), h / 1e3, ":", color=col, lw=1.0, alpha=0.8, label=name)
    for k, (_, mach, h) in enumerate(relaxation_cycle_points(plan, model)):
        ax.plot(mach, h / 1e3, "--", color="0.3", lw=1.2,
                label=f"relaxation, zeroth order ({rel.cost_N_per_m * 1e3:.2f} N/km)" if k == 0 else None)
    _plot_arcs(ax, sol.mach, sol.altitude_m / 1e3, sol)
    start = "the switch onto thrust" if len(sol.phase_labels) > 1 else "γ = 0"
    ax.plot(sol.mach[0], sol.altitude_m[0] / 1e3, "ko", ms=5, label=f"R = 0 ({start})")
    i = len(sol.mach) // 8
    ax.annotate("", xy=(sol.mach[i + 1], sol.altitude_m[i + 1] / 1e3), xytext=(sol.mach[i], sol.altitude_m[i] / 1e3),
                arrowprops={"arrowstyle": "->", "color": "k", "lw": 1.5})
    ss = plan.steady.best
    if ss is not None:
        ax.plot(ss.mach, ss.altitude_m / 1e3, "s", color="tab:orange", ms=9, mec="k",
                label=f"steady state ({ss.cost_N_per_km:.2f} N/km)")
    _zoom_to_data(ax)
    _energy_lines(ax, model, e_lo - ENERGY_LINES_M, e_hi + ENERGY_LINES_M)
    ax.set_xlabel("Mach (-)")
    ax.set_ylabel("altitude h (km)")
    ax.set_title(_title(plan, f"J = {sol.cost_N_per_m * 1e3:.2f} N/km, period {sol.period_m / 1e3:.1f} km, "
                              f"{sol.structure}"), fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))   # beside: the chart is full
    return save_figure(fig, Path(path))


def figure_cost_vs_period(plan, path) -> Path:
    """J (N/km) against the period P (km, log axis): the fixed-period sweep (filled where the
    minimum principle passed), the free-period optimum, and the steady-state, chattering,
    global-bound and zeroth-order relaxation costs as horizontal lines."""
    per = plan.periodic
    fig, ax = plt.subplots(figsize=(8, 5))
    ok = [w for w in per.sweep if w.converged]
    if ok:
        p = np.array([w.period_m for w in ok]) / 1e3
        J = np.array([w.cost_N_per_m for w in ok]) * 1e3
        ax.semilogx(p, J, "-", color="k", lw=1.2, label="J(P), fixed period")
        mp = np.array([w.minimum_principle_ok for w in ok])
        ax.semilogx(p[mp], J[mp], "o", color="k", ms=6, label="minimum principle passed")
        ax.semilogx(p[~mp], J[~mp], "o", mfc="white", mec="k", ms=6, label="minimum principle not passed")
    for i, w in enumerate(x for x in per.sweep if not x.converged):
        ax.axvline(w.period_m / 1e3, color="tab:red", lw=0.6, alpha=0.6, label="not converged" if i == 0 else None)
    b = per.best
    ax.semilogx([b.period_m / 1e3], [b.cost_N_per_m * 1e3], "*", color="tab:purple", ms=15, mec="k",
                label=f"free period: {b.period_m / 1e3:.1f} km, {b.cost_N_per_m * 1e3:.3f} N/km")
    styles = {"steady state": ("tab:orange", "-"), "chattering (at its energy)": ("tab:green", "--"),
              "global relaxed bound": ("tab:olive", ":"), "relaxation, zeroth order": ("0.4", "-.")}
    for name, c in reference_costs_N_per_m(plan).items():
        col, ls = styles[name]
        ax.axhline(c * 1e3, color=col, ls=ls, lw=1.2, label=f"{name}: {c * 1e3:.3f} N/km")
    ticks = sorted({round(w.period_m / 1e3) for w in per.sweep} | {round(b.period_m / 1e3)})
    if ticks:   # plain numbers at the swept periods, not powers of ten
        ax.set_xticks(ticks)
        ax.xaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xlabel("period P (km)")
    ax.set_ylabel("average cost J (N/km)")
    kg_axis(ax)
    ax.set_title(_title(plan, "cost against period"), fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2)
    return save_figure(fig, Path(path))


def figure_along_range(plan, path) -> Path:
    """Thrust fraction tau (-), flight-path angle gamma (deg), specific energy E (km) and altitude
    h (km) against range (km) over one period, thrust arcs shaded."""
    sol = plan.periodic.best
    r = np.asarray(sol.range_m) / 1e3
    fig, axes = plt.subplots(4, 1, figsize=(8, 8.5), sharex=True)
    series = ((sol.thrust_fraction, "thrust fraction τ (-)"), (np.degrees(sol.gamma_rad), "flight-path angle γ (deg)"),
              (sol.energy_m / 1e3, "specific energy E (km)"), (sol.altitude_m / 1e3, "altitude h (km)"))
    _, runs = thrust_arcs(sol)
    for k, (ax, (y, label)) in enumerate(zip(axes, series, strict=True)):
        for a, b, th in runs:
            if th:
                ax.axvspan(r[a], r[min(b, len(r) - 1)], color=THRUST_COLOUR, alpha=0.08, lw=0,
                           label="thrust arc" if k == 0 and a == next(x for x, _, t in runs if t) else None)
        _plot_arcs(ax, r, np.asarray(y), sol, lw=1.6, labels=k == 0)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].set_ylim(-0.05, 1.05)
    axes[1].axhline(0.0, color="k", lw=0.6)
    axes[0].legend(fontsize=7, loc="center right")
    axes[-1].set_xlabel("range R over one period (km)")
    axes[0].set_title(_title(plan, f"one period ({sol.period_m / 1e3:.1f} km, {sol.structure}, "
                                   f"J = {sol.cost_N_per_m * 1e3:.3f} N/km)"), fontsize=9)
    return save_figure(fig, Path(path))


def periodic_figures(plan, model, out_dir, prefix: str = "periodic") -> list[Path]:
    """The three figures under `out_dir` ({prefix}_cycle.png, _cost_vs_period.png, _along_range.png);
    none where the plan has no periodic result or every start collapsed to steady flight."""
    per = plan.periodic
    if per is None or per.best is None:
        return []
    d = Path(out_dir)
    return [figure_cycle(plan, model, d / f"{prefix}_cycle.png"),
            figure_cost_vs_period(plan, d / f"{prefix}_cost_vs_period.png"),
            figure_along_range(plan, d / f"{prefix}_along_range.png")]
