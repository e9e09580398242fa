"""Planner figures (matplotlib, Agg, PNG): hodograph (paper fig. 1), cost against energy, and
command altitudes on the altitude-Mach chart with lines of constant energy (paper fig. 5).

Axes show the planner's SI quantities in reading units: energies and altitudes in km, costs in
N/km with a kg/km axis beside them (N/km / g0), energy rates r = dE/dR in m/km. Every file is
written under a temporary name and renamed, so a reader never sees half a PNG.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from planner.methods.hodograph import ChatteringCurve, hodograph
from planner.methods.level_eval import envelope_mask
from planner.methods.steady_state import SteadyStateCurve

from .canvas import kg_axis, save_figure


def figure_hodograph(model, energy_m: float, theta_N_per_s: float, path, title: str = "") -> Path:
    """Hodograph at one energy E (m), theta (N/s) (paper fig. 1): one curve over tau for every
    second grid altitude, the lower hull, A, B, the chattering point D (here D is the paper's
    label for the hull value at r = 0, not the thrust segment) and the steady state SS."""
    hg = hodograph(model, energy_m, theta_N_per_s)
    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    cmap = plt.get_cmap("viridis")
    hs = hg.altitude_m
    rows = [i for i in range(len(hs)) if np.any(np.isfinite(hg.energy_rate_m_per_m[i]))]
    for i in rows[::2]:
        col = cmap((hs[i] - hs[rows[0]]) / max(hs[rows[-1]] - hs[rows[0]], 1.0))
        ax.plot(hg.energy_rate_m_per_m[i] * 1e3, hg.cost_N_per_m[i] * 1e3, "-", color=col, lw=0.7, alpha=0.8)
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(hs[rows[0]] / 1e3, hs[rows[-1]] / 1e3)) if rows else None
    if sm is not None:
        fig.colorbar(sm, ax=ax, label="altitude (km)", pad=0.12)
    ax.plot(hg.hull_energy_rate * 1e3, hg.hull_cost_N_per_m * 1e3, "k-", lw=1.8, label="lower convex hull")
    ch, ss = hg.chattering, hg.steady
    if ss.feasible:
        ax.plot([0], [ss.cost_N_per_km], "s", color="tab:orange", ms=8,
                label=f"steady state {ss.cost_N_per_km:.2f} N/km")
    if ch.feasible and not ch.convex:
        for p, lab, mk in ((ch.coast, "A coast", "o"), (ch.thrust, "B thrust", "^")):
            ax.plot([p.energy_rate_m_per_m * 1e3], [p.cost_N_per_m * 1e3], mk, color="tab:red", ms=9,
                    label=f"{lab}: h {p.altitude_m / 1e3:.2f} km, M {p.mach:.3f}, tau {p.thrust_fraction:.2f}")
        ax.plot([ch.coast.energy_rate_m_per_m * 1e3, ch.thrust.energy_rate_m_per_m * 1e3],
                [ch.coast.cost_N_per_m * 1e3, ch.thrust.cost_N_per_m * 1e3], "r--", lw=1)
        ax.plot([0], [ch.cost_N_per_km], "D", color="tab:red", ms=7, label=f"D chattering {ch.cost_N_per_km:.2f} N/km")
    ax.axvline(0, color="gray", lw=0.6)
    ax.set_xlabel("energy rate dE/dR (m/km)")
    ax.set_ylabel("cost (F + theta)/V (N/km)")
    kg_axis(ax)
    ax.set_title(title or f"{getattr(model, 'name', '')} hodograph at E = {energy_m / 1e3:.2f} km, "
                 f"theta = {theta_N_per_s:.3g} N/s")
    ax.legend(fontsize=8, loc="upper left")
    ax.grid(alpha=0.3)
    return save_figure(fig, path)


def figure_costs(steady: SteadyStateCurve, chatter: ChatteringCurve, path, title: str = "") -> Path:
    """c_ss(E) and c_ch(E) (N/km) against energy (km), with both best energies and the energies
    without level flight."""
    fig, ax = plt.subplots(figsize=(7.5, 5))
    e = steady.energy_m / 1e3
    ax.plot(e, steady.cost_N_per_m * 1e3, "-", color="tab:orange", label="steady state")
    ax.plot(chatter.array("energy_m") / 1e3, chatter.array("cost_N_per_m") * 1e3, "-", color="tab:blue",
            label="chattering (hull at r = 0)")
    if steady.best:
        ax.plot([steady.best.energy_m / 1e3], [steady.best.cost_N_per_km], "o", color="tab:orange",
                label=f"best SS {steady.best.cost_N_per_km:.2f} N/km at {steady.best.energy_m / 1e3:.2f} km")
    if chatter.best:
        ax.plot([chatter.best.energy_m / 1e3], [chatter.best.cost_N_per_km], "o", color="tab:blue",
                label=f"best chattering {chatter.best.cost_N_per_km:.2f} N/km at {chatter.best.energy_m / 1e3:.2f} km")
    infeas = ~steady.feasible
    if np.any(infeas):
        ax.plot(e[infeas], np.zeros(infeas.sum()), "x", color="k", label="no level flight")
    ax.set_xlabel("specific energy E (km)")
    ax.set_ylabel("cost (N/km)")
    kg_axis(ax)
    ax.set_title(title or f"cost against energy, theta = {steady.theta_N_per_s:.3g} N/s")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return save_figure(fig, path)


def figure_command_altitudes(model, steady: SteadyStateCurve, chatter: ChatteringCurve, path,
                             n_energy_lines: int = 12, title: str = "") -> Path:
    """Altitude against Mach: constant-energy lines, h_c0 (coast), h_c1 (thrust), steady state."""
    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    e = steady.energy_m
    lo, hi = model.altitude_range_m
    for ee in np.linspace(e[0], e[-1], n_energy_lines):
        h = np.linspace(lo, min(hi, ee - 1.0), 300)
        ok, mach, _ = envelope_mask(model, ee, h)
        if np.any(ok):
            ax.plot(mach[ok], h[ok] / 1e3, "-", color="0.75", lw=0.8)
            j = np.flatnonzero(ok)[-1]
            ax.annotate(f"{ee / 1e3:.0f}", (mach[j], h[j] / 1e3), fontsize=7, color="0.4")
    f = np.array([p.feasible and not p.convex for p in chatter.points])
    ax.plot(chatter.side("coast", "mach")[f], chatter.side("coast", "altitude_m")[f] / 1e3, "-", color="tab:blue",
            lw=2, label="h_c0: coast (A)")
    ax.plot(chatter.side("thrust", "mach")[f], chatter.side("thrust", "altitude_m")[f] / 1e3, "-", color="tab:red",
            lw=2, label="h_c1: thrust (B)")
    ax.plot(steady.array("mach"), steady.array("altitude_m") / 1e3, "--", color="tab:orange", label="steady state")
    cv = np.array([p.feasible and p.convex for p in chatter.points])
    if np.any(cv):
        ax.plot(chatter.side("coast", "mach")[cv], chatter.side("coast", "altitude_m")[cv] / 1e3, "o",
                color="tab:purple", ms=3, label="convex: A = B")
    ax.set_xlabel("Mach number")
    ax.set_ylabel("altitude (km)")
    ax.set_title(title or f"command altitudes, theta = {steady.theta_N_per_s:.3g} N/s (grey: constant E, km)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return save_figure(fig, path)


def write_figures(folder, model, steady: SteadyStateCurve, chatter: ChatteringCurve,
                  hodograph_energy_m: float | None = None, prefix: str = "") -> list[Path]:
    """The three planner figures under `folder`; the hodograph at `hodograph_energy_m` (m), by
    default the best chattering energy (else the best steady one, else the middle energy)."""
    folder = Path(folder)
    if hodograph_energy_m is None:
        best = chatter.best or steady.best
        hodograph_energy_m = best.energy_m if best else float(steady.energy_m[len(steady.energy_m) // 2])
    return [
        figure_hodograph(model, hodograph_energy_m, steady.theta_N_per_s, folder / f"{prefix}hodograph.png"),
        figure_costs(steady, chatter, folder / f"{prefix}cost_vs_energy.png"),
        figure_command_altitudes(model, steady, chatter, folder / f"{prefix}command_altitudes.png"),
    ]


