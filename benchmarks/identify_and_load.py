"""Identification from scratch and loading the stored model: medians of repeated runs.

    .venv/bin/python benchmarks/identify_and_load.py [--aircraft F4PM|737,f16,T38,MD11] [--repeats 3]

Targets (docs/design.md §10): the registry's F-4s 30 s, any other JSBSim jet 60 s (identified
with its own sweeps, `aircraft.sweep_curves`). Identification writes nothing here (tables are
built in memory); the load is timed where tables are stored. One line per aircraft.
"""
import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from aircraft.identification import identify  # noqa: E402
from aircraft.registry import AIRCRAFT, TABLES_DIR  # noqa: E402
from aircraft.tables import RawTables, build_model  # noqa: E402

TARGET_REGISTERED_S = 30.0
TARGET_OTHER_S = 60.0


def _median_s(fn, repeats: int) -> float:
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        runs.append(time.perf_counter() - t0)
    return statistics.median(runs)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--aircraft", default="F4PM", help="a comma list of aircraft names")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    for name in a.aircraft.split(","):
        print(_line(name, a.repeats), flush=True)


def _line(name: str, repeats: int) -> str:
    """One aircraft's identification and load medians against their targets."""
    target = TARGET_REGISTERED_S if name in AIRCRAFT else TARGET_OTHER_S
    ident = _median_s(lambda: identify(name), repeats)
    line = (f"{name}: identification median {ident:.2f} s of {repeats} "
            f"(target {target:g} s, ratio {ident / target:.3f})")
    if (TABLES_DIR / f"{name}.npz").is_file():
        load = _median_s(lambda: build_model(RawTables.load(name), name), max(5, repeats))
        line += f"; load median {load:.3f} s (target 1 s, ratio {load:.3f})"
    return line

if __name__ == "__main__":
    main()
