"""Fly a profile (JSON) in JSBSim or on the point mass and measure its cost against the prediction."""
from __future__ import annotations

import json
import sys

from aircraft.fileio import write_json_atomic
from planner.flight_brief import profile_energy_costs
from planner.profiles.cycle_energies import planned_energies
from sim_validation.measure.measurement import measure
from sim_validation.measure.status import flight_status

from . import args as checks

# the measurement's fields in the report (units in their names; see sim_validation.measure.measurement)
MEASURED_FIELDS = (
    "fuel_N", "unlagged_fuel_N", "time_s", "range_m", "cost_sim_N_per_km", "cost_sim_unlagged_N_per_km",
    "lag_share_pp", "mean_energy_m", "energy_change_m", "energy_cost_N_per_m", "energy_cost_energy_m",
    "energy_correction_pp",
    "cost_sim_corrected_N_per_km", "cost_pred_N_per_km", "cost_pred_finite_N_per_km", "gap_pct",
    "gap_finite_pct", "gap_raw_pct", "cost_model_check_N_per_km", "altitude_err_rms_m", "altitude_err_max_m",
    "altitude_err_max_by_law_m", "load_factor_err_rms_g", "energy_drift_per_cycle_m", "switch_energies_m",
    "cycle_costs_N_per_km",
    "energy_span_planned_m", "energy_span_flown_m", "switch_energy_errors_m", "cycle_energy_error_m",
    "cycle_energy_tolerance_m",
)


def add_arguments(p) -> None:
    """The options of `cruise-dash simulate`."""
    p.add_argument("profile", help="profile JSON file (cruise-dash-profile/1, from `cruise-dash plan --profile`)")
    p.add_argument("--sim", type=checks.simulator, default="jsbsim",
                   help="the simulator, in any case: jsbsim (default; 6-DOF, the engine's dynamics) or pointmass "
                        "(the planner's own point-mass model)")
    p.add_argument("--cycles", default=None, help="measured cycles after the settling pass (default: the profile's)")
    p.add_argument("--burn-fuel", action="store_true", help="let the weight fall (JSBSim); default: tank refilled")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.add_argument("--out", default=None, metavar="FILE",
                   help="also write the report (the --json object) to the file FILE, atomically")
    p.add_argument("--rrd", default=None, metavar="FILE.rrd",
                   help="also write the flight's Rerun recording to the file FILE.rrd (the layout of validate's "
                        "flight recordings; open it with the printed command)")


def run(args) -> int:
    """Fly the profile, measure it, print (and write --out); exit code 1 when the flight failed,
    its reason one line on stderr."""
    profile, model = checks.flyable_profile(args.profile)  # refused before anything flies
    cycles = checks.cycles(args.cycles)
    # checked before the flight, not after it; never the profile itself (the report would replace it)
    inputs = {"the profile being flown": args.profile}
    out = checks.output_file(args.out, inputs=inputs)
    rrd = checks.recording_file(args.rrd, "--rrd", inputs=inputs)
    checks.make_folders(files=(out, rrd))
    # k at the profile's planned mean energy, as validate hands its flights (planner.flight_brief):
    # the profile file needs no planner state beyond itself
    energy_cost = profile_energy_costs(model, profile.theta_N_per_s, [profile])[0]
    if args.sim == "jsbsim":  # each runner is imported only when it flies (JSBSim loads slowly)
        from sim_validation.flight.jsbsim_runner import fly_jsbsim
        result = fly_jsbsim(profile, model, cycles=cycles, burn_fuel=args.burn_fuel)
    else:
        from sim_validation.flight.pointmass_runner import fly_pointmass
        result = fly_pointmass(profile, model, cycles=cycles, burn_fuel=args.burn_fuel)
    m = measure(result, energy_cost, planned_energies(profile, model))
    report = {
        "status": result.status, "failure_kind": result.failure_kind, "failure_reason": result.failure_reason,
        "simulator": result.simulator,
        "aircraft": result.aircraft, "method": profile.method, "theta_N_per_s": profile.theta_N_per_s,
        "cycles": result.cycles, "cycles_completed": result.cycles_completed, "burn_fuel": result.burn_fuel,
        "flight_time_s": result.time_s, "steps_per_s": result.steps_per_s,
        "control_hz": result.control_hz, "record_hz": result.record_hz,
    }
    if energy_cost.error:
        report["energy_cost_error"] = energy_cost.error
    mj = m.to_json() if m is not None else {}
    for k in MEASURED_FIELDS:
        report[k] = mj.get(k)
    if report["cost_pred_N_per_km"] is None:
        report["cost_pred_N_per_km"] = profile.predicted_cost_N_per_m * 1e3
    report["status"], report["status_reason"] = flight_status(report)
    if out is not None:
        with checks.writing("--out", out):
            write_json_atomic(out, report)
    if rrd is not None:
        from sim_validation.report.recording import write_flight_recording

        with checks.writing("--rrd", rrd):
            write_flight_recording(rrd, profile, result, model)
        report["rrd"] = str(rrd)
    if not result.ok:  # the table stays on stdout; why the flight failed is the error stream's
        reason = " ".join(str(result.failure_reason).split())  # one line, whatever the runner wrote
        print(f"flight failed: {result.failure_kind}: {reason}", file=sys.stderr)
    if args.json:
        print(json.dumps(report, indent=1))
    else:
        _print(report)
        if rrd is not None:
            print(f"recording: {rrd}; open with {checks.viewer_command(rrd)}")
    return 0 if result.ok else 1


def _fmt(v, f="{:.3f}"):
    return "-" if v is None else f.format(v)


def _print(r: dict) -> None:
    reason = r.get("status_reason")
    print(f"{r['aircraft']} {r['method']} on {r['simulator']}: {r['status']}" + (f" ({reason})" if reason else ""))
    print(f"  measured cycles {r['cycles_completed']}/{r['cycles']}, fuel {_fmt(r['fuel_N'], '{:.1f}')} N, "
          f"time {_fmt(r['time_s'], '{:.1f}')} s, range "
          f"{_fmt(None if r['range_m'] is None else r['range_m'] / 1e3, '{:.2f}')} km")
    print(f"  headline (tank drain)     {_fmt(r['cost_sim_N_per_km'])} N/km")
    print(f"  unlagged (JSBSim's own)   {_fmt(r['cost_sim_unlagged_N_per_km'])} N/km   "
          f"lag share {_fmt(r['lag_share_pp'], '{:+.2f}')} pp")
    print(f"  corrected for dE {_fmt(r['energy_change_m'], '{:+.1f}')} m (k {_fmt(r['energy_cost_N_per_m'], '{:.4f}')}"
          f" N/m) {_fmt(r['cost_sim_corrected_N_per_km'])} N/km   "
          f"correction {_fmt(r['energy_correction_pp'], '{:+.2f}')} pp")
    print(f"  cost predicted            {_fmt(r['cost_pred_N_per_km'])} N/km   gap {_fmt(r['gap_pct'], '{:+.2f}')} % "
          f"(uncorrected {_fmt(r['gap_raw_pct'], '{:+.2f}')} %)")
    print(f"  model check (identified F along the flown states) {_fmt(r['cost_model_check_N_per_km'])} N/km")
    spans = r.get("energy_span_flown_m") or []
    print(f"  energy span planned {_fmt(r['energy_span_planned_m'], '{:.0f}')} m, flown "
          f"{', '.join(_fmt(v, '{:.0f}') for v in spans) or '-'} m; flown cycle off the planned one by "
          f"{_fmt(r['cycle_energy_error_m'], '{:.0f}')} m (bound {_fmt(r['cycle_energy_tolerance_m'], '{:.0f}')} m)")
    print(f"  altitude error RMS {_fmt(r['altitude_err_rms_m'], '{:.2f}')} m, "
          f"max {_fmt(r['altitude_err_max_m'], '{:.2f}')} m; {_fmt(r['steps_per_s'], '{:.0f}')} steps/s")
