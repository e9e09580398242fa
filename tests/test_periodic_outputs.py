"""The periodic optimum's outputs without planning: its plots in plan.rrd read back against what
was logged (the one-period curves against the range, J(P) against the period, the reference
costs constant over the sweep, the thrust arcs of the cycle in Mach), and the thrust-arc runs the
figures and the recording colour by, on a hand-made throttle history."""
from types import SimpleNamespace

import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader
from rrd_read import blueprint, static

from planner.plan_cycles import thrust_arcs
from sim_validation.report.recording import (
    MACH_SCALE,
    PERIODIC_ALONG,
    PlanCurves,
    _arc_strips,
    periodic_plots,
    write_plan,
)

TAG = "F4PM_theta0.00N_per_s"


def _series():
    """One 90 km period: coast 0-30 km, thrust 30-60 km (a phase boundary twice at 30 and 60 km),
    coast to 90 km; E and h sinusoids."""
    r = np.concatenate([np.linspace(0, 30e3, 31), np.linspace(30e3, 60e3, 31), np.linspace(60e3, 90e3, 31)])
    tau = np.concatenate([np.zeros(31), np.ones(31), np.zeros(31)])
    e = 11e3 + 1500.0 * np.sin(2 * np.pi * r / 90e3)
    h = 9e3 + 800.0 * np.cos(2 * np.pi * r / 90e3)
    return {"beats_steady": True, "period_m": 90e3, "structure": "coast-thrust-coast", "cost_N_per_km": 40.0,
            "range_m": r, "mach": 0.9 + 0.05 * np.sin(2 * np.pi * r / 90e3), "altitude_m": h,
            "thrust_fraction": tau, "gamma_deg": 2.0 * np.sin(2 * np.pi * r / 90e3), "energy_m": e,
            "thrust": tau > 0.5, "relaxation_cycle": [("D", np.array([0.85, 0.95]), np.array([7e3, 8e3]))],
            "steady_point": (0.9, 9e3), "sweep_period_m": np.array([20e3, 40e3, 80e3, 150e3]),
            "sweep_cost_N_per_km": np.array([41.5, 40.6, 40.05, 40.3]),
            "reference_N_per_km": {"steady state": 42.1, "global relaxed bound": 38.9}}


def _strip(path, entity):
    """The one static line strip of `entity` as an (N, 3) array of scene points."""
    (strip,) = static(path, entity, "LineStrips3D:strips")
    return np.asarray(strip)


def test_plan_recording_holds_the_periodic_series(tmp_path):
    rr.set_strict_mode(True)
    ps = _series()
    path = tmp_path / "plan.rrd"
    curves = PlanCurves(TAG, "F4PM, theta 0", np.array([6e3, 11e3, 17e3]),
                        {"steady state": np.array([45.0, 42.0, 44.0])}, {"h_c0": np.array([8e3, 9e3, 10e3])})
    write_plan(path, "test", [curves], [], "F4PM", {TAG: ps, "F4PM_theta15.69N_per_s": None})
    summary = RrdReader(str(path)).store().summary()
    for e in ("thrust", "coast", "relaxation", "steady"):
        assert f"/periodic_cycle/{TAG}/{e} " in summary, e
    assert "theta15.69" not in summary          # a plan without a cycle logs none
    plots = periodic_plots({TAG: ps})
    # the planar plots hold the data in their axes' units times their scales
    e = _strip(path, f"/periodic_along/energy_km/{TAG}")
    np.testing.assert_allclose(e[:, 0], ps["range_m"] / 1e3, rtol=1e-6)
    np.testing.assert_allclose(e[:, 2] / plots["energy_km"].z.scale, ps["energy_m"] / 1e3, rtol=1e-6)
    j = _strip(path, f"/periodic_cost/{TAG}/sweep")
    np.testing.assert_allclose(j[:, 0], [20, 40, 80, 150], rtol=1e-6)
    np.testing.assert_allclose(j[:, 2] / plots["cost"].z.scale, ps["sweep_cost_N_per_km"], rtol=1e-6)
    ref = _strip(path, f"/periodic_cost/{TAG}/reference_1")   # the bound over all periods
    np.testing.assert_allclose(ref[:, 0], [20, 150], rtol=1e-6)
    np.testing.assert_allclose(ref[:, 2] / plots["cost"].z.scale, [38.9, 38.9], rtol=1e-6)
    free = np.asarray(static(path, f"/periodic_cost/{TAG}/free_period", "Points3D:positions"))
    np.testing.assert_allclose(free[0, [0, 2]], [90.0, 40.0 * plots["cost"].z.scale], rtol=1e-6)
    cycle = np.vstack([np.asarray(x) for x in static(path, f"/periodic_cycle/{TAG}/thrust", "LineStrips3D:strips")])
    assert cycle[:, 0] / MACH_SCALE == pytest.approx(ps["mach"][31:63], rel=1e-6)
    views, _ = blueprint(path)
    assert {v.origin for v in views.values() if v.kind == "3D"} == {
        "/hodograph", "/periodic_cycle", "/periodic_cost", *(f"/periodic_along/{k}" for k, _, _ in PERIODIC_ALONG)}


def test_thrust_arcs_split_at_the_switches():
    ps = _series()
    mask, runs = thrust_arcs(SimpleNamespace(thrust_fraction=ps["thrust_fraction"]))
    assert mask.sum() == 31
    assert runs == [(0, 31, False), (31, 62, True), (62, 93, False)]
    th, co = _arc_strips(np.arange(93.0)[:, None], mask)
    # each run is joined to the next point, so the drawn curve has no gaps
    assert [len(x) for x in th] == [32] and [len(x) for x in co] == [32, 31]
    assert th[0][0, 0] == 31 and th[0][-1, 0] == 62 and co[1][0, 0] == 62


def test_a_cycle_without_switches_is_one_run():
    _, runs = thrust_arcs(SimpleNamespace(thrust_fraction=np.full(11, 0.7)))
    assert runs == [(0, 11, True)]
    assert thrust_arcs(SimpleNamespace(thrust_fraction=np.zeros(0)))[1] == []
