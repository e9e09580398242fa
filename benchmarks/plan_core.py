"""Steady-state and chattering curves at theta = 0 over 6-17 km: median of repeated runs.

    .venv/bin/python benchmarks/plan_core.py [--repeats 3]
Target: both curves <= 10 s.
"""
import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from aircraft.registry import AIRCRAFT_NAMES  # noqa: E402
from aircraft.tables import load_model  # noqa: E402
from planner.methods.hodograph import chattering_curve  # noqa: E402
from planner.methods.steady_state import steady_state_curve  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    for name in AIRCRAFT_NAMES:
        m = load_model(name)
        times = []
        for _ in range(a.repeats):
            t0 = time.perf_counter()
            ss = steady_state_curve(m, 0.0)
            chattering_curve(m, 0.0, energies_m=ss.energy_m, steady=ss.points)
            times.append(time.perf_counter() - t0)
        med = statistics.median(times)
        print(f"{name}: steady state + chattering, theta 0, 6-17 km: median {med:.2f} s "
              f"(target 10 s, ratio {med / 10:.3f})")


if __name__ == "__main__":
    main()
