"""`make validate` end to end, cold and warm plan cache (docs/design.md §10: <= 60 s cold, <= 20 s warm).

Runs `cruise-dash validate` (default: the full validation of `make validate`, F4PM, both theta,
every method, both simulators, figures) as a subprocess twice, on an empty plan cache of its own
(CRUISE_DASH_CACHE points at a temporary folder; the real logs/.cache is not touched): the first
run plans (cold), the second finds every plan and its figures in the cache (warm) and only
flies, records and draws the flights' figures. Prints both wall times, judged in the one run.

    .venv/bin/python benchmarks/validate_time.py [--quick] [--aircraft F4PM|F4N|all] [--keep]
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET_S = {"cold": 60.0, "warm": 20.0}


def run_validate(args: list[str], out: Path, cache: Path) -> float:
    """Wall time (s) of one `cruise-dash validate` into `out` with the plan cache at `cache`."""
    env = {**os.environ, "CRUISE_DASH_CACHE": str(cache), "PYTHONPATH": str(ROOT)}
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "sim_validation.cli", "validate", *args, "--out", str(out)],
                       cwd=ROOT, env=env, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if r.returncode not in (0, 1):     # 1: a flight failed, the run itself completed
        raise RuntimeError(f"validate exited {r.returncode}: {r.stderr.strip().splitlines()[-1:]}")
    return dt


def main(argv: list[str] | None = None) -> int:
    """Print the cold and the warm wall time against their targets; exit 0."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--aircraft", default=None)
    ap.add_argument("--keep", action="store_true", help="keep the output folders (printed)")
    a = ap.parse_args(argv)
    args = (["--quick"] if a.quick else []) + (["--aircraft", a.aircraft] if a.aircraft else [])
    tmp = Path(tempfile.mkdtemp(prefix="validate_time_"))
    times = {}
    for run in ("cold", "warm"):
        times[run] = run_validate(args, tmp / run, tmp / "cache")
    for run, t in times.items():
        print(f"validate {' '.join(args) or '(make validate)'} {run} cache: {t:.1f} s "
              f"(target {TARGET_S[run]:g} s, ratio {t / TARGET_S[run]:.2f})")
    if a.keep:
        print(f"outputs under {tmp}")
    else:
        import shutil

        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
