"""What each prediction is worth (docs/design.md §5.5): per (aircraft, theta) one table of the methods side
by side -- steady state, chattering (at its energy), the global relaxed bound, relaxation (zeroth
order), averaging, the exact periodic optimum -- each planned and, where it is flyable, flown in
both simulators; and, per flown segment, where a flight loses against its plan.

The reference is the periodic optimum J* (the exact optimum of the point-mass model the flights
use; the steady state where no cycle beats it, `periodic.beats_steady` false). Every gap is in %
of J*, so that the split of an oscillating method's gap adds up exactly:

    theory      = 100 (J_pred - J*) / J*      the method's prediction against the exact optimum
    realisation = 100 (J_flown - J_pred) / J*  its flight against its prediction
    theory + realisation = 100 (J_flown - J*) / J*

J_flown is the energy-corrected headline cost (`cost_sim_corrected_N_per_km`, what gap % reads);
the realisation in % of J* is the flights table's gap % (in % of J_pred) times J_pred / J*. A
flown profile whose prediction differs from the plan's number for its method (the averaging wave
flown at a shorter wavelength, a steady point moved for its thrust margin) gets a row of its own
beside the planned one. Costs in N/km.

Inputs are plain data: the plan JSON (`Plan.to_json()`), the report rows of the flights and the
plan's not-flown list, so the table can be rebuilt from a report.json alone.
"""
from __future__ import annotations

import math

from aircraft.units import G0_M_PER_S2

SIMS = ("pointmass", "jsbsim")
# a flown profile's prediction this far (relative) from the plan's number is a different point
SAME_PREDICTION_REL = 1e-4
BOUND_STATUS = "bound (not flyable)"


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def reference(plan: dict) -> tuple[float | None, str]:
    """(J* in N/km or None, what it is): the periodic optimum's cost, the steady state's where no
    cycle beats it; None with the reason where the plan has no periodic optimum. A cycle whose
    optimality checks did not all pass (`periodic.best.checks_passed`) is the best found, never
    "the optimum"."""
    per = plan.get("periodic")
    if not per:
        return None, "no periodic optimum: not planned"
    best = per.get("best") or {}
    if per.get("error") or not _finite(best.get("cost_N_per_km")):
        return None, f"no periodic optimum: {per.get('error') or 'no cost'}"
    if per.get("beats_steady"):
        cycle = f"period {best['period_m'] / 1e3:.1f} km, {best['throttle_structure']}"
        if best.get("checks_passed") is True:
            return best["cost_N_per_km"], f"periodic optimum: {cycle}"
        failed = ", ".join(best.get("failed_checks") or ["not recorded"])
        return best["cost_N_per_km"], f"periodic best found (checks failed: {failed}): {cycle}"
    return best["cost_N_per_km"], "steady state (no cycle beats it: periodic.beats_steady false)"


def _planned(method: str, label: str, cost, flyable: bool, note: str | None = None) -> dict:
    return {"method": method, "label": label, "planned_N_per_km": cost if _finite(cost) else None,
            "flyable": flyable, "note": note}


def _km(v) -> str:
    return f"{v / 1e3:.2f}" if _finite(v) else "?"


def planned_methods(plan: dict) -> list[dict]:
    """The plan's number for each method, in the table's order (N/km; None with a note where the
    method has none)."""
    ss, ch = plan["steady_state"].get("best") or {}, plan["chattering"].get("best") or {}
    gb = plan["chattering"].get("global_relaxed_bound") or {"error": "not computed"}
    out = [_planned("steady", f"E {_km(ss.get('energy_m'))} km, h {_km(ss.get('altitude_m'))} km, "
                    f"M {ss.get('mach', math.nan):.3f}", ss.get("cost_N_per_km"), True),
           _planned("chattering", f"at its energy E {_km(ch.get('energy_m'))} km", ch.get("cost_N_per_km"), False),
           _planned("global bound", f"energies {_km(gb.get('coast_energy_m'))} (coast) / "
                    f"{_km(gb.get('thrust_energy_m'))} (thrust) km", gb.get("cost_N_per_km"), False, gb.get("error"))]
    rx = plan.get("relaxation")
    if rx is not None:
        b = rx.get("best") or {}
        ok = rx.get("feasible") and not b.get("degenerate")
        label = (f"zeroth order, E1 {_km(b.get('E1_m'))} km, dE {_km(b.get('dE_m'))} km" if rx.get("feasible")
                 else "zeroth order: no feasible cycle")
        note = rx.get("error") or ("degenerate: " + "; ".join(b.get("degenerate_reasons") or []) if
                                   b.get("degenerate") else None)
        out.append(_planned("relaxation", label, b.get("cost_N_per_km") if rx.get("feasible") else None, bool(ok),
                            note))
        fin = rx.get("finite_transient") or {}
        if ok and _finite(fin.get("cost_N_per_km")):
            out.append(_planned("relaxation", f"finite transients (R_f {_km(fin.get('final_range_m'))} km)",
                                fin["cost_N_per_km"], False, "a prediction of the same flights"))
        real = rx.get("realisable")
        if ok and real is not None:
            out.append(_planned("relaxation", f"realisable cycle ({real.get('throttle_structure') or 'none'}, "
                                f"period {_km(real.get('period_m'))} km)", real.get("cost_N_per_km"), True,
                                None if real.get("converged") else real.get("reason")))
    av = plan.get("averaging")
    if av is not None:
        wl = av.get("best_wavelength_m")
        out.append(_planned("averaging", f"E {_km(av.get('energy_m'))} km, wavelength "
                            f"{wl / 1e3 if _finite(wl) else math.nan:.0f} km", av.get("best_cost_N_per_km"), True,
                            av.get("error")))
    per = plan.get("periodic")
    if per is not None:
        J, what = reference(plan)
        cyc = per.get("best_cycle") or {}
        note = per.get("error") or (None if per.get("beats_steady") or not _finite(cyc.get("cost_N_per_km")) else
                                    f"best non-steady cycle {cyc['cost_N_per_km']:.3f} N/km, period "
                                    f"{_km(cyc.get('period_m'))} km")
        label = what if per.get("beats_steady") or J is None else "= steady state (beats_steady false)"
        out.append(_planned("periodic", label, J, True, note))
    return out


def _flown_cell(row: dict | None, pred: float, ref: float | None) -> dict:
    """One simulator's flight of a method: its corrected cost, status and the realisation."""
    if row is None:
        return {"cost_N_per_km": None, "status": "missing", "realisation_pct": None, "total_pct": None}
    J = row.get("cost_sim_corrected_N_per_km")
    ok = _finite(J) and _finite(ref) and _finite(pred)
    return {"cost_N_per_km": J if _finite(J) else None, "status": row.get("status") or "failed",
            "realisation_pct": 100.0 * (J - pred) / ref if ok else None,
            "total_pct": 100.0 * (J - ref) / ref if ok else None}


# why a flyable method's prediction can lie below J*, the exact optimum of the point mass it flies on
BELOW_J_STAR = {
    "relaxation": "the zeroth-order splice (transients of zero range, corners at the switches) promises more "
                  "than the point mass can fly",
    "averaging": "a frozen-energy wave balances its energy only over the period; it is no closed point-mass cycle",
}
REALISABLE = "realisable"     # planner.flyable.REALISABLE: the label suffix of a realisable relaxation flight


def flight_label(row: dict) -> str | None:
    """The flight label of a side-by-side row: the relaxation optimum's command-law flight for its
    zeroth-order row, its realisable flight for the realisable row; None for the other methods."""
    if row["method"] != "relaxation":
        return None
    return f"optimum, {REALISABLE}" if row["label"].startswith("realisable") else "optimum"


def _flights_of(method: str, label: str | None, runs: list[dict]) -> dict[str, dict]:
    """The flights that fly `method`'s planned point, by simulator (relaxation: the flights of
    `label`, not the paper's pairs)."""
    out = {}
    for r in runs:
        if r.get("method") == method and (label is None or r.get("label") == label):
            out.setdefault(r.get("sim"), r)
    return out


def _not_flown(method: str, label: str | None, skipped: list[dict]) -> str:
    for s in skipped:
        if s.get("method") == method and (label is None or s.get("label") in (label, "all")):
            return f"not flown: {s.get('reason')}"
    return "not flown"


def _entry(p: dict, pred, ref, flights: dict | None, status: str | None) -> dict:
    e = dict(p, planned_N_per_km=pred if _finite(pred) else None)
    e["theory_pct"] = 100.0 * (pred - ref) / ref if _finite(pred) and _finite(ref) else None
    e["flown"] = {sim: (_flown_cell(flights.get(sim), pred, ref) if flights else
                        {"cost_N_per_km": None, "status": status, "realisation_pct": None, "total_pct": None})
                  for sim in SIMS}
    return e


def method_table(plan: dict, runs: list[dict], skipped: list[dict]) -> dict:
    """The side-by-side table of one (aircraft, theta): `runs` are the report rows of this plan's
    flights, `skipped` its not-flown list. Rows in the module docstring's order."""
    ref, what = reference(plan)
    rows = []
    for p in planned_methods(plan):
        label = flight_label(p)
        flights = _flights_of(p["method"], label, runs) if p["flyable"] else {}
        if not p["flyable"]:
            status = BOUND_STATUS if p["method"] != "relaxation" else "a prediction, not a flight"
            rows.append(_entry(p, p["planned_N_per_km"], ref, None, status))
            continue
        if not flights:
            rows.append(_entry(p, p["planned_N_per_km"], ref, None, _not_flown(p["method"], label, skipped)))
            continue
        r0 = next(iter(flights.values()))
        pred = r0.get("cost_pred_N_per_km")
        plan_J = p["planned_N_per_km"]
        if _finite(plan_J) and _finite(pred) and abs(pred - plan_J) <= SAME_PREDICTION_REL * abs(plan_J):
            rows.append(_entry(p, pred, ref, flights, None))
            continue
        rows.append(_entry(p, plan_J, ref, None, f"not flown as planned: flown as {r0.get('label')}"))
        rows.append(_entry(dict(p, label=f"as flown: {r0.get('label')}", note=None), pred, ref, flights, None))
    for r in rows:
        below = _finite(r["planned_N_per_km"]) and _finite(ref) and r["planned_N_per_km"] < ref * (1 - 1e-9)
        if r["flyable"] and below:
            why = f"below J*: {BELOW_J_STAR.get(r['method'], 'an approximation that promises too much')}"
            r["note"] = f"{r['note']}; {why}" if r.get("note") else why
    return {"aircraft": plan["aircraft"], "theta_N_per_s": plan["theta_N_per_s"],
            "reference_N_per_km": ref, "reference": what, "rows": rows,
            "relaxation_chains": relaxation_chains(runs, ref)}


CHAIN_STEPS = ("zeroth order", "finite transients", "realisable cycle", "flown point mass", "flown JSBSim")


def relaxation_chains(runs: list[dict], ref: float | None) -> list[dict]:
    """Per relaxation cycle flown by both laws (the optimum, the paper's pairs): the chain zeroth
    order (the paper) -> finite transients -> realisable cycle (exact point mass, same structure)
    -> its flight on the point mass -> in JSBSim, each step's cost (N/km), its share of J*
    ((this - previous) / J*, %) and, for the flights, their status; the command-law flights
    beside it (corrected cost and status per simulator)."""
    by = {}
    for r in runs:
        if r.get("method") == "relaxation":
            by.setdefault(r["label"], {})[r.get("sim")] = r
    chains = []
    for label, command in by.items():
        real = by.get(f"{label}, {REALISABLE}")
        if label.endswith(REALISABLE) or real is None:
            continue
        any_cmd = next(iter(command.values()))
        any_real = next(iter(real.values()))
        costs = [any_cmd.get("cost_pred_N_per_km"), any_cmd.get("cost_pred_finite_N_per_km"),
                 any_real.get("cost_pred_N_per_km"),
                 (real.get("pointmass") or {}).get("cost_sim_corrected_N_per_km"),
                 (real.get("jsbsim") or {}).get("cost_sim_corrected_N_per_km")]
        statuses = [None, None, None, (real.get("pointmass") or {}).get("status"),
                    (real.get("jsbsim") or {}).get("status")]
        steps, prev = [], None
        for name, c, st in zip(CHAIN_STEPS, costs, statuses, strict=True):
            ok = _finite(c) and _finite(ref)
            steps.append({"step": name, "cost_N_per_km": c if _finite(c) else None, "status": st,
                          "vs_J_star_pct": 100.0 * (c - ref) / ref if ok else None,
                          "step_pct": 100.0 * (c - prev) / ref if ok and _finite(prev) else None})
            prev = c if _finite(c) else prev
        chains.append({"cycle": label, "steps": steps,
                       "command_law": {sim: {"cost_N_per_km": r.get("cost_sim_corrected_N_per_km"),
                                             "status": r.get("status")} for sim, r in command.items()}})
    return chains


# -- where a flight loses: per segment -----------------------------------------------------------
def segment_breakdown(profile, result) -> dict | None:
    """Per profile segment, averaged over the measured cycles: the planned fuel (N), time (s) and
    range (m) of the segment (`Segment.predicted`), the flown ones (from the runner's exact switch
    records), and the segment's share of the headline gap (N/km):

        contribution_i = [(C_flown_i - C_pred_i) - J_pred (R_flown_i - R_pred_i)] / R_flown

    with C = fuel + theta t per segment, J_pred = sum C_pred / sum R_pred (the segments' own
    prediction: the finite-transient one for relaxation) and R_flown the flown range of a cycle:
    the contributions add up to J_headline - J_pred exactly (sum C_pred = J_pred sum R_pred).
    None when no measured cycle was completed."""
    from sim_validation.measure.measurement import measured_switches

    w = measured_switches(result)
    if w is None:
        return None
    first, last, n = w
    sw = [s for s in result.switches if first.time_s <= s.time_s <= last.time_s]
    th, k = result.theta_N_per_s, len(profile.segments)
    flown = [[0.0, 0.0, 0.0, [], []] for _ in range(k)]
    for a, b in zip(sw[:-1], sw[1:], strict=True):
        f = flown[a.segment]
        f[0] += b.fuel_N - a.fuel_N
        f[1] += b.time_s - a.time_s
        f[2] += b.range_m - a.range_m
        f[3].append(a.energy_m)
        f[4].append(b.energy_m)
    pred = [(s.predicted.fuel_N, s.predicted.time_s, s.predicted.range_m) for s in profile.segments]
    j_pred = sum(f + th * t for f, t, _ in pred) / sum(r for _, _, r in pred)
    r_flown = sum(f[2] for f in flown) / n
    segs = []
    for s, (pf, pt, pr), (ff, ft, fr, e0, e1) in zip(profile.segments, pred, flown, strict=True):
        ff, ft, fr = ff / n, ft / n, fr / n
        contrib = ((ff + th * ft) - (pf + th * pt) - j_pred * (fr - pr)) / r_flown
        segs.append({"label": s.label, "law": s.law, "planned_fuel_N": pf, "planned_time_s": pt,
                     "planned_range_m": pr, "flown_fuel_N": ff, "flown_time_s": ft, "flown_range_m": fr,
                     "flown_entry_energy_m": float(sum(e0) / len(e0)) if e0 else None,
                     "flown_exit_energy_m": float(sum(e1) / len(e1)) if e1 else None,
                     "contribution_N_per_km": 1e3 * contrib})
    c_flown = sum((s["flown_fuel_N"] + th * s["flown_time_s"]) for s in segs)
    return {"cycles": n, "segments_prediction_N_per_km": 1e3 * j_pred,
            "headline_N_per_km": 1e3 * c_flown / r_flown, "segments": segs}


# -- Markdown ------------------------------------------------------------------------------------
def _f(v, fmt: str) -> str:
    return fmt.format(v) if _finite(v) else "-"


TABLE_TEXT = (
    "J* is the reference: the exact periodic optimum of the point-mass model (the steady state "
    "where no cycle beats it; \"best found\" where its optimality checks failed). "
    "theory % = (planned - J*) / J*; realisation % = (flown - planned) / J*; "
    "vs J* % = (flown - J*) / J* = theory + realisation. Flown costs are the energy-corrected headline "
    "(as in the flights table, whose gap % is in % of the prediction, not of J*); the status is the "
    "flight's (reasons in the flights table). Chattering and the global bound are relaxed bounds, "
    "not flyable.")


def markdown_lines(tables: list[dict]) -> list[str]:
    """report.md's section "What each prediction is worth": one table per (aircraft, theta)."""
    L = ["## What each prediction is worth (methods side by side)", "", TABLE_TEXT, ""]
    for t in tables:
        L += [f"### {t['aircraft']}, theta {t['theta_N_per_s']:.2f} N/s "
              f"({t['theta_N_per_s'] / G0_M_PER_S2:.2f} kg/s)", "",
              f"J* = {_f(t['reference_N_per_km'], '{:.3f}')} N/km: {t['reference']}.", "",
              "| method | point | planned N/km | theory % | point mass N/km | status | realisation % | vs J* % | "
              "JSBSim N/km | status | realisation % | vs J* % |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in t["rows"]:
            notes = [r["note"]] if r.get("note") else []
            statuses = {c["status"] for c in r["flown"].values()}
            shared = None
            if len(statuses) == 1 and all(c["cost_N_per_km"] is None for c in r["flown"].values()):
                shared, _, why = (statuses.pop() or "-").partition(": ")   # the reason once, not per simulator
                notes += [why] if why and why not in notes else []
            cells = []
            for sim in SIMS:
                c = r["flown"][sim]
                cells += [_f(c["cost_N_per_km"], "{:.3f}"), shared or c["status"] or "-",
                          _f(c["realisation_pct"], "{:+.2f}"), _f(c["total_pct"], "{:+.2f}")]
            label = r["label"] + (f" ({'; '.join(notes)})" if notes else "")
            L.append(f"| {r['method']} | {label} | {_f(r['planned_N_per_km'], '{:.3f}')} | "
                     f"{_f(r['theory_pct'], '{:+.2f}')} | " + " | ".join(cells) + " |")
        L.append("")
        L += chain_lines(t.get("relaxation_chains") or [])
    return L


def chain_lines(chains: list[dict]) -> list[str]:
    """The relaxation chains of one table as Markdown: one line per cycle."""
    if not chains:
        return []
    L = ["Relaxation, step by step (cost N/km, then the step's share of J* in %; flights with their "
         "status; the command-altitude flight of the same cycle beside it):", ""]
    for c in chains:
        parts = []
        for s in c["steps"]:
            cell = f"{s['step']} {_f(s['cost_N_per_km'], '{:.3f}')}"
            if s["step_pct"] is not None:
                cell += f" ({s['step_pct']:+.2f})"
            if s["status"]:
                cell += f" {s['status']}"
            parts.append(cell)
        cmd = ", ".join(f"{sim} {_f(v['cost_N_per_km'], '{:.3f}')} {v['status']}"
                        for sim, v in sorted(c["command_law"].items()))
        L.append(f"- {c['cycle']}: " + " -> ".join(parts) + f"; command altitudes: {cmd}")
    L.append("")
    return L


def segment_lines(runs: list[dict]) -> list[str]:
    """report.md's per-segment breakdown of the multi-segment flights of the side-by-side table
    (relaxation optimum): planned against flown fuel, time and range per cycle."""
    L = ["## Where the relaxation flights lose (per segment, mean of the measured cycles)", "",
         "Planned: the segments' own prediction (relaxation: the finite-transient cycle, transients A "
         "and C at their flown range); contribution: the segment's share of headline - that prediction "
         "in N/km, [(C_flown - C_planned) - J_planned (R_flown - R_planned)] / R_flown with C = fuel + "
         "theta t; the contributions add up to the headline's excess.", ""]
    shown = [r for r in runs if (r.get("segments") or {}).get("segments") and len(r["segments"]["segments"]) > 1
             and r.get("method") == "relaxation" and r.get("label") == "optimum"]
    if not shown:
        return []
    for r in shown:
        sb = r["segments"]
        L += [f"### {r['aircraft']} theta {r['theta_N_per_s']:.2f} N/s, {r['method']} {r['label']}, {r['sim']} "
              f"({r['status']}): headline {sb['headline_N_per_km']:.3f} N/km against "
              f"{sb['segments_prediction_N_per_km']:.3f} N/km planned by its segments", "",
              "| segment | law | fuel N planned / flown | time s planned / flown | range km planned / flown | "
              "E in / out flown km | contribution N/km |", "|---|---|---|---|---|---|---|"]
        for s in sb["segments"]:
            L.append(f"| {s['label']} | {s['law']} | {s['planned_fuel_N']:.0f} / {s['flown_fuel_N']:.0f} | "
                     f"{s['planned_time_s']:.1f} / {s['flown_time_s']:.1f} | "
                     f"{s['planned_range_m'] / 1e3:.2f} / {s['flown_range_m'] / 1e3:.2f} | "
                     f"{_f(s['flown_entry_energy_m'] and s['flown_entry_energy_m'] / 1e3, '{:.2f}')} / "
                     f"{_f(s['flown_exit_energy_m'] and s['flown_exit_energy_m'] / 1e3, '{:.2f}')} | "
                     f"{s['contribution_N_per_km']:+.3f} |")
        L.append("")
    return L
