"""Regression on the predicted-versus-simulated cost gap of every validated profile.

Baselines: tests/baselines/validate_quick.json. Re-record them on purpose (after a change that
is meant to move the gaps) with

    .venv/bin/cruise-dash validate --quick --aircraft all --out logs/baselines \
        --record-baselines tests/baselines/validate_quick.json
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
                            "sim": sim, "status": b["status"], "cost_pred_N_per_km": b["cost_pred_N_per_km"],
                            "gap_pct": None if b["gap_pct"] is None else b["gap_pct"] + 2 * b["tolerance_pct"]})
    moved = compare(baseline, rep)
    assert len(moved) == sum(1 for b in baseline["runs"].values() if b["gap_pct"] is not None)


def test_relaxation_never_below_chattering(quick_validation):
    """Relaxation pays for its transients: its cost is >= the chattering bound over its energies."""
    for p in quick_validation["report"]["plans"]:
        rx = p["relaxation"]
        if rx and rx.get("feasible"):
            assert rx["best"]["cost_N_per_km"] >= rx["chattering_min_over_cycle_N_per_km"] - 1e-9, p["aircraft"]
