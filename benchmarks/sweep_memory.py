"""The Monte Carlo driver's memory against --samples: its peak RSS while the tasks run
and over the whole command (the report included), on a LocalCluster of 2 workers.

Each measurement runs `cruise-dash sweep monte-carlo --methods steady --quick --out <tmp>` as a
child process and samples the driver's RSS (the driver alone: the Dask workers are separate
processes) every 0.1 s. The plan is real (steady state, quick preset; the plan cache makes a
repeat instant). The flights are real (`--flights real`: pointmass, 14 s each per worker on this
shared machine under load) or a test-only cheap task (`--flights fake`: each returns a copy of a
real flight row, ~2.5 KB of JSON, under its own task id), so that the driver's side -- task
making, the window, Dask's bookkeeping, the results stream, the report -- is what is measured,
at 10,000 samples in half an hour under load instead of days.

    PYTHONPATH=. python benchmarks/sweep_memory.py --flights fake --samples 100 10000
    PYTHONPATH=. python benchmarks/sweep_memory.py --flights real --samples 100
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil

ROOT = Path(__file__).resolve().parents[1]

# run in the child: the flight task replaced by a copy of a real row (FAKE_ROW_FILE), then the CLI
CHILD = """
import json, os, sys
import sim_validation.runs.sweep as sweep
ROW = None
def fake_flight(job):
    global ROW
    if ROW is None:
        ROW = json.load(open(os.environ["FAKE_ROW_FILE"]))
    return dict(ROW, task_id=job.task_id, sim=job.sim, **job.extra)
if os.environ.get("FAKE_ROW_FILE"):
    sweep.flight_task = fake_flight
from sim_validation.cli import main
sys.exit(main(sys.argv[1:]))
"""


def measure(samples: int, sims: str, fake_row: Path | None, out: Path) -> dict:
    """Run one sweep; the driver's peak RSS (MB) while tasks run and overall, and its wall time."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    if fake_row is not None:
        env["FAKE_ROW_FILE"] = str(fake_row)
    argv = ["sweep", "monte-carlo", "--samples", str(samples), "--seed", "1", "--methods", "steady", "--sim", sims,
            "--quick", "--workers", "2", "--out", str(out)]
    p = subprocess.Popen([sys.executable, "-c", CHILD, *argv], cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True)
    proc = psutil.Process(p.pid)
    expected = 1 + samples * (2 if sims == "both" else 1)   # the plan row and the flights
    peak_run = peak = 0
    t0 = time.monotonic()
    run_end = None
    results = out / "results.jsonl"
    k, series = 0, []     # (rows written, RSS MB) every ~5 s while the tasks run
    while p.poll() is None:
        try:
            rss = proc.memory_info().rss
        except psutil.NoSuchProcess:
            break
        peak = max(peak, rss)
        if run_end is None:
            peak_run = max(peak_run, rss)
            k += 1
            if k % 50 == 0 and results.exists():
                n = sum(1 for _ in open(results, "rb"))
                series.append((n, round(rss / 1e6)))
                if n >= expected:
                    run_end = time.monotonic() - t0
        time.sleep(0.1)
    err = p.communicate()[1]
    if p.returncode != 0:
        raise SystemExit(f"sweep failed ({p.returncode}): {err[-2000:]}")
    step = max(1, len(series) // 8)
    return {"samples": samples, "rows": expected, "peak_run_MB": peak_run / 1e6, "peak_MB": peak / 1e6,
            "run_s": run_end, "wall_s": time.monotonic() - t0, "series": series[::step] + series[-1:]}


def main_() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--flights", choices=("fake", "real"), default="fake")
    ap.add_argument("--samples", type=int, nargs="+", default=[100, 10000])
    ap.add_argument("--sim", default="both", help="both or pointmass (real flights: pointmass)")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        fake_row = None
        if a.flights == "fake":   # one real flight row to copy: a 1-sample real sweep
            measure(1, "pointmass", None, tmp / "template")
            row = next(r for r in map(json.loads, (tmp / "template" / "results.jsonl").read_text().splitlines())
                       if r["kind"] == "flight")
            fake_row = tmp / "row.json"
            fake_row.write_text(json.dumps(row))
            print(f"fake flight row: {len(json.dumps(row))} bytes of JSON", flush=True)
        for n in a.samples:
            r = measure(n, a.sim if a.flights == "fake" else "pointmass", fake_row, tmp / f"mc{n}")
            print(f"{a.flights} flights, {n} samples ({r['rows']} rows): driver peak RSS {r['peak_run_MB']:.0f} MB "
                  f"while the tasks ran ({r['run_s']:.0f} s), {r['peak_MB']:.0f} MB overall (report included; "
                  f"{r['wall_s']:.0f} s); (rows written, RSS MB) along the run: {r['series']}", flush=True)


if __name__ == "__main__":
    main_()
