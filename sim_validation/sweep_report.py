"""A sweep's report: report.json (every row, the summary, the figures) and report.md, written last."""
from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path

from aircraft.fileio import atomic_path, strict_json, write_atomic

from .report import _n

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
    return (f"| {_n(r.get('theta_N_per_s'), '{:.2f}')} | {r.get('method')} | {r.get('sim')} | {extra}"
            f"{r['status']}{': ' + reason if reason else ''} | {_n(r.get('cost_pred_N_per_km'))} | "
            f"{_n(r.get('cost_sim_N_per_km'))} | {_n(r.get('cost_sim_corrected_N_per_km'))} | "
            f"{_n(r.get('gap_pct'), '{:+.2f}')} | {_n(r.get('fuel_sim_N_per_km'))} | "
            f"{_n(r.get('time_sim_s_per_km'), '{:.3f}')} |")


def sweep_markdown(rep: dict) -> str:
    """report.md: the plans, one line per flight task, the summary."""
    mc = rep["kind"] == "monte-carlo"
    L = [f"# cruise-dash sweep {rep['kind']}", "",
         "Inputs: " + "; ".join(f"{k} {v}" for k, v in rep["inputs"].items()) + f". Executor: {rep['executor']}; "
         f"{rep['wall_s']:.0f} s.", "", "Units: " + rep["units"] + ".", "", "## Plans", "",
         "| theta N/s | method | status | predicted N/km | fuel N/km | time s/km | speed m/s |",
         "|---|---|---|---|---|---|---|"]
    for r in (r for r in rep["rows"] if r.get("kind") == "plan"):
        L.append(f"| {r['theta_N_per_s']:.2f} | {r['method']} | {r['status']}"
                 f"{': ' + r['reason'] if r.get('reason') else ''} | {_n(r.get('cost_pred_N_per_km'))} | "
                 f"{_n(r.get('fuel_pred_N_per_km'))} | {_n(r.get('time_pred_s_per_km'), '{:.3f}')} | "
                 f"{_n(r.get('speed_pred_m_s'), '{:.1f}')} |")
    head = "| theta N/s | method | sim | " + ("sample | weight x | ISA K | tailwind m/s | " if mc else "")
    L += ["", "## Flights", "", head + "status | predicted N/km | headline N/km | corrected N/km | gap % | "
          "fuel N/km | time s/km |", "|---" * (10 + (4 if mc else 0)) + "|"]
    L += [_flight_line(r) for r in rep["rows"] if r.get("kind") != "plan"]
    L += ["", "## Summary", "", "```", _summary_text(rep["summary"]), "```", "", "## Figures", ""]
    L += [f"- `{f}`" for f in rep["figures"]]
    return "\n".join(L) + "\n"


def _summary_text(summary) -> str:
    return json.dumps(summary, indent=1)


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
