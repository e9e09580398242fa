"""Tolerances shared by the planner and the flights that judge its plans, each with its reason.

A flight measures its plan only where it flew the plan's cycle: its energies at the cycle's
switches and its energy span within

    max(SWITCH_ENERGY_TOLERANCE_M, SWITCH_ENERGY_SHARE * planned energy span)

of the plan's (`switch_energy_tolerance_m`). 100 m of specific energy is 44 m/s of speed at
300 m/s, or 100 m of altitude: less than the altitude-error bound of a tracked flight, and well
above what the track law's flights of the periodic optimum deviate by (a few metres). 5 % of the
span is the share by which a flown cycle may be larger or smaller and still be the planned one.

The smallest relaxation cycle the planner seeks follows from it: a cycle whose energy swing dE
is under twice that tolerance has switch energies E1 and E2 within each other's tolerance, so no
flight can tell it from an averaging oscillation at one energy -- which the paper's dE > 0
excludes (`MIN_DELTA_E_M`).
"""
from __future__ import annotations

SWITCH_ENERGY_TOLERANCE_M = 100.0   # flown switch energies and span within this of the plan's (m) ...
SWITCH_ENERGY_SHARE = 0.05          # ... or this share of the planned energy span, whichever is larger
MIN_DELTA_E_M = 2.0 * SWITCH_ENERGY_TOLERANCE_M   # smallest relaxation energy swing dE sought (m)


def switch_energy_tolerance_m(planned_span_m: float) -> float:
    """The bound (m) on a flown switch energy's or energy span's difference from the plan's, for
    a cycle whose planned energy span is `planned_span_m` (m)."""
    return max(SWITCH_ENERGY_TOLERANCE_M, SWITCH_ENERGY_SHARE * abs(float(planned_span_m)))
