"""Regression on the status and the (energy-corrected) predicted-versus-simulated cost gap of
every validated profile; a run that is not `ok` is pinned by its status alone.

Baselines: tests/baselines/validate_quick.json. Re-record them on purpose (after a change that
is meant to move the gaps) with

    PYTHONPATH=$PWD .venv/bin/python -m sim_validation.cli validate --quick --aircraft all \
        --out logs/baselines --record-baselines tests/baselines/validate_quick.json
"""
import json

import pytest
from conftest import ROOT

from aircraft.registry import AIRCRAFT_NAMES
from sim_validation.baselines import compare

BASELINE = ROOT / "tests" / "baselines" / "validate_quick.json"


def test_gaps_match_the_baselines(quick_validation):
    baseline = json.loads(BASELINE.read_text())
    moved = compare(baseline, quick_validation["report"])
    assert not moved, "\n".join(moved)


def test_baselines_cover_both_aircraft_and_both_thetas():
    runs = json.loads(BASELINE.read_text())["runs"]
    keys = [k.split("|") for k in runs]
    assert {k[0] for k in keys} == set(AIRCRAFT_NAMES)
    assert {round(float(k[3]), 2) for k in keys} == {0.0, 15.69}
    assert {k[4] for k in keys} == {"jsbsim", "pointmass"}


def test_steady_state_gap_within_one_percent(quick_validation):
    """The flights issue's acceptance, on every aircraft and theta validated."""
    rows = [r for r in quick_validation["report"]["runs"] if r["method"] == "steady"]
    assert len(rows) == 8
    for r in rows:
        assert r["status"] == "ok", r
        assert abs(r["gap_pct"]) <= 1.0, r
    for a in AIRCRAFT_NAMES:
        for th in (0.0, 15.69064):
            pair = {r["sim"]: r["cost_sim_N_per_km"] for r in rows
                    if r["aircraft"] == a and abs(r["theta_N_per_s"] - th) < 1e-3}
            assert pair["jsbsim"] == pytest.approx(pair["pointmass"], rel=0.01)


def test_compare_flags_a_moved_gap():
    baseline = json.loads(BASELINE.read_text())
    rep = {"runs": []}
    for k, b in baseline["runs"].items():
        a, method, label, theta, sim = k.split("|")
        rep["runs"].append({"aircraft": a, "method": method, "label": label, "theta_N_per_s": float(theta),
                            "sim": sim, "status": b["status"], "cost_pred_N_per_km": b.get("cost_pred_N_per_km"),
                            "gap_pct": b["gap_pct"] + 2 * b["tolerance_pct"] if b["status"] == "ok" else None})
    moved = compare(baseline, rep)
    assert len(moved) == sum(1 for b in baseline["runs"].values() if b["status"] == "ok")


def test_compare_pins_a_non_ok_run_by_its_status_only():
    baseline = {"runs": {"A|relaxation|x|0.0000|jsbsim": {"status": "engine-lag", "reason": "lag -7 pp"}}}
    row = {"aircraft": "A", "method": "relaxation", "label": "x", "theta_N_per_s": 0.0, "sim": "jsbsim",
           "status": "engine-lag", "gap_pct": -40.0, "cost_pred_N_per_km": 1.0}
    assert compare(baseline, {"runs": [row]}) == []
    moved = compare(baseline, {"runs": [{**row, "status": "ok"}]})
    assert len(moved) == 1 and "engine-lag -> ok" in moved[0]


def test_no_ok_run_with_a_gap_beyond_15_percent(quick_validation):
    """Issue 13's acceptance: an `ok` number is a result; a gap that large is an artefact."""
    for r in quick_validation["report"]["runs"]:
        if r["status"] == "ok":
            assert abs(r["gap_pct"]) <= 15.0, r


def test_relaxation_never_below_chattering(quick_validation):
    """Relaxation pays for its transients: its cost is >= the chattering bound over its energies."""
    for p in quick_validation["report"]["plans"]:
        rx = p["relaxation"]
        if rx and rx.get("feasible"):
            assert rx["best"]["cost_N_per_km"] >= rx["chattering_min_over_cycle_N_per_km"] - 1e-9, p["aircraft"]
