"""The paper's reference numbers, written once: its Table 1 and the (E1, dE) cycles flown from it.

The paper (Relaxation Oscillations in Aircraft Cruise-Dash Optimisation) prints its costs in
"N/km" and theta in "N/s"; for an F-4 those units do not add up (its 2.3545 "N/km" is about ten
times too low for a weight flow), and they fit kg/km and kg/s. The harness therefore reads Table 1
as kg: theta = 1.6 kg/s is 15.69 N/s, the cost 2.3545 kg/km is 23.09 N/km. Neither F-4 of the
harness is exactly the paper's data set, so these are references to compare trends and ratios
with, not values the planner must reproduce.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Table1Row:
    """One row of the paper's Table 1 (its best relaxation cycle), read as kg (see the module)."""

    theta_kg_per_s: float      # time weight, kg/s
    E1_km: float               # lower energy of the cycle, km
    dE_km: float               # energy increase E2 - E1, km
    cost_kg_per_km: float      # average cost, kg of fuel-equivalent per km

    def to_json(self) -> dict:
        """The row as the report writes it (same keys as the attributes)."""
        return {"theta_kg_per_s": self.theta_kg_per_s, "E1_km": self.E1_km, "dE_km": self.dE_km,
                "cost_kg_per_km": self.cost_kg_per_km}


PAPER_TABLE1: tuple[Table1Row, ...] = (
    Table1Row(theta_kg_per_s=0.0, E1_km=11.8425, dE_km=3.155, cost_kg_per_km=2.3545),
    Table1Row(theta_kg_per_s=1.6, E1_km=15.5376, dE_km=0.8274, cost_kg_per_km=8.3775),
)

# The paper's two cycles as flown by `validate` at every theta, (E1, dE) in m: Table 1 rounded by
# hand when they were first flown (E1 to 10 m; dE 3.155 km as printed, 0.8274 km to 0.830 km).
# They stay as first flown because the regression baselines name the flights after them
# ("paper (11.84, 3.155) km", "paper (15.54, 0.830) km").
PAPER_PAIRS_M: tuple[tuple[float, float], ...] = ((11840.0, 3155.0), (15540.0, 830.0))


def table1_row(theta_kg_per_s: float) -> Table1Row:
    """The Table 1 row whose theta (kg/s) is nearest to `theta_kg_per_s`."""
    return min(PAPER_TABLE1, key=lambda r: abs(r.theta_kg_per_s - theta_kg_per_s))
