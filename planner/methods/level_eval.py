"""Vectorised level-flight evaluations at given (E, h[, tau]) that never leave the tables.

Specific energy E and altitude h in m; the speed follows from them, V = sqrt(2 g0 (E - h)) in
m/s, and M = V / a(h). Costs are (F + theta) / V in N/m with the fuel weight flow F and the time
weight theta in N/s; energy rates r = dE/dR are in m/m. Points outside the model's altitude or
Mach range, at or above the energy (V = 0), or needing more lift than CL_max are returned
infeasible (cost +inf or NaN, values NaN); the model is only queried at the rest, because it
refuses queries outside its tables.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aircraft.splines import OutsideTableError
from aircraft.tables import POLAR_VARIABLE
from aircraft.units import G0_M_PER_S2


def altitude_bounds(model, energy_m):
    """Altitude box (m) at each energy E (m): ([h_lo], [min(h_hi, E)]) as two arrays shaped like E.

    h_lo, h_hi are the model's table limits; Mach and CL are checked point-wise elsewhere."""
    lo, hi = model.altitude_range_m
    e = np.asarray(energy_m, float)
    return np.full_like(e, lo), np.minimum(hi, e)


def _cl_top(model, mach):
    cmax = np.asarray(model.cl_max(mach), float)
    rng = getattr(model, "cl_range", None)
    return np.minimum(cmax, rng[1]) if rng is not None else cmax


def envelope_mask(model, energy_m, altitude_m):
    """(mask, mach, speed_m_s) at (E, h) in m, broadcast together.

    mask: inside the altitude and Mach tables, h < E, and the level-flight lift coefficient
    W / (q S) without thrust lift at most CL_max (and the CL table's top). mach and speed are
    NaN where h >= E or h is outside the altitude tables."""
    e, h = np.broadcast_arrays(np.asarray(energy_m, float), np.asarray(altitude_m, float))
    lo, hi = model.altitude_range_m
    ok = (h >= lo) & (h <= hi) & (e - h > 0)
    v = np.full(e.shape, np.nan)
    mach = np.full(e.shape, np.nan)
    if np.any(ok):
        v[ok] = np.sqrt(2.0 * G0_M_PER_S2 * (e[ok] - h[ok]))
        mach[ok] = v[ok] / model.sound_speed_m_s(h[ok])
    mlo, mhi = model.plan_mach_range
    with np.errstate(invalid="ignore"):
        ok &= (mach >= mlo) & (mach <= mhi)
    if np.any(ok):
        qs = model.dynamic_pressure_Pa(h[ok], mach[ok]) * model.wing_area_m2
        cl = model.weight_N / qs
        sub = cl <= _cl_top(model, mach[ok])
        idx = np.flatnonzero(ok)
        ok.flat[idx[~sub]] = False
    return ok, mach, v


@dataclass
class LevelEval:
    """Steady level flight (T cos(alpha) = D, n = 1) evaluated at an array of (E, h) points."""
    cost_N_per_m: np.ndarray     # (F + theta) / V, +inf where infeasible
    feasible: np.ndarray         # bool: in the envelope, 0 <= tau <= 1 and CL <= CL_max
    mach: np.ndarray
    speed_m_s: np.ndarray
    thrust_fraction: np.ndarray  # tau that balances drag (-), unclipped
    fuel_flow_N_per_s: np.ndarray
    lift_coefficient: np.ndarray  # CL (-)


def level_eval(model, energy_m, altitude_m, theta_N_per_s: float) -> LevelEval:
    """Steady level flight (T cos(alpha) = D, n = 1) at (E, h) in m, theta in N/s (see LevelEval).

    Points inside the envelope where level flight fails (tau outside [0, 1], CL above CL_max)
    have cost +inf and feasible False but keep the model's unclipped tau and its CL, so a caller
    can see by how much it fails; outside the envelope they are NaN."""
    ok, mach, v = envelope_mask(model, energy_m, altitude_m)
    h = np.broadcast_to(np.asarray(altitude_m, float), ok.shape)
    shape = ok.shape
    nan = lambda: np.full(shape, np.nan)  # noqa: E731
    cost, tau, ff, cl = np.full(shape, np.inf), nan(), nan(), nan()
    feas = np.zeros(shape, bool)
    if np.any(ok):
        lf = model.level_flight(h[ok], mach[ok])
        f_ok = np.asarray(lf.feasible, bool)
        tau[ok], ff[ok], cl[ok] = lf.thrust_fraction, lf.fuel_flow_N_per_s, lf.lift_coefficient
        c = (np.asarray(lf.fuel_flow_N_per_s) + theta_N_per_s) / v[ok]
        cost[ok] = np.where(f_ok, c, np.inf)
        feas[ok] = f_ok
    return LevelEval(cost, feas, mach, v, tau, ff, cl)


@dataclass
class HodographEval:
    """Hodograph points (r, c) of level flight (gamma = 0, n = 1) at an array of (E, h, tau)."""
    energy_rate_m_per_m: np.ndarray      # r = dE/dR = (T cos(alpha) - D) / W (m/m), NaN if infeasible
    cost_N_per_m: np.ndarray     # c = (F + theta) / V, NaN if infeasible
    feasible: np.ndarray         # bool: envelope_mask and 0 <= tau <= 1
    mach: np.ndarray
    speed_m_s: np.ndarray


def hodograph_eval(model, energy_m, altitude_m, thrust_fraction, theta_N_per_s: float) -> HodographEval:
    """Hodograph points (r, c) of level flight (n = 1) at (E, h, tau), broadcast together.

    E and h in m, tau in [0, 1], theta in N/s; see HodographEval for the units."""
    e, h, t = np.broadcast_arrays(np.asarray(energy_m, float), np.asarray(altitude_m, float),
                                  np.asarray(thrust_fraction, float))
    ok, mach, v = envelope_mask(model, e, h)
    ok &= (t >= 0.0) & (t <= 1.0)
    r = np.full(e.shape, np.nan)
    c = np.full(e.shape, np.nan)
    if np.any(ok):
        hh, mm, tt = h[ok], mach[ok], t[ok]
        try:
            _, _, excess, _ = model.forces(hh, mm, tt, 1.0)
        except OutsideTableError as e:
            if e.variable != POLAR_VARIABLE:     # the mask keeps altitude and Mach inside: a bug
                raise
            excess = _excess_inside_tables(model, hh, mm, tt)
            inside = np.isfinite(excess)
            ok = np.array(ok)             # a writable array, 0-d included
            ok[ok] = inside
            hh, mm, tt, excess = hh[inside], mm[inside], tt[inside], excess[inside]
        r[ok] = np.asarray(excess) / model.weight_N
        c[ok] = (np.asarray(model.fuel_flow_N_per_s(hh, mm, tt)) + theta_N_per_s) / v[ok]
    return HodographEval(r, c, ok, mach, v)


def _excess_inside_tables(model, h, mach, tau) -> np.ndarray:
    """Level flight's excess thrust (N) point by point, NaN where it needs a lift coefficient
    beyond the polar: the envelope mask bounds W / (q S), and a negative idle thrust (ram drag at
    high Mach) tilted by alpha asks the wing for more than that (the F-16 at tau = 0)."""
    out = np.full(np.shape(h), np.nan)
    for i in range(out.size):
        try:
            out.flat[i] = float(model.forces(h.flat[i], mach.flat[i], tau.flat[i], 1.0)[2])
        except OutsideTableError as e:
            if e.variable != POLAR_VARIABLE:
                raise
    return out


def zoom_search(fun, x0, lo, hi, width, levels: int = 30, points: int = 5, shrink: float = 0.5):
    """Vectorised bounded local minimisation by a shrinking stencil (one call per level).

    fun(x) takes arrays of shape (k, m, d) and returns (k, m) values (inf where infeasible);
    x0, lo, hi, width have shape (k, d). The stencil is the tensor grid of `points` offsets in
    [-width, width] per dimension; the best point becomes the centre and the width shrinks.
    Returns (x, f) of shape (k, d), (k,).
    """
    x = np.array(x0, float)
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    w = np.array(width, float)
    k, d = x.shape
    offs = np.linspace(-1.0, 1.0, points)
    stencil = np.stack(np.meshgrid(*([offs] * d), indexing="ij"), axis=-1).reshape(-1, d)
    f = np.full(k, np.inf)
    for _ in range(levels):
        cand = np.clip(x[:, None, :] + w[:, None, :] * stencil[None, :, :], lo[:, None, :], hi[:, None, :])
        vals = fun(cand)
        vals = np.where(np.isfinite(vals), vals, np.inf)
        j = np.argmin(vals, axis=1)
        fbest = vals[np.arange(k), j]
        better = fbest <= f
        x[better] = cand[np.arange(k), j][better]
        f[better] = fbest[better]
        w *= shrink
    return x, f
