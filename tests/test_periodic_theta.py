"""planner.methods.periodic_theta: continuation in theta and the crossover's march, on a hand-made
family (no solves): a cycle pays below THETA_X; the plan's own starts find it only up to
OWN_UP_TO; continuation from a neighbour's cycle carries it at most STEP_OK of theta."""
from types import SimpleNamespace

import numpy as np
import pytest

from planner.methods import periodic_theta as pt

THETA_X, OWN_UP_TO, STEP_OK = 15.9, 13.0, 1.0
MODEL = SimpleNamespace(name="HAND")


def _point(theta, pays, source):
    cycle = SimpleNamespace(cost_N_per_m=1.0 - (THETA_X - theta) * 1e-3, theta_N_per_s=theta, period_m=55e3,
                            structure="thrust-coast", range_m=np.linspace(0.0, 55e3, 5), final_range_m=55e3,
                            thrust_fraction=np.array([1.0, 1.0, 0.0, 0.0, 1.0]), interval_start=None) if pays else None
    res = SimpleNamespace(beats_steady=pays, best=cycle, steady_cost_N_per_m=1.0, checks_passed=True,
                          failed_checks=[])
    return pt.ThetaPoint(theta, res, source)


@pytest.fixture
def fake_solves(monkeypatch):
    """_planned as the hand-made family: its own starts or a seed within STEP_OK that still pays."""
    calls = []

    def planned(model, theta, energy_range_m, inputs, classes, seeds, source, quick):
        calls.append(theta)
        own = bool(classes) and theta <= OWN_UP_TO
        seeded = any(abs(theta - c.theta_N_per_s) <= STEP_OK + 1e-12 for c in seeds.values())
        return _point(theta, (own or seeded) and theta < THETA_X, "own starts" if own else source)
    monkeypatch.setattr(pt, "_planned", planned)
    monkeypatch.setattr(pt, "theta_inputs", lambda *a, **k: None)
    monkeypatch.setattr(pt, "_seed_pays_more", lambda *a: False)
    return calls


def test_march_reaches_a_theta_a_long_jump_missed(fake_solves):
    reached, crossover = pt.march(None, _point(14.0, True, "x"), 15.69, (6e3, 17e3))
    assert crossover is None and reached.pays and reached.theta_N_per_s == 15.69
    # 15.69 from 14 (1.69 > STEP_OK) fails, 14.845 pays, 15.69 from there pays
    assert fake_solves == pytest.approx([15.69, 14.845, 15.69])


def test_march_brackets_the_crossover_within_the_tolerance(fake_solves):
    reached, c = pt.march(None, _point(15.69, True, "x"), 17.0, (6e3, 17e3))
    assert reached is None and c.status == "bracketed"
    assert c.low_N_per_s < THETA_X <= c.high_N_per_s
    assert c.high_N_per_s - c.low_N_per_s <= pt.CROSSOVER_TOL_N_PER_S
    assert all(p.theta_N_per_s > 15.69 for p in c.bisections)
    # halving from 17 to a paying 15.85, its nearest failure (16.02) retried once from there, one more halving
    assert fake_solves == pytest.approx([17.0, 16.345, 16.0175, 15.85375, 16.0175, 15.935625])


def test_family_continues_where_its_own_starts_collapse(fake_solves):
    fam = pt.periodic_family(MODEL, (12.5, 14.0, 15.69, 17.0))
    pays = {p.theta_N_per_s: p.pays for p in fam.points}
    assert pays == {12.5: True, 14.0: True, 15.69: True, 17.0: False}
    assert fam.points[0].source == "own starts" and fam.points[2].source.startswith("continued from theta")
    c = fam.crossover
    assert c.status == "bracketed" and c.low_N_per_s < THETA_X <= c.high_N_per_s
    assert c.to_json()["width_N_per_s"] <= pt.CROSSOVER_TOL_N_PER_S


def test_no_bracket_is_said_not_invented(fake_solves):
    assert pt.periodic_family(MODEL, (5.0, 10.0)).crossover.status.startswith("cycles beat steady flight at every")
    c = pt.periodic_family(MODEL, (16.0, 17.0)).crossover
    assert c.status.startswith("no cycle beats steady flight at any") and c.estimate_N_per_s is None
