"""Monte Carlo sweep on Dask: 64 JSBSim flights end to end (target <= 180 s on 2 cores) and the
flights' speed-up from 1 to 2 workers (target >= 1.7x), measured in one run.

The 64 flights: 32 samples x 2 methods (steady and averaging: the periodic optimum is not merged
yet; when it is, pass --methods steady,periodic) in JSBSim, full (not quick) plans. Step 1 is the
whole `cruise-dash sweep monte-carlo` (LocalCluster start, the plan, the flights, the report);
step 2 flies the same 64 tasks again from the saved plan on a LocalCluster of 1 and of 2
workers, timing the tasks only (cluster start-up excluded; both clusters warmed by one task).

    PYTHONPATH=. python benchmarks/sweep_monte_carlo.py [--samples 32] [--methods steady,averaging]
"""
from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sim_validation.cli import main  # noqa: E402
from sim_validation.runs.executor import DaskPool  # noqa: E402
from sim_validation.runs.sweep import ResultsLog, run_tasks  # noqa: E402
from sim_validation.runs.sweep_mc import MonteCarlo, mc_tasks  # noqa: E402


def flights_only(src: Path, dst: Path, mc_args: dict, workers: int) -> tuple[float, int]:
    """Fly every flight task of `src`'s sweep again from its saved plan on `workers` workers:
    (wall time of the tasks in s, tasks run). Prints the flight loops' own wall time summed over
    the tasks and the load average: on a machine whose cores other work takes, the loops slow
    down with the workers, which the speed-up then shows."""
    dst.mkdir()
    log = ResultsLog(dst)
    for r in map(json.loads, (src / "results.jsonl").read_text().splitlines()):
        if r["kind"] == "plan":
            log.append(r)
    mc = MonteCarlo(out_dir=str(dst), **mc_args)
    tasks = mc_tasks(mc, log)
    with DaskPool(workers=workers) as pool:
        pool.submit(sum, [0]).result()   # the workers are up
        load0 = os.getloadavg()[0]
        t0 = time.perf_counter()
        res = run_tasks(pool, tasks, log)
        wall = time.perf_counter() - t0
    loops = sum(r["flight_time_s"] * 120 / r["steps_per_s"] for r in log.rows() if r.get("steps_per_s"))
    print(f"  {workers} worker(s): tasks {wall:.1f} s, flight loops {loops:.1f} s summed, load average "
          f"{load0:.2f} before / {os.getloadavg()[0]:.2f} after", flush=True)
    return wall, res.ran


def main_() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=32)
    ap.add_argument("--methods", default="steady,averaging")
    a = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench-mc-"))
    try:
        out = tmp / "mc"
        argv = ["sweep", "monte-carlo", "--samples", str(a.samples), "--seed", "2026", "--methods", a.methods,
                "--sim", "jsbsim", "--workers", "2", "--out", str(out)]
        print(f"{dt.datetime.now():%Y-%m-%d %H:%M}: cruise-dash {' '.join(argv)}", flush=True)
        t0 = time.perf_counter()
        assert main(argv) == 0
        total = time.perf_counter() - t0
        rows = [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines()]
        flights = [r for r in rows if r["kind"] == "flight"]
        statuses = {s: sum(r["status"] == s for r in flights) for s in {r["status"] for r in flights}}
        print(f"Monte Carlo end to end: {len(flights)} JSBSim flights in {total:.1f} s on 2 workers "
              f"(target <= 180 s): {'PASS' if total <= 180 else 'FAIL'}; statuses {statuses}")
        mc_args = dict(samples=tuple(range(a.samples)), seed=2026, theta_N_per_s=0.0, aircraft="F4PM",
                       methods=tuple(m for m in ("steady", "chattering", "relaxation", "averaging", "periodic")
                                     if m in a.methods.split(",")), sims=("jsbsim",), quick=False)
        t1, n1 = flights_only(out, tmp / "w1", mc_args, 1)
        t2, n2 = flights_only(out, tmp / "w2", mc_args, 2)
        print(f"flights only, {n1} tasks: 1 worker {t1:.1f} s, 2 workers {t2:.1f} s: speed-up {t1 / t2:.2f}x "
              f"(target >= 1.7x): {'PASS' if t1 / t2 >= 1.7 else 'FAIL'}")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main_()
