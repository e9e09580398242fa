"""Figures of flights: planned against flown altitude and thrust, and costs on the energy axis."""
from __future__ import annotations

import threading
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import LineCollection

from aircraft.units import G0_M_PER_S2
from planner.plots.canvas import save_figure

# planned_vs_flown's margins (figure fractions): its labels are fixed strings and its ticks short
# numbers, so fixed margins hold them, and the figure skips the two layout passes (tight_layout
# and the crop, a full draw each: about half of the figure's time)
FLIGHT_FIGURE_MARGINS = dict(left=0.08, right=0.985, bottom=0.065, top=0.935, hspace=0.1)


class _FlightFigure:
    """planned_vs_flown's figure, built once per thread and redrawn for every flight: its three
    panels with their ticks and legends are built once, and each flight only sets the data, the
    limits and the title (building them is about half of a fresh figure's time). A flight gets
    the PNG a figure built for it alone gives (`tests/test_flight_figures.py`)."""

    def __init__(self) -> None:
        fig, ax = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
        self.fig, self.ax = fig, ax
        self.lines = [ax[0].plot([], [], color="tab:orange", lw=1.2, label="planned (command)")[0],
                      ax[0].plot([], [], color="tab:blue", lw=0.9, label="flown")[0],
                      ax[1].plot([], [], color="tab:orange", lw=1.2, label="commanded")[0],
                      ax[1].plot([], [], color="tab:blue", lw=0.9, label="produced")[0],
                      ax[2].plot([], [], color="tab:green", lw=1.0)[0]]
        ax[0].set_ylabel("altitude (km)")
        ax[0].legend(loc="best", fontsize=8)
        ax[1].set_ylabel("thrust fraction (-)")
        ax[1].set_ylim(-0.05, 1.05)
        ax[1].legend(loc="best", fontsize=8)
        ax[2].set_ylabel("energy (km)")
        ax[2].set_xlabel("range (km)")
        # one collection per panel, not a line per switch (a relaxation flight has dozens)
        self.switches = [a.add_collection(LineCollection([], colors="0.85", linewidths=0.6, zorder=0,
                                                         transform=a.get_xaxis_transform()), autolim=False)
                         for a in ax]
        fig.subplots_adjust(**FLIGHT_FIGURE_MARGINS)

    def draw(self, path: Path, range_km, series: list, switches_km: list[float], title: str) -> Path:
        """The PNG at `path` of the five curves `series` (against `range_km`), the switches and the title."""
        for line, y in zip(self.lines, series, strict=True):
            line.set_data(range_km, y)
        for c in self.switches:
            c.set_segments([[(x, 0.0), (x, 1.0)] for x in switches_km])
        for a in self.ax:
            a.relim()
            a.autoscale_view()
        self.fig.suptitle(title)
        return save_figure(self.fig, path, laid_out=True, close=False)


# this thread's planned_vs_flown figure (`figure`), built on first use: one per thread, so that a
# Dask worker given more than one thread (README: `--nthreads 1`) never draws two flights on one
_LOCAL = threading.local()


def planned_vs_flown(path: Path, profile, res, meas, status: str | None = None) -> Path:
    """Planned against flown altitude (km), thrust fraction and energy (km) over range (km);
    the title gives `status` (the measured flight's, `status.flight_status`; default the
    runner's) and the gap of the corrected cost."""
    h = res.history
    if not hasattr(_LOCAL, "figure"):
        _LOCAL.figure = _FlightFigure()
    gap = f", corrected gap {meas.gap_pct:+.2f} %, lag {meas.lag_share_pp:+.2f} pp" if meas is not None else ""
    title = (f"{profile.aircraft} {profile.method} on {res.simulator}, theta "
             f"{profile.theta_N_per_s:.2f} N/s: {status or res.status}{gap}")
    series = [h["altitude_cmd_m"] / 1e3, h["altitude_m"] / 1e3, h["thrust_fraction_cmd"], h["thrust_fraction"],
              h["energy_m"] / 1e3]
    return _LOCAL.figure.draw(path, h["range_m"] / 1e3, series, [s.range_m / 1e3 for s in res.switches], title)


def cost_vs_energy_with_flights(path: Path, plan_doc: dict, rows: list[dict], energies: dict) -> Path:
    """After the paper's figures 15/16: planned costs against energy, simulated points on them.

    `energies` maps (method, label) to the energy (m) the flown profile is drawn at (relaxation:
    the mean of E1 and E2; its span is drawn as a bar).
    """
    ss = plan_doc["steady_state"]["curve"]
    ch = plan_doc["chattering"]["curve"]
    fig, ax = plt.subplots(figsize=(9, 5.5))
    e = np.array([p["energy_m"] for p in ss]) / 1e3
    c = np.array([np.nan if p["cost_N_per_km"] is None else p["cost_N_per_km"] for p in ss])
    cc = np.array([np.nan if p["cost_N_per_km"] is None else p["cost_N_per_km"] for p in ch])
    ax.plot(e, c, "k-", label="steady state (plan)")
    ax.plot(e, cc, "k--", label="chattering bound (plan)")
    marks = {"jsbsim": ("o", "tab:blue"), "pointmass": ("s", "tab:orange")}
    seen = set()
    for r in rows:
        key = (r["method"], r["label"])
        if key not in energies or r.get("cost_sim_N_per_km") is None:
            continue
        E, span = energies[key]
        m, col = marks[r["sim"]]
        lab = f"{r['sim']} flights (headline: tank drain)"
        ax.plot([E / 1e3], [r["cost_sim_N_per_km"]], m, color=col, ms=7, mfc="none",
                label=None if lab in seen else lab)
        seen.add(lab)
        if span:
            ax.plot([span[0] / 1e3, span[1] / 1e3], [r["cost_sim_N_per_km"]] * 2, "-", color=col, lw=0.8)
        if r["sim"] == "jsbsim":
            ax.plot([E / 1e3], [r["cost_pred_N_per_km"]], "x", color="tab:red", ms=8,
                    label=None if "pred" in seen else "predicted (zeroth order)")
            seen.add("pred")
            if r.get("cost_sim_corrected_N_per_km") is not None:
                # the headline corrected for the flight's net energy change (k dE)
                ax.plot([E / 1e3], [r["cost_sim_corrected_N_per_km"]], "^", color="tab:green", ms=7,
                        mfc="none", label=None if "corr" in seen else "jsbsim flights, energy-corrected")
                seen.add("corr")
            status = "" if r.get("status") == "ok" else f" ({r.get('status')})"   # a non-ok point is not a result
            ax.annotate(f"{r['method']}{status}", (E / 1e3, r["cost_sim_N_per_km"]), fontsize=7,
                        xytext=(4, 4), textcoords="offset points")
    ax.set_xlabel("specific energy E (km)")
    ax.set_ylabel("average cost (N/km)")
    sec = ax.secondary_yaxis("right", functions=(lambda x: x / G0_M_PER_S2, lambda x: x * G0_M_PER_S2))
    sec.set_ylabel("average cost (kg/km)")
    ax.set_title(f"{plan_doc['aircraft']}, theta = {plan_doc['theta_N_per_s']:.2f} N/s "
                 f"({plan_doc['theta_kg_per_s']:.2f} kg/s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path, laid_out=True)
