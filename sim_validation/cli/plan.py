"""Plan cruise-dash: steady state, chattering bound, relaxation and averaging oscillations, the
periodic optimum, profiles."""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from dataclasses import dataclass
from pathlib import Path

from aircraft.fileio import write_json_atomic
from aircraft.model import AircraftModel
from aircraft.registry import AIRCRAFT_NAMES, DEFAULT_AIRCRAFT, facts
from planner import flyable
from planner.errors import PlanningError
from planner.plan import DEFAULT_N_ENERGIES, METHODS, QUICK_N_ENERGIES, Plan, model_energy_range_m
from planner.plots.plan_figures import plan_figures
from planner.profiles.profile import MAX_SEGMENT_RANGE_M, Profile
from planner.profiles.steady_profile import DEFAULT_RANGE_M, DEFAULT_SETTLING_RANGE_M
from sim_validation.runs.executor import default_workers
from sim_validation.runs.plan_cache import PlanKey, plan_cache
from sim_validation.runs.progress import Progress

from . import args as checks
from .errors import RunFailure, UsageError
from .plan_table import format_table

PROFILE_KINDS = ("steady", "relaxation", "averaging", "periodic")
# Largest --n-energies: the curves and the relaxation tables grow with it (20,000 energies asked
# for 180 GiB); 1001 samples the default 11 km range every 11 m, far finer than the tables'
# 250 m knots, so more buys nothing.
MAX_N_ENERGIES = 1001
# Longest --steady-range-km (km): beyond the F-4s' ~3,000 km on one tank; a simulation of more is
# hours of JSBSim time for the same steady cost.
MAX_STEADY_RANGE_KM = 5000.0
# Longest --wavelength-km (km): a period is one profile segment (planner.profiles.profile.MAX_SEGMENT_RANGE_M)
MAX_WAVELENGTH_KM = MAX_SEGMENT_RANGE_M / 1e3
# Most --workers, against typos (a plan's 12 transient energies keep at most 12 busy)
MAX_WORKERS = 64
# The oscillation methods a --profile needs planned (without --methods): the periodic optimum
# starts from the relaxation cycle and the averaging waves (planner.stages.periodic), so it
# needs them all to be the optimum the full plan finds
PROFILE_METHODS = {"steady": (), "relaxation": ("relaxation",), "averaging": ("averaging",), "periodic": METHODS}


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of `cruise-dash plan`."""
    p.add_argument("--aircraft", type=checks.aircraft_name, default=DEFAULT_AIRCRAFT,
                   help=f"identified aircraft model: {', '.join(AIRCRAFT_NAMES)} in any case, or any identified "
                        "JSBSim aircraft by name (`cruise-dash aircraft list`) or folder path "
                        f"(default {DEFAULT_AIRCRAFT})")
    p.add_argument("--theta", required=True,
                   help="time weight: 0, a bare number (N/s), 15.7N/s or 1.6kg/s")
    p.add_argument("--energy-range-km", default=None, metavar="A,B",
                   help=f"specific-energy range in km (default: the aircraft's, {checks.DEFAULT_ENERGY_RANGE_KM} for "
                        "both F-4s, the measured envelope's for any other)")
    p.add_argument("--n-energies", type=int, default=None,
                   help=f"energies sampled over the range, 3 to {MAX_N_ENERGIES} (default {DEFAULT_N_ENERGIES}, "
                        f"{QUICK_N_ENERGIES} with --quick: validate's plans)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--out", metavar="FILE",
                   help="also write the plan JSON to the file FILE (with --profile: the profile, which needs it)")
    p.add_argument("--figures", metavar="DIR", help="write PNG figures into the folder DIR (made if missing)")
    p.add_argument("--hodograph-energy-km", type=float, default=None,
                   help="energy of the hodograph figure (default: best chattering energy)")
    p.add_argument("--profile", choices=PROFILE_KINDS, default=None,
                   help="write a flyable profile of this method to --out instead of the plan JSON")
    p.add_argument("--steady-range-km", type=float, default=None,
                   help=f"--profile steady: measured range, <= {MAX_STEADY_RANGE_KM:g} km (default "
                        f"{DEFAULT_RANGE_M / 1e3:g} km, after {DEFAULT_SETTLING_RANGE_M / 1e3:g} km settling)")
    p.add_argument("--methods", default=None,
                   help="oscillation methods to plan beside steady state and chattering: a comma list of "
                        "relaxation, averaging, periodic; all, both (relaxation,averaging) or none (default all; "
                        "with --profile only what that profile needs, or a stored plan that holds it)")
    p.add_argument("--E1-km", type=float, default=None, dest="E1_km",
                   help="relaxation: evaluate this lower energy (with --dE-km) instead of the optimum")
    p.add_argument("--dE-km", type=float, default=None, dest="dE_km",
                   help="relaxation: energy increase of the evaluated cycle (km, > 0)")
    p.add_argument("--law", choices=flyable.RELAXATION_LAWS, default=None,
                   help="--profile relaxation: how the cycle is flown: command (default: the paper's command "
                        "altitudes with the transients between them) or realisable (the same cycle made "
                        "dynamically consistent on the full point mass, tracked like the periodic optimum)")
    p.add_argument("--averaging-energy-km", type=float, default=None,
                   help="averaging: the frozen energy (default: where chattering gains most)")
    p.add_argument("--wavelength-km", type=float, default=None,
                   help="averaging: wavelength of the --profile averaging (default: the longest "
                        f"whose energy excursion stays under {flyable.MAX_FLOWN_EXCURSION_M / 1e3:g} km; "
                        f"<= {MAX_WAVELENGTH_KM:g} km)")
    p.add_argument("--cycles", type=int, default=None,
                   help=f"--profile averaging, periodic or relaxation: periods flown (cycles, as simulate calls them), "
                        f"1 to {checks.MAX_CYCLES} "
                        f"(default {flyable.OSCILLATION_CYCLES})")
    p.add_argument("--quick", action="store_true",
                   help="the quick preset (validate --quick's): fewer energies, coarser relaxation tables, short "
                        "wavelength sweep")
    p.add_argument("--no-cache", action="store_true",
                   help="plan afresh: neither read nor write the plan cache (logs/.cache)")
    p.add_argument("--workers", type=int, default=default_workers(),
                   help=f"processes the relaxation transients and the periodic starts are solved on, 1 to "
                        f"{MAX_WORKERS} (default this machine's cores, {default_workers()}); the same plan for any "
                        "number")


@dataclass(frozen=True)
class PlanInputs:
    """The checked inputs of one `plan`: SI units (m, N/s), paths, the methods."""

    theta_N_per_s: float
    energy_range_m: tuple[float, float]
    methods: tuple[str, ...]
    E1_m: float | None
    dE_m: float | None
    averaging_energy_m: float | None
    wavelength_m: float | None
    hodograph_energy_m: float | None
    out: Path | None
    figures: Path | None


def _km(v: float | None) -> float | None:
    return None if v is None else v * 1e3


def check(args) -> tuple[PlanInputs, AircraftModel]:
    """Every input checked before any work (UsageError); the inputs and the loaded model."""
    theta = checks.theta_N_per_s(args.theta)
    args.aircraft = checks.aircraft_name(args.aircraft)
    if args.energy_range_km is None:   # the aircraft's own range (the registry's, else its measured envelope's)
        checks.load_aircraft(args.aircraft)   # not identified: the one line that says so
        args.energy_range_km = ",".join(f"{e / 1e3:g}" for e in facts(args.aircraft).energy_range_m)
    e_range = checks.energy_range_m(args.energy_range_km)
    if args.n_energies is None:   # the presets validate plans with, so that both read one cached plan
        args.n_energies = QUICK_N_ENERGIES if args.quick else DEFAULT_N_ENERGIES
    checks.bounded_int(args.n_energies, "--n-energies", 3, MAX_N_ENERGIES)
    checks.bounded_int(args.workers, "--workers", 1, MAX_WORKERS)
    out = checks.output_file(args.out)
    figures = checks.output_folder(args.figures, "--figures")
    _check_profile_options(args)
    model = checks.load_aircraft(args.aircraft)
    m_lo, m_hi = model_energy_range_m(model)
    if e_range[0] < m_lo or e_range[1] > m_hi:
        raise UsageError(f"--energy-range-km {args.energy_range_km}: outside the {args.aircraft} model, "
                         f"valid {m_lo / 1e3:.3f} to {m_hi / 1e3:.3f} km")
    if args.profile and out is None:
        raise UsageError(f"--profile {args.profile} needs --out PATH for the profile file")
    methods = _check_methods(args, e_range)
    he = _km(args.hodograph_energy_km)
    if he is not None and figures is None:
        raise UsageError("--hodograph-energy-km is used only with --figures DIR; give both or neither")
    if he is not None and not (e_range[0] <= he <= e_range[1]):
        raise UsageError(f"--hodograph-energy-km {args.hodograph_energy_km}: outside the energy range")
    checks.make_folders(figures, files=(out,))
    return PlanInputs(theta_N_per_s=theta, energy_range_m=e_range, methods=methods, E1_m=_km(args.E1_km),
                      dE_m=_km(args.dE_km), averaging_energy_m=_km(args.averaging_energy_km),
                      wavelength_m=_km(args.wavelength_km), hodograph_energy_m=he, out=out,
                      figures=figures), model


def _check_profile_options(args) -> None:
    """Options of one --profile kind: bounded, and refused with another kind (never ignored)."""
    checks.bounded_float(args.steady_range_km, "--steady-range-km", 0.0, MAX_STEADY_RANGE_KM, " km")
    checks.bounded_float(args.wavelength_km, "--wavelength-km", 0.0, MAX_WAVELENGTH_KM, " km")
    checks.bounded_int(args.cycles, "--cycles", 1, checks.MAX_CYCLES)
    for option, value, kinds in (("--steady-range-km", args.steady_range_km, ("steady",)),
                                 ("--cycles", args.cycles, ("averaging", "periodic", "relaxation")),
                                 ("--law", args.law, ("relaxation",))):
        if value is not None and args.profile not in kinds:
            want = " or ".join(f"--profile {k}" for k in kinds)
            raise UsageError(f"{option} is used only with {want}; drop it or add {want.split(' or ')[0]}")
    if args.steady_range_km is None:
        args.steady_range_km = DEFAULT_RANGE_M / 1e3
    if args.cycles is None:
        args.cycles = flyable.OSCILLATION_CYCLES
    if args.law is None:
        args.law = "command"


def _check_methods(args, e_range: tuple[float, float]) -> tuple[str, ...]:
    """The methods to plan: --methods, else what --profile needs (PROFILE_METHODS), else all."""
    if args.methods is not None:
        methods, asked = checks.method_list(args.methods), f"got {args.methods!r}"
    else:
        methods = PROFILE_METHODS[args.profile] if args.profile else METHODS
        asked = f"--profile {args.profile} plans {', '.join(methods) or 'no oscillation method'}"
    for option, value, method in (("--E1-km", args.E1_km, "relaxation"), ("--dE-km", args.dE_km, "relaxation"),
                                  ("--averaging-energy-km", args.averaging_energy_km, "averaging"),
                                  ("--wavelength-km", args.wavelength_km, "averaging")):
        if value is not None and method not in methods:
            raise UsageError(f"{option} is used only when --methods includes {method} ({asked})")
    if (args.E1_km is None) != (args.dE_km is None):
        raise UsageError("--E1-km and --dE-km go together")
    if args.dE_km is not None and not args.dE_km > 0:
        raise UsageError(f"--dE-km must be > 0, got {args.dE_km}")
    if args.E1_km is not None and not (e_range[0] <= args.E1_km * 1e3
                                       and (args.E1_km + args.dE_km) * 1e3 <= e_range[1]):
        raise UsageError(f"--E1-km {args.E1_km} --dE-km {args.dE_km}: the cycle leaves the energy range "
                         f"{e_range[0] / 1e3:g} to {e_range[1] / 1e3:g} km")
    if args.averaging_energy_km is not None and not (e_range[0] <= args.averaging_energy_km * 1e3 <= e_range[1]):
        raise UsageError(f"--averaging-energy-km {args.averaging_energy_km}: outside the energy range")
    if args.profile in METHODS and args.profile not in methods:
        raise UsageError(f"--profile {args.profile} needs --methods to include {args.profile}")
    return methods


def run(args) -> int:
    """Plan, then print the plan (table or JSON) or write the asked profile."""
    inp, model = check(args)
    bar = Progress(f"plan {model.name}", quiet=args.json)
    key = PlanKey(inp.theta_N_per_s, inp.energy_range_m, args.n_energies, inp.methods, args.quick, E1_m=inp.E1_m,
                  dE_m=inp.dE_m, averaging_energy_m=inp.averaging_energy_m, wavelength_m=inp.wavelength_m)
    cache = plan_cache(args.no_cache)
    if args.profile and args.methods is None and cache.enabled:
        every = dataclasses.replace(key, methods=METHODS)   # a stored plan of every method holds the profile's
        key = every if cache.holds(model, every) else key
    try:
        plan = cache.plan(model, key, progress=bar.stage("relaxation transients"),
                          averaging_progress=bar.stage("averaging wavelengths"), processes=args.workers,
                          stage=bar.begin)
    except PlanningError as e:      # the curves every method needs (a method's own failure is in the plan)
        raise RunFailure(f"plan {model.name} at theta {inp.theta_N_per_s:g} N/s failed: {e}") from None
    bar.done()
    if args.profile:
        _write_profile(_profile(args, inp, plan, model), inp.out, args.json)
        return 0
    doc = plan.to_json()
    if inp.figures is not None:
        with checks.writing("--figures", inp.figures):
            doc["figures"] = [str(p) for p in plan_figures(plan, model, inp.figures, inp.hodograph_energy_m)]
    if inp.out is not None:
        with checks.writing("--out", inp.out):
            write_json_atomic(inp.out, doc)
    if args.json:
        json.dump(doc, sys.stdout, allow_nan=False)
        sys.stdout.write("\n")
    else:
        print(format_table(doc))
        if inp.figures is not None:
            print("figures: " + ", ".join(doc["figures"]))
    return 0


def _profile(args, inp: PlanInputs, plan: Plan, model: AircraftModel) -> Profile:
    """The flyable profile of --profile; a planning outcome without one is a one-line error."""
    try:
        if args.profile == "steady":
            prof = flyable.steady_flyable(model, plan, range_m=args.steady_range_km * 1e3)
            if "thrust_margin" in prof.notes:
                print(f"note: {prof.notes['thrust_margin']}", file=sys.stderr)
            return prof
        if args.profile == "relaxation":
            return flyable.relaxation_flyable(model, plan, args.law, args.cycles)
        if args.profile == "periodic":
            return flyable.periodic_flyable(model, plan, args.cycles)
        return flyable.averaging_flyable(model, plan, inp.wavelength_m, args.cycles)
    except PlanningError as e:
        raise UsageError(f"--profile {args.profile}: no flyable profile: {e}") from None


def _write_profile(prof: Profile, path: Path, as_json: bool) -> None:
    with checks.writing("--out", path):
        prof.save(path)
    labels = [s.label for s in prof.segments]
    if as_json:
        json.dump({"profile": str(path), "method": prof.method, "aircraft": prof.aircraft,
                   "theta_N_per_s": prof.theta_N_per_s,
                   "predicted_cost_N_per_km": prof.predicted_cost_N_per_m * 1e3, "segments": labels}, sys.stdout)
        sys.stdout.write("\n")
    else:
        print(f"{prof.method} profile of {prof.aircraft} written to {path}: predicted "
              f"{prof.predicted_cost_N_per_m * 1e3:.3f} N/km, segments {labels}")
