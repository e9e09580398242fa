"""A sweep's report: report.json (every row, the summary, the figures) and report.md, written last."""
from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path

from aircraft.fileio import atomic_path, strict_json, write_atomic

from .report import cell

UNITS = ("costs in N/km (fuel weight + theta time per km of ground range); fuel in N/km, time in s/km, speed "
         "in m/s; theta in N/s; gap % = (corrected - predicted) / predicted, the prediction the nominal plan's")


def build_sweep_report(kind: str, inputs: dict, rows: Iterable[dict], summary, figures: list[str],
                       wall_s: float, pool: str) -> dict:
    """report.json's document; `rows` (plan rows and flight rows) in task-id order, re-iterable and
    left as given (`sweep.RowsByTaskId` streams them from results.jsonl: a large Monte Carlo's rows
    are never all in memory)."""
    doc = strict_json({"kind": kind, "inputs": inputs, "units": UNITS, "executor": pool, "wall_s": wall_s,
                       "rows": [], "summary": summary, "figures": figures})
    doc["rows"] = rows
    return doc


def _flight_line(r: dict) -> str:
    reason = r.get("status_reason") or r.get("failure_reason")
    extra = (f"{r['sample']} | {r['weight_factor']:.3f} | {r['isa_offset_K']:+.1f} | {r['tailwind_m_s']:+.1f} | "
             if "sample" in r else "")
    return (f"| {cell(r.get('theta_N_per_s'), '{:.2f}')} | {r.get('method')} | {r.get('sim')} | {extra}"
            f"{r['status']}{': ' + reason if reason else ''} | {cell(r.get('cost_pred_N_per_km'))} | "
            f"{cell(r.get('cost_sim_N_per_km'))} | {cell(r.get('cost_sim_corrected_N_per_km'))} | "
            f"{cell(r.get('gap_pct'), '{:+.2f}')} | {cell(r.get('fuel_sim_N_per_km'))} | "
            f"{cell(r.get('time_sim_s_per_km'), '{:.3f}')} |")


def sweep_markdown(rep: dict) -> str:
    """report.md: the plans, one line per flight task, the summary."""
    mc = rep["kind"] == "monte-carlo"
    L = [f"# cruise-dash sweep {rep['kind']}", "",
         "Inputs: " + "; ".join(f"{k} {v}" for k, v in rep["inputs"].items()) + f". Executor: {rep['executor']}; "
         f"{rep['wall_s']:.0f} s.", "", "Units: " + rep["units"] + ".", "", "## Plans", "",
         "| theta N/s | method | status | predicted N/km | fuel N/km | time s/km | speed m/s |",
         "|---|---|---|---|---|---|---|"]
    for r in (r for r in rep["rows"] if r.get("kind") == "plan"):
        L.append(f"| {cell(r.get('theta_N_per_s'), '{:.2f}')} | {r['method']} | {r['status']}"
                 f"{': ' + r['reason'] if r.get('reason') else ''} | {cell(r.get('cost_pred_N_per_km'))} | "
                 f"{cell(r.get('fuel_pred_N_per_km'))} | {cell(r.get('time_pred_s_per_km'), '{:.3f}')} | "
                 f"{cell(r.get('speed_pred_m_s'), '{:.1f}')} |")
    head = "| theta N/s | method | sim | " + ("sample | weight x | ISA K | tailwind m/s | " if mc else "")
    L += ["", "## Flights", "", head + "status | predicted N/km | headline N/km | corrected N/km | gap % | "
          "fuel N/km | time s/km |", "|---" * (10 + (4 if mc else 0)) + "|"]
    L += [_flight_line(r) for r in rep["rows"] if r.get("kind") != "plan"]
    L += ["", "## Summary", ""] + (_mc_summary_lines(rep["summary"]) if mc else _theta_summary_lines(rep["summary"]))
    L += ["", "## Figures", ""] + [f"- `{f}`" for f in rep["figures"]]
    return "\n".join(L) + "\n"


def _spread(p: dict | None, fmt: str = "{:.3f}") -> str:
    """median (5th to 95th percentile) of a `sweep_mc._percentiles` summary."""
    return "-" if not p else f"{fmt.format(p['median'])} ({fmt.format(p['p5'])} to {fmt.format(p['p95'])})"


def _mc_summary_lines(summary: dict) -> list[str]:
    """The Monte Carlo summary (`sweep_mc.mc_summary`) as a table: per method and simulator."""
    L = ["Over `ok` flights: median (5th to 95th percentile). Saving: over the steady flight of the same sample "
         "and simulator; survives: the share of samples where it is > 0.", "",
         "| method | sim | flights | statuses | flown corrected N/km | gap % | saving % | saving survives |",
         "|---|---|---|---|---|---|---|---|"]
    for key, e in summary.items():
        method, sim = key.split("/")
        statuses = ", ".join(f"{k} {v}" for k, v in sorted(e["statuses"].items()))
        share = e.get("saving_survives_share")
        survives = "-" if share is None else f"{100 * share:.0f} % of {e['paired_with_steady']}"
        L.append(f"| {method} | {sim} | {e['flights']} | {statuses} | {_spread(e['cost_N_per_km'])} | "
                 f"{_spread(e['gap_pct'], '{:+.2f}')} | {_spread(e.get('saving_pct'), '{:+.2f}')} | {survives} |")
    return L


def _theta_summary_lines(summary: list[dict]) -> list[str]:
    """The theta sweep's summary (`sweep_theta.theta_summary`) as a table: per theta and method."""
    L = ["Savings over steady state at the same theta: planned, and flown (corrected costs, same simulator).", "",
         "| theta N/s | method | plan | predicted N/km | saving % | JSBSim N/km | saving % | point mass N/km | "
         "saving % |", "|---|---|---|---|---|---|---|---|---|"]
    for e in summary:
        if "bracket_N_per_s" in e:   # the periodic crossover's entry: its bracket, no costs (theta None if none)
            lo, hi = e["bracket_N_per_s"]
            L.append(f"| {cell(e['theta_N_per_s'], '{:.2f}')} | {e['method']} | {e['plan_status']}: between "
                     f"{cell(lo, '{:.3f}')} and {cell(hi, '{:.3f}')} N/s | - | - | - | - | - | - |")
            continue
        what = e["method"] + (f": {e['label']}" if e.get("label") else "")
        if e.get("cost_zeroth_order_N_per_km") is not None:
            what += (f" (zeroth order {e['cost_zeroth_order_N_per_km']:.3f} N/km, "
                     f"{cell(e.get('saving_zeroth_order_pct'), '{:+.2f}')} %)")
        L.append(f"| {e['theta_N_per_s']:.2f} | {what} | {e['plan_status']} | {cell(e['cost_pred_N_per_km'])} | "
                 f"{cell(e['saving_pred_pct'], '{:+.2f}')} | {cell(e['jsbsim_cost_N_per_km'])} | "
                 f"{cell(e['jsbsim_saving_pct'], '{:+.2f}')} | {cell(e['pointmass_cost_N_per_km'])} | "
                 f"{cell(e['pointmass_saving_pct'], '{:+.2f}')} |")
    return L


def write_sweep_report(out: Path, rep: dict) -> None:
    """report.md then report.json into `out`, each atomically; the rows written one at a time."""
    write_atomic(out / "report.md", sweep_markdown(rep))
    with atomic_path(out / "report.json") as tmp, open(tmp, "w") as f:
        for i, (k, v) in enumerate(rep.items()):
            f.write(("{" if i == 0 else ",\n") + json.dumps(k) + ": ")
            if k != "rows":
                f.write(json.dumps(v, allow_nan=False))
                continue
            f.write("[")
            for j, r in enumerate(v):
                f.write(("\n" if j == 0 else ",\n") + json.dumps(strict_json(r), allow_nan=False))
            f.write("]")
        f.write("}\n")
