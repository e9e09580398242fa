"""Regression on every number of the main job and of the quick validation (sim_validation.measure.baselines).

The main job -- the full `cruise-dash validate` of F4PM at theta 0 and 1.6 kg/s, every method,
both simulators, as `make validate` runs it -- is flown once by `make test` (the `main_job`
fixture) and compared with tests/baselines/validate_F4PM.json: every flight's status,
prediction, corrected flown cost and gap, and the plans' optima. The quick validation of both
aircraft is compared with tests/baselines/validate_quick.json in `make test-all`. Re-record on
purpose with `make baselines`, and say in the commit why each number moved.
"""
import json
import math

import pytest
from conftest import ROOT

from sim_validation.measure.baselines import PLAN_FIELDS, RERECORD, baseline_doc, compare

MAIN_JOB_BASELINE = ROOT / "tests" / "baselines" / "validate_F4PM.json"
QUICK_BASELINE = ROOT / "tests" / "baselines" / "validate_quick.json"
J_STAR_MARGIN = 1e-3      # a flown point-mass cycle may undercut J* by the energy correction's error only


def test_the_main_job_matches_its_baselines(main_job):
    moved = compare(json.loads(MAIN_JOB_BASELINE.read_text()), main_job["report"])
    assert not moved, "\n".join(moved)


@pytest.mark.slow
def test_the_quick_validation_matches_its_baselines(quick_validation):
    moved = compare(json.loads(QUICK_BASELINE.read_text()), quick_validation["report"])
    assert not moved, "\n".join(moved)


def test_the_main_job_baseline_covers_every_flight_and_plan():
    doc = json.loads(MAIN_JOB_BASELINE.read_text())
    keys = [k.split("|") for k in doc["runs"]]
    assert {k[0] for k in keys} == {"F4PM"} and {k[4] for k in keys} == {"jsbsim", "pointmass"}
    assert {round(float(k[3]), 2) for k in keys} == {0.0, 15.69}
    assert {k[1] for k in keys} == {"steady", "relaxation", "averaging", "periodic"}
    assert any(k[2].endswith("realisable") for k in keys)
    assert set(doc["plans"]) == {"F4PM|0.0000", "F4PM|15.6906"}
    # an off-plan row keeps its numbers
    off = [b for b in doc["runs"].values() if b["status"] != "ok"]
    assert off and all(math.isfinite(b["cost_pred_N_per_km"]) for b in off)


def _report_like(doc: dict) -> dict:
    """A report whose rows and plans are the baseline's own numbers."""
    runs = []
    for k, b in doc["runs"].items():
        a, method, label, theta, sim = k.split("|")
        runs.append({"aircraft": a, "method": method, "label": label, "theta_N_per_s": float(theta), "sim": sim,
                     "status": b["status"], "cost_pred_N_per_km": b["cost_pred_N_per_km"],
                     "cost_sim_corrected_N_per_km": b["cost_sim_corrected_N_per_km"], "gap_pct": b["gap_pct"]})
    plans = []
    for k, b in doc["plans"].items():
        a, theta = k.split("|")
        p = {"aircraft": a, "theta_N_per_s": float(theta)}
        for path, *_ in PLAN_FIELDS:
            d = p
            for part in path[:-1]:
                d = d.setdefault(part, {})
            d[path[-1]] = b[".".join(path)]
        plans.append(p)
    return {"inputs": doc["inputs"], "runs": runs, "plans": plans}


def test_compare_names_the_row_the_field_both_values_and_how_to_rerecord():
    doc = json.loads(MAIN_JOB_BASELINE.read_text())
    rep = _report_like(doc)
    assert compare(doc, rep) == []
    k = next(k for k, b in doc["runs"].items() if b["status"] != "ok" and b["gap_pct"] is not None)
    row = next(r for r in rep["runs"] if f"{r['aircraft']}|{r['method']}|{r['label']}" in k and k.endswith(r["sim"]))
    row["gap_pct"] += 2 * doc["runs"][k]["tolerance_pp"]           # an off-plan row's number moves
    rep["plans"][0]["relaxation"]["best"]["cost_N_per_km"] *= 1.01  # the transients scaled by 1 %
    moved = compare(doc, rep)
    assert len(moved) == 2, moved
    gap = next(m for m in moved if "gap_pct" in m)
    assert gap.startswith(k) and f"recorded {doc['runs'][k]['gap_pct']:.6g}" in gap and RERECORD in gap
    assert any(m.startswith("F4PM|0.0000: relaxation.best.cost_N_per_km recorded") for m in moved)


def test_compare_flags_a_status_change_a_missing_and_a_new_flight():
    doc = json.loads(MAIN_JOB_BASELINE.read_text())
    rep = _report_like(doc)
    gone = rep["runs"].pop(0)
    rep["runs"][0] = dict(rep["runs"][0], status="failed", status_reason="diverged")
    rep["runs"].append(dict(gone, label="a new one"))
    moved = compare(doc, rep)
    assert any("not flown any more" in m for m in moved)
    assert any("status recorded" in m and "now failed (diverged)" in m for m in moved)
    assert any("a new flight without a baseline" in m for m in moved)


def test_baseline_doc_keeps_the_numbers_of_every_row(main_job):
    doc = baseline_doc(main_job["report"])
    assert len(doc["runs"]) == len(main_job["report"]["runs"])
    for r in main_job["report"]["runs"]:
        if r.get("cost_sim_corrected_N_per_km") is not None:
            assert doc["runs"][f"{r['aircraft']}|{r['method']}|{r['label']}|{r['theta_N_per_s']:.4f}|{r['sim']}"][
                "gap_pct"] == r["gap_pct"]


def _j_star(rep: dict) -> dict:
    return {(t["aircraft"], t["theta_N_per_s"]): t["reference_N_per_km"] for t in rep["methods_side_by_side"]}


def _no_point_mass_flight_beats_j_star(rep: dict) -> None:
    """J* is a lower bound for every closed point-mass cycle, up to the energy correction."""
    ref = _j_star(rep)
    for r in rep["runs"]:
        J = r.get("cost_sim_corrected_N_per_km")
        if r["sim"] == "pointmass" and J is not None and r.get("cycles_completed") == r.get("cycles"):
            assert J >= ref[(r["aircraft"], r["theta_N_per_s"])] * (1 - J_STAR_MARGIN), r["label"]


def _flyable_predictions_below_j_star_say_why(rep: dict) -> None:
    for t in rep["methods_side_by_side"]:
        ref = t["reference_N_per_km"]
        for row in t["rows"]:
            if row["flyable"] and row["planned_N_per_km"] is not None and row["planned_N_per_km"] < ref * (1 - 1e-9):
                assert row["note"] and "below J*" in row["note"], row


def test_no_point_mass_flight_of_the_main_job_beats_j_star(main_job):
    _no_point_mass_flight_beats_j_star(main_job["report"])
    _flyable_predictions_below_j_star_say_why(main_job["report"])


@pytest.mark.slow
def test_no_point_mass_flight_of_the_quick_validation_beats_j_star(quick_validation):
    _no_point_mass_flight_beats_j_star(quick_validation["report"])
    _flyable_predictions_below_j_star_say_why(quick_validation["report"])


def _steady_and_realisable_flights_measure_their_plans(rep: dict, steady_pct: float) -> None:
    """Steady flights within `steady_pct` of their prediction and both simulators within 1 % of
    each other; the realisable relaxation flights `ok` within 0.5 % (point mass) / 1.5 % (JSBSim)."""
    for r in rep["runs"]:
        if r["method"] == "steady":
            assert r["status"] == "ok" and abs(r["gap_pct"]) <= steady_pct, r
        if r["method"] == "relaxation" and r["label"].endswith("realisable"):
            bound = 0.5 if r["sim"] == "pointmass" else 1.5
            assert r["status"] == "ok" and abs(r["gap_pct"]) <= bound, (r["label"], r["sim"], r["status_reason"])
            assert r["cycle_energy_error_m"] <= r["cycle_energy_tolerance_m"]
    pairs = {}
    for r in rep["runs"]:
        if r["method"] == "steady":
            pairs.setdefault((r["aircraft"], r["theta_N_per_s"]), {})[r["sim"]] = r["cost_sim_corrected_N_per_km"]
    for p in pairs.values():
        assert p["jsbsim"] == pytest.approx(p["pointmass"], rel=0.01)


def test_the_main_job_flies_its_steady_and_realisable_flights_as_planned(main_job):
    _steady_and_realisable_flights_measure_their_plans(main_job["report"], 0.5)


@pytest.mark.slow
def test_the_quick_validation_flies_its_steady_flights_as_planned(quick_validation):
    for r in quick_validation["report"]["runs"]:
        if r["method"] == "steady":
            assert r["status"] == "ok" and abs(r["gap_pct"]) <= 1.0, r


def test_no_ok_run_with_a_gap_beyond_15_percent(main_job):
    """An `ok` number is a result; a gap that large is an artefact."""
    for r in main_job["report"]["runs"]:
        if r["status"] == "ok":
            assert abs(r["gap_pct"]) <= 15.0, r


def test_relaxation_optimum_is_a_relaxation_cycle(main_job):
    """Not degenerate, at or above the chattering bound over its energies and the global relaxed
    bound, and its realisable cycle at or above J*."""
    ref = _j_star(main_job["report"])
    for p in main_job["report"]["plans"]:
        rx = p["relaxation"]
        b = rx["best"]
        assert rx["feasible"] and not b["degenerate"], b
        assert b["dE_m"] > rx["dE_min_m"] + 100.0
        assert b["cost_N_per_km"] >= rx["chattering_min_over_cycle_N_per_km"] - 1e-9
        assert b["cost_N_per_km"] >= p["global_relaxed_bound"]["cost_N_per_km"]
        assert rx["realisable"]["converged"]
        assert rx["realisable"]["cost_N_per_km"] >= ref[(p["aircraft"], p["theta_N_per_s"])] * (1 - 1e-6)


def test_the_main_job_records_how_its_tables_were_evaluated(main_job):
    """Each plan says which path its NLPs took (`aircraft.bspline_c`): the compiled C tables
    where this machine has a C compiler, the plain casadi.bspline otherwise."""
    from aircraft import bspline_c

    for p in main_job["report"]["plans"]:
        assert p["table_evaluation"] == bspline_c.backend()
        assert p["table_evaluation"].startswith("compiled C" if bspline_c._compiler() else "casadi.bspline")


# the quick preset against the full one, per method: where the quick plan's coarser grids and
# shorter sweeps may move an optimum, and by how much at most (issue 30: the relaxation optimum
# within 0.3 % in cost and 0.3 km in E1 and dE)
QUICK_AGREES = {
    ("steady_state", "best", "cost_N_per_km"): 1e-4,       # the same polish from a coarser energy grid
    ("chattering", "best", "cost_N_per_km"): 2e-3,         # a coarser energy grid under the same hull
    ("relaxation", "best", "cost_N_per_km"): 3e-3,
    ("periodic", "best", "cost_N_per_km"): 2e-3,           # fewer starts and no mesh-doubling check
}
QUICK_RELAXATION_KM = 0.3


@pytest.mark.slow
def test_the_quick_preset_agrees_with_the_full_one(main_job):
    from aircraft.tables import load_model
    from planner.plan import QUICK_N_ENERGIES, PlanRequest, compute_plan

    model = load_model("F4PM")
    for p in main_job["report"]["plans"]:
        ask = PlanRequest(theta_N_per_s=p["theta_N_per_s"], n_energies=QUICK_N_ENERGIES, quick=True)
        quick = compute_plan(model, ask).to_json()
        full = {"steady_state": {"best": p["steady_state_best"]}, "chattering": {"best": p["chattering_best"]},
                "relaxation": p["relaxation"], "periodic": p["periodic"]}
        for path, rel in QUICK_AGREES.items():
            a, b = full, quick
            for k in path:
                a, b = a[k], b[k]
            assert b == pytest.approx(a, rel=rel), (p["theta_N_per_s"], path, a, b)
        for k in ("E1_m", "dE_m"):
            assert abs(quick["relaxation"]["best"][k] - full["relaxation"]["best"][k]) <= QUICK_RELAXATION_KM * 1e3
        # the quick averaging sweep stops at 80 km: it cannot go below the full sweep's best
        assert quick["averaging"]["best_cost_N_per_km"] >= p["averaging"]["best_cost_N_per_km"] * (1 - 1e-9)
