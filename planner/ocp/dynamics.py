"""The point-mass model over range, written once: the full form and the frozen-energy form.

Range R is the independent variable (flat earth: dR = V cos(gamma) dt). States: altitude h [m],
true airspeed V [m/s], flight-path angle gamma [rad]. Controls: load factor n (the lift, wing and
thrust, over the apparent weight W_app of `AircraftModel.apparent_weight_N`) and thrust fraction
tau in [0, 1]. With excess = T cos(alpha) - D [N] from the model's forces and W the weight [N]:

    dh/dR     = tan(gamma)
    dV/dR     = g0 (excess / W - sin(gamma)) / (V cos(gamma))
    dgamma/dR = (g / V^2) (n / cos(gamma) - 1)
    dE/dR     = excess / (W cos(gamma))                 [m/m],  E = h + V^2 / (2 g0)
    fuel      = F / (V cos(gamma))                      [N/m],  F the fuel weight flow [N/s]
    time      = 1 / (V cos(gamma))                      [s/m]
    cost      = (F + theta) / (V cos(gamma))            [N/m],  theta the time weight [N/s]

Conventions the flights share: the specific energy is measured with g0, so it changes only by the
excess force; the path equation balances n W_app against W_app cos(gamma), so its gravity is the
apparent one, g = g0 W_app / W (the point-mass runner flies exactly this, in time).

The frozen-energy form (docs/design.md §5.3, §5.4; collocation, averaging, the energy excursion) holds E
fixed, takes V = sqrt(2 g0 (E - h)) and keeps the h and gamma rows; dE/dR becomes the energy
balance integrand. It takes g = g0 in the path equation, as the planner always has: the apparent
weight still sets the lift and the drag, only the path curvature misses its 0.4-0.8 % relief
(`PATH_GRAVITY`).

Every expression evaluates on numpy arrays, Python floats and CasADi MX alike (the model's tables
are MX-only on the symbolic side); each class holds its state explicitly and computes the
forces once, on construction.
"""
from __future__ import annotations

from functools import cached_property
from typing import Any, Literal

import casadi as ca
import numpy as np

from aircraft.protocol import AircraftModelLike
from aircraft.splines import is_symbolic
from aircraft.units import G0_M_PER_S2

PATH_GRAVITY = ("apparent", "standard")   # g in dgamma/dR: g0 W_app / W (full form) or g0 (frozen)
# |excess| is smoothed symbolically as sqrt(excess^2 + ABS_SMOOTHING_N2) so its derivative exists
# at zero excess (1e-3 N of offset, nothing against forces of 1e4 N)
ABS_SMOOTHING_N2 = 1e-6


class _Numpy:
    sqrt, sin, cos, tan, fabs = np.sqrt, np.sin, np.cos, np.tan, np.abs
    fmin, fmax = np.minimum, np.maximum


class _Casadi:
    sqrt, sin, cos, tan, fabs = ca.sqrt, ca.sin, ca.cos, ca.tan, ca.fabs
    fmin, fmax = ca.fmin, ca.fmax


def _ops(*args: Any):
    return _Casadi if is_symbolic(*args) else _Numpy


class PointMass:
    """The full point-mass model over range at one state and control (arrays broadcast).

    altitude_m [m], speed_m_s [m/s], gamma_rad [rad], load_factor [-], thrust_fraction [-],
    theta_N_per_s: time weight [N/s]. `path_gravity` "apparent" (the flights) or "standard"
    (g0: the frozen-energy convention). `clamp_to_tables`: query the model at Mach, tau and lift
    coefficient clamped into its tables; the NLP's iterates may step a hair outside, where a
    table's zero would be a hole the optimiser dives into. The rates themselves use the
    unclamped state, so at a feasible point the clamp changes nothing.
    """

    def __init__(self, model: AircraftModelLike, altitude_m, speed_m_s, gamma_rad, load_factor,
                 thrust_fraction, theta_N_per_s=0.0,
                 path_gravity: Literal["apparent", "standard"] = "apparent",
                 clamp_to_tables: bool = False) -> None:
        if path_gravity not in PATH_GRAVITY:
            raise ValueError(f"path_gravity {path_gravity!r}; allowed: {', '.join(PATH_GRAVITY)}")
        self.model = model
        self.altitude_m, self.speed_m_s, self.gamma_rad = altitude_m, speed_m_s, gamma_rad
        self.load_factor, self.thrust_fraction = load_factor, thrust_fraction
        self.theta_N_per_s = theta_N_per_s
        self.path_gravity, self.clamp_to_tables = path_gravity, clamp_to_tables
        self._ops = _ops(altitude_m, speed_m_s, gamma_rad, load_factor, thrust_fraction, theta_N_per_s)
        self.mach = speed_m_s / self._rows(model.sound_speed_m_s, altitude_m)
        h, n, tau = altitude_m, load_factor, thrust_fraction
        mach = self.query_mach
        if clamp_to_tables:
            tau = self._clamp(tau, 0.0, 1.0)
            cl_lo, cl_hi = model.cl_range
            qs, w_app = self.qs_N, self.apparent_weight_N
            n = self._clamp(n, cl_lo * qs / w_app, cl_hi * qs / w_app)
        forces = self._rows(model.forces, h, mach, tau, n, reshape=True)
        self.thrust_N, self.drag_N, self.excess_N, self.alpha_rad = forces[:4]
        self.fuel_flow_N_per_s = self._rows(model.fuel_flow_N_per_s, h, mach, tau, reshape=True)
        self._cos_gamma = self._ops.cos(gamma_rad)

    def _rows(self, fn, *args, reshape: bool = False):
        """fn(*args) on symbolic columns, queried as rows and turned back (by transpose, or by
        reshape where the NLP always reshaped). The values are the same either way; the order
        of CasADi's derivative sums is not, and F4N's transient NLPs land in other local optima
        under 1e-17 changes of their Jacobian, so the graph stays the one they were tuned on."""
        if not isinstance(args[0], ca.MX) or args[0].shape[1] != 1:
            return fn(*args)
        out = fn(*(getattr(a, "T", a) for a in args))
        n = args[0].shape[0]
        back = (lambda o: ca.reshape(o, n, 1)) if reshape else (lambda o: o.T)
        return tuple(back(o) for o in out) if isinstance(out, tuple) else back(out)

    def _clamp(self, x, lo, hi):
        return self._ops.fmin(self._ops.fmax(x, lo), hi)

    # -- what the model is queried at --------------------------------------------------------
    @cached_property
    def query_mach(self):
        """The Mach number the tables are read at (clamped into `mach_range` if asked)."""
        return self._clamp(self.mach, *self.model.mach_range) if self.clamp_to_tables else self.mach

    @cached_property
    def qs_N(self):
        """Dynamic pressure times wing area [N], at `query_mach`."""
        q = self._rows(self.model.dynamic_pressure_Pa, self.altitude_m, self.query_mach)
        return q * self.model.wing_area_m2

    @cached_property
    def apparent_weight_N(self):
        """W_app at the state [N] (what n = 1 lifts)."""
        return self._rows(self.model.apparent_weight_N, self.altitude_m, self.speed_m_s)

    @cached_property
    def nominal_lift_coefficient(self):
        """n W_app / (q S): the lift coefficient were the wing to carry all of the lift.

        Above the true one where thrust lifts (alpha > 0); the NLP keeps it inside the polar.
        """
        return self.load_factor * self.apparent_weight_N / self.qs_N

    # -- derivatives over range ------------------------------------------------------------------
    @property
    def altitude_rate(self):
        """dh/dR = tan(gamma) [m/m]."""
        return self._ops.tan(self.gamma_rad)

    @property
    def speed_rate_per_s(self):
        """dV/dR = g0 (excess / W - sin(gamma)) / (V cos(gamma)) [(m/s)/m = 1/s]."""
        return (G0_M_PER_S2 * (self.excess_N / self.model.weight_N - self._ops.sin(self.gamma_rad))
                / (self.speed_m_s * self._cos_gamma))

    @property
    def path_gravity_m_s2(self):
        """g of the path equation [m/s^2]: g0 W_app / W, or g0 (see `path_gravity`)."""
        if self.path_gravity == "standard":
            return G0_M_PER_S2
        return G0_M_PER_S2 * self.apparent_weight_N / self.model.weight_N

    @property
    def gamma_rate_rad_per_m(self):
        """dgamma/dR = (g / V^2) (n / cos(gamma) - 1) [rad/m]."""
        return self.path_gravity_m_s2 / self.speed_m_s**2 * (self.load_factor / self._cos_gamma - 1.0)

    @property
    def energy_rate_m_per_m(self):
        """dE/dR = excess / (W cos(gamma)) [m of specific energy per m of range]."""
        return self.excess_N / (self.model.weight_N * self._cos_gamma)

    def abs_excess_per_weight(self, smooth: bool = False):
        """|excess| / W [-], the scale of the energy balance; `smooth` for a differentiable form."""
        if smooth:
            return self._ops.sqrt(self.excess_N**2 + ABS_SMOOTHING_N2) / self.model.weight_N
        return self._ops.fabs(self.excess_N) / self.model.weight_N

    # -- integrands per metre of range -------------------------------------------------------------
    @property
    def time_s_per_m(self):
        """dt/dR = 1 / (V cos(gamma)) [s/m]."""
        return 1.0 / (self.speed_m_s * self._cos_gamma)

    @property
    def fuel_N_per_m(self):
        """Fuel weight per metre of range, F / (V cos(gamma)) [N/m]."""
        return self.fuel_flow_N_per_s / (self.speed_m_s * self._cos_gamma)

    @property
    def cost_N_per_m(self):
        """Cost per metre of range, (F + theta) / (V cos(gamma)) [N/m]."""
        return (self.fuel_flow_N_per_s + self.theta_N_per_s) / (self.speed_m_s * self._cos_gamma)

    def derivatives(self) -> tuple:
        """(dh/dR [m/m], dV/dR [1/s], dgamma/dR [rad/m]): the state derivatives over range."""
        return self.altitude_rate, self.speed_rate_per_s, self.gamma_rate_rad_per_m


class FrozenEnergyPointMass(PointMass):
    """The point mass at a frozen specific energy E [m]: V = sqrt(2 g0 (E - h)), states h and gamma.

    The same forces and integrands as `PointMass` at that speed, with g0 in the path equation
    (module docstring); `energy_rate_m_per_m` is the balance integrand, no longer a state rate.
    """

    def __init__(self, model: AircraftModelLike, energy_m, altitude_m, gamma_rad, load_factor,
                 thrust_fraction, theta_N_per_s=0.0, clamp_to_tables: bool = False) -> None:
        self.energy_m = energy_m
        speed = model.speed_from_energy_m_s(energy_m, altitude_m)
        super().__init__(model, altitude_m, speed, gamma_rad, load_factor, thrust_fraction,
                         theta_N_per_s, path_gravity="standard", clamp_to_tables=clamp_to_tables)

    def derivatives(self) -> tuple:
        """(dh/dR [m/m], dgamma/dR [rad/m]): the frozen-energy state derivatives."""
        return self.altitude_rate, self.gamma_rate_rad_per_m


def energy_rate_per_m(model: AircraftModelLike, energy_m, altitude_m, gamma_rad, load_factor,
                      thrust_fraction):
    """dE/dR = excess / (W cos(gamma)) [m/m] at frozen energy E [m] (h [m], gamma [rad], n, tau).

    The energy a flight would gain per metre while the frozen-energy plan holds E fixed: its
    cumulative integral along a period is the energy excursion.
    """
    return FrozenEnergyPointMass(model, energy_m, altitude_m, gamma_rad, load_factor,
                                 thrust_fraction).energy_rate_m_per_m


def specific_energy_m(altitude_m, speed_m_s):
    """E = h + V^2 / (2 g0) [m]."""
    return altitude_m + speed_m_s**2 / (2.0 * G0_M_PER_S2)

