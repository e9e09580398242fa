"""Figures of the relaxation oscillation after the paper's 6, 7, 8, 10, 11, 12/13 and 14 (PNG, Agg).

    write_relaxation_figures(result, out_dir, tag="theta0") -> list of paths
"""
from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from planner.methods.transients import linear_fit
from planner.plan_cycles import mach_at, speed_at
from planner.theta import plan_tag

from .canvas import save_figure


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    return save_figure(fig, path, laid_out=True)


def _label(ax, xlabel: str, ylabel: str, title: str, legend: bool = True) -> None:
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    if legend:
        ax.legend(fontsize=8)


def fig_transitions(result, out: Path, tag: str) -> list[Path]:
    """Paper figures 6 and 7: cumulative range (km) and total cost (N) of the transitions B and D
    against energy (km), from the first table energy."""
    tr = result.transitions
    paths = []
    for name, ylabel, scale, fname in (("range", "range (km)", 1e-3, "fig06_transition_range"),
                                       ("cost", "cost (N)", 1.0, "fig07_transition_cost")):
        fig, ax = plt.subplots(figsize=(6, 4))
        for t, lab in ((tr.thrust, "D: increasing energy (thrust)"), (tr.coast, "B: decreasing energy (coast)")):
            e0 = t.energy_m[0]
            y = t.cumulative_at(name, t.energy_m) - t.cumulative_at(name, e0)
            ax.plot(t.energy_m / 1e3, np.where(t.feasible, y * scale, np.nan), label=lab)
        ax.set_xlabel("specific energy E (km)")
        ax.set_ylabel(f"cumulative {ylabel} from {tr.energy_range_m[0] / 1e3:.1f} km")
        ax.set_title(f"Energy transitions, {result.aircraft}, theta = {result.theta_N_per_s:.4g} N/s")
        ax.grid(True, alpha=0.3)
        ax.legend()
        paths.append(_save(fig, out / f"{fname}_{tag}.png"))
    return paths


def fig_transients(result, out: Path, tag: str) -> list[Path]:
    """Paper figures 8, 10 and 11 for the sweep nearest E = 10 km: altitude against R / R_f per
    final range, total cost (N) against R_f (km) with the fitted line, and the zero-range costs
    J_A(E) (N) over energy with their spline and fit sensitivity."""
    sweeps = result.transients.sweeps
    if not sweeps:
        return []
    sw = min(sweeps, key=lambda s: abs(s.energy_m - 10000.0))
    fig, ax = plt.subplots(figsize=(6, 4))
    for s in sw.solutions:
        if s.converged:
            ax.plot(s.range_m / s.final_range_m, s.altitude_m / 1e3, label=f"R_f = {s.final_range_m / 1e3:.0f} km")
    _label(ax, "normalised range R / R_f (-)", "altitude h (km)",
           f"Transient A at E = {sw.energy_m / 1e3:.2f} km ({result.aircraft})")
    paths = [_save(fig, out / f"fig08_transient_altitude_{tag}.png")]

    fig, ax = plt.subplots(figsize=(6, 4))
    r = np.array([s.final_range_m for s in sw.solutions])
    c = np.array([s.cost_N for s in sw.solutions])
    ax.plot(r / 1e3, c, "o", label="collocation (converged)")
    if sw.converged:
        rr = np.linspace(0, r.max(), 50)
        ax.plot(rr / 1e3, sw.intercept_N + sw.slope_N_per_m * rr, "-",
                label=f"LS fit {min(sw.fit_ranges_m) / 1e3:.0f}-{max(sw.fit_ranges_m) / 1e3:.0f} km: "
                      f"J0 = {sw.intercept_N:.1f} N, rms {sw.residual_N:.2f} N")
    _label(ax, "final range R_f (km)", "total transient cost (N)",
           f"Transient cost vs final range, E = {sw.energy_m / 1e3:.2f} km")
    paths.append(_save(fig, out / f"fig10_transient_cost_vs_range_{tag}.png"))

    fig, ax = plt.subplots(figsize=(6, 4))
    e = result.transients.energies_m
    ax.plot(e / 1e3, result.transients.intercepts_N, "o", label="zero-range intercept")
    ee = np.linspace(e.min(), e.max(), 200)
    ax.plot(ee / 1e3, result.transients.cost_N(ee), "-", label="shape-preserving spline (PCHIP)")
    ax.errorbar(e / 1e3, result.transients.intercepts_N, yerr=[s.sensitivity_N for s in sweeps], fmt="none",
                ecolor="gray", capsize=3, label="sensitivity to fit ranges")
    _label(ax, "specific energy E (km)", "zero-range transient cost J_A (N)",
           f"Transient costs, {result.aircraft}, theta = {result.theta_N_per_s:.4g} N/s")
    paths.append(_save(fig, out / f"fig11_transient_cost_vs_energy_{tag}.png"))
    return paths


def fig_cost_map(result, out: Path, tag: str) -> list[Path]:
    """Paper figure 12 (theta = 0) or 13: J(E1, dE) (N/km) against dE (km) for about ten E1,
    with the best cycle."""
    cm = result.cost_map
    if cm is None:
        return []
    fig, ax = plt.subplots(figsize=(6, 4))
    for i in range(0, len(cm.E1_m), max(1, len(cm.E1_m) // 10)):
        ax.plot(cm.dE_m / 1e3, cm.cost_N_per_m[i] * 1e3, label=f"E1 = {cm.E1_m[i] / 1e3:.1f} km")
    if result.feasible:
        ax.plot(result.dE_m / 1e3, result.cost_N_per_m * 1e3, "k*", ms=12, label="best")
    ax.set_xlabel("energy increase dE (km)")
    ax.set_ylabel("average cost J (N/km)")
    fin = cm.cost_N_per_m[np.isfinite(cm.cost_N_per_m)] * 1e3
    if fin.size:
        ax.set_ylim(np.min(fin) * 0.98, np.percentile(fin, 60))
    ax.set_title(f"Relaxation cost J(E1, dE), {result.aircraft}, theta = {result.theta_N_per_s:.4g} N/s")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    num = "12" if result.theta_N_per_s == 0 else "13"
    return [_save(fig, out / f"fig{num}_cost_map_{tag}.png")]


def _speed_axis(model, energy_m, altitude_m):
    """Mach where the model's atmosphere is at hand, else true airspeed (m/s)."""
    return speed_at(energy_m, altitude_m) if model is None else mach_at(model, energy_m, altitude_m)


def fig_best_cycle(result, out: Path, tag: str, model=None, command_altitudes=None) -> list[Path]:
    """Paper figure 14: the best cycle D-A-B-C in altitude against Mach (or airspeed without a
    model), over the loci of the command altitudes h_c0(E) (coast) and h_c1(E) (thrust)."""
    p = result.profile
    if p is None:
        return []
    fig, ax = plt.subplots(figsize=(6, 4))
    if command_altitudes is not None:
        e = np.linspace(result.E1_m, result.E1_m + result.dE_m, 100)
        for fn, name in ((command_altitudes.h_c0, "h_c0(E), coast"), (command_altitudes.h_c1, "h_c1(E), thrust")):
            h = np.asarray(fn(e), float)
            ax.plot(_speed_axis(model, e, h), h / 1e3, "k--", lw=0.8, alpha=0.6, label=name)
    for seg in p.segments:
        if seg.law == "command":
            E, h = np.array(seg.energy_table_m), np.array(seg.altitude_table_m)
        else:
            E, h = np.full(len(seg.range_table_m), seg.energy_m), np.array(seg.altitude_track_m)
        ax.plot(_speed_axis(model, E, h), h / 1e3, "-", lw=2, label=seg.label)
    ax.set_xlabel("airspeed V (m/s)" if model is None else "Mach (-)")
    ax.set_ylabel("altitude h (km)")
    ax.set_title(f"Best relaxation cycle, {result.aircraft}, theta = {result.theta_N_per_s:.4g} N/s\n"
                 f"E1 = {result.E1_m / 1e3:.2f} km, dE = {result.dE_m / 1e3:.2f} km, "
                 f"J = {result.cost_N_per_m * 1e3:.2f} N/km")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    return [_save(fig, out / f"fig14_best_cycle_{tag}.png")]


def write_relaxation_figures(result, out_dir, tag: str | None = None, model=None, command_altitudes=None) -> list[Path]:
    """All relaxation figures for one result; `model` (optional) gives Mach in figure 14."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tag = tag or plan_tag(result.aircraft, result.theta_N_per_s)
    paths = fig_transitions(result, out, tag) + fig_transients(result, out, tag) + fig_cost_map(result, out, tag)
    paths += fig_best_cycle(result, out, tag, model=model, command_altitudes=command_altitudes)
    return paths


__all__ = ["write_relaxation_figures", "linear_fit"]
