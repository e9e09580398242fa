"""What the planner and the runners need of an aircraft model, as `typing.Protocol`s.

Two levels, both `runtime_checkable` (isinstance checks that the members exist, not their
signatures):

- `PointMassForces`: the point-mass forces and the atmosphere they use. Satisfied by the
  identified `AircraftModel`, by the point-mass runner's scalar `FastModel` and by the synthetic
  test aircraft.
- `AircraftModelLike`: everything the planner calls (envelope, engine, polar, level flight).
  Satisfied by `AircraftModel` and the synthetic test aircraft.

Units everywhere: altitude m, Mach dimensionless, thrust fraction tau in [0, 1], load factor n
against the apparent weight, forces and weights N, fuel flow N/s (weight flow), speeds m/s,
density kg/m^3, angles rad, energy m.
"""
from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from .model import LevelFlight


@runtime_checkable
class PointMassForces(Protocol):
    """Forces on a point mass with thrust along the body axis (scalars, arrays or MX alike)."""

    weight_N: float
    wing_area_m2: float

    def sound_speed_m_s(self, altitude_m: Any) -> Any:
        """Speed of sound [m/s]."""

    def density_kg_m3(self, altitude_m: Any) -> Any:
        """Air density [kg/m^3]."""

    def thrust_idle_N(self, altitude_m: Any, mach: Any) -> Any:
        """Idle thrust [N]."""

    def thrust_mil_N(self, altitude_m: Any, mach: Any) -> Any:
        """Thrust at tau = 1 [N]."""

    def apparent_weight_N(self, altitude_m: Any, speed_m_s: Any) -> Any:
        """The weight level flight must lift [N]; the load factor is measured against it."""

    def forces(self, altitude_m: Any, mach: Any, thrust_fraction: Any, load_factor: Any) -> tuple:
        """(thrust_N, drag_N, excess_N, alpha_rad, ...): excess = T cos(alpha) - D [N].

        The first four entries are the contract; an implementation may append more
        (`FastModel` appends the apparent weight it used).
        """


@runtime_checkable
class AircraftModelLike(PointMassForces, Protocol):
    """Everything the planner asks of an aircraft model."""

    name: str

    @property
    def altitude_range_m(self) -> tuple[float, float]:
        """Altitudes a plan may use [m]: inside every table (AircraftModel: below the measured
        envelope's plan altitude cap where one is recorded)."""

    @property
    def mach_range(self) -> tuple[float, float]:
        """Mach numbers every table covers."""

    @property
    def plan_mach_range(self) -> tuple[float, float]:
        """Mach numbers a plan may use: inside every table (AircraftModel: below the measured
        envelope's plan Mach cap where one is recorded)."""

    @property
    def cl_range(self) -> tuple[float, float]:
        """Lift coefficients the polar covers."""

    @staticmethod
    def speed_from_energy_m_s(energy_m: Any, altitude_m: Any) -> Any:
        """V = sqrt(2 g0 (E - h)) [m/s]."""

    def dynamic_pressure_Pa(self, altitude_m: Any, mach: Any) -> Any:
        """q [Pa]."""

    def thrust_N(self, altitude_m: Any, mach: Any, thrust_fraction: Any) -> Any:
        """T = T_idle + tau (T_mil - T_idle) [N]."""

    def fuel_flow_N_per_s(self, altitude_m: Any, mach: Any, thrust_fraction: Any) -> Any:
        """Fuel weight flow [N/s]."""

    def lever(self, thrust_fraction: Any) -> Any:
        """The simulator's throttle lever for a thrust fraction."""

    def cl_max(self, mach: Any) -> Any:
        """Largest usable lift coefficient."""

    def alpha_rad(self, mach: Any, lift_coefficient: Any) -> Any:
        """Angle of attack [rad]."""

    def drag_coefficient(self, mach: Any, lift_coefficient: Any) -> Any:
        """Trimmed drag coefficient."""

    def drag_N(self, altitude_m: Any, mach: Any, load_factor: Any) -> Any:
        """Drag with the aerodynamic lift carrying all of n W_app [N]."""

    def level_flight(self, altitude_m: np.ndarray, mach: np.ndarray) -> LevelFlight:
        """Steady level flight (gamma = 0, n = 1, T cos(alpha) = D) at (h, M)."""
