"""The whole JSBSim flight loop's steps/s beside bare fdm.run() in the same process, for both
F-4s in one run (docs/design.md §10: the loop keeps >= 90 % of the bare rate).

Per aircraft the same trimmed state (the steady-state best point at theta = 0), repeats
interleaved (bare, loop, bare, loop, ...) so that machine load hits both alike; medians, and the
median of the ratios of neighbouring pairs (the steadier figure on a shared machine), which is
the figure judged. Bare is the strict reference: fdm.run() of the aircraft as JSBSim loads it,
WITHOUT the flight's loop system (`sim_validation.flight.loop_system`), whose C++ cost therefore counts
against the loop. Beside it, labelled as such, the ratio against bare fdm.run() of the aircraft
loaded WITH the loop system, engaged (the Python share of the loop alone).
`--clock cpu` times both with this thread's CPU time instead of the wall
clock, so that other processes on a shared machine do not enter the figures (the runner's own
clock is swapped).

    .venv/bin/python benchmarks/flight_loop.py [--aircraft all|F4PM|F4N] [--repeats 5] [--steps 60000]
                                               [--clock wall|cpu]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
import types
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import sim_validation.flight.jsbsim_runner as runner  # noqa: E402
from aircraft.registry import facts  # noqa: E402
from aircraft.session import Session  # noqa: E402
from aircraft.tables import load_model  # noqa: E402
from planner.profiles.steady_profile import steady_profile  # noqa: E402
from sim_validation.flight import loop_system  # noqa: E402
from sim_validation.flight.jsbsim_runner import DEFAULT_CONTROL_EVERY, fly_jsbsim, loop_session  # noqa: E402

POINTS = {"F4PM": (8850.0, 0.80), "F4N": (13450.0, 0.8925)}
CLOCKS = {"wall": time.perf_counter, "cpu": time.thread_time}
clock = time.perf_counter


def bare_rate(name: str, h: float, mach: float, steps: int, with_loops: bool = False) -> float:
    """JSBSim steps/s of bare fdm.run() from a trim at (h in m, Mach): the aircraft as JSBSim loads
    it, or (`with_loops`) loaded with the flight's loop system, engaged at level flight."""
    model = load_model(name)
    s = loop_session(name, model.weight_N, facts(name).pitch_gains) if with_loops else Session(name)
    lf = model.level_flight(h, mach)
    s.set_ic(h, mach, alpha_rad=float(lf.alpha_rad), lever=float(lf.lever))
    s.trim()
    if with_loops:
        loop_system.engage(s, 1.0)
    run = s.fdm.run
    t0 = clock()
    for _ in range(steps):
        run()
    return steps / (clock() - t0)


def loop_rate(name: str, model, h: float, mach: float, steps: int, control_every: int) -> float:
    """JSBSim steps/s of the whole flight loop (fly_jsbsim's own count) on a steady profile of
    about `steps` steps per pass at (h in m, Mach)."""
    v = mach * float(model.sound_speed_m_s(h))
    prof = steady_profile(model, 0.0, h, mach, range_m=steps / 120.0 * v * 0.999, settling_range_m=1.0)
    prof.notes = {}   # one pass of the whole range: no separate settling distance
    r = fly_jsbsim(prof, model=model, cycles=1, control_every=control_every)
    if not r.ok:
        raise RuntimeError(f"benchmark flight failed: {r.failure_reason}")
    return r.steps_per_s


def measure(name: str, repeats: int, steps: int, control_every: int) -> tuple[list[float], list[float], list[float]]:
    """(bare, bare with the loop system, loop) steps/s of `repeats` interleaved triples on `name`."""
    model = load_model(name)
    h, mach = POINTS[name]
    bare, bare_sys, loop = [], [], []
    for _ in range(repeats):
        bare.append(bare_rate(name, h, mach, steps))
        # the flight runs two passes of the range (settling + measured): steps // 2 each
        loop.append(loop_rate(name, model, h, mach, steps // 2, control_every))
        bare_sys.append(bare_rate(name, h, mach, steps, with_loops=True))
    return bare, bare_sys, loop


def main(argv: list[str] | None = None) -> int:
    """Print, per aircraft, the medians and the ratios; exit code 0."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--aircraft", default="all", choices=["all", *sorted(POINTS)])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps", type=int, default=60000)
    ap.add_argument("--control-every", type=int, default=DEFAULT_CONTROL_EVERY)
    ap.add_argument("--clock", choices=sorted(CLOCKS), default="wall")
    a = ap.parse_args(argv)
    global clock
    clock = CLOCKS[a.clock]
    runner.time = types.SimpleNamespace(perf_counter=clock)   # the runner times its loop with it
    names = sorted(POINTS) if a.aircraft == "all" else [a.aircraft]
    repeats = max(3, a.repeats)
    summary = []
    for name in names:
        bare, bare_sys, loop = measure(name, repeats, a.steps, a.control_every)
        b, bs, l_med = statistics.median(bare), statistics.median(bare_sys), statistics.median(loop)
        pair = statistics.median(x / y for x, y in zip(loop, bare, strict=True))
        pair_sys = statistics.median(x / y for x, y in zip(loop, bare_sys, strict=True))
        h, mach = POINTS[name]
        print(f"{name} at h={h:.0f} m, M={mach}: Python wakes every {a.control_every} steps "
              f"({120 / a.control_every:.0f} Hz), {repeats} repeats, {a.clock} clock")
        for label, med, runs in (("bare fdm.run()", b, bare), ("bare fdm.run(), loop system on", bs, bare_sys),
                                 ("flight loop", l_med, loop)):
            print(f"  {label:30s} {med:10.0f} steps/s   (runs: {', '.join(f'{x:.0f}' for x in runs)})")
        print(f"  ratio                          {l_med / b:10.3f}   (of the medians)")
        print(f"  pair ratio                     {pair:10.3f}   (median of loop / bare of neighbouring runs; judged)")
        print(f"  pair ratio, system in bare     {pair_sys:10.3f}   (loop / bare WITH the loop system: not judged)")
        print(f"  loop system alone              {bs / b:10.3f}   (bare with / without it, medians)")
        summary.append(f"{name} {pair:.3f} (system in bare: {pair_sys:.3f})")
    print(f"flight loop / bare fdm.run() (strict pair ratio; docs/design.md §10 asks >= 0.90): {', '.join(summary)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
