"""Plan cruise-dash: steady state, chattering bound, relaxation and averaging oscillations, profiles."""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from aircraft.units import G0_M_PER_S2
from aircraft.fileio import strict_json, write_json_atomic

AIRCRAFT_CHOICES = ("F4PM", "F4N")
PROFILE_KINDS = ("steady", "relaxation", "averaging")
METHODS = ("relaxation", "averaging")
# quick mode (tests, `validate --quick`): coarser transient tables and a short wavelength sweep
QUICK_RELAXATION = {"n_transient_energies": 6, "fit_ranges_m": (20e3, 30e3, 40e3, 60e3)}
QUICK_WAVELENGTHS_M = (5e3, 10e3, 20e3, 40e3, 80e3)
DEFAULT_FLOWN_WAVELENGTH_M = 80e3
DEFAULT_AIRCRAFT = "F4PM"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--aircraft", choices=AIRCRAFT_CHOICES, default=DEFAULT_AIRCRAFT,
                   help="identified aircraft model (default F4PM)")
    p.add_argument("--theta", required=True,
                   help="time weight: 0, a bare number (N/s), 15.7N/s or 1.6kg/s")
    p.add_argument("--energy-range-km", default="6,17", metavar="A,B",
                   help="specific-energy range in km (default 6,17)")
    p.add_argument("--n-energies", type=int, default=111, help="energies sampled over the range (default 111)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--out", metavar="PATH", help="also write the JSON to PATH")
    p.add_argument("--figures", metavar="DIR", help="write PNG figures into DIR")
    p.add_argument("--hodograph-energy-km", type=float, default=None,
                   help="energy of the hodograph figure (default: best chattering energy)")
    p.add_argument("--profile", choices=PROFILE_KINDS, default=None,
                   help="write a flyable profile of this method to --out instead of the plan JSON")
    p.add_argument("--steady-range-km", type=float, default=150.0,
                   help="measured range of the steady-state profile (default 150 km, after 30 km settling)")
    p.add_argument("--methods", default="relaxation,averaging",
                   help="oscillation methods to plan beside steady state and chattering: "
                        "relaxation, averaging, both (default) or none")
    p.add_argument("--E1-km", type=float, default=None, dest="E1_km",
                   help="relaxation: evaluate this lower energy (with --dE-km) instead of the optimum")
    p.add_argument("--dE-km", type=float, default=None, dest="dE_km",
                   help="relaxation: energy increase of the evaluated cycle (km, > 0)")
    p.add_argument("--averaging-energy-km", type=float, default=None,
                   help="averaging: the frozen energy (default: where chattering gains most)")
    p.add_argument("--wavelength-km", type=float, default=None,
                   help="averaging: wavelength of the --profile averaging (default 80 km)")
    p.add_argument("--periods", type=int, default=3, help="averaging profile: periods flown (default 3)")
    p.add_argument("--quick", action="store_true", help="coarser relaxation tables, short wavelength sweep")


@dataclass
class PlanInputs:
    aircraft: str
    theta_N_per_s: float
    energy_range_m: tuple[float, float]
    n_energies: int
    out: Path | None
    figures: Path | None
    hodograph_energy_m: float | None


@dataclass
class PlanResult:
    aircraft: str
    model: object
    theta_N_per_s: float
    energy_range_m: tuple[float, float]
    steady: object            # planner.steady_state.SteadyStateCurve
    chattering: object        # planner.hodograph.ChatteringCurve
    command: object           # planner.command_altitudes.CommandAltitudes
    timing_s: dict = field(default_factory=dict)
    extras: dict = field(default_factory=dict)   # later methods put their JSON sections here
    relaxation: object = None     # planner.relaxation.RelaxationResult
    relaxation_solver: object = None
    averaging: object = None      # planner.averaging.AveragingResult


def _usage(msg: str):
    from sim_validation.cli import UsageError

    return UsageError(msg)


def parse_energy_range_km(text: str) -> tuple[float, float]:
    parts = str(text).replace(" ", "").split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        a, b = float(parts[0]), float(parts[1])
    except ValueError:
        raise _usage(f"--energy-range-km {text!r}: expected two numbers in km as A,B (e.g. 6,17)") from None
    if not (np.isfinite(a) and np.isfinite(b)) or a >= b:
        raise _usage(f"--energy-range-km {text!r}: need finite A < B")
    return a * 1e3, b * 1e3


def model_energy_range_m(model) -> tuple[float, float]:
    """Energies at which the model's tables hold any state (lowest and highest Mach)."""
    lo, hi = model.altitude_range_m
    mlo, mhi = model.mach_range
    e_lo = lo + (mlo * float(model.sound_speed_m_s(lo))) ** 2 / (2 * G0_M_PER_S2)
    e_hi = hi + (mhi * float(model.sound_speed_m_s(hi))) ** 2 / (2 * G0_M_PER_S2)
    return e_lo, e_hi


def parse_inputs(args) -> tuple[PlanInputs, object]:
    """Check every input before any work; returns the inputs and the loaded model."""
    from planner.theta import parse_theta

    try:
        theta = parse_theta(args.theta)
    except ValueError as e:
        raise _usage(f"--theta: {e}") from None
    e_range = parse_energy_range_km(args.energy_range_km)
    if args.n_energies < 3:
        raise _usage("--n-energies must be at least 3")
    out = Path(args.out) if args.out else None
    if out is not None and (out.is_dir() or not out.parent.is_dir()):
        raise _usage(f"--out {args.out}: not a file in an existing folder")
    figures = Path(args.figures) if args.figures else None
    if figures is not None and figures.exists() and not figures.is_dir():
        raise _usage(f"--figures {args.figures}: exists and is not a folder")
    model = load_aircraft(args.aircraft)
    m_lo, m_hi = model_energy_range_m(model)
    if e_range[0] < m_lo or e_range[1] > m_hi:
        raise _usage(f"--energy-range-km {args.energy_range_km}: outside the {args.aircraft} model, "
                     f"valid {m_lo / 1e3:.3f} to {m_hi / 1e3:.3f} km")
    if getattr(args, "profile", None) and out is None:
        raise _usage(f"--profile {args.profile} needs --out PATH for the profile file")
    if getattr(args, "profile", None) == "steady" and not (args.steady_range_km > 0):
        raise _usage(f"--steady-range-km must be > 0, got {args.steady_range_km}")
    methods = [] if args.methods == "none" else [m.strip() for m in args.methods.split(",") if m.strip()]
    for m in methods:
        if m not in METHODS:
            raise _usage(f"--methods {args.methods!r}: {m!r} unknown; allowed: relaxation, averaging, none")
    args.methods_list = methods
    if (args.E1_km is None) != (args.dE_km is None):
        raise _usage("--E1-km and --dE-km go together")
    if args.dE_km is not None and not args.dE_km > 0:
        raise _usage(f"--dE-km must be > 0, got {args.dE_km}")
    if args.E1_km is not None and not (e_range[0] <= args.E1_km * 1e3 and (args.E1_km + args.dE_km) * 1e3 <= e_range[1]):
        raise _usage(f"--E1-km {args.E1_km} --dE-km {args.dE_km}: the cycle leaves the energy range "
                     f"{e_range[0] / 1e3:g} to {e_range[1] / 1e3:g} km")
    if args.averaging_energy_km is not None and not (e_range[0] <= args.averaging_energy_km * 1e3 <= e_range[1]):
        raise _usage(f"--averaging-energy-km {args.averaging_energy_km}: outside the energy range")
    if args.wavelength_km is not None and not args.wavelength_km > 0:
        raise _usage(f"--wavelength-km must be > 0, got {args.wavelength_km}")
    if args.periods < 1:
        raise _usage(f"--periods must be >= 1, got {args.periods}")
    if getattr(args, "profile", None) in METHODS and args.profile not in methods:
        raise _usage(f"--profile {args.profile} needs --methods to include {args.profile}")
    he = args.hodograph_energy_km * 1e3 if args.hodograph_energy_km is not None else None
    if he is not None and not (e_range[0] <= he <= e_range[1]):
        raise _usage(f"--hodograph-energy-km {args.hodograph_energy_km}: outside the energy range")
    return PlanInputs(args.aircraft, theta, e_range, args.n_energies, out, figures, he), model


def load_aircraft(name: str):
    from aircraft.tables import load_model

    try:
        return load_model(name)
    except FileNotFoundError as e:
        raise _usage(f"{name}: {e}") from None


def compute_plan(inp: PlanInputs, model) -> PlanResult:
    from planner.command_altitudes import command_altitudes_from_curve
    from planner.hodograph import chattering_curve
    from planner.steady_state import steady_state_curve

    t0 = time.perf_counter()
    ss = steady_state_curve(model, inp.theta_N_per_s, energy_range_m=inp.energy_range_m, n_energies=inp.n_energies)
    t1 = time.perf_counter()
    ch = chattering_curve(model, inp.theta_N_per_s, energies_m=ss.energy_m, steady=ss.points)
    t2 = time.perf_counter()
    cmd = command_altitudes_from_curve(ch)
    timing = {"steady_state": t1 - t0, "chattering": t2 - t1, "command_altitudes": time.perf_counter() - t2}
    return PlanResult(inp.aircraft, model, inp.theta_N_per_s, inp.energy_range_m, ss, ch, cmd, timing)


def compute_oscillations(res: PlanResult, methods, quick: bool = False, E1_m=None, dE_m=None,
                         averaging_energy_m=None, wavelength_m=None) -> None:
    """Relaxation and averaging oscillations of a plan, into res (objects) and res.extras (JSON).

    A method that cannot be planned is a named outcome in its section, never a number."""
    model, th = res.model, res.theta_N_per_s
    if "relaxation" in methods:
        from planner.relaxation import plan_relaxation
        from planner.transients import TransientSolver

        t0 = time.perf_counter()
        solver = TransientSolver(model)
        kw = QUICK_RELAXATION if quick else {}
        try:
            rel = plan_relaxation(model, th, res.energy_range_m, res.command, E1_m=E1_m, dE_m=dE_m,
                                  solver=solver, **kw)
            res.relaxation, res.relaxation_solver = rel, solver
            res.extras["relaxation"] = rel.to_json()
        except (ValueError, RuntimeError) as e:
            res.extras["relaxation"] = {"feasible": False, "error": str(e).splitlines()[0]}
        res.timing_s["relaxation"] = time.perf_counter() - t0
    if "averaging" in methods:
        from planner.averaging import plan_averaging

        t0 = time.perf_counter()
        wl = QUICK_WAVELENGTHS_M if quick else None
        if wavelength_m is not None:
            wl = tuple(sorted(set((wl or __import__("planner.averaging", fromlist=["x"]).DEFAULT_WAVELENGTHS_M)
                                  + (float(wavelength_m),))))
        try:
            avg = plan_averaging(model, th, energy_m=averaging_energy_m, wavelengths_m=wl)
            res.averaging = avg
            res.extras["averaging"] = avg.to_json()
        except (ValueError, RuntimeError) as e:
            res.extras["averaging"] = {"error": str(e).splitlines()[0], "wavelengths": []}
        res.timing_s["averaging"] = time.perf_counter() - t0


def _f(v):
    if v is None:
        return None
    v = float(v)
    return v if np.isfinite(v) else None


def _kg(n_per_km):
    return None if n_per_km is None else n_per_km / G0_M_PER_S2


def plan_to_json(res: PlanResult) -> dict:
    """The whole plan as one JSON-ready dict (costs in N/km with kg/km beside them)."""
    ss, ch, cmd = res.steady, res.chattering, res.command
    ss_curve = [{"energy_m": p.energy_m, "feasible": p.feasible, "cost_N_per_km": _f(p.cost_N_per_km),
                 "cost_kg_per_km": _f(p.cost_kg_per_km), "altitude_m": _f(p.altitude_m), "mach": _f(p.mach),
                 "thrust_fraction": _f(p.thrust_fraction), "fuel_flow_N_per_s": _f(p.fuel_flow_N_per_s)}
                for p in ss.points]
    ch_curve = []
    for p in ch.points:
        a, b = p.coast, p.thrust
        ch_curve.append({
            "energy_m": p.energy_m, "feasible": p.feasible, "convex": p.convex,
            "cost_N_per_km": _f(p.cost_N_per_km), "cost_kg_per_km": _f(p.cost_kg_per_km),
            "steady_cost_N_per_km": _f(p.steady_cost_N_per_m * 1e3), "gain_fraction": _f(p.gain_fraction),
            "coast_altitude_m": _f(a.altitude_m) if a else None, "thrust_altitude_m": _f(b.altitude_m) if b else None,
            "coast_mach": _f(a.mach) if a else None, "thrust_mach": _f(b.mach) if b else None,
            "coast_thrust_fraction": _f(a.thrust_fraction) if a else None,
            "thrust_thrust_fraction": _f(b.thrust_fraction) if b else None,
            "thrust_share": _f(p.thrust_share), "lambda_E_N_per_m": _f(p.lambda_E)})
    gains = np.array([p.gain_fraction if p.feasible else np.nan for p in ch.points], float)
    max_gain = None
    if np.any(np.isfinite(gains)):
        i = int(np.nanargmax(gains))
        max_gain = {"energy_m": ch.points[i].energy_m, "gain_fraction": float(gains[i]),
                    "cost_N_per_km": _f(ch.points[i].cost_N_per_km),
                    "steady_cost_N_per_km": _f(ch.points[i].steady_cost_N_per_m * 1e3)}
    doc = {
        "aircraft": res.aircraft,
        "theta_N_per_s": res.theta_N_per_s,
        "theta_kg_per_s": res.theta_N_per_s / G0_M_PER_S2,
        "weight_N": float(res.model.weight_N),
        "energy_range_m": [float(res.energy_range_m[0]), float(res.energy_range_m[1])],
        "units": "SI; costs in N/km (fuel weight + theta * time per km) and kg/km (= N/km / g0)",
        "steady_state": {"best": ss.best.to_json() if ss.best else None, "curve": ss_curve, "notes": ss.notes},
        "chattering": {"best": ch.best.to_json() if ch.best else None, "curve": ch_curve,
                       "max_gain": max_gain, "notes": ch.notes},
        "command_altitudes": {"points": cmd.raw_points(),
                              "max_spline_deviation_m": _f(cmd.max_spline_error_m())},
        "model_warnings": list(getattr(res.model, "warnings", [])),
        "timing_s": res.timing_s,
    }
    doc.update(res.extras)
    return strict_json(doc)


def format_table(doc: dict, every: int = 5) -> str:
    def num(v, fmt):
        return format(v, fmt) if v is not None else "-"

    out = [f"cruise-dash plan: {doc['aircraft']}, theta = {doc['theta_N_per_s']:.4g} N/s "
           f"({doc['theta_kg_per_s']:.4g} kg/s), W = {doc['weight_N']:.0f} N; costs in N/km (kg/km)"]
    b = doc["steady_state"]["best"]
    if b:
        out.append(f"steady state best: E {b['energy_m'] / 1e3:.3f} km, h {b['altitude_m'] / 1e3:.3f} km, "
                   f"M {b['mach']:.3f}, tau {b['thrust_fraction']:.3f}: {b['cost_N_per_km']:.3f} N/km "
                   f"({b['cost_kg_per_km']:.4f} kg/km)")
    c = doc["chattering"]["best"]
    if c:
        extra = (" (convex: same as steady state)" if c["convex"] else
                 f", A h {c['coast']['altitude_m'] / 1e3:.3f} km M {c['coast']['mach']:.3f} "
                 f"tau {c['coast']['thrust_fraction']:.2f} / B h {c['thrust']['altitude_m'] / 1e3:.3f} km "
                 f"M {c['thrust']['mach']:.3f} tau {c['thrust']['thrust_fraction']:.2f}, share at B "
                 f"{c['thrust_share']:.3f}")
        out.append(f"chattering best:   E {c['energy_m'] / 1e3:.3f} km: {c['cost_N_per_km']:.3f} N/km "
                   f"({c['cost_kg_per_km']:.4f} kg/km){extra}")
    g = doc["chattering"]["max_gain"]
    if g:
        out.append(f"largest chattering gain: {100 * g['gain_fraction']:.2f} % at E {g['energy_m'] / 1e3:.3f} km")
    out.append("")
    out.append(f"{'E km':>7} | {'SS N/km':>8} {'kg/km':>7} {'h km':>6} {'M':>5} {'tau':>5} | "
               f"{'CH N/km':>8} {'kg/km':>7} {'hA km':>6} {'hB km':>6} {'share':>5} {'gain%':>6}")
    ss, ch = doc["steady_state"]["curve"], doc["chattering"]["curve"]
    for i in list(range(0, len(ss), every)) + ([len(ss) - 1] if (len(ss) - 1) % every else []):
        s, q = ss[i], ch[i]
        h = s["altitude_m"] / 1e3 if s["altitude_m"] is not None else None
        ha = q["coast_altitude_m"] / 1e3 if q["coast_altitude_m"] is not None else None
        hb = q["thrust_altitude_m"] / 1e3 if q["thrust_altitude_m"] is not None else None
        gain = 100 * q["gain_fraction"] if q["gain_fraction"] is not None else None
        out.append(f"{s['energy_m'] / 1e3:7.2f} | {num(s['cost_N_per_km'], '8.3f')} {num(s['cost_kg_per_km'], '7.4f')} "
                   f"{num(h, '6.2f')} {num(s['mach'], '5.3f')} {num(s['thrust_fraction'], '5.3f')} | "
                   f"{num(q['cost_N_per_km'], '8.3f')} {num(q['cost_kg_per_km'], '7.4f')} {num(ha, '6.2f')} "
                   f"{num(hb, '6.2f')} {num(q['thrust_share'], '5.3f')} {num(gain, '6.2f')}"
                   + (" (no level flight)" if not s["feasible"] else ""))
    rx = doc.get("relaxation")
    if rx:
        b = rx.get("best") or {}
        if rx.get("feasible") and b.get("cost_N_per_km") is not None:
            ft = rx.get("finite_transient") or {}
            out.append("")
            out.append(f"relaxation best: E1 {b['E1_m'] / 1e3:.3f} km, dE {b['dE_m'] / 1e3:.3f} km: "
                       f"{b['cost_N_per_km']:.3f} N/km ({b['cost_kg_per_km']:.4f} kg/km); with "
                       f"{(ft.get('final_range_m') or 0) / 1e3:.0f} km transients "
                       f"{num(ft.get('cost_N_per_km'), '.3f')} N/km; solves {rx.get('solve_statuses')}")
        else:
            out.append(f"relaxation: none ({rx.get('error') or '; '.join(rx.get('notes', []))})")
    av = doc.get("averaging")
    if av:
        if av.get("wavelengths"):
            out.append(f"averaging at E {av['energy_m'] / 1e3:.3f} km (c_ch {num(av.get('chattering_cost_N_per_km'), '.3f')}, "
                       f"c_ss {num(av.get('steady_cost_N_per_km'), '.3f')} N/km):")
            for w in av["wavelengths"]:
                out.append(f"  wavelength {w['wavelength_m'] / 1e3:7.1f} km: {num(w.get('cost_N_per_km'), '8.3f')} N/km, "
                           f"H {num(w.get('hamiltonian_N_per_km'), '8.3f')} N/km, {w.get('status')}")
        else:
            out.append(f"averaging: none ({av.get('error')})")
    notes = doc["steady_state"]["notes"] + doc["chattering"]["notes"] + doc["model_warnings"]
    out += [f"note: {n}" for n in notes]
    out.append("time: " + ", ".join(f"{k} {v:.2f} s" for k, v in doc["timing_s"].items()))
    return "\n".join(out)


def make_profile(kind: str, res: PlanResult, args):
    """The flyable profile of one method from a computed plan (planner.profile.Profile)."""
    if kind == "steady":
        from planner.steady_profile import flyable_steady_point, steady_profile

        b = res.steady.best
        if b is None:
            raise _usage("no feasible steady state in the energy range: no steady profile")
        h, m, note = flyable_steady_point(res.model, res.theta_N_per_s, b.energy_m, b.altitude_m, b.mach)
        prof = steady_profile(res.model, res.theta_N_per_s, h, m, range_m=args.steady_range_km * 1e3)
        if note:
            prof.notes["thrust_margin"] = note
            print(f"note: {note}", file=sys.stderr)
        return prof
    if kind == "relaxation":
        rel = res.relaxation
        if rel is None or rel.profile is None:
            why = (res.extras.get("relaxation") or {}).get("error") or "; ".join(getattr(rel, "notes", []) or [])
            raise _usage(f"no flyable relaxation cycle: {why or 'infeasible'}")
        return rel.profile
    if kind == "averaging":
        from planner.averaging import averaging_profile

        if res.averaging is None:
            raise _usage(f"no averaging oscillation: {(res.extras.get('averaging') or {}).get('error')}")
        wl = args.wavelength_km * 1e3 if args.wavelength_km is not None else None
        try:
            prof = averaging_profile(res.model, res.averaging, wl or flown_wavelength(res.averaging, res.model),
                                     args.periods)
            w = min(res.averaging.converged(), key=lambda x: abs(x.wavelength_m - prof.notes["wavelength_m"]))
            prof.notes["energy_excursion_m"] = energy_excursion_m(res.model, w.solution)
            return prof
        except ValueError as e:
            raise _usage(f"--profile averaging: {e}") from None
    raise _usage(f"--profile {kind}: not available")


def method_figures(res: PlanResult, folder: Path) -> list:
    """Figures of the oscillation methods (after the paper's 2-4 and 6-14)."""
    out = []
    if res.relaxation is not None and res.relaxation.feasible:
        from planner.relaxation_figures import write_relaxation_figures

        out += list(write_relaxation_figures(res.relaxation, folder, model=res.model,
                                             command_altitudes=res.command))
    if res.averaging is not None:
        from planner.averaging_figures import averaging_figures

        out += list(averaging_figures(res.averaging, folder).values())
    return out


def energy_excursion_m(model, sol) -> float:
    """Peak-to-peak of the energy a real flight would gain and lose along a frozen-energy period:
    the cumulative integral of excess / (W cos gamma) dR. The averaging problem freezes E and
    balances it only over the period; a flight cannot, so a long coast arc (70 km at tau = 0 on
    F4PM at 80 km wavelength loses ~6 km of energy) is not flyable as planned."""
    from aircraft.units import G0_M_PER_S2 as g0

    h, gam, tau, n = (np.asarray(a, float) for a in (sol.altitude_m, sol.gamma_rad, sol.thrust_fraction, sol.load_factor))
    v = np.sqrt(2 * g0 * (sol.energy_m - h))
    mach = v / model.sound_speed_m_s(h)
    excess = model.forces(h, mach, np.clip(tau, 0, 1), n)[2]
    rate = excess / (model.weight_N * np.cos(gam))
    r = np.asarray(sol.range_m, float)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(r))])
    return float(cum.max() - cum.min())


MAX_FLOWN_EXCURSION_M = 1500.0


def flown_wavelength(avg, model=None) -> float:
    """The wavelength flown by default: the longest converged one whose energy excursion stays
    under MAX_FLOWN_EXCURSION_M (the frozen-energy assumption holds there), else the shortest."""
    ok = sorted(avg.converged(), key=lambda w: w.wavelength_m)
    if not ok:
        raise _usage("averaging: no converged wavelength")
    if model is None:
        return min(ok, key=lambda w: abs(np.log(w.wavelength_m / DEFAULT_FLOWN_WAVELENGTH_M))).wavelength_m
    good = [w for w in ok if energy_excursion_m(model, w.solution) <= MAX_FLOWN_EXCURSION_M]
    return (good[-1] if good else ok[0]).wavelength_m


def run(args) -> int:
    inp, model = parse_inputs(args)
    res = compute_plan(inp, model)
    compute_oscillations(res, args.methods_list, args.quick,
                         None if args.E1_km is None else args.E1_km * 1e3,
                         None if args.dE_km is None else args.dE_km * 1e3,
                         None if args.averaging_energy_km is None else args.averaging_energy_km * 1e3,
                         None if args.wavelength_km is None else args.wavelength_km * 1e3)
    if getattr(args, "profile", None):
        prof = make_profile(args.profile, res, args)
        prof.save(inp.out)
        if args.json:
            json.dump({"profile": str(inp.out), "method": prof.method, "aircraft": prof.aircraft,
                       "theta_N_per_s": prof.theta_N_per_s,
                       "predicted_cost_N_per_km": prof.predicted_cost_N_per_m * 1e3,
                       "segments": [s.label for s in prof.segments]}, sys.stdout)
            sys.stdout.write("\n")
        else:
            print(f"{prof.method} profile of {prof.aircraft} written to {inp.out}: predicted "
                  f"{prof.predicted_cost_N_per_m * 1e3:.3f} N/km, segments {[s.label for s in prof.segments]}")
        return 0
    if inp.figures is not None:
        from planner.figures import write_figures

        paths = write_figures(inp.figures, model, res.steady, res.chattering, inp.hodograph_energy_m)
        paths += method_figures(res, inp.figures)
        res.extras["figures"] = [str(p) for p in paths]
    doc = plan_to_json(res)
    if inp.out is not None:
        write_json_atomic(inp.out, doc)
    if args.json:
        json.dump(doc, sys.stdout, allow_nan=False)
        sys.stdout.write("\n")
    else:
        print(format_table(doc))
        if inp.figures is not None:
            print("figures: " + ", ".join(doc["figures"]))
    return 0
