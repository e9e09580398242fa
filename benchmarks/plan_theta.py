"""Planning one theta with every method (docs/design.md §10: <= 15 s F4PM, <= 20 s F4N): median wall time.

The whole `compute_plan` of `cruise-dash plan` (steady state, chattering, command altitudes and
every method of `planner.plan.METHODS`, the full preset unless --quick) on both F-4s, uncached,
in this process and, as `plan` does, on this machine's cores (--workers: the chattering
points, the relaxation transients, the averaging sweep and the periodic starts are forked,
`planner.parallel`), repeats interleaved between the aircraft (the model is loaded once; the
first run loads the compiled tables, `aircraft.bspline_c`, and registers them, the
`table_derivatives` stage, which a `cruise-dash plan` pays every time: ~0.03 s once the
library is built); the median per aircraft is the figure judged, with the plan's own per-stage
timings (median) beside it, and the CPU the plan took (this process and its forked children) with
the schedule's utilisation CPU / (workers x wall): host contention slows CPU and wall alike, so
the utilisation says how well the stages fill the cores where the wall time alone is noise.

    .venv/bin/python benchmarks/plan_theta.py [--aircraft all|F4PM|F4N] [--theta 0] [--repeats 3] [--quick]
                                              [--workers N] [--methods periodic]

`--methods` plans those oscillation methods only (a comma list of planner.plan.METHODS; `plan
--methods periodic` is <= 12 s for F4PM).
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from aircraft.registry import AIRCRAFT_NAMES, facts  # noqa: E402
from aircraft.tables import load_model  # noqa: E402
from planner.plan import DEFAULT_N_ENERGIES, METHODS, QUICK_N_ENERGIES, PlanRequest, compute_plan  # noqa: E402
from planner.theta import parse_theta  # noqa: E402
from sim_validation.runs.executor import default_workers  # noqa: E402

TARGET_S = {"F4PM": 15.0, "F4N": 20.0}
PERIODIC_ALONE_TARGET_S = {"F4PM": 12.0}


def main(argv: list[str] | None = None) -> int:
    """Print per aircraft the median plan time, its runs and the median stage times; exit 0."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--aircraft", default="all", choices=["all", *AIRCRAFT_NAMES])
    ap.add_argument("--theta", default="0")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="the quick preset (validate --quick)")
    ap.add_argument("--workers", type=int, default=default_workers(),
                    help=f"planning processes (default this machine's cores, {default_workers()}, as `plan`)")
    ap.add_argument("--methods", default=",".join(METHODS), help=f"a comma list of {', '.join(METHODS)} (default all)")
    a = ap.parse_args(argv)
    methods = tuple(m for m in METHODS if m in a.methods.split(","))
    if not methods or len(methods) != len(a.methods.split(",")):
        ap.error(f"--methods {a.methods!r}: a comma list of {', '.join(METHODS)}")
    targets = PERIODIC_ALONE_TARGET_S if methods == ("periodic",) else TARGET_S
    theta = parse_theta(a.theta)
    names = list(AIRCRAFT_NAMES) if a.aircraft == "all" else [a.aircraft]
    models = {n: load_model(n) for n in names}
    n_e = QUICK_N_ENERGIES if a.quick else DEFAULT_N_ENERGIES
    runs = {n: [] for n in names}
    cpu = {n: [] for n in names}
    stages = {n: {} for n in names}
    for _ in range(max(1, a.repeats)):
        for n in names:
            t0, c0 = time.perf_counter(), _cpu_s()
            plan = compute_plan(models[n], PlanRequest(theta_N_per_s=theta, energy_range_m=facts(n).energy_range_m,
                                                       n_energies=n_e, methods=methods, quick=a.quick),
                                processes=a.workers)
            runs[n].append(time.perf_counter() - t0)
            cpu[n].append(_cpu_s() - c0)
            for k, v in plan.timings_s.items():
                stages[n].setdefault(k, []).append(v)
    for n in names:
        med = statistics.median(runs[n])
        st = ", ".join(f"{k} {statistics.median(v):.1f}" for k, v in stages[n].items())
        print(f"{n} theta {theta:g} N/s, methods {', '.join(methods)}{' (quick)' if a.quick else ''}, "
              f"{a.workers} process{'es' if a.workers > 1 else ''}: "
              f"median {med:.1f} s of {len(runs[n])} (runs {', '.join(f'{x:.1f}' for x in runs[n])}); "
              f"target {targets.get(n, float('nan')):g} s, ratio {med / targets.get(n, float('nan')):.2f}")
        print(f"  stages (median s): {st}")
        util = [c / (a.workers * w) for c, w in zip(cpu[n], runs[n], strict=True)]
        print(f"  CPU (this process and its children) median {statistics.median(cpu[n]):.1f} s; the schedule's "
              f"utilisation CPU / ({a.workers} x wall) median {statistics.median(util):.2f} "
              f"(runs {', '.join(f'{u:.2f}' for u in util)}): on a shared machine the steadier figure of the schedule")
    return 0


def _cpu_s() -> float:
    """CPU seconds of this process and its waited-for children (the forked planning processes)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


if __name__ == "__main__":
    sys.exit(main())
