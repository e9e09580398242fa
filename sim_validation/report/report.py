"""The validate report: report.json, report.md, the terminal summary, plan.rrd, summary figures."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from aircraft.fileio import strict_json, write_atomic, write_json_atomic
from aircraft.units import G0_M_PER_S2
from planner.paper import PAPER_TABLE1, table1_row
from planner.theta import plan_tag

from .flight_figures import cost_vs_energy_with_flights
from .method_table import markdown_lines, method_table, segment_lines
from .recording import write_plan


def cell(v, fmt="{:.3f}"):
    """A number as a table cell: `fmt` of it, "-" for None or NaN."""
    return "-" if v is None or (isinstance(v, float) and not np.isfinite(v)) else fmt.format(v)


def _kg(v):
    return None if v is None else v / G0_M_PER_S2


def build_report(result: dict, args_summary: dict) -> dict:
    """report.json from `run_pipeline`'s result: the runs (costs in N/km and kg/km), the plans'
    best points and methods, the methods side by side per plan (`method_table`), the paper's
    Table 1."""
    runs = []
    for r in result["runs"]:
        r = dict(r)
        r.pop("traceback", None)
        for k in ("cost_pred_N_per_km", "cost_sim_N_per_km", "cost_sim_corrected_N_per_km"):
            r[k.replace("N_per_km", "kg_per_km")] = _kg(r.get(k))
        runs.append(r)
    plans, tables = [], []
    for p in result["plans"]:
        d = p.plan
        plans.append({
            "aircraft": p.aircraft, "theta_N_per_s": p.theta_N_per_s,
            "steady_state_best": d["steady_state"]["best"], "chattering_best": d["chattering"]["best"],
            "chattering_max_gain": d["chattering"]["max_gain"],
            "global_relaxed_bound": d["chattering"].get("global_relaxed_bound"),
            "relaxation": d.get("relaxation"), "averaging": d.get("averaging"), "periodic": d.get("periodic"),
            "skipped": p.skipped, "figures": p.figures, "wall_s": p.wall_s,
            "table_evaluation": d.get("table_evaluation"),
        })
        mine = [r for r in runs if r["aircraft"] == p.aircraft and r["theta_N_per_s"] == p.theta_N_per_s]
        tables.append(method_table(d, mine, p.skipped))
    return strict_json({"inputs": args_summary, "runs": runs, "plans": plans, "methods_side_by_side": tables,
                        "paper_table1": [r.to_json() for r in PAPER_TABLE1], "wall_s": result["wall_s"],
                        "units": "costs in N/km (fuel weight + theta time per km) and kg/km = N/km / g0"})


COLUMNS_TEXT = (
    "status: `ok` only where the flight tracked its plan, stayed in the envelope, closed its cycles and "
    "no artefact dominates (otherwise the status names what it is, with the reason); "
    "headline: (fuel the tanks lost + theta t) / range over the measured cycles (JSBSim's own tank drain; "
    "point mass: the model's fuel); "
    "unlagged: the same with the unlagged fuel JSBSim itself computes (F4N: thrust x tsfc floored at the "
    "idle fuel flow; F4PM: thrust / Isp; point mass: its own fuel); "
    "lag pp: (headline - unlagged) / predicted, the engine's fuel-flow lag in percentage points; "
    "corrected: the headline corrected for the net energy change dE over the measured cycles, "
    "(fuel + theta t - k dE) / range with k the hull's marginal cost of energy at the planned mean energy "
    "(correction pp in percentage points of the prediction); "
    "gap %: corrected against the zeroth-order prediction.")


def _status_text(r: dict) -> str:
    reason = r.get("status_reason") or r.get("failure_reason")
    return r["status"] + (f": {reason}" if reason else "")


def markdown(rep: dict) -> str:
    """report.md: the flights table and the plans beside the paper's Table 1 (kg/km)."""
    L = ["# cruise-dash validation report", "",
         f"Aircraft {', '.join(rep['inputs']['aircraft'])}; "
         f"theta {', '.join(f'{t:.2f}' for t in rep['inputs']['theta_N_per_s'])} N/s; "
         f"{'quick' if rep['inputs']['quick'] else 'full'} run, {rep['wall_s']:.0f} s.", "",
         "Costs: N/km is fuel weight plus theta times time per km; kg/km = N/km / g0. The gap is "
         "(corrected - predicted) / predicted against the zeroth-order prediction; its split: "
         "point mass (the energy-state approximations, flown on the model) + 6-DOF/engine "
         "(JSBSim against the point mass), the latter = JSBSim's fuel-flow lag share + the rest.", "",
         "## Flights", "", "Columns: " + COLUMNS_TEXT, "",
         "The model check is the identified model's steady fuel flow integrated along the flown states: "
         "it checks the model against the flight and is never the flight's cost.", "",
         "| aircraft | method | profile | theta N/s | sim | status | predicted N/km (kg/km) | headline N/km | "
         "unlagged N/km | lag pp | dE m | correction pp | corrected N/km (kg/km) | gap % | finite-transient gap % | "
         "split: point mass / fuel lag / rest % | model check N/km | alt. err RMS / max m |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rep["runs"]:
        sp = r.get("gap_split") or {}
        split = (f"{cell(sp.get('pointmass_pct'), '{:+.2f}')} / {cell(sp.get('fuel_lag_pct'), '{:+.2f}')} / "
                 f"{cell(sp.get('sixdof_rest_pct'), '{:+.2f}')}") if sp else "-"
        L.append(f"| {r['aircraft']} | {r['method']} | {r['label']} | {r['theta_N_per_s']:.2f} | {r['sim']} | "
                 f"{_status_text(r)} | "
                 f"{cell(r.get('cost_pred_N_per_km'))} ({cell(r.get('cost_pred_kg_per_km'), '{:.4f}')}) | "
                 f"{cell(r.get('cost_sim_N_per_km'))} | {cell(r.get('cost_sim_unlagged_N_per_km'))} | "
                 f"{cell(r.get('lag_share_pp'), '{:+.2f}')} | {cell(r.get('energy_change_m'), '{:+.1f}')} | "
                 f"{cell(r.get('energy_correction_pp'), '{:+.2f}')} | "
                 f"{cell(r.get('cost_sim_corrected_N_per_km'))} "
                 f"({cell(r.get('cost_sim_corrected_kg_per_km'), '{:.4f}')}) | "
                 f"{cell(r.get('gap_pct'), '{:+.2f}')} | {cell(r.get('gap_finite_pct'), '{:+.2f}')} | {split} | "
                 f"{cell(r.get('cost_model_check_N_per_km'))} | "
                 f"{cell(r.get('altitude_err_rms_m'), '{:.1f}')} / {cell(r.get('altitude_err_max_m'), '{:.1f}')} |")
    L += [""] + markdown_lines(rep.get("methods_side_by_side", [])) + segment_lines(rep["runs"])
    L += ["## Plans beside the paper's Table 1 (kg/km)", "",
          "| aircraft | theta kg/s | steady state | chattering | relaxation (E1, dE km) | "
          "paper: relaxation (E1, dE km) |",
          "|---|---|---|---|---|---|"]
    for p in rep["plans"]:
        th = p["theta_N_per_s"] / G0_M_PER_S2
        paper = table1_row(th)
        ss = p["steady_state_best"] or {}
        ch = p["chattering_best"] or {}
        rx = (p.get("relaxation") or {}).get("best") or {}
        rx_s = (f"{cell(_kg(rx.get('cost_N_per_km')), '{:.4f}')} "
                f"({cell(rx.get('E1_m') and rx['E1_m'] / 1e3, '{:.2f}')}, "
                f"{cell(rx.get('dE_m') and rx['dE_m'] / 1e3, '{:.3f}')})") if rx else "-"
        e_ss = cell(ss.get("energy_m") and ss["energy_m"] / 1e3, "{:.2f}")
        e_ch = cell(ch.get("energy_m") and ch["energy_m"] / 1e3, "{:.2f}")
        L.append(f"| {p['aircraft']} | {th:.2f} | {cell(_kg(ss.get('cost_N_per_km')), '{:.4f}')} at E {e_ss} km | "
                 f"{cell(_kg(ch.get('cost_N_per_km')), '{:.4f}')} at E {e_ch} km | {rx_s} | "
                 f"{paper.cost_kg_per_km} ({paper.E1_km}, {paper.dE_km}) |")
        for s in p["skipped"]:
            L.append(f"|  | | not flown: {s['method']} {s['label']}: {s['reason']} | | | |")
    L += ["", "The paper's costs are read as kg/km (docs/design.md §3); the literature F-4 data burn about twice "
          "the paper's fuel (Isp 1600 s), so compare trends and ratios, not absolute values.", "",
          "## Files", ""]
    for r in rep["runs"]:
        if r.get("rrd"):
            L.append(f"- `{r['rrd']}`" + (f" (figure `{r['figure']}`)" if r.get("figure") else ""))
    return "\n".join(L) + "\n"


def summary_table(rep: dict) -> str:
    """The terminal summary: one line per flight (costs in N/km, lag and correction in pp, gap in
    %), the status reason after it, and a sentence per column below."""
    L = [f"{'aircraft':8} {'method':10} {'profile':24} {'theta':>6} {'sim':9} {'status':14} {'pred':>8} "
         f"{'headline':>8} {'unlagged':>8} {'lag pp':>7} {'corr pp':>7} {'corrected':>9} {'gap %':>7}"]
    for r in rep["runs"]:
        reason = r.get("status_reason") or r.get("failure_reason")
        L.append(f"{r['aircraft']:8} {r['method']:10} {r['label'][:24]:24} {r['theta_N_per_s']:6.2f} {r['sim']:9} "
                 f"{r['status']:14} {cell(r.get('cost_pred_N_per_km'), '{:8.3f}'):>8} "
                 f"{cell(r.get('cost_sim_N_per_km'), '{:8.3f}'):>8} "
                 f"{cell(r.get('cost_sim_unlagged_N_per_km'), '{:8.3f}'):>8} "
                 f"{cell(r.get('lag_share_pp'), '{:+7.2f}'):>7} {cell(r.get('energy_correction_pp'), '{:+7.2f}'):>7} "
                 f"{cell(r.get('cost_sim_corrected_N_per_km'), '{:9.3f}'):>9} {cell(r.get('gap_pct'), '{:+7.2f}'):>7}"
                 + (f"  {reason}" if reason else ""))
    L += ["", "costs in N/km; " + COLUMNS_TEXT]
    return "\n".join(L)


def write_plan_recording(path: Path, plans) -> None:
    """plan.rrd of the first plan's aircraft: every theta's curves and periodic optimum, the
    first plan's hodographs (default aircraft, first theta)."""
    first = plans[0]
    mine = [p for p in plans if p.aircraft == first.aircraft]
    write_plan(path, f"plan-{first.aircraft}", [p.plan_series["curves"] for p in mine],
               first.plan_series["hodographs"], first.plan_series["curves"].title,
               {p.plan_series["curves"].tag: p.plan_series.get("periodic") for p in mine})


def write_report(out: Path, rep: dict) -> None:
    """report.md and report.json into the folder `out`."""
    write_atomic(out / "report.md", markdown(rep))
    write_json_atomic(out / "report.json", rep)


# The marker of a run folder whose validate has not finished: written before any work, removed
# only after report.json; a folder that holds it (interrupted, killed, crashed) is incomplete
INCOMPLETE_NAME = "INCOMPLETE"


def mark_incomplete(out: Path, started: str, asked: str) -> Path:
    """Write `out`/INCOMPLETE (one line: when the run started and what was asked) atomically."""
    return write_atomic(out / INCOMPLETE_NAME, f"incomplete validate run, started {started}: {asked}\n")


def clear_incomplete(out: Path) -> None:
    """Remove `out`/INCOMPLETE (the run's report.json is on disk); absent is fine."""
    (out / INCOMPLETE_NAME).unlink(missing_ok=True)


def write_validation(out: Path, result: dict, inputs: dict) -> dict:
    """Everything `validate` writes after the flights, into the folder `out`: plan.rrd, the cost
    figure of each plan with its flights, report.md and report.json (written last, so that a
    report on disk means a complete run). Returns the report."""
    rep = build_report(result, inputs)
    write_plan_recording(out / "plan.rrd", result["plans"])
    rep["plan_rrd"] = str(out / "plan.rrd")
    for p in result["plans"] if result["figures"] else []:
        rows = [r for r in rep["runs"] if r["aircraft"] == p.aircraft and r["theta_N_per_s"] == p.theta_N_per_s]
        f = cost_vs_energy_with_flights(out / "figures" / plan_tag(p.aircraft, p.theta_N_per_s) /
                                        "cost_vs_energy_flown.png", p.plan, rows, p.flown_energies)
        rep.setdefault("figures", []).append(str(f))
    write_report(out, rep)
    clear_incomplete(out)
    return rep
