"""The identified energy-state / point-mass model of one aircraft.

One definition serves numpy arrays (planner grids, simulators) and CasADi MX symbols
(collocation): every table is a `SmoothTable`, and the formulas below use only operations both
accept. Queries outside the tables raise ValueError naming the variable (numpy path); symbolic
callers keep their variables inside `altitude_range_m` / `mach_range` by bounds.

Conventions (SI): altitude h in m, Mach M, thrust fraction tau in [0, 1] with
T = T_idle + tau (T_mil - T_idle), load factor n = (aerodynamic lift + thrust lift) / W,
forces in N, fuel flow as a weight flow in N/s, angles in rad.
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Callable

import casadi as ca
import numpy as np

from .splines import SmoothTable, TableGroup, is_symbolic, table_groups
from .sweep_curves import FLOOR_SMOOTHING_REL, smooth_max
from .units import G0_M_PER_S2

# Fixed-point passes for the thrust component of lift: T sin(alpha) is ~1 % of W at cruise, so
# each pass shrinks the error ~100-fold; two passes reach 1e-4 relative, three 1e-6.
THRUST_LIFT_PASSES = 3


def _cos(x):
    return ca.cos(x) if is_symbolic(x) else np.cos(x)


def _sin(x):
    return ca.sin(x) if is_symbolic(x) else np.sin(x)


def _sqrt(x):
    return ca.sqrt(x) if is_symbolic(x) else np.sqrt(x)


def thrust_lift_fixed_point(alpha_rad: Callable, mach, lift_N, qs_N, sin: Callable, thrust_N=None,
                            thrust_of: Callable | None = None, passes: int = THRUST_LIFT_PASSES):
    """The lift coefficient when thrust along the body axis carries part of the lift.

    Solves q S CL + T sin(alpha(M, CL)) = lift_N by fixed point on CL, starting from
    CL = lift_N / (q S). The thrust is either given (`thrust_N`, N: the manoeuvring forces) or a
    function `thrust_of(CL, alpha)` of the pass's lift coefficient and angle of attack (level
    flight: T = D(CL) / cos(alpha)). Generic over Python floats, numpy arrays and CasADi MX: the
    caller passes the matching `sin` (math.sin, np.sin or casadi.sin) and `alpha_rad(M, CL)`
    [rad]; lift_N and qs_N (dynamic pressure times wing area) in N.

    Returns (CL after `passes` passes, alpha [rad] and thrust [N] of the last pass, which were
    evaluated at the CL before it).
    """
    cl = lift_N / qs_N
    alpha = thrust = thrust_N
    for _ in range(passes):
        alpha = alpha_rad(mach, cl)
        thrust = thrust_N if thrust_of is None else thrust_of(cl, alpha)
        cl = (lift_N - thrust * sin(alpha)) / qs_N
    return cl, alpha, thrust


ENERGY_ROUNDING_M = 1e-6    # E - h this far below 0 is rounding, not a state above its energy


@dataclass
class LevelFlight:
    """Steady level flight (gamma = 0, thrust = drag along the path) at given altitude and Mach.

    Arrays broadcast like the inputs. `feasible` is False where tau is outside [0, 1] or the lift
    needed exceeds CL_max; the other fields are still filled so a caller can see by how much.
    """

    altitude_m: np.ndarray
    mach: np.ndarray
    speed_m_s: np.ndarray
    thrust_fraction: np.ndarray
    lever: np.ndarray
    thrust_N: np.ndarray
    drag_N: np.ndarray
    fuel_flow_N_per_s: np.ndarray
    alpha_rad: np.ndarray
    lift_coefficient: np.ndarray
    feasible: np.ndarray


def solve_level_flight(model, h, mach, qs, weight_N, drag_of_cl,
                       passes: int = THRUST_LIFT_PASSES + 1) -> LevelFlight:
    """Level flight by fixed point on the thrust lift: L + T sin(alpha) = W, T cos(alpha) = D(CL).

    Shared by every object with the model's interface (`aircraft.protocol.AircraftModelLike`);
    `drag_of_cl(CL)` gives the drag in N at the flight's dynamic pressure. Arrays h [m], mach,
    qs (q S, N) and weight_N (the weight level flight must carry, N) broadcast. Numpy only.
    """
    cl_top = model.cl_range[1]

    # the polar ends at cl_top: a lift coefficient above it (infeasible, flagged below) is
    # evaluated at the edge so the iteration still reports by how much
    def alpha_of(mach_, cl):
        return model.alpha_rad(mach_, np.minimum(cl, cl_top))

    def thrust_of(cl, alpha):
        return drag_of_cl(np.minimum(cl, cl_top)) / np.cos(alpha)

    # one pass more than the manoeuvring forces: the thrust and alpha returned are the last
    # pass's, one CL update behind
    cl, alpha, thrust = thrust_lift_fixed_point(alpha_of, mach, weight_N, qs, np.sin,
                                                thrust_of=thrust_of, passes=passes)
    drag = thrust * np.cos(alpha)
    ti, tm = model.thrust_idle_N(h, mach), model.thrust_mil_N(h, mach)
    tau = (thrust - ti) / (tm - ti)
    ok = (tau >= 0) & (tau <= 1) & (cl <= np.minimum(model.cl_max(mach), cl_top))
    tau_c = np.clip(tau, 0.0, 1.0)
    return LevelFlight(h, mach, mach * model.sound_speed_m_s(h), tau, model.lever(tau_c), thrust, drag,
                       model.fuel_flow_N_per_s(h, mach, tau_c), alpha, cl, ok)


@dataclass
class AircraftModel:
    """The identified model of one aircraft: smooth tables of atmosphere, engine and trimmed polar.

    weight_N: the (constant) weight [N]; wing_area_m2 [m^2]; `tables` by name (see
    `aircraft.tables`); lever_grid / tau_of_lever_grid: the JSBSim lever and the thrust fraction
    it gives, both increasing. Every method takes numpy arrays or CasADi MX (except `lever` and
    `thrust_fraction`, numeric only) with altitudes in m and Mach numbers dimensionless.
    """

    name: str
    weight_N: float
    wing_area_m2: float
    tables: dict[str, SmoothTable]
    lever_grid: np.ndarray          # JSBSim throttle lever, increasing
    tau_of_lever_grid: np.ndarray   # thrust fraction at those levers, increasing from 0 to 1
    provenance: dict = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    # the engines' idle fuel floor [N/s] where the identification found one (aircraft.sweep_curves);
    # the fuel table is then the rising part alone
    fuel_floor_N_per_s: float | None = None

    # -- table lookups ------------------------------------------------------------------------
    @cached_property
    def _groups(self) -> dict[str, TableGroup]:
        return table_groups(self.tables)

    def prepare_symbolic(self) -> None:
        """Make the tables ready for the NLPs now: registered with the compiled library
        (`aircraft.bspline_c`), or, on the plain casadi.bspline path, every group's first and
        second derivative B-splines built (CasADi caches them in the group's function, so the
        NLPs built later reuse them).

        The first NLP built on a model would otherwise do this inside `casadi.nlpsol`: on the
        plain path 1.7 s for F4PM's 3-D fuel table (2 x 10^6 coefficients), one C++ call each
        that a Ctrl-C cannot interrupt. A plan calls this first, so that later in the plan every
        NLP build and IPOPT solve stops within a fraction of a second."""
        for grp in {id(g): g for g in self._groups.values()}.values():
            if grp.compiled_id() is None:
                grp.function.jacobian().jacobian()

    def table(self, key: str, *args):
        """Table `key` at the arguments: numpy through the table itself, CasADi MX through its
        group's multi-output B-spline (`aircraft.splines.TableGroup`: the atmosphere's tables
        share one basis evaluation, the thrusts another, alpha and CD at the same CL a third)."""
        t = self.tables[key]
        return self._groups[key].call(t, *args) if is_symbolic(*args) else t(*args)

    # -- envelope ---------------------------------------------------------------------------
    @property
    def table_altitude_range_m(self) -> tuple[float, float]:
        """Altitudes covered by every table [m]: where a flight may go."""
        t = self.tables["thrust_mil_N"]
        return t.lows[0], t.highs[0]

    @property
    def altitude_range_m(self) -> tuple[float, float]:
        """Altitudes a plan may use [m]: the tables', below the measured envelope's
        `plan_altitude_max_m` where the identification recorded one (aircraft.envelope: a margin
        below the tables' top, so that a flight of the plan's highest point stays inside them)."""
        lo, hi = self.table_altitude_range_m
        cap = (self.provenance.get("envelope") or {}).get("plan_altitude_max_m")
        return lo, hi if cap is None else min(hi, float(cap))

    @property
    def mach_range(self) -> tuple[float, float]:
        """Mach numbers covered by the engine and the polar."""
        t, a = self.tables["thrust_mil_N"], self.tables["cd"]
        return max(t.lows[1], a.lows[0]), min(t.highs[1], a.highs[0])

    @property
    def plan_mach_range(self) -> tuple[float, float]:
        """Mach numbers a plan may use: the tables', below the measured envelope's
        `plan_mach_max` where the identification recorded one (aircraft.envelope: a margin below
        the tables' top Mach, so that a flight of the plan's fastest point stays inside them)."""
        lo, hi = self.mach_range
        cap = (self.provenance.get("envelope") or {}).get("plan_mach_max")
        return lo, hi if cap is None else min(hi, float(cap))

    @property
    def cl_range(self) -> tuple[float, float]:
        """Lift coefficients covered by the polar."""
        a = self.tables["cd"]
        return a.lows[1], a.highs[1]

    # -- atmosphere ---------------------------------------------------------------------------
    def temperature_K(self, altitude_m):
        """Static temperature [K] (JSBSim's standard atmosphere)."""
        return self.table("temperature_K", altitude_m)

    def density_kg_m3(self, altitude_m):
        """Air density [kg/m^3]."""
        return self.table("density_kg_m3", altitude_m)

    def sound_speed_m_s(self, altitude_m):
        """Speed of sound [m/s]."""
        return self.table("sound_speed_m_s", altitude_m)

    @staticmethod
    def speed_from_energy_m_s(energy_m, altitude_m):
        """V = sqrt(2 g0 (E - h)) [m/s]; E below h by more than ENERGY_ROUNDING_M raises (numpy)
        since no such state exists; within it (h = E at a grid's top, rounded) V is 0."""
        if not is_symbolic(energy_m, altitude_m):
            e = np.asarray(energy_m, float) - np.asarray(altitude_m, float)
            if np.any(e < -ENERGY_ROUNDING_M):
                raise ValueError("altitude above the specific energy: no kinetic energy left "
                                 f"(E - h min {np.min(e):.1f} m, must be >= 0)")
            return np.sqrt(2.0 * G0_M_PER_S2 * np.maximum(e, 0.0))
        return _sqrt(2.0 * G0_M_PER_S2 * (energy_m - altitude_m))

    def apparent_weight_N(self, altitude_m, speed_m_s):
        """What level flight must lift in JSBSim [N]: m (g(h) - omega^2 r - V^2 / r).

        JSBSim flies over a rotating WGS84 Earth (the harness flies north along the equator):
        gravity falls with altitude and the centrifugal relief of Earth's rotation and of the
        curved path take 0.4-0.8 % off the weight, which is a 1 % effect on induced drag.
        The planner keeps the flat-earth equations; n is measured against this weight.
        """
        g = self.table("gravity_m_s2", altitude_m) - speed_m_s**2 / self.table("radius_m", altitude_m)
        return self.weight_N * g / G0_M_PER_S2

    def dynamic_pressure_Pa(self, altitude_m, mach):
        """q = rho V^2 / 2 [Pa]."""
        a = self.sound_speed_m_s(altitude_m)
        return 0.5 * self.density_kg_m3(altitude_m) * (mach * a) ** 2

    # -- engine -----------------------------------------------------------------------------
    def thrust_idle_N(self, altitude_m, mach):
        """Both engines' thrust at idle [N]."""
        return self.table("thrust_idle_N", altitude_m, mach)

    def thrust_mil_N(self, altitude_m, mach):
        """Both engines' thrust at the top of the planner's throttle range [N]."""
        return self.table("thrust_mil_N", altitude_m, mach)

    def thrust_N(self, altitude_m, mach, thrust_fraction):
        """T = T_idle + tau (T_mil - T_idle) [N]."""
        ti = self.thrust_idle_N(altitude_m, mach)
        return ti + thrust_fraction * (self.thrust_mil_N(altitude_m, mach) - ti)

    def fuel_flow_N_per_s(self, altitude_m, mach, thrust_fraction):
        """Fuel flow as a weight flow [N/s]: the table, or, where the engines have an idle fuel
        floor, the smooth maximum of the table's rising part and the floor (aircraft.sweep_curves)."""
        return self.with_fuel_floor(self.table("fuel_flow_N_per_s", altitude_m, mach, thrust_fraction))

    @cached_property
    def without_fuel_floor(self) -> AircraftModel:
        """This model with the fuel table's rising part alone (no idle floor), on the same tables:
        what the NLPs that hold the floor as an epigraph read (planner.ocp.collocation)."""
        if self.fuel_floor_N_per_s is None:
            return self
        rising = replace(self, fuel_floor_N_per_s=None)
        rising.__dict__["_groups"] = self._groups       # the same splines, not built again
        return rising

    def with_fuel_floor(self, fuel_flow_N_per_s):
        """The fuel table's value (N/s) raised to the engines' idle fuel floor, where they have one."""
        floor = self.fuel_floor_N_per_s
        if floor is None:
            return fuel_flow_N_per_s
        return smooth_max(fuel_flow_N_per_s, floor, FLOOR_SMOOTHING_REL * floor)

    def lever(self, thrust_fraction):
        """JSBSim throttle lever for a thrust fraction (monotone and invertible, numeric only).

        Interpolated linearly in sqrt(tau): JSBSim's turbine spools N2 linearly with the lever
        and makes thrust go with N2norm^2, so sqrt(tau) is linear in the lever and this map is
        exact for it; for any other monotone law it is still monotone.
        """
        tau = np.asarray(thrust_fraction, float)
        if np.any((tau < -1e-9) | (tau > 1 + 1e-9)):
            raise ValueError(f"thrust fraction {tau.min():.4g}..{tau.max():.4g} outside 0 to 1")
        out = np.interp(np.sqrt(np.clip(tau, 0, 1)), np.sqrt(self.tau_of_lever_grid), self.lever_grid)
        return out if out.shape else float(out)

    def thrust_fraction(self, lever):
        """The thrust fraction a JSBSim lever gives (inverse of `lever`, numeric only)."""
        lv = np.asarray(lever, float)
        lo, hi = self.lever_grid[0], self.lever_grid[-1]
        if np.any((lv < lo - 1e-9) | (lv > hi + 1e-9)):
            raise ValueError(f"lever {lv.min():.4g}..{lv.max():.4g} outside the dry range {lo:.3g} to {hi:.3g}")
        out = np.interp(lv, self.lever_grid, np.sqrt(self.tau_of_lever_grid)) ** 2
        return out if out.shape else float(out)

    # -- aerodynamics -------------------------------------------------------------------------
    def cl_max(self, mach):
        """Largest usable lift coefficient (stall margin included in the tables)."""
        return self.table("cl_max", mach)

    def drag_coefficient(self, mach, lift_coefficient):
        """Level-flight trimmed drag polar CD(M, CL) (elevator trimmed, thrust moment included)."""
        return self.table("cd", mach, lift_coefficient)

    def alpha_rad(self, mach, lift_coefficient):
        """Trimmed angle of attack [rad] at (M, CL)."""
        return self.table("alpha_rad", mach, lift_coefficient)

    def drag_N(self, altitude_m, mach, load_factor):
        """D(h, M, n) = q S CD(n W_app / (q S), M) [N]: aerodynamic lift carries all of n W_app."""
        qs = self.dynamic_pressure_Pa(altitude_m, mach) * self.wing_area_m2
        w = self.apparent_weight_N(altitude_m, mach * self.sound_speed_m_s(altitude_m))
        return qs * self.drag_coefficient(mach, load_factor * w / qs)

    def forces(self, altitude_m, mach, thrust_fraction, load_factor):
        """Thrust, drag and the net force along the path, with thrust along the body axis.

        Returns (thrust_N, drag_N, excess_N, alpha_rad) where excess_N = T cos(alpha) - D is what
        changes the energy (dE/dt = V * excess / W) and the aerodynamic lift is n W_app - T sin(alpha).
        """
        qs = self.dynamic_pressure_Pa(altitude_m, mach) * self.wing_area_m2
        thrust = self.thrust_N(altitude_m, mach, thrust_fraction)
        lift = load_factor * self.apparent_weight_N(altitude_m, mach * self.sound_speed_m_s(altitude_m))
        cl, _, _ = thrust_lift_fixed_point(self.alpha_rad, mach, lift, qs, _sin, thrust_N=thrust)
        alpha = self.alpha_rad(mach, cl)
        drag = qs * self.drag_coefficient(mach, cl)
        return thrust, drag, thrust * _cos(alpha) - drag, alpha

    def level_flight(self, altitude_m, mach) -> LevelFlight:
        """tau, lever, drag, fuel flow and alpha for gamma = 0, n = 1, T cos(alpha) = D (numpy)."""
        h, mach = np.broadcast_arrays(np.asarray(altitude_m, float), np.asarray(mach, float))
        qs = self.dynamic_pressure_Pa(h, mach) * self.wing_area_m2
        weight = self.apparent_weight_N(h, mach * self.sound_speed_m_s(h))
        return solve_level_flight(self, h, mach, qs, weight,
                                  lambda cl: qs * self.drag_coefficient(mach, cl))


def tables_sha256(model: AircraftModel) -> str:
    """sha256 (hex) of the model's identification provenance, canonical JSON (sorted keys).

    The provenance holds the hashes of the XML files and data the tables were identified from,
    the jsbsim version, the grids and the identification time: a re-identification or another
    aircraft gives another hash."""
    text = json.dumps(model.provenance, sort_keys=True, separators=(",", ":"))   # strict: a value JSON
    # cannot hold would hash as its str() and make two different provenances equal
    return hashlib.sha256(text.encode()).hexdigest()
