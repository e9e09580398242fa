"""The whole JSBSim flight loop's steps/s beside bare fdm.run() in the same process.

Same aircraft, same trimmed state (the steady-state best point at theta = 0), repeats
interleaved (bare, loop, bare, loop, ...) so that machine load hits both alike; medians.

    .venv/bin/python benchmarks/flight_loop.py [--aircraft F4PM|F4N] [--repeats 5] [--steps 60000]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from aircraft.session import Session  # noqa: E402
from aircraft.tables import load_model  # noqa: E402
from planner.steady_profile import steady_profile  # noqa: E402
from sim_validation.jsbsim_runner import DEFAULT_CONTROL_EVERY, fly_jsbsim  # noqa: E402

POINTS = {"F4PM": (8850.0, 0.80), "F4N": (13450.0, 0.8925)}


def bare_rate(name: str, h: float, mach: float, steps: int) -> float:
    s = Session(name)
    lf = load_model(name).level_flight(h, mach)
    s.set_ic(h, mach, alpha_rad=float(lf.alpha_rad), lever=float(lf.lever))
    s.trim()
    run = s.fdm.run
    t0 = time.perf_counter()
    for _ in range(steps):
        run()
    return steps / (time.perf_counter() - t0)


def loop_rate(name: str, model, h: float, mach: float, steps: int, control_every: int) -> float:
    v = mach * float(model.sound_speed_m_s(h))
    prof = steady_profile(model, 0.0, h, mach, range_m=steps / 120.0 * v * 0.999, settling_range_m=1.0)
    prof.notes = {}   # one pass of the whole range: no separate settling distance
    r = fly_jsbsim(prof, model=model, cycles=1, control_every=control_every)
    if not r.ok:
        raise RuntimeError(f"benchmark flight failed: {r.failure_reason}")
    return r.steps_per_s


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--aircraft", default="F4PM", choices=sorted(POINTS))
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps", type=int, default=60000)
    ap.add_argument("--control-every", type=int, default=DEFAULT_CONTROL_EVERY)
    a = ap.parse_args(argv)
    model = load_model(a.aircraft)
    h, mach = POINTS[a.aircraft]
    bare, loop = [], []
    for _ in range(max(3, a.repeats)):
        bare.append(bare_rate(a.aircraft, h, mach, a.steps))
        loop.append(loop_rate(a.aircraft, model, h, mach, a.steps // 2, a.control_every))
    # the flight runs two passes of the range (settling + measured): steps // 2 each
    b, l = statistics.median(bare), statistics.median(loop)
    print(f"{a.aircraft} at h={h:.0f} m, M={mach}: control every {a.control_every} steps "
          f"({120 / a.control_every:.0f} Hz), {max(3, a.repeats)} repeats")
    print(f"  bare fdm.run()  {b:10.0f} steps/s   (runs: {', '.join(f'{x:.0f}' for x in bare)})")
    print(f"  flight loop     {l:10.0f} steps/s   (runs: {', '.join(f'{x:.0f}' for x in loop)})")
    print(f"  ratio           {l / b:10.3f}   (target >= 0.70)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
