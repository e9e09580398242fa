"""Rerun recordings read back: entities, row counts, and the logged physics against the report."""
import numpy as np
import pytest
from rerun.chunk import RrdReader

from sim_validation.jsbsim_runner import DEFAULT_RECORD_HZ
from sim_validation.pointmass_runner import DEFAULT_DT_S

RECORD_HZ = {"jsbsim": DEFAULT_RECORD_HZ, "pointmass": 1.0 / DEFAULT_DT_S}   # the runners' row rates

FLOWN = ["altitude/flown", "altitude/planned", "energy/flown", "mach/flown", "flight_path_angle/flown",
         "thrust_fraction/flown", "thrust_fraction/planned", "lever/flown", "fuel_flow/flown", "fuel_flow/unlagged",
         "cumulative_cost/flown", "tracking_error/altitude", "speed/flown"]


def _scalars(path, entity):
    """(time_s, values) of one scalar entity, concatenated over its chunks."""
    ts, vs = [], []
    for ch in RrdReader(str(path)).stream().filter(content="/" + entity, is_static=False,
                                                   components="Scalars:scalars"):
        b = ch.to_record_batch()
        t = b.column("time").to_numpy().astype("int64") / 1e9
        v = np.concatenate([np.asarray(x, float) for x in b.column("Scalars:scalars").to_pylist()])
        ts.append(t)
        vs.append(v)
    t, v = np.concatenate(ts), np.concatenate(vs)
    o = np.argsort(t, kind="stable")
    return t[o], v[o]


def test_every_flight_has_a_complete_recording(quick_validation):
    runs = quick_validation["report"]["runs"]
    assert runs
    for r in runs:
        assert r["status"] != "failed", r      # every measured flight, whatever its status, is recorded
        summary = RrdReader(r["rrd"]).store().summary()
        for e in FLOWN + ["path/flown", "path/aircraft", "events"]:
            assert f"/{e} " in summary, (r["rrd"], e)
        t, _ = _scalars(r["rrd"], "altitude/flown")
        rows = [line for line in summary.splitlines() if line.startswith("/altitude/flown ") and "static=False" in line]
        assert sum(int(line.split("rows=")[1].split()[0]) for line in rows) == len(t)
        # rows at the runner's rate over the whole flight
        assert len(t) == pytest.approx(r["flight_time_s"] * RECORD_HZ[r["sim"]], rel=0.02)


def test_logged_fuel_flow_and_speed_integrate_to_the_report(quick_validation):
    """Trapezoids of the logged fuel flow (what the tanks lose: on F4PM the fuel system's
    external drain) and V cos(gamma) over the measured window give the fuel and range the report
    measured (from the runners' exact switch records)."""
    for r in quick_validation["report"]["runs"]:
        t, ff = _scalars(r["rrd"], "fuel_flow/flown")
        _, v = _scalars(r["rrd"], "speed/flown")
        _, g = _scalars(r["rrd"], "flight_path_angle/flown")
        # the recording's clock is whole nanoseconds: the window's end rows are within 1 us of it
        w = (t >= r["measured_from_s"] - 1e-6) & (t <= r["measured_to_s"] + 1e-6)
        fuel = np.trapezoid(ff[w], t[w])
        rng = np.trapezoid(v[w] * np.cos(np.radians(g[w])), t[w])
        assert fuel == pytest.approx(r["fuel_N"], rel=5e-3), r["rrd"]
        assert rng == pytest.approx(r["range_m"], rel=2e-3), r["rrd"]


def test_plan_recording(quick_validation):
    s = RrdReader(str(quick_validation["out"] / "plan.rrd")).store().summary()
    for e in ("/hodograph/points", "/hodograph/hull"):
        assert e in s
    assert s.count("/cost/") >= 4 and s.count("/command_altitude/") >= 4


def test_no_temporary_files_left(quick_validation):
    left = [p for p in quick_validation["out"].rglob("*") if ".tmp" in p.name]
    assert left == []


def test_no_figures_means_no_png_but_a_full_report(quick_validation):
    """`validate --no-figures` (the fixture's) writes the report and every recording, and no PNG."""
    out = quick_validation["out"]
    assert not list(out.rglob("*.png"))
    assert (out / "report.md").is_file() and (out / "plan.rrd").is_file()
    assert all(r.get("figure") is None for r in quick_validation["report"]["runs"])
