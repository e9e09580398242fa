"""Averaging-oscillation sweep benchmark: plan_averaging(F4PM, theta = 0) at the default energy over the
default wavelengths, from scratch (chattering curve, NLP builds, solves) each time; prints the median of 3.

    .venv/bin/python benchmarks/averaging_sweep.py [F4PM|F4N] [--energy 6000]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from aircraft.tables import load_model  # noqa: E402
from planner.methods.averaging import plan_averaging  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("aircraft", nargs="?", default="F4PM")
    ap.add_argument("--energy", type=float, default=None, help="frozen energy, m (default: largest chattering gain)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--theta", type=float, default=0.0, help="theta, N/s (default 0)")
    a = ap.parse_args()
    model = load_model(a.aircraft)
    times, res = [], None
    for i in range(a.repeats):
        t0 = time.perf_counter()
        res = plan_averaging(model, a.theta, energy_m=a.energy)
        times.append(time.perf_counter() - t0)
        print(f"run {i + 1}: {times[-1]:.2f} s", flush=True)
    print(f"{model.name} E = {res.energy_m:.0f} m ({res.energy_choice}); c_ch {res.chattering_cost_N_per_m * 1e3:.3f}, "
          f"c_ss {res.steady_cost_N_per_m * 1e3:.3f} N/km")
    print(f"{'R_f km':>7} {'N':>4} {'status':<22} {'it':>4} {'t s':>6} {'J N/km':>8} {'H N/km':>8} {'spread%':>8} "
          f"{'(H-J)/J':>8} {'near c0':>7} {'near c1':>7} {'tau viol%':>9}  structure")
    for w in res.wavelengths:
        print(f"{w.wavelength_m / 1e3:7.0f} {w.n_intervals:4d} {w.status[:22]:<22} {w.iterations:4d} "
              f"{w.solve_time_s:6.2f} "
              f"{w.cost_N_per_km:8.3f} {w.hamiltonian_N_per_km:8.3f} {w.hamiltonian.spread_pct:8.2f} "
              f"{w.free_wavelength_gap:+8.4f} {w.share_near_h_c0:7.3f} {w.share_near_h_c1:7.3f} "
              f"{w.hamiltonian.tau_violation_pct:9.4f}  {w.structure} ({len(w.attempts)} solve(s))")
    print(res.free_wavelength()["note"])
    print(f"median of {len(times)}: {statistics.median(times):.2f} s (limit 60 s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
