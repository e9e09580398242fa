"""Rerun recordings: one `.rrd` per flight and one for the plan (DESIGN 7, notes/rerun.md).

Everything is logged as whole arrays with `send_columns` on two timelines, `time` (s, a
duration) and `range_m` (integer metres, a sequence). Each recording is written to a temporary
name and renamed only after the stream is closed and its footer written, so an interrupted run
leaves no half-written recording under the final name.
"""
from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from aircraft.fileio import atomic_path

APP_ID = "cruise-dash"

# (entity path, series name, unit, colour) per planned/flown pair of a flight recording
FLOWN_COLOUR = [31, 119, 180]
PLANNED_COLOUR = [255, 127, 14]


@dataclass
class Series:
    """One scalar channel of a flight: `values` on the flight's time base."""

    entity: str            # e.g. "altitude/flown"
    name: str              # legend name, with unit
    values: np.ndarray
    colour: list[int] = field(default_factory=lambda: list(FLOWN_COLOUR))


@dataclass
class Event:
    """A text event at a time (s) and range (m): a segment switch or a failure."""

    time_s: float
    range_m: float
    text: str


@contextmanager
def _recording(path: Path, recording_id: str, blueprint):
    """A recording stream saved to `path` through aircraft.fileio's temporary name; renamed only
    once the stream is closed (Rerun writes the footer then), deleted if the block raises."""
    with atomic_path(path, ".rrd.tmp") as tmp:
        rec = rr.RecordingStream(APP_ID, recording_id=recording_id)
        rec.save(str(tmp), default_blueprint=blueprint)
        try:
            with rec:
                yield rec
        finally:
            rec.flush()
            del rec


def flight_blueprint(groups: list[str]) -> rrb.Blueprint:
    """The default layout of a flight recording: the 3-D path and the switches beside one
    time-series view per channel group."""
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(rrb.Spatial3DView(origin="/path", name="3-D path (km)"),
                         rrb.TextLogView(origin="/events", name="segment switches"),
                         row_shares=[3, 1]),
            rrb.Grid(*[rrb.TimeSeriesView(origin=f"/{g}", name=g.replace("_", " ")) for g in groups]),
            column_shares=[2, 3],
        ),
        rrb.TimePanel(expanded=False),
        collapse_panels=True,
    )


def write_flight(path: Path, recording_id: str, time_s: np.ndarray, range_m: np.ndarray,
                 position_m: np.ndarray, series: list[Series], events: list[Event]) -> None:
    """One flight: the series on both timelines, the 3-D path, switch events."""
    time_s = np.asarray(time_s, float)
    rng = np.round(np.asarray(range_m, float)).astype(np.int64)
    groups = list(dict.fromkeys(s.entity.split("/")[0] for s in series))
    with _recording(path, recording_id, flight_blueprint(groups)) as rec:
        idx = [rr.TimeColumn("time", duration=time_s), rr.TimeColumn("range_m", sequence=rng)]
        for s in series if len(time_s) else []:
            v = np.asarray(s.values, float)
            if v.shape != time_s.shape:
                raise ValueError(f"series {s.entity}: {v.shape} samples for {time_s.shape} times")
            rec.log(s.entity, rr.SeriesLines(names=s.name, colors=[s.colour]), static=True)
            rec.send_columns(s.entity, indexes=idx, columns=rr.Scalars.columns(scalars=v))
        km = np.asarray(position_m, float).reshape(-1, 3) / 1000.0
        if len(km) == 0:
            km = np.zeros((1, 3))
            idx = [rr.TimeColumn("time", duration=[0.0]), rr.TimeColumn("range_m", sequence=[0])]
        rec.log("/path/flown", rr.LineStrips3D([km], colors=[FLOWN_COLOUR]), static=True)
        rec.send_columns("/path/aircraft", indexes=idx,
                         columns=rr.Points3D.columns(positions=km).partition(np.ones(len(km), int)))
        for e in events:
            rec.set_time("time", duration=float(e.time_s))
            rec.set_time("range_m", sequence=int(round(e.range_m)))
            rec.log("/events", rr.TextLog(e.text, level=rr.TextLogLevel.INFO))


# the periodic optimum's views in plan.rrd: its cycle (3-D, altitude up) and series on two timelines
PERIODIC_ALONG = (("thrust_fraction", "thrust fraction tau (-)"), ("gamma_deg", "flight-path angle gamma (deg)"),
                  ("energy_km", "specific energy E (km)"), ("altitude_km", "altitude h (km)"))
MACH_SCALE = 10.0      # the cycle's x axis is 10 x Mach, so that Mach and altitude (km) span alike
THRUST_COLOUR, COAST_COLOUR, RELAXATION_COLOUR = [214, 39, 40], [31, 119, 180], [90, 90, 90]


def plan_blueprint(periodic: bool = False) -> rrb.Blueprint:
    """The default layout of plan.rrd: costs and command altitudes over energy, the hodographs;
    with `periodic`, a second tab with the periodic cycle in (Mach, altitude), J against the
    period (timeline `period_m`) and tau, gamma, E, h over one period (timeline `period_range_m`)."""
    energy = rrb.Horizontal(
        rrb.Spatial2DView(origin="/hodograph", name="hodograph (r, cost N/km)"),
        rrb.Vertical(rrb.TimeSeriesView(origin="/cost", name="cost against energy (N/km)"),
                     rrb.TimeSeriesView(origin="/command_altitude", name="command altitudes (m)")),
        name="plan against energy (timeline energy_m)")
    if not periodic:
        return rrb.Blueprint(energy, rrb.TimePanel(expanded=True))
    cycle = rrb.Horizontal(
        rrb.Vertical(rrb.Spatial3DView(origin="/periodic_cycle",
                                       name=f"periodic cycle: x {MACH_SCALE:g} x Mach, z altitude (km)"),
                     rrb.TimeSeriesView(origin="/periodic_cost", name="J against period P (N/km; timeline period_m)"),
                     row_shares=[3, 2]),
        rrb.Vertical(*[rrb.TimeSeriesView(origin=f"/periodic_along/{k}", name=f"{name} (timeline period_range_m)")
                       for k, name in PERIODIC_ALONG]),
        name="periodic optimum")
    return rrb.Blueprint(rrb.Tabs(energy, cycle), rrb.TimePanel(expanded=True))


def _xz(mach, altitude_m) -> np.ndarray:
    """(10 x Mach, 0, altitude km) points of the cycle's 3-D view."""
    m = np.asarray(mach, float)
    return np.column_stack([MACH_SCALE * m, np.zeros_like(m), np.asarray(altitude_m, float) / 1e3])


def _arc_strips(x: np.ndarray, thrust: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The polyline x split into thrust and coast runs (each joined to the next point)."""
    from planner.periodic_figures import mask_runs

    th, co = [], []
    for a, b, on in mask_runs(thrust):
        (th if on else co).append(x[a:min(b + 1, len(x))])
    return th, co


def write_periodic(rec, tag: str, ps: dict) -> None:
    """One plan's periodic optimum into plan.rrd under `tag` (e.g. F4PM_theta0.00): the cycle and
    the relaxation cycle in (Mach, altitude), the steady point (static), J(P) with the reference
    costs on the `period_m` timeline, tau, gamma, E, h on the `period_range_m` timeline."""
    what = "periodic optimum" if ps["beats_steady"] else "best non-steady cycle (steady is the optimum)"
    base = f"/periodic_cycle/{tag}"
    rec.log("/periodic_cycle", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)   # the view's origin: z (altitude) up
    th, co = _arc_strips(_xz(ps["mach"], ps["altitude_m"]), np.asarray(ps["thrust"], bool))
    rec.log(f"{base}/thrust", rr.LineStrips3D(th, colors=[THRUST_COLOUR], radii=0.02,
                                              labels=[f"{tag} {what}: thrust"] * len(th)), static=True)
    rec.log(f"{base}/coast", rr.LineStrips3D(co, colors=[COAST_COLOUR], radii=0.02,
                                             labels=[f"{tag} {what}: coast"] * len(co)), static=True)
    if ps["relaxation_cycle"]:
        rec.log(f"{base}/relaxation", rr.LineStrips3D(
            [_xz(m, h) for _, m, h in ps["relaxation_cycle"]], colors=[RELAXATION_COLOUR], radii=0.01,
            labels=[f"relaxation {lab}" for lab, _, _ in ps["relaxation_cycle"]]), static=True)
    if ps["steady_point"] is not None:
        mach, h = ps["steady_point"]
        rec.log(f"{base}/steady", rr.Points3D(_xz([mach], [h]), colors=[[255, 127, 14]], radii=0.08,
                                              labels=["steady state"]), static=True)
    _periodic_cost(rec, tag, ps)
    r = np.round(np.asarray(ps["range_m"], float)).astype(np.int64)
    idx = [rr.TimeColumn("period_range_m", sequence=r)]
    values = {"thrust_fraction": ps["thrust_fraction"], "gamma_deg": ps["gamma_deg"],
              "energy_km": np.asarray(ps["energy_m"]) / 1e3, "altitude_km": np.asarray(ps["altitude_m"]) / 1e3}
    for k, name in PERIODIC_ALONG:
        path = f"/periodic_along/{k}/{tag}"
        rec.log(path, rr.SeriesLines(names=f"{tag}: {name}"), static=True)
        rec.send_columns(path, indexes=idx, columns=rr.Scalars.columns(scalars=np.asarray(values[k], float)))


def _periodic_cost(rec, tag: str, ps: dict) -> None:
    """J(P) (N/km) of the sweep, the free-period optimum as a point, and each reference cost as a
    constant line over the sweep's periods, on the integer `period_m` timeline."""
    p = np.asarray(ps["sweep_period_m"], float)
    every = np.append(p, ps["period_m"])
    span = np.array([every.min(), every.max()])
    base = f"/periodic_cost/{tag}"
    if p.size:
        o = np.argsort(p)
        rec.log(f"{base}/sweep", rr.SeriesLines(names=f"{tag}: J(P), fixed period (N/km)"), static=True)
        rec.send_columns(f"{base}/sweep", indexes=[rr.TimeColumn("period_m", sequence=np.round(p[o]).astype(np.int64))],
                         columns=rr.Scalars.columns(scalars=np.asarray(ps["sweep_cost_N_per_km"], float)[o]))
    rec.log(f"{base}/free_period", rr.SeriesPoints(names=f"{tag}: free period (N/km)", marker_sizes=6), static=True)
    rec.send_columns(f"{base}/free_period", indexes=[rr.TimeColumn("period_m", sequence=[int(round(ps["period_m"]))])],
                     columns=rr.Scalars.columns(scalars=[ps["cost_N_per_km"]]))
    for k, (name, c) in enumerate(ps["reference_N_per_km"].items()):
        path = f"{base}/reference_{k}"
        rec.log(path, rr.SeriesLines(names=f"{tag}: {name} (N/km)"), static=True)
        rec.send_columns(path, indexes=[rr.TimeColumn("period_m", sequence=np.round(span).astype(np.int64))],
                         columns=rr.Scalars.columns(scalars=[c, c]))


def write_plan(path: Path, recording_id: str, energy_m: np.ndarray, curves: dict[str, np.ndarray],
               command_altitudes: dict[str, np.ndarray],
               hodographs: list[tuple[float, list[np.ndarray], np.ndarray]],
               periodic: dict[str, dict] | None = None) -> None:
    """The plan: cost curves and command altitudes on an `energy_m` timeline, and hodographs;
    with `periodic` ({tag: `pipeline.periodic_series`}), each periodic optimum (`write_periodic`).

    `hodographs`: (energy_m, [one (r, c) polyline per altitude], hull polyline (r, c)); the
    hodograph at each energy is shown at that energy on the `energy_m` timeline, scaled to
    r in 1e-3 (m/m = per mil) and c in N/km so both axes are readable.
    """
    e = np.round(np.asarray(energy_m, float)).astype(np.int64)
    periodic = {k: v for k, v in (periodic or {}).items() if v is not None}
    with _recording(path, recording_id, plan_blueprint(bool(periodic))) as rec:
        for tag, ps in periodic.items():
            write_periodic(rec, tag, ps)
        idx = [rr.TimeColumn("energy_m", sequence=e)]
        palette = [[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40]]
        for k, (name, v) in enumerate(curves.items()):
            rec.log(f"/cost/{name}", rr.SeriesLines(names=f"{name} (N/km)", colors=[palette[k % 4]]), static=True)
            rec.send_columns(f"/cost/{name}", indexes=idx, columns=rr.Scalars.columns(scalars=np.asarray(v, float)))
        for k, (name, v) in enumerate(command_altitudes.items()):
            rec.log(f"/command_altitude/{name}", rr.SeriesLines(names=f"{name} (m)", colors=[palette[k % 4]]),
                    static=True)
            rec.send_columns(f"/command_altitude/{name}", indexes=idx,
                             columns=rr.Scalars.columns(scalars=np.asarray(v, float)))
        for energy, lines, hull in hodographs:
            rec.set_time("energy_m", sequence=int(round(energy)))
            strips = [np.column_stack([line[:, 0] * 1e3, line[:, 1]]) for line in lines]
            rec.log("/hodograph/points", rr.LineStrips2D(strips, colors=[[150, 150, 150]], radii=0.02))
            rec.log("/hodograph/hull", rr.LineStrips2D([np.column_stack([hull[:, 0] * 1e3, hull[:, 1]])],
                                                       colors=[[214, 39, 40]], radii=0.04))
