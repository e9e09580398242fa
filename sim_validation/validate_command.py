"""Validate: plan every aircraft and theta, fly every profile in JSBSim and on the point mass, report."""
from __future__ import annotations

import datetime as _dt
import json
from pathlib import Path

from aircraft.session import KNOWN_AIRCRAFT

from .errors import UsageError

DEFAULT_THETAS = ("0", "1.6kg/s")


def add_arguments(p) -> None:
    p.add_argument("--aircraft", default="F4PM", help="F4PM (default), F4N or all")
    p.add_argument("--theta", action="append", default=None,
                   help="time weight with unit, repeatable (default: 0 and 1.6kg/s)")
    p.add_argument("--out", default=None, help="output folder (default logs/<timestamp>)")
    p.add_argument("--quick", action="store_true", help="coarser plans, shorter flights (<= 90 s)")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--json", action="store_true", help="print report.json on stdout")
    p.add_argument("--record-baselines", metavar="PATH", default=None,
                   help="re-record the regression baselines (tests/baselines/*.json) from this run")


def run(args) -> int:
    from planner.theta import parse_theta

    from .pipeline import run_pipeline
    from .progress import Progress
    from .report import build_report, summary_table, write_plan_recording, write_report

    names = list(KNOWN_AIRCRAFT) if args.aircraft == "all" else [args.aircraft]
    for n in names:
        if n not in KNOWN_AIRCRAFT:
            raise UsageError(f"--aircraft {n!r} unknown; allowed: {', '.join(KNOWN_AIRCRAFT)}, all")
    thetas = []
    for t in args.theta or DEFAULT_THETAS:
        try:
            thetas.append(parse_theta(t))
        except ValueError as e:
            raise UsageError(f"--theta: {e}") from None
    if args.workers < 1:
        raise UsageError(f"--workers must be >= 1, got {args.workers}")
    out = Path(args.out or f"logs/{_dt.datetime.now():%Y%m%d-%H%M%S}")
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out}: exists and is not a folder")
    bar = Progress("validate", quiet=args.json)
    result = run_pipeline(names, thetas, out, args.quick, workers=args.workers, progress=bar.update)
    bar.done()
    rep = build_report(result, {"aircraft": names, "theta_N_per_s": thetas, "quick": args.quick,
                                "out": str(out)})
    write_plan_recording(out / "plan.rrd", result["plans"])
    rep["plan_rrd"] = str(out / "plan.rrd")
    from .flight_figures import cost_vs_energy_with_flights
    from .pipeline import flown_energies

    for p in result["plans"]:
        rows = [r for r in rep["runs"] if r["aircraft"] == p.aircraft and r["theta_N_per_s"] == p.theta_N_per_s]
        f = cost_vs_energy_with_flights(out / "figures" / f"{p.aircraft}_theta{p.theta_N_per_s:.2f}" /
                                        "cost_vs_energy_flown.png", p.plan, rows, flown_energies(p))
        rep.setdefault("figures", []).append(str(f))
    write_report(out, rep)
    if args.record_baselines:
        from .baselines import record

        record(Path(args.record_baselines), rep)
    if args.json:
        print(json.dumps(rep, indent=1))
    else:
        print(summary_table(rep))
        print(f"report: {out / 'report.md'}; recordings: {out / 'recordings'}; open with "
              f".venv/bin/rerun {out / 'plan.rrd'}")
    failed = [r for r in rep["runs"] if r["status"] != "ok"]
    return 1 if failed else 0
