"""Figures of the averaging oscillations after the paper's figures 2, 3 and 4 (matplotlib Agg, PNG).

- altitude against normalised range R / R_f for several wavelengths, with h_c0 and h_c1 (fig. 2);
- flight-path angle against normalised range (fig. 3);
- average cost J and Hamiltonian H against wavelength, with the chattering and steady-state
  costs c_ch(E), c_ss(E) (fig. 4).
"""
from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from planner.methods.averaging import AveragingResult

from .canvas import kg_axis, save_figure


def _title(res: AveragingResult, what: str) -> str:
    return (f"{res.aircraft}: averaging oscillations, {what} "
            f"(E = {res.energy_m / 1e3:.2f} km, θ = {res.theta_N_per_s:.3g} N/s)")


def _colours(n):
    cmap = plt.get_cmap("viridis")
    return [cmap(i / max(n - 1, 1)) for i in range(n)]


def _against_normalised_range(res: AveragingResult, path, value, ylabel: str, what: str, refs) -> Path:
    """One curve per converged wavelength of `value(solution)` against R / R_f (figures 2, 3).

    `refs`: (y, colour, style, label) reference lines."""
    ok = res.converged()
    fig, ax = plt.subplots(figsize=(7.5, 5))
    for w, col in zip(ok, _colours(len(ok)), strict=True):
        s = w.solution
        ax.plot(s.range_m / s.final_range_m, value(s), color=col, lw=1.3, label=f"{w.wavelength_m / 1e3:.0f} km")
    for y, col, ls, label in refs:
        ax.axhline(y, color=col, ls=ls, lw=0.9 if label else 0.6, label=label)
    ax.set_xlabel("normalised range R / R_f (-)")
    ax.set_ylabel(ylabel)
    ax.set_title(_title(res, what), fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(title="wavelength R_f", fontsize=7, ncol=2)
    return save_figure(fig, Path(path))


def figure_altitude(res: AveragingResult, path) -> Path:
    """Paper figure 2: altitude (km) against R / R_f per wavelength, with h_c0 and h_c1."""
    return _against_normalised_range(
        res, path, lambda s: s.altitude_m / 1e3, "altitude (km)", "altitude",
        [(res.h_c0_m / 1e3, "tab:blue", "--", "h_c0 (coast, A)"),
         (res.h_c1_m / 1e3, "tab:red", "--", "h_c1 (thrust, B)")])


def figure_flight_path_angle(res: AveragingResult, path) -> Path:
    """Paper figure 3: flight-path angle (deg) against R / R_f per wavelength."""
    return _against_normalised_range(res, path, lambda s: np.degrees(s.gamma_rad), "flight-path angle γ (deg)",
                                     "flight-path angle", [(0.0, "k", "-", None)])


def figure_cost(res: AveragingResult, path) -> Path:
    """Paper figure 4: average cost J and mean Hamiltonian H (N/km) against wavelength R_f (km,
    log axis), with c_ch(E) and c_ss(E); J should fall toward c_ch and meet H (the
    free-wavelength condition H = J) as R_f grows."""
    ok = res.converged()
    r = np.array([w.wavelength_m for w in ok]) / 1e3
    J = np.array([w.cost_N_per_km for w in ok])
    H = np.array([w.hamiltonian_N_per_km for w in ok])
    fig, ax = plt.subplots(figsize=(7.5, 5))
    ax.semilogx(r, J, "o-", color="k", label="average cost J")
    ax.semilogx(r, H, "s--", color="tab:purple", label="Hamiltonian H (mean, from multipliers)")
    ax.axhline(res.chattering_cost_N_per_m * 1e3, color="tab:green", ls=":", label="chattering c_ch(E)")
    ax.axhline(res.steady_cost_N_per_m * 1e3, color="tab:orange", ls=":", label="steady state c_ss(E)")
    failed = [w.wavelength_m / 1e3 for w in res.wavelengths if not w.converged]
    for i, f in enumerate(failed):
        ax.axvline(f, color="tab:red", lw=0.6, alpha=0.6, label="not converged" if i == 0 else None)
    ax.set_xlabel("wavelength R_f (km)")
    ax.set_ylabel("cost (N/km)")
    kg_axis(ax)
    ax.set_title(_title(res, "cost and Hamiltonian"), fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return save_figure(fig, Path(path))


def figure_hamiltonian(res: AveragingResult, path) -> Path:
    """The optimality checks along each solution: H against its mean (constant on an optimal arc)
    and the switching function (least H on thrust minus least H on coast: < 0 where the solution
    thrusts, zero at its switches), both from the collocation multipliers."""
    ok = res.converged()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7.5, 6.5), sharex=True)
    for w, col in zip(ok, _colours(len(ok)), strict=True):
        H = w.hamiltonian
        s = H.range_m / w.wavelength_m
        a1.plot(s, (H.value_N_per_m / H.mean_N_per_m - 1.0) * 100.0, color=col, lw=1.1,
                label=f"{w.wavelength_m / 1e3:.0f} km ({H.spread_pct:.2f} %)")
        a2.plot(s, H.switching_N_per_m * 1e3, color=col, lw=1.1)
        for r in w.solution.switch_ranges_m:
            a2.axvline(r / w.wavelength_m, color=col, lw=0.5, ls=":")
    a1.axhspan(-0.5, 0.5, color="tab:green", alpha=0.08, label="±0.5 % (1 % spread)")
    a1.set_ylabel("H / mean(H) − 1 (%)")
    a1.legend(title="R_f (spread)", fontsize=7, ncol=2)
    a1.grid(alpha=0.3)
    a2.axhline(0.0, color="k", lw=0.8)
    a2.set_ylabel("switching function (N/km)\n< 0: thrust minimises H")
    a2.set_xlabel("normalised range R / R_f (-); dotted: phase boundaries (throttle switches)")
    a2.grid(alpha=0.3)
    a1.set_title(_title(res, "Hamiltonian and switching function along the solutions"), fontsize=9)
    return save_figure(fig, Path(path))


def averaging_figures(res: AveragingResult, out_dir, prefix: str = "averaging") -> dict[str, Path]:
    """The four figures under out_dir: {prefix}_altitude.png, _gamma.png, _cost.png, _hamiltonian.png."""
    d = Path(out_dir)
    return {"altitude": figure_altitude(res, d / f"{prefix}_altitude.png"),
            "flight_path_angle": figure_flight_path_angle(res, d / f"{prefix}_gamma.png"),
            "cost": figure_cost(res, d / f"{prefix}_cost.png"),
            "hamiltonian": figure_hamiltonian(res, d / f"{prefix}_hamiltonian.png")}
