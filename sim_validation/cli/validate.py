"""Validate: plan every aircraft and theta, fly every profile in JSBSim and on the point mass, report."""
from __future__ import annotations

import datetime as _dt
import json
import sys
from pathlib import Path

from aircraft.registry import AIRCRAFT_NAMES, DEFAULT_AIRCRAFT
from planner.errors import PlanningError
from planner.flyable import QUICK_STEADY_RANGE_M
from planner.profiles.steady_profile import DEFAULT_RANGE_M
from sim_validation.measure.baselines import record
from sim_validation.report.report import INCOMPLETE_NAME, mark_incomplete, summary_table, write_validation
from sim_validation.runs.executor import default_workers
from sim_validation.runs.pipeline import run_pipeline
from sim_validation.runs.progress import Progress

from . import args as checks
from .errors import Interrupted, RunFailure, UsageError

DEFAULT_THETAS = ("0", "1.6kg/s")


def add_arguments(p) -> None:
    """The options of `cruise-dash validate`."""
    others = ", ".join(n for n in AIRCRAFT_NAMES if n != DEFAULT_AIRCRAFT)
    p.add_argument("--aircraft", default=DEFAULT_AIRCRAFT, type=checks.aircraft_or_all,
                   help=f"{DEFAULT_AIRCRAFT} (default), {others}, all (the two), in any case, or any identified "
                        "JSBSim aircraft by name or folder path (`cruise-dash aircraft list`)")
    p.add_argument("--theta", action="append", default=None,
                   help="time weight with unit, repeatable (default: 0 and 1.6kg/s)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="the run's folder DIR: report, figures, profiles, recordings (made if missing; default "
                        "logs/<timestamp> under the working folder)")
    p.add_argument("--quick", action="store_true",
                   help=f"coarser plans (the planner's quick preset) and a {QUICK_STEADY_RANGE_M / 1e3:g} km "
                        f"steady flight instead of {DEFAULT_RANGE_M / 1e3:g} km")
    p.add_argument("--methods", default="all",
                   help="oscillation methods planned and flown beside steady state: a comma list of "
                        "relaxation, averaging, periodic, or all (default), both (relaxation,averaging), none")
    p.add_argument("--workers", type=int, default=default_workers(),
                   help=f"processes that plan (one theta each) and fly in parallel (default this machine's cores, "
                        f"{default_workers()})")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run on the Dask cluster whose scheduler is at ADDRESS (e.g. tcp://127.0.0.1:8786) "
                        "instead of local processes")
    p.add_argument("--json", action="store_true", help="print report.json on stdout")
    p.add_argument("--no-figures", action="store_true",
                   help="no PNG figures (the report and the recordings are still written)")
    p.add_argument("--no-cache", action="store_true",
                   help="plan afresh: neither read nor write the plan cache (logs/.cache)")
    p.add_argument("--record-baselines", metavar="PATH", default=None,
                   help="re-record the regression baselines (tests/baselines/*.json) from this run")


def run(args) -> int:
    """Check the inputs, run the pipeline, write and print the report; 1 if any flight failed
    (status `failed`; a flight with a named status such as `engine-lag` or `off-plan` was measured
    and says what its number is, which is not a failure of the run)."""
    names = list(AIRCRAFT_NAMES) if args.aircraft == "all" else [checks.aircraft_name(args.aircraft)]
    for n in names:
        checks.load_aircraft(n)   # identified, or the one line that says how
    thetas = [checks.theta_N_per_s(t) for t in args.theta or DEFAULT_THETAS]
    methods = checks.method_list(args.methods)
    if args.workers < 1:
        raise UsageError(f"--workers must be >= 1, got {args.workers}")
    scheduler = checks.scheduler_address(args.scheduler)
    out = checks.output_folder(args.out, "--out") or Path(f"logs/{_dt.datetime.now():%Y%m%d-%H%M%S}")
    inputs = {"aircraft": names, "theta_N_per_s": thetas, "quick": args.quick, "methods": list(methods),
              "out": str(out)}
    checks.make_folders(out)
    asked = " ".join(f"{k} {v}" for k, v in inputs.items() if k != "out")
    with checks.output_lock(out, f"validate {asked}"):   # one run at a time in the folder
        with checks.writing("--out", out):  # before any work: a folder without report.json says why
            mark_incomplete(out, f"{_dt.datetime.now().astimezone():%Y-%m-%d %H:%M:%S %z}", asked)
        bar = Progress("validate", quiet=args.json)
        try:
            result = run_pipeline(names, thetas, out, args.quick, workers=args.workers, progress=bar.status,
                                  figures=not args.no_figures, scheduler=scheduler,
                                  engine="dask" if scheduler else "processes", use_cache=not args.no_cache,
                                  methods=methods)
            bar.done()
            rep = write_validation(out, result, inputs)  # removes the marker after report.json
        except KeyboardInterrupt:
            raise Interrupted(f"{out} is incomplete (marked by {out / INCOMPLETE_NAME})") from None
        except PlanningError as e:  # a plan's curves, which every method and flight needs
            raise RunFailure(f"a plan failed, {out} is incomplete (marked by {out / INCOMPLETE_NAME}): {e}") from None
        if args.record_baselines:
            moved = record(Path(args.record_baselines), rep)
            print(f"baselines {args.record_baselines} re-recorded; {len(moved)} numbers moved" +
                  "".join(f"\n  {line.split('; re-record')[0]}" for line in moved), file=sys.stderr)
    if args.json:
        print(json.dumps(rep, indent=1))
    else:
        print(summary_table(rep))
        print(f"report: {out / 'report.md'}; recordings: {out / 'recordings'}; open the plan with "
              f"{checks.viewer_command(out / 'plan.rrd')}")
    return 1 if any(r["status"] in ("failed", "refused") for r in rep["runs"]) else 0
