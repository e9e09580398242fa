"""Identify an aircraft's energy-state model from JSBSim (and check it against JSBSim trims)."""
from __future__ import annotations

import json
import sys
import time

from aircraft.registry import AIRCRAFT_NAMES, DEFAULT_AIRCRAFT
from aircraft.tables import TABLES_DIR, RawTables, build_model, provenance_mismatches
from sim_validation.runs.progress import Progress

from . import args as checks
from .errors import RunFailure, UsageError

# Trim points of --check: fewer than 25 give no useful error statistics (median and max of a
# handful); 2000 trims take about a minute of JSBSim (each 3.3 ms plus its settling) and say no more.
MIN_POINTS, MAX_POINTS = 25, 2000
CHECK_SEED = 20261212


def add_arguments(p) -> None:
    """The options of `cruise-dash identify`."""
    p.add_argument("--aircraft", default=DEFAULT_AIRCRAFT, type=checks.aircraft_name,
                   help=f"the JSBSim aircraft to identify: {', '.join(AIRCRAFT_NAMES)} in any case, another JSBSim "
                        "aircraft by name (`cruise-dash aircraft list`) or the path of an aircraft folder NAME "
                        "holding NAME.xml "
                        f"(default {DEFAULT_AIRCRAFT})")
    p.add_argument("--force", action="store_true", help="re-identify even if stored tables match")
    p.add_argument("--check", action="store_true", help="compare the model with JSBSim trims")
    p.add_argument("--points", type=int, default=None,
                   help=f"--check: random trim points, {MIN_POINTS} to {MAX_POINTS} (default {MIN_POINTS})")
    p.add_argument("--seed", type=int, default=CHECK_SEED,
                   help=f"--check: seed of the random trim points (default {CHECK_SEED}: the same points every run)")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")


def run(args) -> int:
    """Identify (when the stored tables are missing, stale or --force), load, optionally check."""
    if args.points is not None and not args.check:
        raise UsageError("--points is used only with --check; add --check or drop --points")
    if args.points is None:
        args.points = MIN_POINTS
    if not MIN_POINTS <= args.points <= MAX_POINTS:
        raise UsageError(f"--points {args.points}: must be an integer from {MIN_POINTS} to {MAX_POINTS}")
    from aircraft.check import check_model, summarise  # JSBSim only when identifying or checking
    from aircraft.identification import IdentificationError, identify
    name = checks.aircraft_name(args.aircraft)
    report: dict = {"aircraft": name}
    stale = None
    try:
        raw = RawTables.load(name)
        stale = provenance_mismatches(raw.provenance, name)
    except FileNotFoundError:
        raw = None
    except ValueError as e:  # an older or damaged table file: identify anew
        log(args, str(e))
        raw = None
    if raw is None or stale or args.force:
        why = "forced" if args.force else ("no stored tables" if raw is None else "; ".join(stale))
        log(args, f"identifying {name} from JSBSim ({why})")
        bar = Progress(f"identify {name}", quiet=args.json)
        t0 = time.perf_counter()
        try:
            raw = identify(name, progress=bar.update)
        except IdentificationError as e:
            raise RunFailure(str(e)) from None
        bar.done()
        raw.save(name)
        report["identification_s"] = round(time.perf_counter() - t0, 2)
        log(args, f"tables written to {TABLES_DIR}/{name}.npz ({report['identification_s']} s)")
    else:
        log(args, f"stored tables of {name} match the installed jsbsim and XML files")
    t0 = time.perf_counter()
    model = build_model(raw, name)
    report["load_s"] = round(time.perf_counter() - t0, 3)
    report["provenance"] = raw.provenance
    if args.check:
        log(args, f"checking against {args.points} JSBSim trims")
        report.update(summarise(name, check_model(model, args.points, args.seed)))
    if args.json:
        print(json.dumps(report, indent=1))
    else:
        print_table(report)
    return 0


def log(args, msg: str) -> None:
    """Progress text on stderr unless --json."""
    if not args.json:
        print(msg, file=sys.stderr)


def print_table(r: dict) -> None:
    """The --check comparison as a table (errors in %, altitude in m)."""
    if "points" not in r:
        return
    print(f"{'h [m]':>8} {'Mach':>6} {'fuel err %':>10} {'drag err %':>10} {'lever jsb':>9} {'lever mdl':>9}")
    for c in r["comparisons"]:
        if c["trimmed"]:
            print(f"{c['altitude_m']:8.0f} {c['mach']:6.3f} {c['fuel_flow_err_pct']:10.3f} "
                  f"{c['drag_err_pct']:10.3f} {c['lever_jsbsim']:9.4f} {c['lever_model']:9.4f}")
        else:
            print(f"{c['altitude_m']:8.0f} {c['mach']:6.3f}  {c['failure']}")
    print(f"{r['aircraft']}: {r['points']} trims, fuel-flow error median {r['fuel_flow_err_median_pct']:.3f} %, "
          f"max {r['fuel_flow_err_max_pct']:.3f} %; drag error max {r['drag_err_max_pct']:.3f} %; "
          f"lever error max {r['lever_err_max']:.4f}; jsbsim {r['jsbsim_version']}")
