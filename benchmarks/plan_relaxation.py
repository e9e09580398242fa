"""Time planning one theta with relaxation (command altitudes + plan_relaxation); prints the median.

    .venv/bin/python benchmarks/plan_relaxation.py [--aircraft F4PM] [--theta 0] [--repeats 3]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from aircraft.registry import AIRCRAFT_NAMES, DEFAULT_AIRCRAFT, facts  # noqa: E402
from aircraft.tables import load_model  # noqa: E402
from planner.methods.command_altitudes import command_altitudes  # noqa: E402
from planner.methods.relaxation import plan_relaxation  # noqa: E402
from planner.theta import parse_theta  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--aircraft", default=DEFAULT_AIRCRAFT, choices=AIRCRAFT_NAMES)
    ap.add_argument("--theta", default="0")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    theta = parse_theta(a.theta)
    times = []
    for i in range(a.repeats):
        t0 = time.perf_counter()
        model = load_model(a.aircraft)          # fresh model and solvers each run: build time included
        cmd = command_altitudes(model, theta)
        res = plan_relaxation(model, theta, facts(a.aircraft).energy_range_m, cmd)
        times.append(time.perf_counter() - t0)
        j = res.to_json()
        print(f"run {i + 1}: {times[-1]:.1f} s  best E1 {j['best']['E1_m']} m dE {j['best']['dE_m']} m "
              f"cost {j['best']['cost_N_per_km']} N/km  solves {j['n_solves']} {j['solve_statuses']}", flush=True)
    print(f"median {statistics.median(times):.1f} s over {a.repeats} runs ({a.aircraft}, theta {theta:.4g} N/s)")


if __name__ == "__main__":
    main()
