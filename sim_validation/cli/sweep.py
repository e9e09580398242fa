"""Sweep: the theta family (the fuel-time trade) or a Monte Carlo of the nominal plans, on Dask."""
from __future__ import annotations

import datetime as _dt
import itertools
import json
import re
import sys
from pathlib import Path

import numpy as np

from aircraft.model import tables_sha256
from aircraft.registry import AIRCRAFT_NAMES, DEFAULT_AIRCRAFT
from sim_validation.flight.simulators import SIMULATORS
from sim_validation.report.sweep_figures import cost_figure, distribution_figure, scatter_figure, trade_figure
from sim_validation.report.sweep_report import build_sweep_report, write_sweep_report
from sim_validation.runs.executor import default_workers, open_pool
from sim_validation.runs.plan_cache import planner_version
from sim_validation.runs.progress import Progress
from sim_validation.runs.sweep import (
    REPORT_FIELDS,
    RESULTS_NAME,
    ResultsLog,
    SweepRun,
    TaskStream,
    check_resume,
    record_inputs,
    run_tasks,
    sweep_methods,
)
from sim_validation.runs.sweep_mc import MonteCarlo, mc_summary, mc_tasks
from sim_validation.runs.sweep_theta import ThetaSweep, theta_summary, theta_tasks

from . import args as checks
from .errors import Interrupted, UsageError

THETA_HELP = "Plan every method at each theta and fly each method's optimum: the fuel-time trade."
MC_HELP = "Fly the nominal plans under random weight, ISA offset and wind: how far the plans' numbers survive."
MAX_THETAS = 1000
MAX_SAMPLES = 100_000


def _common(p) -> None:
    p.add_argument("--aircraft", default=DEFAULT_AIRCRAFT, type=checks.aircraft_name,
                   help=f"{', '.join(AIRCRAFT_NAMES)} in any case, or any identified JSBSim aircraft by name or "
                        f"folder path (default {DEFAULT_AIRCRAFT})")
    p.add_argument("--methods", default=",".join(sweep_methods()),
                   help=f"comma-separated subset of {','.join(sweep_methods())} (default all)")
    p.add_argument("--sim", default="both", type=checks.simulators,
                   help=f"both (default), {' or '.join(SIMULATORS)}, in any case")
    p.add_argument("--quick", action="store_true", help="coarser plans, shorter steady flights")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="the sweep's folder DIR (made if missing; default logs/sweep-<kind>-<timestamp> under the "
                        "working folder)")
    who = p.add_mutually_exclusive_group()
    who.add_argument("--workers", type=int, default=None,
                     help=f"processes of a local Dask cluster (default this machine's cores, {default_workers()})")
    who.add_argument("--scheduler", metavar="ADDRESS", default=None,
                     help="an existing Dask cluster's scheduler, e.g. tcp://127.0.0.1:8786")
    p.add_argument("--resume", action="store_true", help="skip the tasks already in DIR/results.jsonl")


def add_arguments(p) -> None:
    """`cruise-dash sweep theta ...` and `cruise-dash sweep monte-carlo ...`."""
    sub = p.add_subparsers(dest="sweep", required=True)
    t = sub.add_parser("theta", help=THETA_HELP, description=THETA_HELP)
    t.add_argument("--theta", required=True, help="a list (0,5,1.6kg/s) or A:B:N (N >= 2 values from A to B; "
                                                  "N/s unless a unit is given)")
    _common(t)
    m = sub.add_parser("monte-carlo", help=MC_HELP, description=MC_HELP)
    m.add_argument("--samples", type=int, required=True, help=f"number of samples, 1 to {MAX_SAMPLES}")
    m.add_argument("--seed", type=int, required=True, help="the sweep's seed (an integer >= 0)")
    m.add_argument("--sample", type=int, default=None, help="re-fly sample K alone (0 <= K < samples)")
    m.add_argument("--theta", default="0", help="the plan's time weight with unit (default 0)")
    _common(m)


def theta_values(text: str) -> tuple[float, ...]:
    """theta values (N/s) from `A:B:N` or a comma-separated list, each with its unit."""
    parts = text.split(":")
    if len(parts) == 3:
        a, b = checks.theta_N_per_s(parts[0]), checks.theta_N_per_s(parts[1])
        # a range of one value would sweep A alone without a word: one theta is written alone
        if not re.fullmatch(r"\d+", parts[2].strip()) or not 2 <= int(parts[2]) <= MAX_THETAS:
            raise UsageError(f"--theta {text!r}: N in A:B:N must be an integer from 2 to {MAX_THETAS} "
                             "(one theta: give it alone, e.g. --theta 0)")
        if not a < b:
            raise UsageError(f"--theta {text!r}: need A < B in A:B:N")
        return tuple(float(x) for x in np.linspace(a, b, int(parts[2])))
    if len(parts) != 1 or not text.strip():
        raise UsageError(f"--theta {text!r}: expected a comma-separated list or A:B:N")
    vals = tuple(checks.theta_N_per_s(s) for s in text.split(","))
    if len(set(vals)) != len(vals) or len(vals) > MAX_THETAS:
        raise UsageError(f"--theta {text!r}: values must be distinct, at most {MAX_THETAS}")
    return vals


def _methods(text: str) -> tuple[str, ...]:
    allowed = sweep_methods()
    got = tuple(m.strip() for m in text.split(",") if m.strip())
    bad = [m for m in got if m not in allowed]
    if bad or not got or len(set(got)) != len(got):
        raise UsageError(f"--methods {text!r}: allowed a comma-separated subset of {','.join(allowed)}")
    return tuple(m for m in allowed if m in got)


def _checked(args) -> dict:
    """Every check of the arguments before any work; the settings of the run."""
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be >= 1, got {args.workers}")
    model = checks.load_aircraft(args.aircraft)   # the stored tables exist
    out = checks.output_folder(args.out, "--out") or Path(f"logs/sweep-{args.sweep}-{_dt.datetime.now():%Y%m%d-%H%M%S}")
    return {"methods": _methods(args.methods), "sims": SIMULATORS if args.sim == "both" else (args.sim,),
            "out": out, "scheduler": checks.scheduler_address(args.scheduler), "model": model}


def _spec(args, s: dict):
    """The sweep asked for (ThetaSweep or MonteCarlo)."""
    if args.sweep == "theta":
        return ThetaSweep(theta_values(args.theta), args.aircraft, s["methods"], s["sims"], args.quick, str(s["out"]))
    checks.bounded_int(args.samples, "--samples", 1, MAX_SAMPLES)
    if args.seed < 0:
        raise UsageError(f"--seed must be an integer >= 0, got {args.seed}")
    if args.sample is not None:
        checks.bounded_int(args.sample, "--sample", 0, args.samples - 1, f" (--samples {args.samples})")
    samples = (args.sample,) if args.sample is not None else range(args.samples)
    return MonteCarlo(samples, args.seed, checks.theta_N_per_s(args.theta), args.aircraft, s["methods"], s["sims"],
                      args.quick, str(s["out"]))


def _inputs(args, s: dict, spec) -> dict:
    """What the sweep computes, as recorded in DIR/sweep.json for --resume (where it runs,
    --workers or --scheduler, is not: it changes no row)."""
    common = {"sweep": args.sweep, "aircraft": args.aircraft, "methods": list(s["methods"]), "sims": list(s["sims"]),
              "preset": "quick" if args.quick else "full"}
    versions = {"planner_version": planner_version(), "tables_sha256": tables_sha256(s["model"])}
    if args.sweep == "theta":
        return {**common, "theta_N_per_s": list(spec.thetas_N_per_s), **versions}
    return {**common, "theta_N_per_s": spec.theta_N_per_s, "seed": spec.seed, "samples": args.samples,
            "sample": args.sample, **versions}


def _shown(inputs: dict) -> dict:
    """The inputs as a report shows them: the versions' hashes stay in DIR/sweep.json."""
    return {k: v for k, v in inputs.items() if k not in ("sweep", "planner_version", "tables_sha256")}


def _figures(args, spec, rows: list[dict], out: Path) -> tuple[object, list[str]]:
    fig = out / "figures"
    if args.sweep == "theta":
        return theta_summary(rows, spec.methods), [
            str(trade_figure(fig / "fuel_time_trade.png", rows, spec.methods, spec.aircraft)),
            str(cost_figure(fig / "cost_vs_theta.png", rows, spec.methods, spec.aircraft))]
    return mc_summary(rows, spec.methods, spec.sims), [
        str(distribution_figure(fig / "mc_cost_gap_distribution.png", rows, spec.methods, spec.sims, spec.aircraft)),
        str(scatter_figure(fig / "mc_gap_vs_perturbation.png", rows, spec.methods, spec.aircraft))]


def _run(args, s: dict, tasks: TaskStream, log: ResultsLog) -> tuple[SweepRun, str]:
    """Run the tasks on the executor asked for; (what ran, the executor's description)."""
    try:
        pool = open_pool(args.workers, s["scheduler"], "dask")
    except (OSError, TimeoutError) as e:
        raise UsageError(f"--scheduler {s['scheduler']}: cannot connect: {str(e).splitlines()[0]}") from None
    print(f"sweep {args.sweep}: {pool.describe()}; {tasks.count} task(s) known so far (each plan adds its "
          f"flights), {len(log.ids)} row(s) already in {log.path}; results stream there", file=sys.stderr)
    bar = Progress(f"sweep {args.sweep}")
    with pool:   # a Ctrl-C here is run()'s Interrupted (what finished is in the log)
        res = run_tasks(pool, tasks, log, bar.update)
    bar.done()
    return res, pool.describe(dashboard=False)   # the report outlives the cluster and its dashboard


def run(args) -> int:
    """Check the inputs, run the sweep's unfinished tasks on the executor, write the report; 0 when
    every task has its row (a flight's own status, failed included, is a result)."""
    s = _checked(args)
    spec = _spec(args, s)
    inputs = _inputs(args, s, spec)
    out = s["out"]
    checks.make_folders(out)
    with checks.output_lock(out, f"sweep {args.sweep} {json.dumps(_shown(inputs))}"):
        log = ResultsLog(out)
        if not args.resume and log.path.exists():
            raise UsageError(f"--out {out}: holds {RESULTS_NAME} of an earlier sweep; add --resume or choose "
                             "another folder")
        try:
            if args.resume:
                check_resume(out, inputs)
                log.load()
            else:
                record_inputs(out, inputs)
        except ValueError as e:
            raise UsageError(str(e)) from None
        try:
            return _sweep(args, s, spec, inputs, log)
        except KeyboardInterrupt:
            raise Interrupted(f"{log.path} holds every finished task; --resume continues") from None


def _sweep(args, s: dict, spec, inputs: dict, log: ResultsLog) -> int:
    out = s["out"]
    stream = theta_tasks(spec, log) if args.sweep == "theta" else mc_tasks(spec, log)
    it = iter(stream)
    first = next(it, None)           # is anything left to run? (no cluster is started for nothing)
    if first is not None:
        res, where = _run(args, s, TaskStream(stream.count, itertools.chain([first], it), parts=[stream]), log)
    else:
        res, where = SweepRun(0, stream.skipped, 0.0), "nothing run"
    summary, figures = _figures(args, spec, list(log.rows(REPORT_FIELDS)), out)
    rep = build_sweep_report(args.sweep, _shown(inputs), log.by_task_id(), summary, figures, res.wall_s, where)
    with checks.writing("--out", out):
        write_sweep_report(out, rep)
    print(f"sweep {args.sweep}: {res.ran} task(s) run in {res.wall_s:.1f} s, {res.skipped} skipped; "
          f"report: {out / 'report.md'}", file=sys.stderr)
    return 0
