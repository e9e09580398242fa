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


def plan_blueprint() -> rrb.Blueprint:
    """The default layout of plan.rrd: costs and command altitudes over energy, the hodographs."""
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial2DView(origin="/hodograph", name="hodograph (r, cost N/km)"),
            rrb.Vertical(rrb.TimeSeriesView(origin="/cost", name="cost against energy (N/km)"),
                         rrb.TimeSeriesView(origin="/command_altitude", name="command altitudes (m)")),
        ),
        rrb.TimePanel(expanded=True),
    )


def write_plan(path: Path, recording_id: str, energy_m: np.ndarray, curves: dict[str, np.ndarray],
               command_altitudes: dict[str, np.ndarray],
               hodographs: list[tuple[float, list[np.ndarray], np.ndarray]]) -> None:
    """The plan: cost curves and command altitudes on an `energy_m` timeline, and hodographs.

    `hodographs`: (energy_m, [one (r, c) polyline per altitude], hull polyline (r, c)); the
    hodograph at each energy is shown at that energy on the `energy_m` timeline, scaled to
    r in 1e-3 (m/m = per mil) and c in N/km so both axes are readable.
    """
    e = np.round(np.asarray(energy_m, float)).astype(np.int64)
    with _recording(path, recording_id, plan_blueprint()) as rec:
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
