"""Fly a profile (JSON) in JSBSim or on the point mass and measure its cost against the prediction."""
from __future__ import annotations

import json
import sys

from sim_validation.measurement import measure

from . import args as checks


def add_arguments(p) -> None:
    """The options of `cruise-dash simulate`."""
    p.add_argument("profile", help="profile JSON file (cruise-dash-profile/1)")
    p.add_argument("--sim", choices=("jsbsim", "pointmass"), default="jsbsim")
    p.add_argument("--cycles", default=None, help="measured cycles after the settling pass (default: the profile's)")
    p.add_argument("--burn-fuel", action="store_true", help="let the weight fall (JSBSim); default: tank refilled")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")


def run(args) -> int:
    """Fly the profile, measure it, print; exit code 1 when the flight failed."""
    profile, _model = checks.flyable_profile(args.profile)  # refused before anything flies
    cycles = checks.cycles(args.cycles)
    if args.sim == "jsbsim":  # each runner is imported only when it flies (JSBSim loads slowly)
        from sim_validation.jsbsim_runner import fly_jsbsim
        result = fly_jsbsim(profile, cycles=cycles, burn_fuel=args.burn_fuel)
    else:
        from sim_validation.pointmass_runner import fly_pointmass
        result = fly_pointmass(profile, cycles=cycles, burn_fuel=args.burn_fuel)
    m = measure(result)
    report = {
        "status": result.status, "failure_reason": result.failure_reason, "simulator": result.simulator,
        "aircraft": result.aircraft, "method": profile.method, "theta_N_per_s": profile.theta_N_per_s,
        "cycles": result.cycles, "cycles_completed": result.cycles_completed, "burn_fuel": result.burn_fuel,
        "flight_time_s": result.time_s, "steps_per_s": result.steps_per_s,
        "control_hz": result.control_hz, "record_hz": result.record_hz,
    }
    fields = ("fuel_N", "time_s", "range_m", "cost_sim_N_per_km", "cost_sim_steady_fuel_N_per_km",
              "cost_sim_ideal_fuel_N_per_km", "cost_pred_N_per_km", "cost_pred_finite_N_per_km", "gap_pct",
              "gap_finite_pct", "gap_steady_fuel_pct", "fuel_lag_pct", "altitude_err_rms_m",
              "altitude_err_max_m", "energy_drift_per_cycle_m", "switch_energies_m", "cycle_costs_N_per_km",
              "steady_fuel_N", "ideal_fuel_N")
    mj = m.to_json() if m is not None else {}
    for k in fields:
        report[k] = mj.get(k)
    if report["cost_pred_N_per_km"] is None:
        report["cost_pred_N_per_km"] = profile.predicted_cost_N_per_m * 1e3
    if args.json:
        print(json.dumps(report, indent=1))
    else:
        _print(report)
    return 0 if result.ok else 1


def _fmt(v, f="{:.3f}"):
    return "-" if v is None else f.format(v)


def _print(r: dict) -> None:
    print(f"{r['aircraft']} {r['method']} on {r['simulator']}: {r['status']}"
          + (f" ({r['failure_reason']})" if r["failure_reason"] else ""), file=sys.stdout)
    print(f"  measured cycles {r['cycles_completed']}/{r['cycles']}, fuel {_fmt(r['fuel_N'], '{:.1f}')} N, "
          f"time {_fmt(r['time_s'], '{:.1f}')} s, range {_fmt(r['range_m'] and r['range_m'] / 1e3, '{:.2f}')} km")
    print(f"  cost sim (own fuel flow)  {_fmt(r['cost_sim_N_per_km'])} N/km")
    print(f"  cost sim (model steady F) {_fmt(r['cost_sim_steady_fuel_N_per_km'])} N/km")
    print(f"  cost predicted            {_fmt(r['cost_pred_N_per_km'])} N/km   gap {_fmt(r['gap_pct'])} % "
          f"(steady-F gap {_fmt(r['gap_steady_fuel_pct'])} %, fuel-lag share {_fmt(r['fuel_lag_pct'])} %)")
    print(f"  altitude error RMS {_fmt(r['altitude_err_rms_m'], '{:.2f}')} m, max {_fmt(r['altitude_err_max_m'], '{:.2f}')} m; "
          f"{_fmt(r['steps_per_s'], '{:.0f}')} steps/s")
