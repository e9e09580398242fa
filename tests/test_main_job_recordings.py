"""The recordings of the main job (`conftest.main_job`, the full F4PM validate), read back: plan.rrd
opens on each plan's whole energy range with its hodographs coloured by energy, and every flight's
recording opens on its whole flight. The layouts of hand-made recordings are checked in detail in
test_recordings.py; these hold the main job's own files to the same layout at no extra flight."""
import numpy as np
from rrd_read import WHOLE, assert_opens_on_the_whole_energy_range, blueprint, scalars, static


def _plan_tags(report: dict) -> list[str]:
    return sorted(f"{p['aircraft']}_theta{p['theta_N_per_s']:.2f}N_per_s" for p in report["plans"])


def test_the_main_jobs_plan_recording_opens_on_the_whole_energy_range(main_job):
    path = main_job["out"] / "plan.rrd"
    views, panels = blueprint(path)
    tags = _plan_tags(main_job["report"])
    series = [v for v in views.values() if v.kind == "TimeSeries"]
    assert sorted(v.origin for v in series) == sorted([f"/command_altitude/{t}" for t in tags]
                                                      + [f"/cost/{t}" for t in tags])
    assert_opens_on_the_whole_energy_range(series, panels)
    for t in tags:      # the curves over the validate's whole energy range, 6 to 17 km
        e, c = scalars(path, f"/cost/{t}/steady_state", "energy_m")
        assert e[0] == 6000 and e[-1] == 17000 and np.all(np.isfinite(c))
    assert {v.origin for v in views.values() if v.kind == "3D"} >= {"/hodograph", "/periodic_cycle"}


def test_the_main_jobs_hodographs_have_one_colour_per_energy(main_job):
    path = main_job["out"] / "plan.rrd"
    hulls = [e for e in static_entities(path) if e.startswith("/hodograph/E") and e.endswith("/hull")]
    assert len(hulls) >= 4
    colours = [static(path, h, "LineStrips3D:colors")[0] for h in hulls]
    assert len(set(colours)) == len(hulls)


def static_entities(path) -> list[str]:
    """The entity paths of a recording, from its store's summary."""
    from rerun.chunk import RrdReader

    return sorted({line.split()[0] for line in RrdReader(str(path)).store().summary().splitlines()
                   if line.strip().startswith("/")})


def test_every_flight_of_the_main_job_opens_on_its_whole_flight(main_job):
    rrds = {r["rrd"] for r in main_job["report"]["runs"] if r.get("rrd")}
    assert len(rrds) == len(main_job["report"]["runs"])
    for rrd in sorted(rrds):
        views, panels = blueprint(rrd)
        series = [v for v in views.values() if v.kind == "TimeSeries"]
        assert len(series) == 10, rrd
        assert all(v.properties["TimeAxis"]["view_range"] == WHOLE for v in series), rrd
        assert panels["time_panel"]["state"] == "expanded", rrd
        (path_view,) = [v for v in views.values() if v.kind == "3D"]
        assert path_view.origin == "/path" and "altitude ×" in path_view.name, rrd
