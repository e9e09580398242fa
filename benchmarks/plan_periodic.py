"""Time planning the periodic method, all starts: prints the medians it is judged by.

Cases: F4PM theta 0, F4PM theta 1.6 kg/s, F4N theta 0 (or one `--aircraft`/`--theta`), each
full (every start class, the five-period sweep, mesh doubling) and quick (the plan's quick
preset: steady start only, one 40 km sweep period, no mesh doubling). The plan's curves (steady
state, chattering, command altitudes: the starts are made of them) are computed once per case,
outside the clock (the tables' CasADi derivatives are then built, as in a plan); each timed run
builds a fresh PeriodicSolver (NLP builds included) and runs the starts, the polish, the checks
and the sweep. Wall time is what the targets are; CPU time (this process) is printed
beside it because the machine is shared and wall time moves with its load.

    .venv/bin/python benchmarks/plan_periodic.py [--aircraft F4PM --theta 0] [--repeats 3] [--quick-only]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from aircraft.registry import AIRCRAFT_NAMES  # noqa: E402
from aircraft.tables import load_model  # noqa: E402
from planner.methods import periodic  # noqa: E402
from planner.plan import PlanRequest, compute_plan  # noqa: E402
from planner.theta import parse_theta  # noqa: E402

CASES = (("F4PM", "0"), ("F4PM", "1.6kg/s"), ("F4N", "0"))


def _run(model, theta, plan, quick: bool) -> tuple[float, float, periodic.PeriodicResult]:
    """One timed periodic plan: (wall s, CPU s, result)."""
    t0, c0 = time.perf_counter(), time.process_time()
    inputs = periodic.start_inputs(model, theta, plan.energy_range_m, plan.steady.best, plan.chattering, plan.command)
    res = periodic.plan_periodic(
        model, theta, plan.energy_range_m, inputs,
        periods_m=periodic.QUICK_PERIODS_M if quick else periodic.DEFAULT_PERIODS_M,
        start_classes=periodic.QUICK_START_CLASSES if quick else periodic.START_CLASSES,
        mesh_check_on=not quick)
    return time.perf_counter() - t0, time.process_time() - c0, res


def _line(res: periodic.PeriodicResult) -> str:
    b = res.to_json()["best"]
    checks = ", ".join(f"{k} {v.get('ok')}" for k, v in res.checks.items())
    return (f"beats steady {res.beats_steady}  cost {b['cost_N_per_km']:.4f} N/km  period {b['period_m']} m  "
            f"[{checks}]  starts " + ", ".join(f"{s.start} {s.cost_N_per_m * 1e3:.4f}" for s in res.starts))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--aircraft", choices=AIRCRAFT_NAMES, help="one case only (with --theta)")
    ap.add_argument("--theta", default="0")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick-only", action="store_true", help="only the quick preset")
    a = ap.parse_args()
    if a.repeats < 1:
        ap.error("--repeats must be at least 1")
    cases = ((a.aircraft, a.theta),) if a.aircraft else CASES
    modes = (True,) if a.quick_only else (False, True)
    summary = []
    for name, theta_text in cases:
        theta = parse_theta(theta_text)
        model = load_model(name)
        plan = compute_plan(model, PlanRequest(theta_N_per_s=theta, methods=()))
        model.prepare_symbolic()
        for quick in modes:
            wall, cpu = [], []
            for i in range(a.repeats):
                w, c, res = _run(model, theta, plan, quick)
                wall.append(w)
                cpu.append(c)
                print(f"{name} theta {theta_text} {'quick' if quick else 'full'} run {i + 1}: {w:.2f} s "
                      f"(CPU {c:.2f} s)  {_line(res)}", flush=True)
            summary.append(f"median {statistics.median(wall):5.2f} s (CPU {statistics.median(cpu):5.2f} s) over "
                           f"{a.repeats} runs: {name} theta {theta_text} {'quick' if quick else 'full'}")
    print("\n".join(summary))


if __name__ == "__main__":
    main()
