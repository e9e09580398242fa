"""The methods side by side (sim_validation.report.method_table) on hand-made plans and flight rows: the
theory / realisation split against hand-worked percentages (it must add up to flown - J*), the
statuses, a flown point that is not the planned one, no cycle beating steady flight; and the
per-segment breakdown of a hand-made flight against hand-worked contributions. No planning."""
from types import SimpleNamespace

import pytest

from sim_validation.flight.guidance import SwitchEvent
from sim_validation.report.method_table import (
    BOUND_STATUS,
    flight_label,
    markdown_lines,
    method_table,
    segment_breakdown,
    segment_lines,
)


def _plan(beats=True, periodic_error=None):
    per = {"beats_steady": beats, "steady_cost_N_per_km": 42.0,
           "best": ({"period_m": 92.2e3, "cost_N_per_km": 40.0, "throttle_structure": "coast-thrust-coast",
                     "checks_passed": True, "failed_checks": []} if beats
                    else {"period_m": None, "cost_N_per_km": 42.0, "throttle_structure": "steady"}),
           "best_cycle": None if beats else {"period_m": 60e3, "cost_N_per_km": 42.1}}
    if periodic_error:
        per = {"error": periodic_error, "sweep": [], "starts": []}
    return {"aircraft": "F4PM", "theta_N_per_s": 0.0,
            "steady_state": {"best": {"energy_m": 10e3, "altitude_m": 9e3, "mach": 0.9, "cost_N_per_km": 42.0}},
            "chattering": {"best": {"energy_m": 11e3, "cost_N_per_km": 38.9},
                           "global_relaxed_bound": {"cost_N_per_km": 38.8, "coast_energy_m": 12e3,
                                                    "thrust_energy_m": 9e3}},
            "relaxation": {"feasible": True, "best": {"E1_m": 8e3, "dE_m": 5.5e3, "cost_N_per_km": 40.4}},
            "averaging": {"energy_m": 11e3, "best_wavelength_m": 80e3, "best_cost_N_per_km": 41.6},
            "periodic": per}


def _row(method, label, sim, pred, flown, status="ok"):
    return {"aircraft": "F4PM", "theta_N_per_s": 0.0, "method": method, "label": label, "sim": sim,
            "cost_pred_N_per_km": pred, "cost_sim_corrected_N_per_km": flown, "status": status}


RUNS = [_row("steady", "best energy", "jsbsim", 42.0, 42.2), _row("steady", "best energy", "pointmass", 42.0, 42.0),
        _row("relaxation", "optimum", "jsbsim", 40.4, 44.6, "off-plan"),
        _row("relaxation", "optimum", "pointmass", 40.4, 44.4, "off-plan"),
        _row("relaxation", "paper (11.84, 3.155) km", "pointmass", 41.6, 99.0),   # not the optimum: not in the table
        _row("averaging", "wavelength 10 km", "jsbsim", 51.0, 51.1),
        _row("averaging", "wavelength 10 km", "pointmass", 51.0, 51.2),
        _row("periodic", "optimum, period 92 km", "jsbsim", 40.0, 40.4),
        _row("periodic", "optimum, period 92 km", "pointmass", 40.0, 40.02, "failed"), ]


def _by(table, method, label_start=""):
    rows = [r for r in table["rows"] if r["method"] == method and r["label"].startswith(label_start)]
    assert len(rows) == 1, (method, label_start, table["rows"])
    return rows[0]


def test_split_adds_up_to_hand_worked_percentages():
    t = method_table(_plan(), RUNS, [])
    assert t["reference_N_per_km"] == 40.0 and t["reference"].startswith("periodic optimum: period 92.2 km")
    rx = _by(t, "relaxation", "zeroth order")
    # J* = 40: theory (40.4 - 40) / 40 = +1 %; point mass (44.4 - 40.4) / 40 = +10 %, JSBSim 4.2 / 40 = +10.5 %
    assert rx["theory_pct"] == pytest.approx(1.0)
    assert rx["flown"]["pointmass"]["realisation_pct"] == pytest.approx(10.0)
    assert rx["flown"]["jsbsim"]["realisation_pct"] == pytest.approx(10.5)
    assert [rx["flown"][s]["status"] for s in ("pointmass", "jsbsim")] == ["off-plan", "off-plan"]
    for r in t["rows"]:               # conservation on every flown cell: theory + realisation = flown - J*
        for c in r["flown"].values():
            if c["cost_N_per_km"] is not None:
                assert r["theory_pct"] + c["realisation_pct"] == pytest.approx(100 * (c["cost_N_per_km"] / 40 - 1))
                assert c["total_pct"] == pytest.approx(100 * (c["cost_N_per_km"] / 40 - 1))
    per = _by(t, "periodic")
    assert per["theory_pct"] == pytest.approx(0.0)
    assert per["flown"]["pointmass"]["status"] == "failed" and per["flown"]["jsbsim"]["total_pct"] == pytest.approx(1.0)


def test_bounds_are_not_flown_and_lie_below_the_reference():
    t = method_table(_plan(), RUNS, [])
    for m, cost in (("chattering", 38.9), ("global bound", 38.8)):
        r = _by(t, m)
        assert r["theory_pct"] == pytest.approx(100 * (cost / 40 - 1))
        assert {c["status"] for c in r["flown"].values()} == {BOUND_STATUS}
        assert all(c["realisation_pct"] is None for c in r["flown"].values())


def test_a_flown_point_other_than_the_planned_one_gets_its_own_row():
    t = method_table(_plan(), RUNS, [])
    planned, flown = _by(t, "averaging", "E 11.00 km"), _by(t, "averaging", "as flown: wavelength 10 km")
    assert planned["planned_N_per_km"] == 41.6 and planned["theory_pct"] == pytest.approx(4.0)
    assert planned["flown"]["jsbsim"]["status"] == "not flown as planned: flown as wavelength 10 km"
    # flown at 10 km: theory (51 - 40) / 40 = 27.5 %, realisation (51.1 - 51) / 40 = 0.25 %
    assert flown["theory_pct"] == pytest.approx(27.5)
    assert flown["flown"]["jsbsim"]["realisation_pct"] == pytest.approx(0.25)


def test_no_cycle_beating_steady_flight_makes_steady_the_reference():
    runs = [r for r in RUNS if r["method"] != "periodic"]
    skipped = [{"method": "periodic", "label": "optimum", "reason": "periodic: no cycle beats steady flight"}]
    t = method_table(_plan(beats=False), runs, skipped)
    assert t["reference_N_per_km"] == 42.0 and "beats_steady false" in t["reference"]
    assert _by(t, "steady")["theory_pct"] == pytest.approx(0.0)
    per = _by(t, "periodic")
    assert per["flown"]["jsbsim"]["status"] == "not flown: periodic: no cycle beats steady flight"
    assert per["note"] == "best non-steady cycle 42.100 N/km, period 60.00 km"
    assert _by(t, "relaxation", "zeroth order")["theory_pct"] == pytest.approx(100 * (40.4 / 42 - 1))


def test_without_a_periodic_optimum_no_gap_is_invented():
    t = method_table(_plan(periodic_error="SolverError: every start failed"), RUNS, [])
    assert t["reference_N_per_km"] is None and "every start failed" in t["reference"]
    assert all(r["theory_pct"] is None for r in t["rows"])
    assert all(c["realisation_pct"] is None for r in t["rows"] for c in r["flown"].values())
    text = "\n".join(markdown_lines([t]))
    assert "J* = - N/km: no periodic optimum: SolverError" in text


def _flight():
    """Two segments, a settling cycle 0 and two measured cycles; theta 2 N/s. Per measured cycle
    (mean): segment 0 fuel 100 N, 10 s, 1000 m; segment 1 no fuel, 30 s, 3000 m."""
    sw, t, r, f = [], 0.0, 0.0, 0.0
    legs = {0: [(100.0, 10.0, 1000.0), (0.0, 30.0, 3000.0)], 1: [(95.0, 10.0, 1000.0), (0.0, 30.0, 2900.0)],
            2: [(105.0, 10.0, 1000.0), (0.0, 30.0, 3100.0)]}
    for cyc in (0, 1, 2):
        for seg, (df, dt, dr) in enumerate(legs[cyc]):
            sw.append(SwitchEvent(cyc, seg, t, r, 1e4, 9e3, fuel_N=f))
            f, t, r = f + df, t + dt, r + dr
    sw.append(SwitchEvent(3, 0, t, r, 1e4, 9e3, fuel_N=f))
    res = SimpleNamespace(switches=sw, cycles_completed=2, theta_N_per_s=2.0, history={"time_s": [0.0, t]})
    pred = [SimpleNamespace(fuel_N=90.0, time_s=10.0, range_m=1000.0), SimpleNamespace(fuel_N=0.0, time_s=30.0,
                                                                                    range_m=3200.0)]
    prof = SimpleNamespace(segments=[SimpleNamespace(label=lab, law="command", predicted=p)
                                     for lab, p in zip("DB", pred, strict=True)])
    return prof, res


def test_segment_breakdown_against_hand_worked_contributions():
    prof, res = _flight()
    sb = segment_breakdown(prof, res)
    # planned: C = 90 + 2*10 = 110 N and 0 + 2*30 = 60 N over 4200 m: 170 / 4200 N/m
    j_pred = 170.0 / 4200.0
    assert sb["cycles"] == 2 and sb["segments_prediction_N_per_km"] == pytest.approx(1e3 * j_pred)
    d, b = sb["segments"]
    assert (d["flown_fuel_N"], d["flown_time_s"], d["flown_range_m"]) == pytest.approx((100.0, 10.0, 1000.0))
    assert (b["flown_fuel_N"], b["flown_time_s"], b["flown_range_m"]) == pytest.approx((0.0, 30.0, 3000.0))
    # D burnt 10 N more over its planned range; B flew 200 m short, worth j_pred * 200 N; per 4000 m flown
    assert d["contribution_N_per_km"] == pytest.approx(1e3 * 10.0 / 4000.0)
    assert b["contribution_N_per_km"] == pytest.approx(1e3 * j_pred * 200.0 / 4000.0)
    assert sb["headline_N_per_km"] == pytest.approx(1e3 * 180.0 / 4000.0)
    assert d["contribution_N_per_km"] + b["contribution_N_per_km"] == pytest.approx(
        sb["headline_N_per_km"] - sb["segments_prediction_N_per_km"])
    run = dict(_row("relaxation", "optimum", "pointmass", 40.4, 45.0), segments=sb)
    assert any("| D | command | 90 / 100 |" in line for line in segment_lines([run]))


def test_segment_breakdown_without_a_measured_cycle_is_none():
    prof, res = _flight()
    res.cycles_completed = 0
    assert segment_breakdown(prof, res) is None


def test_side_by_side_of_the_quick_validation(quick_validation):
    """The report's tables on real plans and flights: one per plan, the split adding up on every
    flown cell, each flown cell carrying its flight's status."""
    rep = quick_validation["report"]
    tables = rep["methods_side_by_side"]
    assert [(t["aircraft"], t["theta_N_per_s"]) for t in tables] == [(p["aircraft"], p["theta_N_per_s"])
                                                                      for p in rep["plans"]]
    for t in tables:
        ref = t["reference_N_per_km"]
        assert ref is not None, t["reference"]
        methods = list(dict.fromkeys(r["method"] for r in t["rows"]))   # a flown point's own row repeats its method
        assert methods[:3] == ["steady", "chattering", "global bound"] and methods[-1] == "periodic"
        runs = {(r["method"], r["label"] if r["method"] == "relaxation" else None, r["sim"]): r
                for r in rep["runs"] if (r["aircraft"], r["theta_N_per_s"]) == (t["aircraft"], t["theta_N_per_s"])}
        for r in t["rows"]:
            for sim, c in r["flown"].items():
                if c["cost_N_per_km"] is None:
                    continue
                run = runs[(r["method"], flight_label(r), sim)]
                assert c["status"] == run["status"]
                assert r["planned_N_per_km"] == run["cost_pred_N_per_km"]
                assert r["theory_pct"] + c["realisation_pct"] == pytest.approx(100 * (c["cost_N_per_km"] / ref - 1))


def test_relaxation_chain_against_hand_worked_shares_of_j_star():
    """zeroth order 40.4 -> finite transients 40.2 -> realisable 40.1 -> flown point mass 40.12 ->
    JSBSim 40.5 N/km, J* = 40: steps -0.5, -0.25, +0.05, +0.95 % of J*; the command-altitude
    flights (44.4, 44.6) beside the chain; the realisable row flown by the realisable flights."""
    plan = _plan()
    plan["relaxation"]["finite_transient"] = {"final_range_m": 20e3, "cost_N_per_km": 40.2}
    plan["relaxation"]["realisable"] = {"converged": True, "cost_N_per_km": 40.1, "period_m": 80e3,
                                        "throttle_structure": "coast-thrust-coast"}
    runs = [dict(r, cost_pred_finite_N_per_km=40.2) if r["label"] == "optimum" else r for r in RUNS]
    runs += [_row("relaxation", "optimum, realisable", "pointmass", 40.1, 40.12),
             _row("relaxation", "optimum, realisable", "jsbsim", 40.1, 40.5)]
    t = method_table(plan, runs, [])
    chain, = t["relaxation_chains"]
    assert chain["cycle"] == "optimum"
    assert [s["cost_N_per_km"] for s in chain["steps"]] == [40.4, 40.2, 40.1, 40.12, 40.5]
    steps = [s["step_pct"] for s in chain["steps"]]
    assert steps[0] is None and steps[1:] == pytest.approx([-0.5, -0.25, 0.05, 0.95], abs=1e-9)
    assert chain["steps"][-1]["vs_J_star_pct"] == pytest.approx(1.25)
    assert chain["command_law"]["jsbsim"] == {"cost_N_per_km": 44.6, "status": "off-plan"}
    real = _by(t, "relaxation", "realisable cycle")
    assert real["flown"]["pointmass"]["realisation_pct"] == pytest.approx(0.05)
    assert _by(t, "relaxation", "finite transients")["flyable"] is False
    text = "\n".join(markdown_lines([t]))
    assert "- optimum: zeroth order 40.400 -> finite transients 40.200 (-0.50)" in text


def test_a_cycle_whose_checks_failed_is_the_best_found_not_the_optimum():
    plan = _plan()
    plan["periodic"]["best"].update(checks_passed=False, failed_checks=["minimum_principle"])
    t = method_table(plan, RUNS, [])
    assert t["reference_N_per_km"] == 40.0
    assert t["reference"].startswith("periodic best found (checks failed: minimum_principle): period 92.2 km")
    assert "optimum" not in t["reference"]
    text = "\n".join(markdown_lines([t]))
    assert "J* = 40.000 N/km: periodic best found (checks failed: minimum_principle)" in text
