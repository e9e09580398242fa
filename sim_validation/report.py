"""The validate report: report.json, report.md, the terminal summary, plan.rrd, summary figures."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from aircraft.fileio import strict_json, write_atomic, write_json_atomic
from aircraft.units import G0_M_PER_S2
from planner.paper import PAPER_TABLE1, table1_row

from .flight_figures import cost_vs_energy_with_flights
from .recording import write_plan


def _n(v, fmt="{:.3f}"):
    return "-" if v is None or (isinstance(v, float) and not np.isfinite(v)) else fmt.format(v)


def _kg(v):
    return None if v is None else v / G0_M_PER_S2


def build_report(result: dict, args_summary: dict) -> dict:
    """report.json from `run_pipeline`'s result: the runs (costs in N/km and kg/km), the plans'
    best points and methods, the paper's Table 1."""
    plans = []
    for p in result["plans"]:
        d = p.plan
        plans.append({
            "aircraft": p.aircraft, "theta_N_per_s": p.theta_N_per_s,
            "steady_state_best": d["steady_state"]["best"], "chattering_best": d["chattering"]["best"],
            "chattering_max_gain": d["chattering"]["max_gain"],
            "relaxation": d.get("relaxation"), "averaging": d.get("averaging"),
            "skipped": p.skipped, "figures": p.figures, "wall_s": p.wall_s,
        })
    runs = []
    for r in result["runs"]:
        r = dict(r)
        r.pop("traceback", None)
        for k in ("cost_pred_N_per_km", "cost_sim_N_per_km"):
            r[k.replace("N_per_km", "kg_per_km")] = _kg(r.get(k))
        runs.append(r)
    return strict_json({"inputs": args_summary, "runs": runs, "plans": plans, "paper_table1": [r.to_json() for r in PAPER_TABLE1],
                  "wall_s": result["wall_s"],
                  "units": "costs in N/km (fuel weight + theta time per km) and kg/km = N/km / g0"})


def markdown(rep: dict) -> str:
    """report.md: the flights table and the plans beside the paper's Table 1 (kg/km)."""
    L = ["# cruise-dash validation report", "",
         f"Aircraft {', '.join(rep['inputs']['aircraft'])}; theta {', '.join(f'{t:.2f}' for t in rep['inputs']['theta_N_per_s'])} N/s; "
         f"{'quick' if rep['inputs']['quick'] else 'full'} run, {rep['wall_s']:.0f} s.", "",
         "Costs: N/km is fuel weight plus theta times time per km; kg/km = N/km / g0. The gap is "
         "(simulated - predicted) / predicted against the zeroth-order prediction; its split: "
         "point mass (the energy-state approximations, flown on the model) + 6-DOF/engine "
         "(JSBSim against the point mass), the latter = JSBSim's fuel-flow lag + the rest.", "",
         "## Flights", "",
         "The simulated cost uses each simulator's own fuel flow (JSBSim: what left its tank). "
         "JSBSim's turbine model lets fuel flow rise at no more than 1000 pph/s, so under a "
         "switching throttle it burns far less than its steady fuel flow; the column 'with steady "
         "F' integrates the model's steady fuel flow along the flown states instead (the fuel-lag "
         "share of the split is the difference).", "",
         "| aircraft | method | profile | theta N/s | sim | status | predicted N/km (kg/km) | simulated N/km (kg/km) | with steady F N/km | gap % | finite-transient gap % | split: point mass / fuel lag / rest % | alt. err RMS / max m | energy drift m/cycle |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rep["runs"]:
        sp = r.get("gap_split") or {}
        split = (f"{_n(sp.get('pointmass_pct'), '{:+.2f}')} / {_n(sp.get('fuel_lag_pct'), '{:+.2f}')} / "
                 f"{_n(sp.get('sixdof_rest_pct'), '{:+.2f}')}") if sp else "-"
        status = r["status"] + (f": {r['failure_reason']}" if r.get("failure_reason") else "")
        L.append(f"| {r['aircraft']} | {r['method']} | {r['label']} | {r['theta_N_per_s']:.2f} | {r['sim']} | {status} | "
                 f"{_n(r.get('cost_pred_N_per_km'))} ({_n(r.get('cost_pred_kg_per_km'), '{:.4f}')}) | "
                 f"{_n(r.get('cost_sim_N_per_km'))} ({_n(r.get('cost_sim_kg_per_km'), '{:.4f}')}) | "
                 f"{_n(r.get('cost_sim_steady_fuel_N_per_km'))} | "
                 f"{_n(r.get('gap_pct'), '{:+.2f}')} | {_n(r.get('gap_finite_pct'), '{:+.2f}')} | {split} | "
                 f"{_n(r.get('altitude_err_rms_m'), '{:.1f}')} / {_n(r.get('altitude_err_max_m'), '{:.1f}')} | "
                 f"{_n(r.get('energy_drift_per_cycle_m'), '{:+.1f}')} |")
    L += ["", "## Plans beside the paper's Table 1 (kg/km)", "",
          "| aircraft | theta kg/s | steady state | chattering | relaxation (E1, dE km) | paper: relaxation (E1, dE km) |",
          "|---|---|---|---|---|---|"]
    for p in rep["plans"]:
        th = p["theta_N_per_s"] / G0_M_PER_S2
        paper = table1_row(th)
        ss = p["steady_state_best"] or {}
        ch = p["chattering_best"] or {}
        rx = (p.get("relaxation") or {}).get("best") or {}
        rx_s = (f"{_n(_kg(rx.get('cost_N_per_km')), '{:.4f}')} ({_n(rx.get('E1_m') and rx['E1_m'] / 1e3, '{:.2f}')}, "
                f"{_n(rx.get('dE_m') and rx['dE_m'] / 1e3, '{:.3f}')})") if rx else "-"
        L.append(f"| {p['aircraft']} | {th:.2f} | {_n(_kg(ss.get('cost_N_per_km')), '{:.4f}')} at E {_n(ss.get('energy_m') and ss['energy_m'] / 1e3, '{:.2f}')} km | "
                 f"{_n(_kg(ch.get('cost_N_per_km')), '{:.4f}')} at E {_n(ch.get('energy_m') and ch['energy_m'] / 1e3, '{:.2f}')} km | {rx_s} | "
                 f"{paper.cost_kg_per_km} ({paper.E1_km}, {paper.dE_km}) |")
        for s in p["skipped"]:
            L.append(f"|  | | not flown: {s['method']} {s['label']}: {s['reason']} | | | |")
    L += ["", "The paper's costs are read as kg/km (DESIGN 3); the literature F-4 data burn about twice "
          "the paper's fuel (Isp 1600 s), so compare trends and ratios, not absolute values.", "",
          "## Files", ""]
    for r in rep["runs"]:
        if r.get("rrd"):
            L.append(f"- `{r['rrd']}`" + (f" (figure `{r['figure']}`)" if r.get("figure") else ""))
    return "\n".join(L) + "\n"


def summary_table(rep: dict) -> str:
    """The terminal summary: one line per flight (costs in N/km, gap in %)."""
    L = [f"{'aircraft':8} {'method':10} {'profile':24} {'theta':>6} {'sim':9} {'status':7} {'pred N/km':>10} {'sim N/km':>10} {'gap %':>7}"]
    for r in rep["runs"]:
        L.append(f"{r['aircraft']:8} {r['method']:10} {r['label'][:24]:24} {r['theta_N_per_s']:6.2f} {r['sim']:9} "
                 f"{r['status']:7} {_n(r.get('cost_pred_N_per_km'), '{:10.3f}'):>10} "
                 f"{_n(r.get('cost_sim_N_per_km'), '{:10.3f}'):>10} {_n(r.get('gap_pct'), '{:+7.2f}'):>7}"
                 + (f"  {r['failure_reason']}" if r.get("failure_reason") else ""))
    return "\n".join(L)


def write_plan_recording(path: Path, plans) -> None:
    """plan.rrd of the first plan (default aircraft, first theta) plus the others' curves."""
    first = plans[0]
    curves, cmds = {}, {}
    for p in plans:
        tag = f"{p.aircraft}_theta{p.theta_N_per_s:.2f}"
        if p.aircraft != first.aircraft:
            continue
        for k, v in p.plan_series["curves"].items():
            curves[f"{tag}/{k}"] = v
        for k, v in p.plan_series["command_altitudes"].items():
            cmds[f"{tag}/{k}"] = v
    write_plan(path, f"plan-{first.aircraft}", first.plan_series["energy_m"], curves, cmds,
               first.plan_series["hodographs"])


def write_report(out: Path, rep: dict) -> None:
    """report.md and report.json into the folder `out`."""
    write_atomic(out / "report.md", markdown(rep))
    write_json_atomic(out / "report.json", rep)


def write_validation(out: Path, result: dict, inputs: dict) -> dict:
    """Everything `validate` writes after the flights, into the folder `out`: plan.rrd, the cost
    figure of each plan with its flights, report.md and report.json (written last, so that a
    report on disk means a complete run). Returns the report."""
    rep = build_report(result, inputs)
    write_plan_recording(out / "plan.rrd", result["plans"])
    rep["plan_rrd"] = str(out / "plan.rrd")
    for p in result["plans"]:
        rows = [r for r in rep["runs"] if r["aircraft"] == p.aircraft and r["theta_N_per_s"] == p.theta_N_per_s]
        f = cost_vs_energy_with_flights(out / "figures" / f"{p.aircraft}_theta{p.theta_N_per_s:.2f}" /
                                        "cost_vs_energy_flown.png", p.plan, rows, p.flown_energies)
        rep.setdefault("figures", []).append(str(f))
    write_report(out, rep)
    return rep
