"""The flight loop against bare fdm.run() in machine instructions instead of seconds: the ratio of
benchmarks/flight_loop.py without the noise of a shared machine (docs/design.md §10).

Per aircraft, valgrind's callgrind counts the instructions of a whole process that flies the
benchmark's flight loop, and of one that runs bare fdm.run() (the aircraft as JSBSim loads it,
without the loop system), each at two lengths; the difference over the difference of steps is
the cost of one step with everything the process does per step (JSBSim, the loop system, Python),
and set-up, imports and trim cancel. The ratio bare / loop is the share of bare stepping the loop
keeps. Instructions are not time: Python's interpreter retires fewer instructions per cycle than
JSBSim's arithmetic, so the time ratio is lower where Python's share is large. Slow: each process
runs about 50 times slower under valgrind (about 2 minutes each, 8 per aircraft).

    .venv/bin/python benchmarks/flight_loop_instructions.py [--aircraft all|F4PM|F4N] [--steps 4000 36000]
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
AIRCRAFT = ("F4N", "F4PM")
# one process: the benchmark's own flight loop or bare rate, for a given number of steps
CHILD = """
import sys
sys.path.insert(0, {root!r}); sys.path.insert(0, {root!r} + "/benchmarks")
import flight_loop as fl
from aircraft.tables import load_model
name, mode, steps = sys.argv[1], sys.argv[2], int(sys.argv[3])
h, m = fl.POINTS[name]
if mode == "loop":
    fl.loop_rate(name, load_model(name), h, m, steps // 2, fl.DEFAULT_CONTROL_EVERY)
else:
    fl.bare_rate(name, h, m, steps)
"""


def instructions(name: str, mode: str, steps: int) -> int:
    """Instructions callgrind counts in one process of `mode` ("loop" or "bare") over `steps`."""
    cmd = ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", sys.executable, "-c",
           CHILD.format(root=str(ROOT)), name, mode, str(steps)]
    # a fixed hash seed: with a random one the set-up's count varies by ~1e7 between processes
    env = dict(os.environ, PYTHONHASHSEED="0")
    out = subprocess.run(cmd, capture_output=True, text=True, errors="replace", env=env)
    if out.returncode != 0:
        raise RuntimeError(f"{name} {mode} {steps}: exit {out.returncode}\n{out.stderr[-2000:]}")
    counts = [int(c.replace(",", "")) for c in re.findall(r"Collected : ([\d,]+)", out.stderr)]
    return max(counts)


def main(argv: list[str] | None = None) -> int:
    """Print per aircraft the instructions per step of each and their ratio; exit 2 without valgrind."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--aircraft", default="all", choices=["all", *AIRCRAFT])
    ap.add_argument("--steps", type=int, nargs=2, default=[4000, 36000])
    a = ap.parse_args(argv)
    if shutil.which("valgrind") is None:
        print("valgrind is not installed: this benchmark counts instructions with its callgrind tool")
        return 2
    n1, n2 = sorted(a.steps)
    if n1 < 1000 or n2 - n1 < 8000:
        print(f"--steps {n1} {n2}: allowed are a short run >= 1000 steps and a long one >= 8000 steps longer")
        return 2
    summary = []
    for name in AIRCRAFT if a.aircraft == "all" else (a.aircraft,):
        per_step = {}
        for mode in ("bare", "loop"):
            c1, c2 = instructions(name, mode, n1), instructions(name, mode, n2)
            per_step[mode] = (c2 - c1) / (n2 - n1)
            print(f"{name} {mode}: {per_step[mode]:,.0f} instructions per step ({n1} and {n2} steps)", flush=True)
        ratio = per_step["bare"] / per_step["loop"]
        print(f"{name}: flight loop keeps {ratio:.3f} of bare fdm.run() in instructions")
        summary.append(f"{name} {ratio:.3f}")
    print(f"flight loop / bare fdm.run() in instructions (docs/design.md §10: >= 0.90 in time): {', '.join(summary)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
