"""A periodic point-mass cycle as a flyable profile: one "track" segment per period (docs/design.md §5.6).

What the exact periodic optimum (`planner.methods.periodic`) and the realisable relaxation cycle
(`planner.methods.realisable`) fly: h, gamma, tau, n and V against range over one period of a
`planner.ocp.periodic_ocp.CycleSolution`, so that the flown E(R) is the planned one too, flown
`cycles` times after a settling period.
"""
from __future__ import annotations

import numpy as np

from aircraft.model import tables_sha256
from planner.ocp.periodic_ocp import CycleSolution
from planner.profiles.profile import EndCondition, Prediction, Profile, Segment

PROFILE_STEP_M = 0.01          # a throttle switch in the flown table: a step over 1 cm


def cycle_profile(model, sol: CycleSolution, method: str, cycles: int, notes: dict) -> Profile:
    """The profile of one converged cycle (its own cost the prediction), with `notes` beside the
    cycle's period, structure, cost per period and mesh."""
    rng = np.asarray(sol.range_m, float).copy()
    dup = np.nonzero(np.diff(rng) <= 0.0)[0] + 1      # a phase boundary: one range, two control values
    rng[dup] += PROFILE_STEP_M
    seg = Segment(label="period", law="track", end=EndCondition(type="range", range_m=float(sol.period_m)),
                  predicted=Prediction(fuel_N=float(sol.fuel_N), time_s=float(sol.time_s), range_m=float(sol.period_m)),
                  range_table_m=[float(v) for v in rng], altitude_track_m=[float(v) for v in sol.altitude_m],
                  gamma_track_rad=[float(v) for v in sol.gamma_rad],
                  thrust_fraction_track=[float(min(max(v, 0.0), 1.0)) for v in sol.thrust_fraction],
                  load_factor_track=[float(v) for v in sol.load_factor],
                  speed_track_m_s=[float(v) for v in sol.speed_m_s])
    return Profile(aircraft=model.name, method=method, theta_N_per_s=float(sol.theta_N_per_s),
                   weight_N=float(model.weight_N), initial_altitude_m=float(sol.altitude_m[0]),
                   initial_mach=float(sol.mach[0]), segments=[seg], cycles_default=int(cycles),
                   predicted_cost_N_per_m=float(sol.cost_N_per_m),
                   notes={"period_m": float(sol.period_m), "throttle_structure": sol.structure,
                          "cost_per_period_N": float(sol.cost_N), "n_intervals": int(sol.n_intervals),
                          "controls": "n and tau piecewise linear between nodes (collocation)", **notes},
                   tables_sha256=tables_sha256(model)).validate()
