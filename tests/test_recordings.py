"""Rerun recordings read back: the layout each opens on (the default blueprint: views, visible
ranges, cameras, panels, the path's exaggeration), entities, row counts, and the logged physics
against the report."""
import json
import math

import numpy as np
import pytest
from rerun.chunk import RrdReader
from rrd_read import WHOLE, assert_opens_on_the_whole_energy_range, blueprint, scalars, static
from test_flights import RELAX_LINES, relaxation_like

from aircraft.tables import load_model
from planner.methods.hodograph import chattering_points
from planner.plan import PlanRequest, compute_plan
from planner.profiles.steady_profile import steady_profile
from sim_validation.flight.jsbsim_runner import DEFAULT_RECORD_HZ
from sim_validation.flight.pointmass_runner import DEFAULT_DT_S, fly_pointmass
from sim_validation.report.planar_view import FOV_Y_RAD
from sim_validation.report.recording import (
    FLIGHT_PATH_ASPECT,
    FLIGHT_VIEWS,
    HODOGRAPH_ASPECT,
    write_flight_recording,
    write_plan,
)

# one xdist worker for the module: its flight and plan.rrd fixtures are computed once
pytestmark = pytest.mark.xdist_group("recordings")

RECORD_HZ = {"jsbsim": DEFAULT_RECORD_HZ, "pointmass": 1.0 / DEFAULT_DT_S}   # the runners' row rates

FLOWN = ["altitude/flown", "altitude/planned", "energy/flown", "mach/flown", "flight_path_angle/flown",
         "thrust_fraction/flown", "thrust_fraction/planned", "lever/flown", "fuel_flow/flown", "fuel_flow/unlagged",
         "cumulative_cost/flown", "tracking_error/altitude", "speed/flown"]


def _scalars(path, entity):
    """(time_s, values) of one scalar entity of a flight recording."""
    return scalars(path, "/" + entity, "time")


def _in_view(eye: dict, aspect: float, points: np.ndarray) -> np.ndarray:
    """Whether each scene point lies inside the field of view of a camera looking along +y at the
    plane y = 0 (a planar plot): the half-extents there are d tan(fov/2) high, aspect times that wide."""
    pos, target = np.asarray(eye["position"]), np.asarray(eye["look_target"])
    d = target[1] - pos[1]
    half_h = d * math.tan(FOV_Y_RAD / 2)
    return (np.abs(points[:, 0] - target[0]) <= aspect * half_h) & (np.abs(points[:, 2] - target[2]) <= half_h)


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    """A hand-made relaxation-like cycle (D, A, B, C) flown on the point mass, and its recording."""
    model = load_model("F4PM")
    prof = relaxation_like(model, h1=RELAX_LINES["F4PM"][0], h0=RELAX_LINES["F4PM"][1])
    res = fly_pointmass(prof, cycles=1, model=model)
    assert res.ok, res.failure_reason
    path = tmp_path_factory.mktemp("rrd") / "flight.rrd"
    write_flight_recording(path, prof, res, model)
    return path, prof, res


def test_flight_recording_opens_on_the_whole_flight(flight):
    path, _, _ = flight
    views, panels = blueprint(path)
    series = {n: v for n, v in views.items() if v.kind == "TimeSeries"}
    assert set(series) == set(FLIGHT_VIEWS.values())
    for v in series.values():
        assert v.properties["TimeAxis"]["view_range"] == WHOLE, v.name     # the x axis over the whole flight
        ranges = {r["timeline"]: r["range"] for r in v.properties["VisibleTimeRanges"]["ranges"]}
        assert set(ranges) == {"time", "range_m"}                            # all data on both timelines
        assert all(r == {"start": None, "end": None} for r in ranges.values())
    assert panels["time_panel"]["state"] == "expanded" and panels["time_panel"]["timeline"] == "time"
    assert panels["blueprint_panel"]["state"] == "collapsed" and panels["selection_panel"]["state"] == "collapsed"
    assert views["segment switches"].kind == "TextLog"


def test_flight_path_is_exaggerated_as_its_name_says_and_framed_whole(flight):
    path, prof, res = flight
    views, _ = blueprint(path)
    (view,) = [v for v in views.values() if v.kind == "3D"]
    assert view.origin == "/path" and view.properties["LineGrid3D"]["visible"] is False
    k = float(view.name.split("altitude ×")[1].split()[0])
    assert k in (1, 2, 5, 10, 20, 50, 100)
    # the drawn path against the recorded altitude and range: z = k h (km), x = range (km)
    t, h = _scalars(path, "altitude/flown")
    rng, _ = scalars(path, "/altitude/flown", "range_m")
    flown = np.asarray(static(path, "/path/flown", "LineStrips3D:strips")[0])
    np.testing.assert_allclose(flown[:, 2], k * h / 1e3, rtol=1e-6)
    np.testing.assert_allclose(flown[:, 0], rng / 1e3, atol=5e-4)         # range_m is in whole metres
    # a 1.5 km swing over ~100 km is not flat: drawn 1/7.5 to 1/3 of the range (1-2-5 steps)
    aspect = np.ptp(flown[:, 2]) / np.ptp(flown[:, 0])
    assert 1 / 7.5 <= aspect <= 1 / 3 + 1e-9, aspect
    planned = np.vstack([np.asarray(s) for s in static(path, "/path/planned", "LineStrips3D:strips")])
    np.testing.assert_allclose(np.sort(planned[:, 2]), np.sort(k * res.history["altitude_cmd_m"] / 1e3), rtol=1e-6)
    eye = view.properties["EyeControls3D"]
    assert eye["eye_up"] == [0.0, 0.0, 1.0] and eye["position"][1] < 0.0     # square on, altitude up
    assert _in_view(eye, FLIGHT_PATH_ASPECT, np.vstack([flown, planned])).all()
    # the switches marked where the runner switched, labelled by the segment entered
    marks = np.asarray(static(path, "/path/switches", "Points3D:positions"))
    labels = static(path, "/path/switches", "Points3D:labels")
    sw = [s for s in res.switches if 0 <= s.segment < len(prof.segments)]
    assert labels == [prof.segments[s.segment].label for s in sw] and set(labels) == {"A", "B", "C", "D"}
    np.testing.assert_allclose(marks[:, 0], [s.range_m / 1e3 for s in sw], rtol=1e-6)
    np.testing.assert_allclose(marks[:, 2], [k * s.altitude_m / 1e3 for s in sw], rtol=1e-6)
    assert _in_view(eye, FLIGHT_PATH_ASPECT, marks).all()


@pytest.fixture(scope="module")
def plan_rrd(tmp_path_factory):
    """plan.rrd of a small F4PM plan at theta = 0 (steady state and chattering on 9 energies,
    its hodographs) beside a made-up second plan with a relaxation span."""
    from sim_validation.runs.pipeline import plan_series

    model = load_model("F4PM")
    plan = compute_plan(model, PlanRequest(theta_N_per_s=0.0, energy_range_m=(6000.0, 17000.0), n_energies=9,
                                           methods=(), quick=True))
    s = plan_series(model, plan, quick=True)
    other = plan_series(model, plan, quick=True, with_hodographs=False)["curves"]
    other.tag, other.title = "F4PM_theta15.69N_per_s", "F4PM, made up"
    other.spans = {"relaxation cycle E1 to E2 (zeroth order)": (8000.0, 13000.0, 41.0)}
    path = tmp_path_factory.mktemp("rrd") / "plan.rrd"
    write_plan(path, "test-plan", [s["curves"], other], s["hodographs"], s["curves"].title)
    return path, model, s


def test_plan_recording_opens_on_the_whole_energy_range(plan_rrd):
    path, _, s = plan_rrd
    views, panels = blueprint(path)
    series = [v for v in views.values() if v.kind == "TimeSeries"]
    assert sorted(v.origin for v in series) == ["/command_altitude/F4PM_theta0.00N_per_s",
                                                "/command_altitude/F4PM_theta15.69N_per_s",
                                                "/cost/F4PM_theta0.00N_per_s", "/cost/F4PM_theta15.69N_per_s"]
    assert_opens_on_the_whole_energy_range(series, panels)
    e, c = scalars(path, "/cost/F4PM_theta0.00N_per_s/steady_state", "energy_m")
    assert e[0] == 6000 and e[-1] == 17000 and len(e) == 9
    e, c = scalars(path, "/cost/F4PM_theta15.69N_per_s/relaxation_cycle_E1_to_E2__zeroth_order", "energy_m")
    assert list(e) == [8000, 13000] and list(c) == [41.0, 41.0]


def test_plan_hodographs_coloured_by_energy_with_their_tangency_points(plan_rrd):
    path, model, s = plan_rrd
    views, _ = blueprint(path)
    (view,) = [v for v in views.values() if v.kind == "3D"]
    assert view.origin == "/hodograph" and "blue" in view.name and "yellow" in view.name
    summary = RrdReader(str(path)).store().summary()
    energies = [h.energy_m for h in s["hodographs"]]
    assert len(energies) >= 4
    colours = [static(path, f"/hodograph/E{e:05.0f}m/hull", "LineStrips3D:colors")[0] for e in energies]
    assert len(set(colours)) == len(energies)                               # one colour per energy
    # A and B where the chattering points computed on their own put them (r m/km across, c N/km up, 1:1)
    ref = chattering_points(model, energies, 0.0)
    eye = view.properties["EyeControls3D"]
    for e, cp in zip(energies, ref, strict=True):
        for lab, p in (("A", cp.coast), ("B", cp.thrust)):
            at = np.asarray(static(path, f"/hodograph/E{e:05.0f}m/{lab}", "Points3D:positions"))
            np.testing.assert_allclose(at[0], [p.energy_rate_m_per_m * 1e3, 0.0, p.cost_N_per_m * 1e3],
                                       rtol=2e-3, atol=0.05)
            assert _in_view(eye, HODOGRAPH_ASPECT, at).all(), (e, lab)
        assert f"/hodograph/E{e:05.0f}m/lines " in summary
    labels = static(path, "/hodograph/axes/labels", "Points3D:labels")
    assert "0 m/km" in labels and any(x.endswith(" N/km") for x in labels)   # ticks carry their units


def test_simulate_writes_the_recording_asked_for(tmp_path, capsys):
    from sim_validation.cli import main

    model = load_model("F4PM")
    prof = tmp_path / "steady.json"
    steady_profile(model, 0.0, 9000.0, 0.8, range_m=20e3, settling_range_m=5e3).save(prof)
    rrd = tmp_path / "my flights" / "steady.rrd"
    assert main(["simulate", str(prof), "--sim", "pointmass", "--rrd", str(rrd), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["rrd"] == str(rrd) and rrd.is_file() and not list(rrd.parent.glob("*.tmp"))
    views, _ = blueprint(rrd)
    assert {v.name for v in views.values() if v.kind == "TimeSeries"} == set(FLIGHT_VIEWS.values())
    t, _ = _scalars(rrd, "altitude/flown")
    assert t[-1] == pytest.approx(rep["flight_time_s"], abs=0.2)
    assert main(["simulate", str(prof), "--sim", "pointmass", "--rrd", str(rrd)]) == 0
    out = capsys.readouterr().out
    assert f"'{rrd.resolve()}'" in out.splitlines()[-1]                   # quoted for the shell: a space in it


@pytest.mark.parametrize("bad, why", [("x.txt", "not a .rrd file name"), ("", "empty path")])
def test_simulate_refuses_a_bad_rrd_before_flying(bad, why, tmp_path, capsys):
    from sim_validation.cli import main

    prof = tmp_path / "steady.json"
    steady_profile(load_model("F4PM"), 0.0, 9000.0, 0.8, range_m=20e3).save(prof)
    assert main(["simulate", str(prof), "--rrd", str(tmp_path / bad) if bad else ""]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and why in err[0] and "--rrd" in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["steady.json"]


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


def test_plan_recording_of_the_validation(quick_validation):
    s = RrdReader(str(quick_validation["out"] / "plan.rrd")).store().summary()
    assert "/hodograph/E06000m/hull " in s and "/hodograph/E17000m/lines " in s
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
