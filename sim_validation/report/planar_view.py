"""A 2-D plot drawn in a Rerun 3-D view: the flight path, the hodographs, the periodic cycle.

Rerun's 2-D views put y down (image rows), and Rerun has no y-up 2-D plot of curves; a 3-D view
of the x-z plane, seen square on from -y with z up, is one. Its axes carry labelled ticks in the
data's own units, and its camera (`PlanarPlot.eye`) frames a given data box, so a recording opens
on the whole curve. Scene coordinates are the data times each axis's `scale` (a stated factor:
the flight path's altitude exaggeration), so a hovered point reads in data units over the scale.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

# Rerun's 3-D perspective camera: its vertical field of view (measured on screenshots of the
# 0.41 viewer: a box framed for this angle fills the view's height)
FOV_Y_RAD = math.radians(55.0)
FRAME_MARGIN = 1.12          # the camera frames the box this much larger, so that ticks fit too
AXIS_COLOUR = [160, 160, 160]
GRID_COLOUR = [90, 90, 90, 110]
TICK_FRACTION = 0.015        # the gap from the box to its tick labels, of the box's larger side
# lines in one plane z-fight in the 3-D view's depth test (a planned path over the flown one shows
# along part of the flight only): each layer lies this fraction of the box's larger side nearer
# the camera than the one below it, far too little to shift it on screen
LAYER_STEP = 2e-3


def ui_points(r: float) -> float:
    """A radius in the viewer's UI points (constant on screen whatever the scene's scale)."""
    return float(rr.components.Radius.ui_points(r))


def nice_step(span: float, ticks: int = 5) -> float:
    """The 1-2-5 step that cuts `span` into about `ticks` intervals (span > 0)."""
    raw = span / max(ticks, 1)
    mag = 10.0 ** math.floor(math.log10(raw))
    return next(s * mag for s in (1.0, 2.0, 5.0, 10.0) if s * mag >= raw * 0.999)


def nice_ticks(lo: float, hi: float, ticks: int = 5) -> np.ndarray:
    """Multiples of `nice_step` inside [lo, hi]."""
    step = nice_step(hi - lo, ticks)
    k = np.arange(math.ceil(lo / step - 1e-9), math.floor(hi / step + 1e-9) + 1)
    return k * step


@dataclass(frozen=True)
class Axis:
    """One axis of the plot: data span (lo, hi) in data units, scene units per data unit, and
    the tick label's format with its unit (e.g. "{:g} km"): the view's name says which quantity
    is on which axis, so the plot carries no axis names to crowd its ticks."""

    lo: float
    hi: float
    scale: float
    tick_format: str

    @property
    def ticks(self) -> np.ndarray:
        return nice_ticks(self.lo, self.hi)


@dataclass(frozen=True)
class PlanarPlot:
    """Data (u, v) drawn at scene (u * x.scale, 0, v * z.scale): x across, z up."""

    x: Axis
    z: Axis

    def scene(self, u, v, layer: int = 0) -> np.ndarray:
        """(N, 3) scene points of data points (u, v), `layer` steps (LAYER_STEP) in front of the
        plot's plane: what is drawn over something else has a higher layer."""
        u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
        size = max((self.x.hi - self.x.lo) * self.x.scale, (self.z.hi - self.z.lo) * self.z.scale)
        return np.column_stack([u.ravel() * self.x.scale, np.full(u.size, -layer * LAYER_STEP * size),
                                v.ravel() * self.z.scale])

    def log_axes(self, rec: rr.RecordingStream, origin: str) -> None:
        """z up at the view's `origin`, and static grid lines, ticks and their labels under
        `origin`/axes (entities of their own, so that the user can hide them)."""
        rec.log(origin, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        path = f"{origin}/axes"
        x, z = self.x, self.z
        xt, zt = x.ticks, z.ticks
        grid = ([self.scene([u, u], [z.lo, z.hi]) for u in xt] + [self.scene([x.lo, x.hi], [v, v]) for v in zt])
        rec.log(f"{path}/grid", rr.LineStrips3D(grid, colors=[GRID_COLOUR], radii=ui_points(0.5)), static=True)
        frame = [self.scene([x.lo, x.hi, x.hi, x.lo, x.lo], [z.lo, z.lo, z.hi, z.hi, z.lo])]
        rec.log(f"{path}/frame", rr.LineStrips3D(frame, colors=[AXIS_COLOUR], radii=ui_points(0.8)), static=True)
        u = self.label_offset()
        (x0, _, z0), (x1, _, z1) = self.scene([x.lo, x.hi], [z.lo, z.hi])
        sx, sz = xt * x.scale, zt * z.scale
        at = np.vstack([np.column_stack([sx, np.zeros(len(sx)), np.full(len(sx), z0 - 2.5 * u)]),
                        np.column_stack([np.full(len(sz), x0 - 4.5 * u), np.zeros(len(sz)), sz])])
        labels = [x.tick_format.format(v) for v in xt] + [z.tick_format.format(v) for v in zt]
        rec.log(f"{path}/labels", rr.Points3D(at, labels=labels, show_labels=True, colors=[AXIS_COLOUR],
                                              radii=ui_points(0.1)), static=True)

    def label_offset(self) -> float:
        """The scene distance between the box and its tick labels: a share of the box's larger side."""
        (x0, _, z0), (x1, _, z1) = self.scene([self.x.lo, self.x.hi], [self.z.lo, self.z.hi])
        return TICK_FRACTION * max(x1 - x0, z1 - z0)

    def frame(self) -> tuple[np.ndarray, np.ndarray]:
        """The scene box (lower, upper corner) the camera frames: the data box and its labels."""
        u = self.label_offset()
        lo, hi = self.scene([self.x.lo, self.x.hi], [self.z.lo, self.z.hi])
        return lo - np.array([9 * u, 0.0, 5 * u]), hi + np.array([2 * u, 0.0, 2 * u])

    def eye(self, aspect: float) -> rrb.EyeControls3D:
        """A camera square on to the plot from -y, z up, framing the data box and its tick labels
        in a view `aspect` = width / height wide."""
        lo, hi = self.frame()
        centre = 0.5 * (lo + hi)
        width, height = (hi - lo)[0], (hi - lo)[2]
        half = FRAME_MARGIN * 0.5 * max(height, width / aspect)
        distance = half / math.tan(FOV_Y_RAD / 2)
        return rrb.EyeControls3D(kind=rrb.components.Eye3DKind.Orbital,
                                 position=(float(centre[0]), float(centre[1] - distance), float(centre[2])),
                                 look_target=tuple(float(c) for c in centre), eye_up=(0.0, 0.0, 1.0))


def fitted(x: tuple[float, float], z: tuple[float, float], x_format: str, z_format: str, aspect: float,
           pad: float = 0.05) -> PlanarPlot:
    """A plot of x (scene units = data units) against z scaled so that the box is `aspect` times
    as wide as high: for curves whose axes have unrelated units (the ticks carry their values)."""
    (xl, xh), (zl, zh) = x, z
    if not xh > xl:
        xl, xh = xl - 0.5, xh + 0.5
    if not zh > zl:
        half = max(abs(zh) * 0.05, 1e-3)
        zl, zh = zl - half, zh + half
    px, pz = pad * (xh - xl), pad * (zh - zl)
    xl, xh, zl, zh = xl - px, xh + px, zl - pz, zh + pz
    return PlanarPlot(x=Axis(xl, xh, 1.0, x_format), z=Axis(zl, zh, (xh - xl) / (zh - zl) / aspect, z_format))


def exaggeration(range_span_km: float, altitude_span_km: float, aspect: float = 3.0, most: float = 100.0) -> float:
    """The 1-2-5 factor (1 to `most`) that draws an altitude span about 1/`aspect` of the range
    span: a 1 km swing over 127 km of range is a flat line unless exaggerated."""
    if altitude_span_km <= 0 or range_span_km <= 0:
        return most
    want = range_span_km / aspect / altitude_span_km
    if want <= 1.0:
        return 1.0
    mag = 10.0 ** math.floor(math.log10(want))
    return min(most, max(s * mag for s in (1.0, 2.0, 5.0) if s * mag <= want * 1.0001))
