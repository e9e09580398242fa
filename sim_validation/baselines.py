"""Regression baselines of the predicted-versus-simulated cost gap.

`cruise-dash validate --quick --aircraft all --record-baselines tests/baselines/validate_quick.json`
re-records them on purpose; tests/test_regression.py re-runs the same validation and fails when a
gap moves by more than the tolerance stored with the baseline.
"""
from __future__ import annotations

import datetime as _dt
from pathlib import Path

from aircraft.fileio import write_json_atomic

# percentage points a gap may move before the regression test fails, per method: steady flights
# are deterministic to rounding; the periodic optimum (its own issue, not built yet) is one
# smooth cycle; the other oscillations switch on sampled energies and move more
TOLERANCE_PCT = {"steady": 0.2, "periodic": 0.5, "relaxation": 1.0, "averaging": 1.0}
OSCILLATION_TOLERANCE_PCT = 1.0    # any other oscillation method


def key(r: dict) -> str:
    """The baseline key of a report row: aircraft|method|label|theta (N/s)|simulator."""
    return f"{r['aircraft']}|{r['method']}|{r['label']}|{r['theta_N_per_s']:.4f}|{r['sim']}"


def record(path: Path, rep: dict) -> None:
    """Write the baselines of a validate report to `path`, per run: its status, and only for an
    `ok` run its costs (N/km), its gap (on the corrected cost) and the gap's tolerance
    (percentage points). A run that is not `ok` is baselined as its status (with its reason for
    the reader), never as a gap: its number measures an artefact, not the plan."""
    rows = {}
    for r in rep["runs"]:
        b = {"status": r["status"]}
        if r["status"] == "ok":
            b.update(cost_pred_N_per_km=r.get("cost_pred_N_per_km"),
                     cost_sim_corrected_N_per_km=r.get("cost_sim_corrected_N_per_km"), gap_pct=r.get("gap_pct"),
                     tolerance_pct=TOLERANCE_PCT.get(r["method"], OSCILLATION_TOLERANCE_PCT))
        else:
            b["reason"] = r.get("status_reason") or r.get("failure_reason")
        rows[key(r)] = b
    doc = {"recorded_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
           "inputs": rep["inputs"], "runs": rows}
    write_json_atomic(path, doc)


def compare(baseline: dict, rep: dict) -> list[str]:
    """What moved: one line per run whose status changed, whose gap (ok runs only) left its
    tolerance or whose prediction moved, or that went missing or is new."""
    now = {key(r): r for r in rep["runs"]}
    bad = []
    for k, b in baseline["runs"].items():
        r = now.get(k)
        if r is None:
            bad.append(f"{k}: not flown any more")
            continue
        if r["status"] != b["status"]:
            why = r.get("status_reason") or r.get("failure_reason")
            bad.append(f"{k}: status {b['status']} -> {r['status']} ({why})")
            continue
        if b["status"] != "ok":     # baselined as its status: the gap of an artefact is not compared
            continue
        if r.get("gap_pct") is None:
            bad.append(f"{k}: no gap measured any more")
        elif abs(r["gap_pct"] - b["gap_pct"]) > b["tolerance_pct"]:
            bad.append(f"{k}: gap {b['gap_pct']:+.3f} % -> {r['gap_pct']:+.3f} % (tolerance {b['tolerance_pct']} pp)")
        elif abs(r["cost_pred_N_per_km"] - b["cost_pred_N_per_km"]) > 1e-3 * abs(b["cost_pred_N_per_km"]):
            bad.append(f"{k}: prediction {b['cost_pred_N_per_km']:.4f} -> {r['cost_pred_N_per_km']:.4f} N/km")
    for k in now:
        if k not in baseline["runs"]:
            bad.append(f"{k}: new run without a baseline (re-record on purpose)")
    return bad
