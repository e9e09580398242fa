"""The aircraft model's forces on fine regular grids, read by scalar pure Python.

The point-mass runner calls the forces thousands of times per simulated minute with scalars;
a scalar call of the smooth CasADi-backed tables costs tens of times these grids'. The tables are
sampled once per aircraft (10 m in altitude for the atmosphere, 50 m x 0.0025 Mach for thrust,
0.0025 Mach x 0.0025 CL for the polar): relative error ~1e-5 against the splines.
"""
from __future__ import annotations

import math

import numpy as np

from aircraft.model import THRUST_LIFT_PASSES
from aircraft.units import G0_M_PER_S2

# grid steps of the samples (see the module docstring)
ATMOSPHERE_STEP_M = 10.0
ENGINE_ALTITUDE_STEP_M = 50.0
MACH_STEP = 0.0025
CL_STEP = 0.0025


def _cell(x, x0, dx, n):
    """Cell index and fraction of x on a regular grid, clamped to the grid's ends."""
    f = (x - x0) / dx
    i = int(f)
    if i < 0:
        return 0, 0.0
    if i >= n - 1:
        return n - 2, 1.0
    return i, f - i


class _Grid1:
    """Linear interpolation on a regular 1-D grid of n points from x0 to x1, clamped at the ends."""

    def __init__(self, x0, x1, n, values):
        self.x0, self.dx, self.n = x0, (x1 - x0) / (n - 1), n
        self.v = [float(v) for v in values]

    def __call__(self, x):
        i, t = _cell(x, self.x0, self.dx, self.n)
        v = self.v
        return v[i] + (v[i + 1] - v[i]) * t


class _Grid2:
    """Bilinear interpolation on a regular 2-D grid, clamped at the edges."""

    def __init__(self, x0, x1, nx, y0, y1, ny, values):
        self.x0, self.dx, self.nx = x0, (x1 - x0) / (nx - 1), nx
        self.y0, self.dy, self.ny = y0, (y1 - y0) / (ny - 1), ny
        self.v = np.asarray(values, float).tolist()

    def __call__(self, x, y):
        i, tx = _cell(x, self.x0, self.dx, self.nx)
        j, ty = _cell(y, self.y0, self.dy, self.ny)
        return _bilinear(self.v, i, tx, j, ty)


class ApparentWeight:
    """`AircraftModel.apparent_weight_N` on the atmosphere's grid, scalar pure Python: N from
    altitude (m) and airspeed (m/s). Gravity and Earth's radius at altitude are smooth to 1e-12
    between 10 m samples (1.9e-12 relative on 2000 random points); the JSBSim runner's weight
    ratio reads it (a tenth of a scalar call of the tables)."""

    def __init__(self, model) -> None:
        h0, h1 = model.table_altitude_range_m
        n = int(round((h1 - h0) / ATMOSPHERE_STEP_M)) + 1
        hs = np.linspace(h0, h1, n)
        self.g = _Grid1(h0, h1, n, model.tables["gravity_m_s2"](hs))
        self.r = _Grid1(h0, h1, n, model.tables["radius_m"](hs))
        self.weight_N = float(model.weight_N)

    def __call__(self, h: float, v: float) -> float:
        return self.of(self.g(h), self.r(h), v)

    def of(self, g_m_s2: float, radius_m: float, v: float) -> float:
        """m (g - v^2 / r) from gravity (m/s^2) and radius (m) at the altitude and v (m/s) [N]."""
        return self.weight_N * (g_m_s2 - v * v / radius_m) / G0_M_PER_S2


class FastModel:
    """The model's forces on fine regular grids, scalar pure Python (see module docstring).

    Satisfies `aircraft.protocol.PointMassForces` (altitudes in m, Mach, thrust fraction,
    load factor; N, m/s, kg/m^3). The runner's hot loop reads the grids under their short names
    (`a`, `rho`, `ti`, `tm`, `S`) to skip a method call; the protocol names are the same objects.
    """

    def __init__(self, model) -> None:
        self.model = model
        h0, h1 = model.table_altitude_range_m
        m0, m1 = model.mach_range
        c0, c1 = model.cl_range
        nh1 = int(round((h1 - h0) / ATMOSPHERE_STEP_M)) + 1
        hs = np.linspace(h0, h1, nh1)
        self.a = _Grid1(h0, h1, nh1, model.sound_speed_m_s(hs))
        self.rho = _Grid1(h0, h1, nh1, model.density_kg_m3(hs))
        self.w_app = ApparentWeight(model)
        self.g, self.r = self.w_app.g, self.w_app.r
        nh = int(round((h1 - h0) / ENGINE_ALTITUDE_STEP_M)) + 1
        nm = int(round((m1 - m0) / MACH_STEP)) + 1
        H, M = np.meshgrid(np.linspace(h0, h1, nh), np.linspace(m0, m1, nm), indexing="ij")
        self.ti = _Grid2(h0, h1, nh, m0, m1, nm, model.thrust_idle_N(H, M))
        self.tm = _Grid2(h0, h1, nh, m0, m1, nm, model.thrust_mil_N(H, M))
        nc = int(round((c1 - c0) / CL_STEP)) + 1
        Mc, C = np.meshgrid(np.linspace(m0, m1, nm), np.linspace(c0, c1, nc), indexing="ij")
        self.alpha = _Grid2(m0, m1, nm, c0, c1, nc, model.alpha_rad(Mc, C))
        self.cd = _Grid2(m0, m1, nm, c0, c1, nc, model.drag_coefficient(Mc, C))
        self.weight_N = float(model.weight_N)
        self.S = self.wing_area_m2 = float(model.wing_area_m2)
        self.sound_speed_m_s, self.density_kg_m3 = self.a, self.rho
        self.thrust_idle_N, self.thrust_mil_N = self.ti, self.tm

    def apparent_weight_N(self, h: float, v: float) -> float:
        """AircraftModel.apparent_weight_N on the grids [N] (h in m, v in m/s)."""
        return self.w_app(h, v)

    def forces(self, h: float, mach: float, tau: float, n: float) -> tuple[float, float, float, float, float]:
        """(thrust_N, drag_N, excess_N, alpha_rad, apparent weight_N) as AircraftModel.forces."""
        return self.state_forces(h, mach, None, tau, n)[1:]

    def state_forces(self, h: float, mach: float, speed_m_s: float | None, tau: float,
                     n: float) -> tuple[float, float, float, float, float, float]:
        """(Mach, thrust_N, drag_N, excess_N, alpha_rad, apparent weight_N) at altitude h (m) and
        Mach, or with `speed_m_s` given at that airspeed (Mach = V / a(h) then), thrust fraction
        tau and load factor n.

        The runner's hot path, so every grid read is written out here (each `_cell` and
        `_bilinear` inline, the thrust-lift fixed point of `aircraft.model.thrust_lift_fixed_point`
        unrolled over its THRUST_LIFT_PASSES): the same arithmetic in the same order as the grids'
        own interpolations, so the same numbers, at half the calls."""
        mach, qs, w_app = self._air(h, mach, speed_m_s)
        eng = self.ti
        f = (h - eng.x0) / eng.dx
        i = int(f)
        if i < 0:
            i, tx = 0, 0.0
        elif i >= eng.nx - 1:
            i, tx = eng.nx - 2, 1.0
        else:
            tx = f - i
        f = (mach - eng.y0) / eng.dy
        j = int(f)
        if j < 0:
            j, ty = 0, 0.0
        elif j >= eng.ny - 1:
            j, ty = eng.ny - 2, 1.0
        else:
            ty = f - j
        r0, r1 = eng.v[i], eng.v[i + 1]
        lo = r0[j] + (r0[j + 1] - r0[j]) * ty
        ti = lo + (r1[j] + (r1[j + 1] - r1[j]) * ty - lo) * tx
        r0, r1 = self.tm.v[i], self.tm.v[i + 1]
        lo = r0[j] + (r0[j + 1] - r0[j]) * ty
        tm = lo + (r1[j] + (r1[j + 1] - r1[j]) * ty - lo) * tx
        thrust = ti + tau * (tm - ti)
        pol = self.alpha
        f = (mach - pol.x0) / pol.dx
        i = int(f)
        if i < 0:
            i, tx = 0, 0.0
        elif i >= pol.nx - 1:
            i, tx = pol.nx - 2, 1.0
        else:
            tx = f - i
        c0, dc, jmax = pol.y0, pol.dy, pol.ny - 1
        a0, a1 = pol.v[i], pol.v[i + 1]
        lift = n * w_app
        cl = lift / qs
        alpha = 0.0
        for _ in range(THRUST_LIFT_PASSES + 1):   # the passes, then alpha and drag at the last CL
            f = (cl - c0) / dc
            j = int(f)
            if j < 0:
                j, ty = 0, 0.0
            elif j >= jmax:
                j, ty = jmax - 1, 1.0
            else:
                ty = f - j
            lo = a0[j] + (a0[j + 1] - a0[j]) * ty
            alpha = lo + (a1[j] + (a1[j + 1] - a1[j]) * ty - lo) * tx
            cl = (lift - thrust * math.sin(alpha)) / qs
        d0, d1 = self.cd.v[i], self.cd.v[i + 1]
        lo = d0[j] + (d0[j + 1] - d0[j]) * ty
        drag = qs * (lo + (d1[j] + (d1[j + 1] - d1[j]) * ty - lo) * tx)
        return mach, thrust, drag, thrust * math.cos(alpha) - drag, alpha, w_app

    def _air(self, h: float, mach: float, speed_m_s: float | None) -> tuple[float, float, float]:
        """(Mach, q S in N, apparent weight in N) at altitude h (m) and Mach, or at `speed_m_s`
        (Mach = V / a(h) then): `state_forces`' atmosphere, its grid reads written out."""
        atm = self.a
        f = (h - atm.x0) / atm.dx
        i = int(f)
        if i < 0:
            i, t = 0, 0.0
        elif i >= atm.n - 1:
            i, t = atm.n - 2, 1.0
        else:
            t = f - i
        av = atm.v
        a = av[i] + (av[i + 1] - av[i]) * t
        if speed_m_s is not None:
            mach = speed_m_s / a
        v = mach * a
        rv, gv, radv = self.rho.v, self.g.v, self.r.v
        qs = 0.5 * (rv[i] + (rv[i + 1] - rv[i]) * t) * v * v * self.S
        g = gv[i] + (gv[i + 1] - gv[i]) * t
        radius = radv[i] + (radv[i + 1] - radv[i]) * t
        return mach, qs, self.weight_N * (g - v * v / radius) / G0_M_PER_S2


def _bilinear(v, i, tx, j, ty):
    """`_Grid2`'s interpolation of the values v at cell (i, j), fractions (tx, ty)."""
    r0, r1 = v[i], v[i + 1]
    a = r0[j] + (r0[j + 1] - r0[j]) * ty
    b = r1[j] + (r1[j + 1] - r1[j]) * ty
    return a + (b - a) * tx


_FAST: dict[int, tuple[object, FastModel]] = {}


def fast_model(model) -> FastModel:
    """The FastModel of `model`, built once per model object (building samples every table)."""
    hit = _FAST.get(id(model))
    if hit is None or hit[0] is not model:
        hit = (model, FastModel(model))
        _FAST[id(model)] = hit
    return hit[1]
