"""Synthetic aircraft with the AircraftModel interface, for known-answer planner tests.

Analytic everything: exponential density, constant (or troposphere-like) speed of sound, a
parabolic polar (or a constant drag), thrust constant or density-lapsed, fuel flow given as a
function. Out-of-range numpy queries raise ValueError like the real model.

Factories:
- `convex_aircraft()`: polar drag, T_mil constant, T_idle 0, no thrust lift, fuel flow
  F = V (f0 + f1 tau + f2 tau^2). At theta = 0, c = f0 + f1 tau + f2 tau^2 and
  r = (T1 tau - D(h)) / W: at any r the lowest c is at the least drag, so the hodograph's lower
  boundary is the minimum-drag altitude's convex curve: c_ch = c_ss = phi(D_min / T1),
  D_min = 2 W sqrt(k CD0), at the altitude where q = W sqrt(k / CD0) / S (Lambert W).
- `nonconvex_aircraft()`: constant drag D0, T_mil = T1, no thrust lift, fuel flow
  F = V g(h, tau), g = g0 + g1 (2 tau - tau^2) + g2 ((h - hA - (hB - hA) tau) / 1 km)^2.
  At theta = 0, r = (T1 tau - D0)/W does not depend on h, and min over h of c is
  g0 + g1 (2 tau - tau^2) (concave in r): the hull at r = 0 is the chord from tau = 0 at hA
  (point A) to tau = 1 at hB (point B): c_ch = g0 + g1 D0/T1, thrust share D0/T1,
  lambda_E = -g1 W / T1; steady state tau = D0/T1 at h = hA + (hB - hA) D0/T1,
  c_ss = g0 + g1 (2 tau - tau^2).
- `generic_aircraft()`: a rough fighter (polar, lapsed thrust, idle fuel floor, thrust lift):
  non-convex, for property tests.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.special import lambertw

from aircraft.model import LevelFlight, solve_level_flight, thrust_lift_fixed_point
from aircraft.units import G0_M_PER_S2


def _check(name, x, lo, hi):
    a = np.asarray(x, float)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"synthetic: {name} is not finite")
    if np.any((a < lo - 1e-9 * max(1, abs(lo))) | (a > hi + 1e-9 * max(1, abs(hi)))):
        bad = a[(a < lo - 1e-9 * max(1, abs(lo))) | (a > hi + 1e-9 * max(1, abs(hi)))].flat[0]
        raise ValueError(f"synthetic: {name} = {bad:.6g} is outside the table, valid range {lo:.6g} to {hi:.6g}")
    return a


# fixed-point passes on the thrust lift: the synthetic lift slope gives a larger thrust lift than
# the F-4's, one pass more reaches the same 1e-6
THRUST_LIFT_PASSES = 4
LEVEL_FLIGHT_PASSES = 5


@dataclass
class SyntheticAircraft:
    """Analytic aircraft with the AircraftModel interface (`aircraft.protocol.AircraftModelLike`).

    Flat, non-rotating earth: the apparent weight is the weight. Units as the real model: m, N,
    N/s, m/s, kg/m^3, rad; numpy only (no CasADi evaluation).
    """

    name: str = "SYN"
    weight_N: float = 180e3
    wing_area_m2: float = 50.0
    altitude_limits_m: tuple[float, float] = (0.0, 20000.0)
    mach_limits: tuple[float, float] = (0.2, 2.0)
    cl_limits: tuple[float, float] = (0.0, 60.0)
    cl_max_value: float = 50.0
    rho0_kg_m3: float = 1.225
    scale_height_m: float = 8000.0
    sound_speed_const_m_s: float | None = 300.0   # None: 340 m/s minus 4 m/s per km to 11 km
    drag: str = "polar"                            # "polar" or "constant"
    cd0: float = 0.02
    cd0_fn: Callable | None = None                 # M -> CD0 (numpy or CasADi); None: constant cd0
    k_induced: float = 0.1
    drag_constant_N: float = 20e3
    cl_alpha_per_rad: float | None = None          # None: alpha = 0 (no thrust lift)
    thrust_mil_fn: Callable = None                 # (h, M) -> N
    thrust_idle_fn: Callable = None                # (h, M) -> N
    fuel_fn: Callable = None                       # (h, M, tau, V, T) -> N/s
    provenance: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)

    # -- envelope
    @property
    def altitude_range_m(self):
        """Altitude limits [m]."""
        return tuple(map(float, self.altitude_limits_m))

    @property
    def mach_range(self):
        """Mach limits."""
        return tuple(map(float, self.mach_limits))

    @property
    def plan_mach_range(self):
        """Mach limits a plan may use: the tables' (no measured envelope)."""
        return self.mach_range

    @property
    def cl_range(self):
        """Lift-coefficient limits of the polar."""
        return tuple(map(float, self.cl_limits))

    # -- atmosphere
    def density_kg_m3(self, h):
        """Exponential atmosphere [kg/m^3]."""
        h = _check("altitude_m", h, *self.altitude_range_m)
        return self.rho0_kg_m3 * np.exp(-h / self.scale_height_m)

    def sound_speed_m_s(self, h):
        """Constant, or troposphere-like falling to 11 km [m/s]."""
        h = _check("altitude_m", h, *self.altitude_range_m)
        if self.sound_speed_const_m_s is not None:
            return np.full_like(h, self.sound_speed_const_m_s)
        return 340.0 - 4e-3 * np.minimum(h, 11000.0)

    @staticmethod
    def speed_from_energy_m_s(energy_m, altitude_m):
        """V = sqrt(2 g0 (E - h)) [m/s]."""
        e = np.asarray(energy_m, float) - np.asarray(altitude_m, float)
        if np.any(e < 0):
            raise ValueError("altitude above the specific energy")
        return np.sqrt(2 * G0_M_PER_S2 * e)

    def apparent_weight_N(self, h, speed_m_s):
        """The weight [N]: no gravity gradient and no centrifugal relief here."""
        return np.broadcast_to(float(self.weight_N), np.broadcast(np.asarray(h), np.asarray(speed_m_s)).shape) * 1.0

    def dynamic_pressure_Pa(self, h, mach):
        """q [Pa]."""
        _check("mach", mach, *self.mach_range)
        return 0.5 * self.density_kg_m3(h) * (np.asarray(mach) * self.sound_speed_m_s(h)) ** 2

    # -- engine
    def thrust_mil_N(self, h, mach):
        """Thrust at tau = 1 [N]."""
        h = _check("altitude_m", h, *self.altitude_range_m)
        mach = _check("mach", mach, *self.mach_range)
        return np.broadcast_to(self.thrust_mil_fn(h, mach), np.broadcast(h, mach).shape) * 1.0

    def thrust_idle_N(self, h, mach):
        """Idle thrust [N]."""
        h = _check("altitude_m", h, *self.altitude_range_m)
        mach = _check("mach", mach, *self.mach_range)
        return np.broadcast_to(self.thrust_idle_fn(h, mach), np.broadcast(h, mach).shape) * 1.0

    def thrust_N(self, h, mach, tau):
        """T = T_idle + tau (T_mil - T_idle) [N]."""
        ti, tm = self.thrust_idle_N(h, mach), self.thrust_mil_N(h, mach)
        return ti + np.asarray(tau) * (tm - ti)

    def fuel_flow_N_per_s(self, h, mach, tau):
        """Fuel weight flow [N/s] from `fuel_fn`."""
        t = _check("thrust_fraction", tau, 0.0, 1.0)
        v = np.asarray(mach) * self.sound_speed_m_s(h)
        return self.fuel_fn(np.asarray(h, float), np.asarray(mach, float), t, v, self.thrust_N(h, mach, t))

    def lever(self, tau):
        """The lever is the thrust fraction here."""
        t = _check("thrust_fraction", tau, 0.0, 1.0)
        return t if t.shape else float(t)

    # -- aerodynamics
    def cl_max(self, mach):
        """Constant CL_max."""
        mach = _check("mach", mach, *self.mach_range)
        return np.full_like(mach, self.cl_max_value)

    def alpha_rad(self, mach, cl):
        """CL / CL_alpha [rad], or 0 (no thrust lift)."""
        _check("mach", mach, *self.mach_range)
        cl = _check("lift_coefficient", cl, *self.cl_range)
        if self.cl_alpha_per_rad is None:
            return np.zeros_like(cl)
        return cl / self.cl_alpha_per_rad

    def drag_coefficient(self, mach, cl):
        """Parabolic polar CD0 + k CL^2."""
        _check("mach", mach, *self.mach_range)
        cl = _check("lift_coefficient", cl, *self.cl_range)
        return self.zero_lift_drag(mach) + self.k_induced * cl ** 2

    def zero_lift_drag(self, mach):
        """CD0 at Mach `mach`: `cd0_fn`, or the constant cd0."""
        return self.cd0 + 0.0 * mach if self.cd0_fn is None else self.cd0_fn(mach)

    def drag_N(self, h, mach, n):
        """Drag with the wing carrying all of n W [N] (polar, or D0 n^2)."""
        qs = self.dynamic_pressure_Pa(h, mach) * self.wing_area_m2
        if self.drag == "constant":
            return self.drag_constant_N * np.asarray(n, float) ** 2 + 0 * qs
        return qs * self.drag_coefficient(mach, np.asarray(n) * self.weight_N / qs)

    def _drag_cl(self, qs, mach, cl):
        if self.drag == "constant":
            return self.drag_constant_N * (cl * qs / self.weight_N) ** 2
        return qs * self.drag_coefficient(mach, cl)

    def forces(self, h, mach, tau, n):
        """(thrust_N, drag_N, excess_N, alpha_rad) as AircraftModel.forces."""
        qs = self.dynamic_pressure_Pa(h, mach) * self.wing_area_m2
        thrust = self.thrust_N(h, mach, tau)
        lift = np.asarray(n, float) * self.weight_N
        cl, _, _ = thrust_lift_fixed_point(self.alpha_rad, mach, lift, qs, np.sin, thrust_N=thrust,
                                           passes=THRUST_LIFT_PASSES)
        alpha = self.alpha_rad(mach, cl)
        if self.drag == "constant":   # constant drag: D0 n^2 regardless of thrust lift
            drag = self.drag_constant_N * np.asarray(n, float) ** 2 + 0 * qs
        else:
            drag = self._drag_cl(qs, mach, cl)
        return thrust, drag, thrust * np.cos(alpha) - drag, alpha

    def level_flight(self, h, mach) -> LevelFlight:
        """Level flight through the shared `solve_level_flight`."""
        h, mach = np.broadcast_arrays(np.asarray(h, float), np.asarray(mach, float))
        qs = self.dynamic_pressure_Pa(h, mach) * self.wing_area_m2
        drag = ((lambda cl: self.drag_constant_N + 0 * qs) if self.drag == "constant"
                else (lambda cl: self._drag_cl(qs, mach, cl)))
        return solve_level_flight(self, h, mach, qs, self.weight_N, drag, passes=LEVEL_FLIGHT_PASSES)


# -- factories with hand-worked answers -------------------------------------------------------

CONVEX = dict(T1=60e3, f0=0.005, f1=0.02, f2=0.01)


def convex_aircraft() -> SyntheticAircraft:
    """Polar drag, constant thrust, convex fuel flow (module docstring)."""
    p = CONVEX
    return SyntheticAircraft(
        name="SYN-CONVEX", drag="polar",
        thrust_mil_fn=lambda h, mach: p["T1"] + 0.0 * h * mach,
        thrust_idle_fn=lambda h, mach: np.zeros(np.broadcast(h, mach).shape),
        fuel_fn=lambda h, mach, tau, v, t: v * (p["f0"] + p["f1"] * tau + p["f2"] * tau ** 2))


def convex_answer(ac: SyntheticAircraft, energy_m: float) -> dict:
    """Closed form at theta = 0: c_ss = c_ch = phi(D_min / T1) at the minimum-drag altitude."""
    p = CONVEX
    w, s, k, cd0 = ac.weight_N, ac.wing_area_m2, ac.k_induced, ac.cd0
    dmin = 2 * w * np.sqrt(k * cd0)
    tau = dmin / p["T1"]
    q_star = w * np.sqrt(k / cd0) / s
    # rho0 exp(-h/H) g0 (E - h) = q*, with u = E - h: (u/H) exp(u/H) = q* exp(E/H) / (rho0 g0 H)
    hs = ac.scale_height_m
    z = q_star * np.exp(energy_m / hs) / (ac.rho0_kg_m3 * G0_M_PER_S2 * hs)
    u = hs * float(np.real(lambertw(z)))
    return dict(cost_N_per_m=p["f0"] + p["f1"] * tau + p["f2"] * tau ** 2, thrust_fraction=tau,
                altitude_m=energy_m - u, speed_m_s=np.sqrt(2 * G0_M_PER_S2 * u))


NONCONVEX = dict(D0=20e3, T1=60e3, g0=0.01, g1=0.02, g2=0.002, hA=9000.0, hB=6000.0)


def nonconvex_aircraft() -> SyntheticAircraft:
    """Constant drag, fuel flow non-convex in tau with an altitude bowl (module docstring)."""
    p = NONCONVEX

    def fuel(h, mach, tau, v, t):
        x = (h - p["hA"] - (p["hB"] - p["hA"]) * tau) / 1000.0
        return v * (p["g0"] + p["g1"] * (2 * tau - tau ** 2) + p["g2"] * x ** 2)

    return SyntheticAircraft(
        name="SYN-NONCONVEX", drag="constant", drag_constant_N=p["D0"],
        thrust_mil_fn=lambda h, mach: p["T1"] + 0.0 * h * mach,
        thrust_idle_fn=lambda h, mach: np.zeros(np.broadcast(h, mach).shape),
        fuel_fn=fuel)


def nonconvex_answer(ac: SyntheticAircraft) -> dict:
    """Closed form at theta = 0 (module docstring): costs N/m, altitudes m, rates m/m."""
    p = NONCONVEX
    share = p["D0"] / p["T1"]
    w = ac.weight_N
    return dict(
        chattering_cost_N_per_m=p["g0"] + p["g1"] * share,
        thrust_share=share,
        lambda_E=-p["g1"] * w / p["T1"],
        coast=dict(altitude_m=p["hA"], thrust_fraction=0.0, energy_rate_m_per_m=-p["D0"] / w),
        thrust=dict(altitude_m=p["hB"], thrust_fraction=1.0, energy_rate_m_per_m=(p["T1"] - p["D0"]) / w),
        steady_cost_N_per_m=p["g0"] + p["g1"] * (2 * share - share ** 2),
        steady_altitude_m=p["hA"] + (p["hB"] - p["hA"]) * share,
        steady_thrust_fraction=share,
    )


def generic_aircraft() -> SyntheticAircraft:
    """A rough fighter: lapsed thrust, idle thrust, idle fuel floor (non-convex), thrust lift."""
    rho0 = 1.225

    def tmil(h, mach):
        return 80e3 * (np.exp(-h / 8000.0)) ** 0.8 * (1 + 0.25 * mach)

    def fuel(h, mach, tau, v, t):
        return 2.0e-5 * (0.35 * tmil(h, mach) + 0.65 * t) * G0_M_PER_S2 * (1 + 0.1 * mach)

    return SyntheticAircraft(
        name="SYN-GENERIC", drag="polar", cd0=0.018, k_induced=0.12, weight_N=182e3,
        wing_area_m2=49.2, altitude_limits_m=(0.0, 16000.0), mach_limits=(0.3, 1.8),
        cl_limits=(0.0, 1.6), cl_max_value=1.2, sound_speed_const_m_s=None, rho0_kg_m3=rho0,
        cl_alpha_per_rad=3.4, thrust_mil_fn=tmil, thrust_idle_fn=lambda h, mach: 0.04 * tmil(h, mach),
        fuel_fn=fuel)


def _exp(x):
    import casadi as ca

    return ca.exp(x) if isinstance(x, (ca.MX, ca.SX, ca.DM)) else np.exp(x)


def _tanh(x):
    import casadi as ca

    return ca.tanh(x) if isinstance(x, (ca.MX, ca.SX, ca.DM)) else np.tanh(x)


# A drag rise in Mach (CD0 steps up by dCD0 over ~width about M_dd), thrust lapsing with density,
# fuel weight flow = thrust / Isp: F4PM's physics in closed form. At higher theta its periodic
# optimum climbs along the drag rise at partial throttle: a singular arc.
DRAG_RISE = dict(cd0=0.013, dcd0=0.018, mach_dd=0.93, width=0.025, k=0.16, T0=80e3, lapse=0.8, isp_s=1600.0)


def drag_rise_aircraft() -> SyntheticAircraft:
    """Polar drag with a smooth Mach drag rise, thrust T0 (rho/rho0)^lapse, fuel T / Isp; every
    formula evaluates on numpy arrays and CasADi symbols."""
    p = DRAG_RISE

    def cd0(mach):
        return p["cd0"] + p["dcd0"] * 0.5 * (1.0 + _tanh((mach - p["mach_dd"]) / p["width"]))

    def tmil(h, mach):
        return p["T0"] * _exp(-p["lapse"] * h / 8000.0) + 0.0 * mach

    return SyntheticAircraft(
        name="SYN-DRAG-RISE", drag="polar", cd0=p["cd0"], cd0_fn=cd0, k_induced=p["k"],
        thrust_mil_fn=tmil, thrust_idle_fn=lambda h, mach: np.zeros(np.broadcast(h, mach).shape),
        fuel_fn=lambda h, mach, tau, v, t: t / p["isp_s"])
