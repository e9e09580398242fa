"""The curves drawn through an identification sweep's measured points (docs/design.md §4): fuel
flow against thrust fraction, and the trimmed polar's drag against lift.

## Fuel flow

JSBSim's FGTurbine burns max(thrust x TSFC, IdleFF): IdleFF is one constant per engine, so at low
thrust the fuel flow sits on a floor and above a corner it rises with thrust. Where that corner
lies moves with (h, M): on the T-38 it is near the cruise thrust. A table in (h, M, tau) cannot
hold a corner that moves: interpolated across (h, M) it is smeared over the corners' spread
(1.6 % of the T-38's cruise fuel flow), and a shape-preserving spline rounds it over two knot
spacings. So, for the aircraft the registry does not hold:

- the rising part is tabulated alone: monotone cubic (PCHIP) through the measured points above
  the floor, continued below them along its end slope. It is smooth, and the concave thrust x
  TSFC(N2) curve between the sweep's levers comes out to ~0.01 % where the linear interpolant
  missed it by ~0.3 % (the F-16 at low thrust);
- the floor is one number, stated only when every sweep point that reached it agrees on it;
- the model's fuel flow is the smooth maximum of the two (`smooth_max`, width
  FLOOR_SMOOTHING_REL of the floor: at the corner 0.05 % above the true one, nowhere else
  visibly).

## The trimmed polar
CD against CL through the angle-of-attack samples is a monotone cubic (PCHIP): CD is convex in
CL, and chords would put a smooth polar (the F-4's) 0.2 % high. But JSBSim's tables are linear
between their breakpoints, and where a breakpoint is a corner of the polar (the F-16's CD is a V
in alpha about 0, at a sample) PCHIP's zero slope at the vertex put its drag 0.9 % low. So on
the two sample intervals either side of a corner (`polar_corners`) the polar is the chord: the
data's own straight lines.

The registry's F-4s keep the linear interpolant onto the sweep's own thrust fractions and the
plain PCHIP polar their stored tables were made with: re-identified, they reproduce those tables.
"""
from __future__ import annotations

import casadi as ca
import numpy as np
from scipy.interpolate import PchipInterpolator

# a sample of the polar is a corner when its change of slope is this many times its neighbours'
CORNER_RATIO = 4.0
TURN_ROUNDING_REL = 1e-9
# the sweep halves the intervals at the polar's corners this many times (0.5 deg -> 0.125 deg)
REFINE_ROUNDS = 2

# two readings of the floor agree to this (relative): JSBSim computes it from constants
FLOOR_REL_TOL = 1e-6
# the smooth maximum's width, relative to the floor (its largest error is half of it, at the corner)
FLOOR_SMOOTHING_REL = 1e-3


def linear_on_grid(tau_grid: np.ndarray, tau_measured: np.ndarray, ff: np.ndarray) -> np.ndarray:
    """Fuel flow at `tau_grid`, linear between the measured points (the registry's F-4s)."""
    return np.interp(tau_grid, tau_measured, ff)


def floor_points(ff: np.ndarray) -> int:
    """How many points at the bottom of one sweep (ascending thrust) read the first one's fuel
    flow: 2 or more are a floor."""
    n = 1
    while n < len(ff) and abs(ff[n] - ff[0]) <= FLOOR_REL_TOL * abs(ff[0]):
        n += 1
    return n


def common_floor_N_per_s(rows: np.ndarray) -> float | None:
    """The floor every sweep (rows of fuel flow, ascending thrust) that reached one agrees on,
    or None: no sweep reached a floor, or their floors differ (an engine this model cannot
    describe; its fuel then stays one smooth table)."""
    floors = np.array([r[0] for r in rows if floor_points(r) >= 2])
    if floors.size == 0 or np.ptp(floors) > FLOOR_REL_TOL * floors.max():
        return None
    return float(floors.mean())


def rising_on_grid(tau_grid: np.ndarray, tau_measured: np.ndarray, ff: np.ndarray,
                   on_floor: bool) -> np.ndarray:
    """The rising part of one sweep's fuel flow at `tau_grid`: PCHIP through the measured points
    above the floor (all of them when not `on_floor`), continued linearly below its first point
    along its slope there (the floor points are left out: the model's maximum puts them back)."""
    n = floor_points(ff) if on_floor else 1
    if n >= 2 and len(ff) - n == 2:
        # two points above the floor (the T-37 near full thrust): the straight line through them
        slope = (ff[-1] - ff[-2]) / (tau_measured[-1] - tau_measured[-2])
        return ff[-2] + slope * (tau_grid - tau_measured[-2])
    # fewer (low Mach at the ceiling) make no curve of their own: the curve through every point,
    # floor included, which the maximum leaves as it is
    j = n if n >= 2 and len(ff) - n >= 3 else 0
    curve = PchipInterpolator(tau_measured[j:], ff[j:], extrapolate=False)
    t0 = tau_measured[j]
    slope0 = float(curve.derivative()(t0))
    out = curve(np.clip(tau_grid, t0, tau_measured[-1]))
    below = tau_grid < t0
    out[below] = ff[j] + slope0 * (tau_grid[below] - t0)
    return out


def smooth_max(a, b, width: float):
    """max(a, b) rounded over `width` (same units): (a + b + sqrt((a - b)^2 + width^2)) / 2, for
    numpy arrays and CasADi symbols alike; at a = b it is width / 2 above both."""
    d = a - b
    root = ca.sqrt(d * d + width * width) if isinstance(d, (ca.SX, ca.MX, ca.DM)) else np.sqrt(d * d + width * width)
    return 0.5 * (a + b + root)


def polar_turns(cl: np.ndarray, cd: np.ndarray) -> np.ndarray:
    """How much the polar's slope dCD/dCL grows at each inner sample (1 .. n-2) of increasing `cl`."""
    return np.diff(np.diff(cd) / np.diff(cl))


def corner_threshold(cl: np.ndarray, cd: np.ndarray) -> float:
    """The turn above which a sample of a uniform sweep is a corner: CORNER_RATIO times the median
    turn (a smooth polar turns about as much at every sample), or times TURN_ROUNDING_REL of its
    steepest slope where that is more."""
    turn = polar_turns(cl, cd)
    if turn.size == 0:
        return np.inf
    # a floor of rounding: a polar of straight pieces has a median turn of ~1e-16
    slope_scale = float(np.max(np.abs(np.diff(cd) / np.diff(cl))))
    return CORNER_RATIO * max(float(np.median(np.abs(turn))), TURN_ROUNDING_REL * slope_scale)


def polar_corners(cl: np.ndarray, cd: np.ndarray, threshold: float | None = None) -> np.ndarray:
    """The samples (indices into increasing `cl`) where the polar turns by more than `threshold`
    (default `corner_threshold` of these samples): the corners where straight pieces meet."""
    turn = polar_turns(cl, cd)
    if threshold is None:
        threshold = corner_threshold(cl, cd)
    return np.flatnonzero(turn > threshold) + 1


def refine_near_corners(alpha: np.ndarray, cl: np.ndarray, cd: np.ndarray, threshold: float) -> np.ndarray:
    """The angles of attack halving the sample intervals either side of each corner (`polar_corners`
    at `threshold`), for samples increasing in CL."""
    k = polar_corners(cl, cd, threshold)
    ends = np.unique(np.concatenate([k - 1, k]))
    return 0.5 * (alpha[ends] + alpha[ends + 1])


def polar_on_grid(cl_grid: np.ndarray, cl: np.ndarray, cd: np.ndarray, corners: bool,
                  corners_threshold: float | None = None) -> np.ndarray:
    """CD at `cl_grid` (inside the samples): PCHIP through the samples, the chord on the two
    intervals either side of each corner (`polar_corners` at `corners_threshold`, where `corners`)."""
    out = PchipInterpolator(cl, cd)(cl_grid)
    if corners:
        for k in polar_corners(cl, cd, corners_threshold):
            near = (cl_grid >= cl[k - 1]) & (cl_grid <= cl[k + 1])
            out[near] = np.interp(cl_grid[near], cl, cd)
    return out
