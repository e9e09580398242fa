"""Validate: check the models against JSBSim, plan, fly, and write the report under logs/."""
from __future__ import annotations

import datetime as _dt
import json
import sys
from pathlib import Path

from aircraft.session import KNOWN_AIRCRAFT

from .errors import UsageError


def add_arguments(p) -> None:
    p.add_argument("--aircraft", default="F4PM", help="F4PM, F4N or all")
    p.add_argument("--out", default=None, help="output folder (default logs/<timestamp>)")
    p.add_argument("--quick", action="store_true")


def run(args) -> int:
    from aircraft.check import check_model, summarise
    from aircraft.tables import load_model

    from planner.profile import write_atomic

    names = list(KNOWN_AIRCRAFT) if args.aircraft == "all" else [args.aircraft]
    for n in names:
        if n not in KNOWN_AIRCRAFT:
            raise UsageError(f"unknown aircraft {n!r}; allowed: {', '.join(KNOWN_AIRCRAFT)}, all")
    out = Path(args.out or f"logs/{_dt.datetime.now():%Y%m%d-%H%M%S}")
    report = {"runs": [], "identification": []}
    for n in names:
        r = summarise(n, check_model(load_model(n), points=25))
        r.pop("comparisons")
        report["identification"].append(r)
        print(f"{n}: fuel-flow error median {r['fuel_flow_err_median_pct']:.3f} %, max "
              f"{r['fuel_flow_err_max_pct']:.3f} %; drag error max {r['drag_err_max_pct']:.3f} %",
              file=sys.stderr)
    write_atomic(out / "report.json", json.dumps(report, indent=1) + "\n")
    print(f"report written to {out / 'report.json'}", file=sys.stderr)
    return 0
