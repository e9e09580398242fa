"""Time planning the periodic method for one (aircraft, theta), all starts; prints the median.

The plan's other methods (steady, chattering, relaxation, averaging: the starts come from them)
are computed once, outside the clock; each timed run builds a fresh PeriodicSolver (NLP build
time included) and runs every start, the checks and the period sweep.

    .venv/bin/python benchmarks/plan_periodic.py [--aircraft F4PM] [--theta 0] [--repeats 3] [--quick]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from aircraft.registry import AIRCRAFT_NAMES, DEFAULT_AIRCRAFT  # noqa: E402
from aircraft.tables import load_model  # noqa: E402
from planner import periodic  # noqa: E402
from planner.plan import compute_plan  # noqa: E402
from planner.theta import parse_theta  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--aircraft", default=DEFAULT_AIRCRAFT, choices=AIRCRAFT_NAMES)
    ap.add_argument("--theta", default="0")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="the quick preset (steady start, 2 periods, no mesh check)")
    a = ap.parse_args()
    theta = parse_theta(a.theta)
    model = load_model(a.aircraft)
    plan = compute_plan(model, theta, methods=("relaxation", "averaging"), quick=True)
    times = []
    for i in range(a.repeats):
        t0 = time.perf_counter()
        res = periodic.plan_periodic(
            model, theta, plan.energy_range_m, plan.steady.best, plan.relaxation, plan.averaging, plan.command,
            periods_m=periodic.QUICK_PERIODS_M if a.quick else periodic.DEFAULT_PERIODS_M,
            start_classes=periodic.QUICK_START_CLASSES if a.quick else periodic.START_CLASSES,
            mesh_check_on=not a.quick)
        times.append(time.perf_counter() - t0)
        b = res.to_json()["best"]
        print(f"run {i + 1}: {times[-1]:.1f} s  beats steady {res.beats_steady}  cost {b['cost_N_per_km']:.4f} N/km  "
              f"period {b['period_m']} m  starts " + ", ".join(
                  f"{s.start} {s.cost_N_per_m * 1e3:.4f}" for s in res.starts), flush=True)
    print(f"median {statistics.median(times):.1f} s over {a.repeats} runs ({a.aircraft}, theta {theta:.4g} N/s"
          f"{', quick' if a.quick else ''})")


if __name__ == "__main__":
    main()
