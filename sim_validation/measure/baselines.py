"""Regression baselines of the main job and of the quick validation (design §9).

A baseline file pins the numbers a validate report is judged by, predictions included:

- per flight (aircraft|method|label|theta N/s|simulator): its status, its prediction
  (`cost_pred_N_per_km`, relative PREDICTION_REL), its energy-corrected flown cost and its gap
  (`cost_sim_corrected_N_per_km`, `gap_pct`; percentage points of the prediction, FLOWN_PP per
  kind of flight). A row that is not `ok` keeps its numbers too: an off-plan flight's prediction
  and flown cost are the report's, and they must not move unseen;
- per plan (aircraft|theta N/s): the steady optimum, the chattering optimum, the global relaxed
  bound, the relaxation optimum (E1, dE, its zeroth-order, finite-transient and realisable
  costs, whether it is degenerate), the averaging sweep's best, the periodic optimum J* and its
  period (`PLAN_FIELDS`, each with its tolerance and why).

`compare(baseline, report)` returns one line per number outside its tolerance (naming the row,
the field, the recorded and the new value, the tolerance), per status changed, per row or plan
missing or new, or one line for a file of another format, each saying how to re-record on
purpose (`make baselines`); `record(path, report)` writes a new file and returns the same lines
against the old one, so that a re-recording shows every number it moves.

Files: tests/baselines/validate_F4PM.json (the full `cruise-dash validate` of F4PM at both
theta: the main job, checked by `make test`) and tests/baselines/validate_quick.json (the quick
preset of both aircraft, `make test-all`).
"""
from __future__ import annotations

import datetime as _dt
import math
from pathlib import Path

from aircraft.fileio import strict_json, write_json_atomic

BASELINE_FORMAT = 2     # the file's layout; a file of another (older) layout is re-recorded whole
RERECORD = "re-record on purpose with `make baselines` and say in the commit why it moved"

# The planner is deterministic on one machine; these absorb rounding across machines and nothing
# a real change makes: a 1 % change of the transient costs moves the relaxation's zeroth-order
# cost by ~1e-3, a 20 % change of a tracking gain its flown cost by ~0.1-1 pp.
PREDICTION_REL = 1e-4
FLOWN_PP = {"steady": 0.2, "periodic": 0.5, "relaxation, realisable": 0.5, "relaxation": 1.0, "averaging": 1.0}
OSCILLATION_PP = 1.0         # any other method's flights

# (JSON path in the plan, tolerance, kind, why): kind "rel" relative, "abs" absolute (units of the
# field), "exact" equal
PLAN_FIELDS = (
    (("steady_state_best", "cost_N_per_km"), PREDICTION_REL, "rel", "a polished optimum"),
    (("steady_state_best", "energy_m"), 5.0, "abs", "the polish resolves the best energy to metres"),
    (("chattering_best", "cost_N_per_km"), PREDICTION_REL, "rel", "an exact hull"),
    (("global_relaxed_bound", "cost_N_per_km"), PREDICTION_REL, "rel", "an exact hull"),
    (("relaxation", "best", "E1_m"), 30.0, "abs",
     "Nelder-Mead to 1 m on a map whose floor is flat: rounding may slide the optimum tens of metres"),
    (("relaxation", "best", "dE_m"), 30.0, "abs", "as E1"),
    (("relaxation", "best", "cost_N_per_km"), PREDICTION_REL, "rel", "the zeroth-order cost at the optimum"),
    (("relaxation", "best", "degenerate"), None, "exact", "a degenerate optimum is another outcome"),
    (("relaxation", "finite_transient", "cost_N_per_km"), PREDICTION_REL, "rel", "a converged NLP"),
    (("relaxation", "realisable", "cost_N_per_km"), PREDICTION_REL, "rel", "a converged, checked NLP"),
    (("averaging", "best_cost_N_per_km"), PREDICTION_REL, "rel", "a converged NLP"),
    (("averaging", "best_wavelength_m"), None, "exact", "the sweep's own wavelength"),
    (("periodic", "beats_steady"), None, "exact", "whether a cycle pays is the answer"),
    (("periodic", "best", "cost_N_per_km"), PREDICTION_REL, "rel", "J*: a converged, checked NLP"),
    (("periodic", "best", "period_m"), 3e-3, "rel", "the free period sits on a flat J(P)"),
)


def run_key(r: dict) -> str:
    """The baseline key of a report row: aircraft|method|label|theta (N/s)|simulator."""
    return f"{r['aircraft']}|{r['method']}|{r['label']}|{r['theta_N_per_s']:.4f}|{r['sim']}"


def plan_key(p: dict) -> str:
    """The baseline key of a report plan: aircraft|theta (N/s)."""
    return f"{p['aircraft']}|{p['theta_N_per_s']:.4f}"


def flown_pp(r: dict) -> float:
    """The tolerance (pp) of a flight's flown cost and gap: its kind's FLOWN_PP."""
    realisable = r["method"] == "relaxation" and r["label"].endswith("realisable")
    kind = "relaxation, realisable" if realisable else r["method"]
    return FLOWN_PP.get(kind, OSCILLATION_PP)


def _dig(d, path):
    for k in path:
        if not isinstance(d, dict):
            return None
        d = d.get(k)
    return d


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _run_entry(r: dict) -> dict:
    return {"status": r["status"], "reason": r.get("status_reason") or r.get("failure_reason"),
            "cost_pred_N_per_km": r.get("cost_pred_N_per_km"),
            "cost_sim_corrected_N_per_km": r.get("cost_sim_corrected_N_per_km"), "gap_pct": r.get("gap_pct"),
            "tolerance_pp": flown_pp(r), "prediction_rel": PREDICTION_REL}


def _plan_entry(p: dict) -> dict:
    return {".".join(path): _dig(p, path) for path, *_ in PLAN_FIELDS}


def baseline_doc(rep: dict) -> dict:
    """The baseline document of a validate report (module docstring)."""
    now = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    return strict_json({"format": BASELINE_FORMAT, "recorded_utc": now,
                        "inputs": rep["inputs"], "runs": {run_key(r): _run_entry(r) for r in rep["runs"]},
                        "plans": {plan_key(p): _plan_entry(p) for p in rep["plans"]},
                        "plan_tolerances": {".".join(path): {"tolerance": tol, "kind": kind, "why": why}
                                            for path, tol, kind, why in PLAN_FIELDS}})


def record(path: Path, rep: dict) -> list[str]:
    """Write the baselines of a validate report to `path` (atomically) and return what moved
    against the file it replaces (every number, one line each; empty for a new file)."""
    doc = baseline_doc(rep)
    moved = compare(_read(path), rep) if Path(path).is_file() else []
    if moved and moved[0].startswith(FORMAT_MOVED):
        moved = [f"{path}: {moved[0]}; every number re-recorded in format {BASELINE_FORMAT}"]
    write_json_atomic(path, doc)
    return moved


FORMAT_MOVED = "the baselines were recorded in format"


def _read(path: Path) -> dict:
    import json

    return json.loads(Path(path).read_text())


def _moved_number(where: str, field: str, old, new, tol: float, kind: str, unit: str = "") -> str | None:
    """The line for a number outside its tolerance (kind "rel" or "abs"), None if it held."""
    if not _finite(old) and not _finite(new):
        return None
    if not (_finite(old) and _finite(new)):
        return f"{where}: {field} recorded {old}, now {new}; {RERECORD}"
    diff = abs(new - old) / abs(old) if kind == "rel" and old != 0 else abs(new - old)
    if diff <= tol:
        return None
    bound = f"{tol:g} relative" if kind == "rel" else f"{tol:g}{unit}"
    return f"{where}: {field} recorded {old:.6g}, now {new:.6g} (tolerance {bound}); {RERECORD}"


def _compare_run(k: str, b: dict, r: dict) -> list[str]:
    out = []
    if r["status"] != b["status"]:
        why = r.get("status_reason") or r.get("failure_reason")
        out.append(f"{k}: status recorded {b['status']}, now {r['status']} ({why}); {RERECORD}")
    for field, tol, kind, unit in (("cost_pred_N_per_km", b.get("prediction_rel", PREDICTION_REL), "rel", ""),
                                   ("gap_pct", b["tolerance_pp"], "abs", " pp")):
        line = _moved_number(k, field, b.get(field), r.get(field), tol, kind, unit)
        if line:
            out.append(line)
    old, new, pred = b.get("cost_sim_corrected_N_per_km"), r.get("cost_sim_corrected_N_per_km"), b.get(
        "cost_pred_N_per_km")
    if _finite(pred) and pred:   # the flown cost in pp of the prediction, as the gap
        line = _moved_number(k, "cost_sim_corrected_N_per_km", old, new, b["tolerance_pp"] / 100.0 * abs(pred),
                             "abs", " N/km")
        if line:
            out.append(line)
    return out


def compare(baseline: dict, rep: dict) -> list[str]:
    """What moved: one line per number outside its tolerance, per status changed, per row or
    plan missing or new (module docstring)."""
    if baseline.get("format") != BASELINE_FORMAT:
        return [f"{FORMAT_MOVED} {baseline.get('format', 1)}, this code reads format {BASELINE_FORMAT}; {RERECORD}"]
    now = {run_key(r): r for r in rep["runs"]}
    bad = []
    for k, b in baseline["runs"].items():
        if k not in now:
            bad.append(f"{k}: not flown any more; {RERECORD}")
            continue
        bad += _compare_run(k, b, now[k])
    bad += [f"{k}: a new flight without a baseline; {RERECORD}" for k in now if k not in baseline["runs"]]
    plans = {plan_key(p): p for p in rep.get("plans", [])}
    for k, b in baseline.get("plans", {}).items():
        p = plans.get(k)
        if p is None:
            bad.append(f"{k}: not planned any more; {RERECORD}")
            continue
        for path, tol, kind, _ in PLAN_FIELDS:
            field, old, new = ".".join(path), b.get(".".join(path)), _dig(p, path)
            if kind == "exact":
                if old != new:
                    bad.append(f"{k}: {field} recorded {old}, now {new}; {RERECORD}")
                continue
            line = _moved_number(k, field, old, new, tol, kind, " m" if field.endswith("_m") else "")
            if line:
                bad.append(line)
    return bad
