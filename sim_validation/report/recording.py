"""Rerun recordings: one `.rrd` per flight and one for the plan (docs/design.md §11, notes/rerun.md).

Everything is logged as whole arrays with `send_columns` on the flight's two timelines, `time`
(s, a duration) and `range_m` (integer metres, a sequence), or the plan's `energy_m`. Each
recording carries the layout it opens on (its default blueprint): every time series over its
whole timeline, the time panel expanded on the right timeline, the side panels collapsed, and
the paths and curves as planar plots (`planar_view`) framed by their camera. Each recording is
written to a temporary name and renamed only after the stream is closed and its footer written,
so an interrupted run leaves no half-written recording under the final name.
"""
from __future__ import annotations

import os
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from aircraft.fileio import atomic_path
from planner.plan_cycles import mask_runs
from planner.profiles.cycle_energies import hold_energy_m
from planner.profiles.profile import Profile

from .planar_view import Axis, PlanarPlot, exaggeration, fitted, ui_points

APP_ID = "cruise-dash"
FLIGHT_TIMELINES = ("time", "range_m")     # s (a duration), integer metres (a sequence)
PLAN_TIMELINES = ("energy_m",)             # integer metres of specific energy

FLOWN_COLOUR = [31, 119, 180]
PLANNED_COLOUR = [255, 127, 14]
MARK_COLOUR = [230, 230, 230]
THRUST_COLOUR, COAST_COLOUR, RELAXATION_COLOUR = [214, 39, 40], [31, 119, 180], [150, 150, 150]
PALETTE = [[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40], [148, 103, 189]]
REFERENCE_COLOURS = [[200, 200, 200], [255, 187, 120], [152, 223, 138], [197, 176, 213]]

# every time series opens on its whole timeline: the flight, the energy range, the period sweep
WHOLE_TIMELINE = rr.TimeRange(start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.infinite())


LEGEND_ROW_SHARE = 0.17      # of a time-series view's height a legend row takes in the flight layout


def series_view(origin: str, name: str, timelines: tuple[str, ...], values: list | None = None,
                **kw) -> rrb.TimeSeriesView:
    """A time-series view opening on the whole of each of its `timelines`: all data visible, the
    x axis over all of it (the time cursor does not zoom it). With the `values` of its series:
    one series has no legend (the view's name says what it is); several get a legend top left
    and as much headroom above the data as it needs."""
    kw["time_ranges"] = [rrb.VisibleTimeRange(t, start=rrb.TimeRangeBoundary.infinite(),
                                              end=rrb.TimeRangeBoundary.infinite()) for t in timelines]
    if values is not None:
        kw.setdefault("plot_legend", rrb.PlotLegend(corner="LeftTop", visible=len(values) > 1))
        y = headroom_range(values) if len(values) > 1 else None
        if y is not None:
            kw.setdefault("axis_y", rrb.ScalarAxis(range=y))
    return rrb.TimeSeriesView(origin=origin, name=name, axis_x=rrb.TimeAxis(view_range=WHOLE_TIMELINE), **kw)


def headroom_range(values: list) -> tuple[float, float] | None:
    """The y range (lo, hi) of the finite `values` with room above for a legend row per series;
    None when there is nothing finite to show."""
    v = np.concatenate([np.asarray(x, float).ravel() for x in values])
    v = v[np.isfinite(v)]
    if not v.size:
        return None
    lo, hi = float(v.min()), float(v.max())
    span = hi - lo if hi > lo else max(abs(hi) * 0.05, 1e-3)
    share = min(0.6, LEGEND_ROW_SHARE * len(values))
    return lo - 0.08 * span, hi + span * share / (1.0 - share)


def panels(timeline: str) -> list:
    """The time panel expanded on `timeline` and paused, the blueprint and selection panels
    collapsed: the views get the screen."""
    return [rrb.TimePanel(state="expanded", timeline=timeline, play_state="paused"),
            rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed")]


def planar_view(origin: str, name: str, plot: PlanarPlot, aspect: float) -> rrb.Spatial3DView:
    """A 3-D view of a planar plot, its camera framing the plot in a view `aspect` wide/high."""
    return rrb.Spatial3DView(origin=origin, name=name, eye_controls=plot.eye(aspect), line_grid=rrb.LineGrid3D(False))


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


# -- flights ------------------------------------------------------------------------------------
# the time-series views of a flight recording, by entity group: view name with its unit
FLIGHT_VIEWS = {
    "altitude": "altitude h (m)", "energy": "energy E (m)", "mach": "Mach M", "flight_path_angle": "gamma (deg)",
    "thrust_fraction": "thrust fraction tau", "lever": "lever", "fuel_flow": "fuel flow F (N/s)",
    "speed": "airspeed V (m/s)", "cumulative_cost": "fuel + θ·t (N)", "tracking_error": "h - h_cmd (m)",
}
# the 3-D path's view in the flight layout (two fifths of the width, three quarters of the height
# above the expanded time panel; measured on a 1600 x 900 window): its width over its height,
# for the camera's framing
FLIGHT_PATH_ASPECT = 1.45
PATH_ASPECT = 3.0           # the exaggerated altitude span is drawn about a third of the range span


@dataclass
class Series:
    """One scalar channel of a flight: `values` on the flight's time base, under `entity`
    (group/name: the group is its view in FLIGHT_VIEWS, the view's name carries the unit)."""

    entity: str            # e.g. "altitude/flown"
    name: str              # legend name
    values: np.ndarray
    colour: list[int] = field(default_factory=lambda: list(FLOWN_COLOUR))
    width: float = 2.0     # UI points: a flown line shows beside the thinner planned one drawn over it


@dataclass
class Event:
    """A text event at a time (s) and range (m): a segment switch or a failure."""

    time_s: float
    range_m: float
    text: str


@dataclass
class PathMark:
    """A labelled point on the 3-D path (a segment switch): range and altitude in m."""

    range_m: float
    altitude_m: float
    label: str


def flight_plot(range_m: np.ndarray, altitudes_m: list[np.ndarray]) -> PlanarPlot:
    """The 3-D path's plot: range (km) across, altitude (km) up exaggerated by a 1-2-5 factor
    (`planar_view.exaggeration`), framing every finite altitude in `altitudes_m` over the range."""
    r_km = np.asarray(range_m, float) / 1e3
    h_km = np.concatenate([np.asarray(a, float).ravel() for a in altitudes_m]) / 1e3
    h_km = h_km[np.isfinite(h_km)]
    r_lo, r_hi = (float(r_km.min()), float(r_km.max())) if r_km.size else (0.0, 1.0)
    r_hi = max(r_hi, r_lo + 1.0)
    h_lo, h_hi = (float(h_km.min()), float(h_km.max())) if h_km.size else (0.0, 1.0)
    k = exaggeration(r_hi - r_lo, h_hi - h_lo, PATH_ASPECT)
    # a span too small for the largest factor is widened about its middle, not drawn as a slab
    half = max(h_hi - h_lo, (r_hi - r_lo) / (PATH_ASPECT * k)) / 2
    mid = (h_lo + h_hi) / 2
    return PlanarPlot(x=Axis(r_lo, r_hi, 1.0, "{:g} km"), z=Axis(mid - half, mid + half, k, "{:g} km"))


def path_view_name(plot: PlanarPlot) -> str:
    """The 3-D path's view name, stating the altitude exaggeration."""
    return f"path: altitude ×{plot.z.scale:g} against range; planned orange, flown blue"


def flight_blueprint(series: list[Series], plot: PlanarPlot) -> rrb.Blueprint:
    """The default layout of a flight recording: the 3-D path and the switches beside one
    time-series view per channel group (FLIGHT_VIEWS), each over the whole flight."""
    groups = list(dict.fromkeys(s.entity.split("/")[0] for s in series))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(planar_view("/path", path_view_name(plot), plot, FLIGHT_PATH_ASPECT),
                         rrb.TextLogView(origin="/events", name="segment switches"),
                         row_shares=[3, 1]),
            rrb.Grid(*[series_view(f"/{g}", FLIGHT_VIEWS[g], FLIGHT_TIMELINES,
                                   [s.values for s in series if s.entity.startswith(g + "/")]) for g in groups]),
            column_shares=[2, 3],
        ),
        *panels(FLIGHT_TIMELINES[0]),
    )


def write_flight(path: Path, recording_id: str, time_s: np.ndarray, range_m: np.ndarray, altitude_m: np.ndarray,
                 planned_altitude_m: np.ndarray, series: list[Series], marks: list[PathMark],
                 events: list[Event]) -> None:
    """One flight: the series on both timelines, the planned and flown paths (range, altitude in
    m) with the switches marked, the aircraft moving along the flown path, switch events."""
    time_s = np.asarray(time_s, float)
    rng = np.asarray(range_m, float)
    plot = flight_plot(rng, [altitude_m, planned_altitude_m])
    with _recording(path, recording_id, flight_blueprint(series if len(time_s) else [], plot)) as rec:
        idx = [rr.TimeColumn(FLIGHT_TIMELINES[0], duration=time_s),
               rr.TimeColumn(FLIGHT_TIMELINES[1], sequence=np.round(rng).astype(np.int64))]
        for s in series if len(time_s) else []:
            v = np.asarray(s.values, float)
            if v.shape != time_s.shape:
                raise ValueError(f"series {s.entity}: {v.shape} samples for {time_s.shape} times")
            rec.log(s.entity, rr.SeriesLines(names=s.name, colors=[s.colour], widths=s.width), static=True)
            rec.send_columns(s.entity, indexes=idx, columns=rr.Scalars.columns(scalars=v))
        _log_path(rec, plot, rng, np.asarray(altitude_m, float), np.asarray(planned_altitude_m, float), marks, idx)
        for e in events:
            rec.set_time(FLIGHT_TIMELINES[0], duration=float(e.time_s))
            rec.set_time(FLIGHT_TIMELINES[1], sequence=int(round(e.range_m)))
            rec.log("/events", rr.TextLog(e.text, level=rr.TextLogLevel.INFO))


def _log_path(rec, plot: PlanarPlot, range_m, altitude_m, planned_m, marks: list[PathMark], idx) -> None:
    """The 3-D path's entities under /path: axes, planned and flown lines, switch marks, and the
    aircraft on the time-lines."""
    plot.log_axes(rec, "/path")
    flown = plot.scene(range_m / 1e3, altitude_m / 1e3)
    ok = np.isfinite(planned_m)
    rec.log("/path/planned", rr.LineStrips3D(_runs(plot.scene(range_m / 1e3, planned_m / 1e3, layer=1), ok),
                                             colors=[PLANNED_COLOUR], radii=ui_points(1.0)), static=True)
    rec.log("/path/flown", rr.LineStrips3D([flown], colors=[FLOWN_COLOUR], radii=ui_points(1.5)), static=True)
    if marks:
        at = plot.scene([m.range_m / 1e3 for m in marks], [m.altitude_m / 1e3 for m in marks], layer=2)
        rec.log("/path/switches", rr.Points3D(at, labels=[m.label for m in marks], show_labels=True,
                                              colors=[MARK_COLOUR], radii=ui_points(3.0)), static=True)
    if len(flown) == 0:
        flown = np.zeros((1, 3))
        idx = [rr.TimeColumn(FLIGHT_TIMELINES[0], duration=[0.0]), rr.TimeColumn(FLIGHT_TIMELINES[1], sequence=[0])]
    rec.send_columns("/path/aircraft", indexes=idx,
                     columns=rr.Points3D.columns(positions=flown, radii=[ui_points(4.0)] * len(flown),
                                                 colors=[MARK_COLOUR] * len(flown)).partition(np.ones(len(flown), int)))


def _runs(points: np.ndarray, ok: np.ndarray) -> list[np.ndarray]:
    """The runs of consecutive `ok` rows of `points` (a planned altitude is NaN where not planned)."""
    return [points[a:b] for a, b, on in mask_runs(ok) if on and b - a >= 2]


def planned_energy(profile: Profile, history: dict, model) -> np.ndarray:
    """The energy (m) the profile plans at each recorded row: a hold's energy in the model's
    atmosphere, a track's frozen energy; NaN on command segments (there the law follows the
    flown energy down or up its table)."""
    seg = np.nan_to_num(history["segment"], nan=-1).astype(int)
    out = np.full(len(seg), np.nan)
    for i, s in enumerate(profile.segments):
        if s.law == "hold":
            out[seg == i] = hold_energy_m(model, s.altitude_m, s.mach)
        elif s.law == "track" and s.energy_m is not None:
            out[seg == i] = s.energy_m
    return out


def flight_series(profile: Profile, res, model) -> list[Series]:
    """The planned and flown channels of a flight, grouped by FLIGHT_VIEWS."""
    h = res.history
    t = h["time_s"]
    return [
        Series("altitude/flown", "flown", h["altitude_m"]),
        Series("altitude/planned", "planned (command)", h["altitude_cmd_m"], PLANNED_COLOUR, 1.0),
        Series("energy/flown", "flown", h["energy_m"]),
        Series("energy/planned", "planned (hold, track)", planned_energy(profile, h, model), PLANNED_COLOUR, 1.0),
        Series("mach/flown", "flown", h["mach"]),
        Series("mach/planned", "held (hold segments)", h["mach_cmd"], PLANNED_COLOUR, 1.0),
        Series("flight_path_angle/flown", "flown", np.degrees(h["gamma_rad"])),
        Series("flight_path_angle/planned", "commanded", np.degrees(h["gamma_cmd_rad"]), PLANNED_COLOUR, 1.0),
        Series("thrust_fraction/flown", "produced", h["thrust_fraction"]),
        Series("thrust_fraction/planned", "commanded", h["thrust_fraction_cmd"], PLANNED_COLOUR, 1.0),
        Series("lever/flown", "JSBSim lever" if res.simulator == "jsbsim" else "lever (model map)", h["lever"]),
        Series("fuel_flow/flown", "the tanks' loss", h["fuel_flow_N_per_s"]),
        Series("fuel_flow/unlagged", "unlagged (JSBSim's thrust x tsfc)", h["unlagged_fuel_flow_N_per_s"]),
        Series("fuel_flow/model_check", "model check: identified steady F", h["model_fuel_flow_N_per_s"],
               PLANNED_COLOUR, 1.0),
        Series("speed/flown", "flown", h["speed_m_s"]),
        Series("cumulative_cost/flown", "flown", h["fuel_N"] + res.theta_N_per_s * t),
        Series("tracking_error/altitude", "flown - command", h["altitude_m"] - h["altitude_cmd_m"]),
    ]


def write_flight_recording(path: Path, profile: Profile, res, model) -> None:
    """The flight's Rerun recording (`write_flight`): planned and flown channels, the paths with
    the switches marked by their segment, switches and a failure as events."""
    if len(res.history["time_s"]) < 2:  # failed before it flew: a recording that says why
        res = _empty_history(res)
    h = res.history
    t = h["time_s"]
    switches = [s for s in res.switches if 0 <= s.segment < len(profile.segments)]
    events = [Event(s.time_s, s.range_m, f"cycle {s.cycle} segment {s.segment} "
                    f"({profile.segments[s.segment].label}) at E {s.energy_m:.0f} m, h {s.altitude_m:.0f} m")
              for s in switches]
    marks = [PathMark(s.range_m, s.altitude_m, profile.segments[s.segment].label) for s in switches]
    if res.status != "ok":
        events.append(Event(float(t[-1]) if len(t) else 0.0, float(h["range_m"][-1]) if len(t) else 0.0,
                            f"FAILED: {res.failure_reason}"))
    rid = f"{profile.aircraft}-{profile.method}-{res.simulator}-{os.getpid()}-{time.time_ns()}"
    write_flight(path, rid, t, h["range_m"], h["altitude_m"], h["altitude_cmd_m"], flight_series(profile, res, model),
                 marks, events)


def _empty_history(res):
    """`res` with every channel emptied (a flight that failed before its second row)."""
    import dataclasses

    return dataclasses.replace(res, history={k: np.zeros(0) for k in res.history})


# -- the plan -----------------------------------------------------------------------------------
# The periodic tab's curves over one period, against the range flown in it (km): key, axis name, unit format
PERIODIC_ALONG = (("thrust_fraction", "thrust fraction tau", "{:g}"), ("gamma_deg", "flight-path angle gamma", "{:g}°"),
                  ("energy_km", "energy E", "{:g} km"), ("altitude_km", "altitude h", "{:g} km"))
MACH_SCALE = 20.0      # the cycle's x axis is 20 x Mach, so that Mach and altitude (km) span alike
# the plan layout's planar views (measured on a 1600 x 900 window): width over height, for the
# cameras' framing; the fitted plots' boxes a little narrower, for their labels
HODOGRAPH_SHARE = 1.5          # the hodographs' width beside one plan's column
HODOGRAPH_ASPECT, CYCLE_ASPECT, PERIOD_COST_ASPECT, ALONG_ASPECT = 1.15, 2.3, 3.7, 1.45
PERIOD_COST_BOX, ALONG_BOX = 2.8, 1.5
HODOGRAPH_MARGIN = 0.25       # the hodograph view frames the tangency points' span and this share more
ENERGY_COLOURMAP, ENERGY_COLOUR_SPAN = "viridis", (0.3, 1.0)   # its dark end is lost on the dark background


@dataclass
class HodographCurves:
    """The hodograph at one energy (m) for plan.rrd: one (r m/m, c N/km) polyline per grid
    altitude, its lower hull, and the tangency points A (coast) and B (thrust) as (r m/m, c N/km)
    (None where the chattering point is infeasible or convex)."""

    energy_m: float
    lines: list[np.ndarray]
    hull: np.ndarray
    coast: tuple[float, float] | None
    thrust: tuple[float, float] | None


@dataclass
class PlanCurves:
    """One plan's curves for plan.rrd over its energies (m): costs (N/km) and command altitudes
    (m) by name, and energy spans drawn at their cost: name -> (E_lo m, E_hi m, cost N/km)."""

    tag: str                                   # planner.theta.plan_tag: its entities' paths
    title: str                                 # planner.theta.plan_title: its views' names
    energy_m: np.ndarray
    costs: dict[str, np.ndarray]
    command_altitudes: dict[str, np.ndarray]
    spans: dict[str, tuple[float, float, float]] = field(default_factory=dict)


def energy_colours(energies_m) -> list[list[int]]:
    """A colour per energy, from dark (lowest) to bright (highest) on ENERGY_COLOURMAP."""
    from matplotlib import colormaps

    e = np.asarray(energies_m, float)
    lo, hi = ENERGY_COLOUR_SPAN
    s = lo + (hi - lo) * (e - e.min()) / max(np.ptp(e), 1e-9)
    return [[int(round(255 * c)) for c in colormaps[ENERGY_COLOURMAP](x)[:3]] for x in s]


def hodograph_plot(hods: list[HodographCurves]) -> PlanarPlot:
    """r (m/km) across and c (N/km) up, 1:1 (the hull's slope is -lambda_E as drawn, and a hovered
    point reads in those units), framing every energy's tangency points and r = 0 with a margin."""
    pts = np.array([p for h in hods for p in (h.coast, h.thrust) if p is not None] or [(0.0, 0.0)], float)
    r = np.append(pts[:, 0] * 1e3, 0.0)
    c = np.append(pts[:, 1], 0.0)
    pad_r, pad_c = HODOGRAPH_MARGIN * max(np.ptp(r), 1.0), HODOGRAPH_MARGIN * max(np.ptp(c), 1.0)
    return PlanarPlot(x=Axis(r.min() - pad_r, r.max() + pad_r, 1.0, "{:g} m/km"),
                      z=Axis(max(0.0, c.min() - pad_c), c.max() + pad_c, 1.0, "{:g} N/km"))


def hodograph_view_name(title: str, hods: list[HodographCurves]) -> str:
    """The hodograph view's name: whose, and the energy its colours stand for (the axes carry
    their units)."""
    e = [h.energy_m / 1e3 for h in hods]
    return (f"hodographs {title}: cost c against energy rate r; E {min(e):g} km blue to {max(e):g} km yellow" if e
            else f"hodographs {title}: none")


def periodic_plots(periodic: dict[str, dict]) -> dict[str, PlanarPlot]:
    """The periodic tab's plots over every plan's optimum ({tag: `pipeline.periodic_series`}):
    "cycle" (Mach x MACH_SCALE across, altitude km up, framing the cycles, the relaxation
    cycles and the steady points), "cost" (J N/km over the period km, the reference costs
    included) and one per PERIODIC_ALONG key over the range flown in one period (km)."""
    every = list(periodic.values())
    m = [x for ps in every for x in ps["mach"]] + [x for ps in every for _, mm, _ in ps["relaxation_cycle"] for x in mm]
    h = ([x / 1e3 for ps in every for x in ps["altitude_m"]]
         + [x / 1e3 for ps in every for _, _, hh in ps["relaxation_cycle"] for x in hh])
    for ps in every:
        if ps["steady_point"] is not None:
            m.append(ps["steady_point"][0])
            h.append(ps["steady_point"][1] / 1e3)
    m, h = np.asarray(m or [0.8], float), np.asarray(h or [9.0], float)
    pm, ph = 0.08 * max(np.ptp(m), 0.05), 0.08 * max(np.ptp(h), 0.5)
    out = {"cycle": PlanarPlot(x=Axis(m.min() - pm, m.max() + pm, MACH_SCALE, "M {:.2f}"),
                               z=Axis(h.min() - ph, h.max() + ph, 1.0, "{:g} km"))}
    periods = np.array([v for ps in every for v in [*ps["sweep_period_m"], ps["period_m"]]], float) / 1e3
    costs = np.array([v for ps in every for v in [*ps["sweep_cost_N_per_km"], ps["cost_N_per_km"],
                                                  *ps["reference_N_per_km"].values()]], float)
    out["cost"] = fitted((periods.min(), periods.max()), (costs.min(), costs.max()), "{:g} km", "{:g} N/km",
                         PERIOD_COST_BOX)
    length = max(float(np.max(ps["range_m"])) for ps in every) / 1e3
    values = {k: np.concatenate([_along(ps)[k] for ps in every]) for k, _, _ in PERIODIC_ALONG}
    for k, _, fmt in PERIODIC_ALONG:
        out[k] = fitted((0.0, length), (float(values[k].min()), float(values[k].max())), "{:g} km", fmt,
                        ALONG_BOX)
    return out


def _along(ps: dict) -> dict[str, np.ndarray]:
    """One period's curves of PERIODIC_ALONG (their units), against `ps["range_m"]`."""
    return {"thrust_fraction": np.asarray(ps["thrust_fraction"], float),
            "gamma_deg": np.asarray(ps["gamma_deg"], float),
            "energy_km": np.asarray(ps["energy_m"], float) / 1e3,
            "altitude_km": np.asarray(ps["altitude_m"], float) / 1e3}


def plan_blueprint(plans: list[PlanCurves], hods: list[HodographCurves], hodograph_title: str,
                   periodic: dict[str, PlanarPlot] | None = None) -> rrb.Blueprint:
    """The default layout of plan.rrd: the hodographs beside, per plan, its costs and command
    altitudes over the whole energy range; with `periodic` (`periodic_plots`), a second tab with
    the periodic cycles in (Mach, altitude) over the steady points, J against the period and
    tau, gamma, E, h over one period: planar plots, readable whatever the time panel's timeline."""
    per_plan = [rrb.Vertical(series_view(f"/cost/{p.tag}", f"cost against energy (N/km), {p.title}", PLAN_TIMELINES,
                                         list(p.costs.values()) + [[c] for _, _, c in p.spans.values()]),
                             series_view(f"/command_altitude/{p.tag}", f"command altitudes (m), {p.title}",
                                         PLAN_TIMELINES, list(p.command_altitudes.values())))
                for p in plans]
    energy = rrb.Horizontal(
        planar_view("/hodograph", hodograph_view_name(hodograph_title, hods), hodograph_plot(hods), HODOGRAPH_ASPECT),
        *per_plan, column_shares=[HODOGRAPH_SHARE] + [1.0] * len(per_plan),
        name="plan against energy (timeline energy_m)")
    if not periodic:
        return rrb.Blueprint(energy, *panels(PLAN_TIMELINES[0]))
    cycle = rrb.Horizontal(
        rrb.Vertical(planar_view("/periodic_cycle", f"periodic cycle: altitude against Mach (×{MACH_SCALE:g}); thrust "
                                 "red, coast blue, relaxation grey, steady orange", periodic["cycle"],
                                 CYCLE_ASPECT),
                     planar_view("/periodic_cost", "cost J against the period P: fixed-period sweep, free period, "
                                 "references",
                                 periodic["cost"], PERIOD_COST_ASPECT),
                     row_shares=[3, 2]),
        rrb.Grid(*[planar_view(f"/periodic_along/{k}", f"{name} over the range of one period", periodic[k],
                               ALONG_ASPECT) for k, name, _ in PERIODIC_ALONG], grid_columns=2),
        name="periodic optimum")
    return rrb.Blueprint(rrb.Tabs(energy, cycle), *panels(PLAN_TIMELINES[0]))


def write_periodic(rec, tag: str, ps: dict, plots: dict[str, PlanarPlot], colour: list[int]) -> None:
    """One plan's periodic optimum into plan.rrd under `tag` (planner.theta.plan_tag), on
    `periodic_plots`: the cycle split into thrust and coast arcs, the relaxation cycle and the
    steady point in (Mach, altitude); J(P), the free period and the reference costs; tau, gamma,
    E, h over one period in `colour`."""
    plot = plots["cycle"]
    base = f"/periodic_cycle/{tag}"
    th, co = _arc_strips(plot.scene(ps["mach"], np.asarray(ps["altitude_m"], float) / 1e3, layer=1),
                         np.asarray(ps["thrust"], bool))
    what = "periodic optimum" if ps["beats_steady"] else "best non-steady cycle (steady is the optimum)"
    for name, strips, c in (("thrust", th, THRUST_COLOUR), ("coast", co, COAST_COLOUR)):
        rec.log(f"{base}/{name}", rr.LineStrips3D(strips, colors=[c], radii=ui_points(1.5), show_labels=False,
                                                  labels=[f"{tag} {what}: {name}"] * len(strips)), static=True)
    if ps["relaxation_cycle"]:
        rec.log(f"{base}/relaxation", rr.LineStrips3D(
            [plot.scene(m, np.asarray(h) / 1e3) for _, m, h in ps["relaxation_cycle"]], colors=[RELAXATION_COLOUR],
            radii=ui_points(0.8), labels=[lab for lab, _, _ in ps["relaxation_cycle"]], show_labels=True), static=True)
    if ps["steady_point"] is not None:
        mach, h = ps["steady_point"]
        rec.log(f"{base}/steady", rr.Points3D(plot.scene([mach], [h / 1e3], layer=2), colors=[PLANNED_COLOUR],
                                              radii=ui_points(5.0), labels=[f"steady state {tag}"], show_labels=True),
                static=True)
    _periodic_cost(rec, tag, ps, plots["cost"], colour)
    along = _along(ps)
    r_km = np.asarray(ps["range_m"], float) / 1e3
    for k, _, _ in PERIODIC_ALONG:
        rec.log(f"/periodic_along/{k}/{tag}", rr.LineStrips3D([plots[k].scene(r_km, along[k])], colors=[colour],
                                                              radii=ui_points(1.2), labels=[tag], show_labels=False),
                static=True)


def _arc_strips(x: np.ndarray, thrust: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The polyline x split into thrust and coast runs (each joined to the next point)."""
    th, co = [], []
    for a, b, on in mask_runs(thrust):
        (th if on else co).append(x[a:min(b + 1, len(x))])
    return th, co


def _periodic_cost(rec, tag: str, ps: dict, plot: PlanarPlot, colour: list[int]) -> None:
    """J(P) (N/km) of the converged sweep against the period (km), the free-period optimum as a
    labelled point, and each reference cost as a labelled level line over the sweep's periods."""
    p = np.asarray(ps["sweep_period_m"], float) / 1e3
    span = np.array([min(p.min(initial=ps["period_m"] / 1e3), ps["period_m"] / 1e3),
                     max(p.max(initial=ps["period_m"] / 1e3), ps["period_m"] / 1e3)])
    base = f"/periodic_cost/{tag}"
    if p.size:
        o = np.argsort(p)
        rec.log(f"{base}/sweep", rr.LineStrips3D([plot.scene(p[o], np.asarray(ps["sweep_cost_N_per_km"], float)[o])],
                                                 colors=[colour], radii=ui_points(1.2), show_labels=False,
                                                 labels=[f"{tag}: J(P), fixed period"]), static=True)
    rec.log(f"{base}/free_period", rr.Points3D(plot.scene([ps["period_m"] / 1e3], [ps["cost_N_per_km"]]),
                                               colors=[colour], radii=ui_points(4.0), show_labels=True,
                                               labels=[f"free period {ps['period_m'] / 1e3:.0f} km: "
                                                       f"{ps['cost_N_per_km']:.2f} N/km"]), static=True)
    # each reference level labelled at one end, alternating, so that equal levels do not overprint
    for k, (name, c) in enumerate(ps["reference_N_per_km"].items()):
        colour = REFERENCE_COLOURS[k % len(REFERENCE_COLOURS)]
        rec.log(f"{base}/reference_{k}", rr.LineStrips3D([plot.scene(span, [c, c])], colors=[colour],
                                                         radii=ui_points(1.1)), static=True)
        rec.log(f"{base}/reference_{k}/label", rr.Points3D(plot.scene([span[k % 2]], [c]), colors=[colour],
                                                           radii=ui_points(2.0), labels=[f"{name} {c:.2f}"],
                                                           show_labels=True), static=True)


def _entity(name: str) -> str:
    """A legend name as an entity path part: letters, digits and underscores."""
    return "".join(c if c.isalnum() else "_" for c in name).strip("_")


def _log_plan_curves(rec, p: PlanCurves) -> None:
    """One plan's costs, spans and command altitudes on the `energy_m` timeline."""
    idx = [rr.TimeColumn(PLAN_TIMELINES[0], sequence=np.round(np.asarray(p.energy_m, float)).astype(np.int64))]
    for k, (name, v) in enumerate(p.costs.items()):
        path = f"/cost/{p.tag}/{_entity(name)}"
        rec.log(path, rr.SeriesLines(names=name, colors=[PALETTE[k % len(PALETTE)]]), static=True)
        rec.send_columns(path, indexes=idx, columns=rr.Scalars.columns(scalars=np.asarray(v, float)))
    for k, (name, (lo, hi, c)) in enumerate(p.spans.items(), start=len(p.costs)):
        path = f"/cost/{p.tag}/{_entity(name)}"
        rec.log(path, rr.SeriesLines(names=name, colors=[PALETTE[k % len(PALETTE)]], widths=3.0), static=True)
        rec.send_columns(path, indexes=[rr.TimeColumn(PLAN_TIMELINES[0], sequence=[int(round(lo)), int(round(hi))])],
                         columns=rr.Scalars.columns(scalars=[c, c]))
    for k, (name, v) in enumerate(p.command_altitudes.items()):
        path = f"/command_altitude/{p.tag}/{_entity(name)}"
        rec.log(path, rr.SeriesLines(names=name, colors=[PALETTE[k % len(PALETTE)]]), static=True)
        rec.send_columns(path, indexes=idx, columns=rr.Scalars.columns(scalars=np.asarray(v, float)))


def _log_hodographs(rec, hods: list[HodographCurves], plot: PlanarPlot) -> None:
    """Every hodograph static under /hodograph/E<energy>m, coloured by its energy: the altitude
    lines thin and translucent, the hull thick, A and B dotted, B labelled with the energy."""
    plot.log_axes(rec, "/hodograph")
    rec.log("/hodograph/steady_line", rr.LineStrips3D([plot.scene([0.0, 0.0], [plot.z.lo, plot.z.hi])],
                                                      colors=[[230, 230, 230]], radii=ui_points(0.8),
                                                      labels=["r = 0: level flight at constant energy"],
                                                      show_labels=True), static=True)
    for h, colour in zip(hods, energy_colours([h.energy_m for h in hods]), strict=True):
        base = f"/hodograph/E{h.energy_m:05.0f}m"
        rec.log(f"{base}/lines", rr.LineStrips3D([plot.scene(line[:, 0] * 1e3, line[:, 1]) for line in h.lines],
                                                 colors=[colour + [60]], radii=ui_points(0.4)), static=True)
        rec.log(f"{base}/hull", rr.LineStrips3D([plot.scene(h.hull[:, 0] * 1e3, h.hull[:, 1])], colors=[colour],
                                                radii=ui_points(1.6)), static=True)
        for lab, p, shown in (("A", h.coast, False), ("B", h.thrust, True)):
            if p is not None:   # A's of all energies crowd near one point: labelled on hover only
                rec.log(f"{base}/{lab}", rr.Points3D(plot.scene([p[0] * 1e3], [p[1]]), colors=[colour],
                                                      radii=ui_points(3.5), show_labels=shown,
                                                      labels=[f"{lab}, E {h.energy_m / 1e3:.1f} km"]), static=True)


def write_plan(path: Path, recording_id: str, plans: list[PlanCurves], hodographs: list[HodographCurves],
               hodograph_title: str = "", periodic: dict[str, dict] | None = None) -> None:
    """plan.rrd: each plan's cost curves, spans and command altitudes on the `energy_m`
    timeline, the hodographs of one plan (static, coloured by energy, r in m/km
    and c in N/km; its views named by `hodograph_title`); with `periodic` ({tag:
    `pipeline.periodic_series`}), each periodic optimum."""
    periodic = {k: v for k, v in (periodic or {}).items() if v is not None}
    plots = periodic_plots(periodic) if periodic else None
    with _recording(path, recording_id, plan_blueprint(plans, hodographs, hodograph_title, plots)) as rec:
        views = {"cycle": "/periodic_cycle", "cost": "/periodic_cost",
                 **{k: f"/periodic_along/{k}" for k, _, _ in PERIODIC_ALONG}}
        for key, view in views.items() if plots else ():
            plots[key].log_axes(rec, view)
        for k, (tag, ps) in enumerate(periodic.items()):
            write_periodic(rec, tag, ps, plots, PALETTE[k % len(PALETTE)])
        for p in plans:
            _log_plan_curves(rec, p)
        if hodographs:
            _log_hodographs(rec, hodographs, hodograph_plot(hodographs))
