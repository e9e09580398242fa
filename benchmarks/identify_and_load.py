"""Identification from scratch and loading the stored model: medians of repeated runs.

    .venv/bin/python benchmarks/identify_and_load.py [--aircraft F4PM] [--repeats 3]
Identification writes nothing here (tables are built in memory).
"""
import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from aircraft.identification import identify  # noqa: E402
from aircraft.tables import RawTables, build_model  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--aircraft", default="F4PM")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    ident = []
    for _ in range(a.repeats):
        t0 = time.perf_counter()
        identify(a.aircraft)
        ident.append(time.perf_counter() - t0)
    load = []
    for _ in range(max(5, a.repeats)):
        t0 = time.perf_counter()
        build_model(RawTables.load(a.aircraft), a.aircraft)
        load.append(time.perf_counter() - t0)
    print(f"{a.aircraft}: identification median {statistics.median(ident):.2f} s "
          f"(target 90 s, ratio {statistics.median(ident) / 90:.3f}); "
          f"load median {statistics.median(load):.3f} s (target 1 s, ratio {statistics.median(load):.3f})")


if __name__ == "__main__":
    main()
