"""The acceptance thresholds: what decides that a plan's answer is checked and that a flight is
`ok`, each with its reason. The modules that apply them import them from here.

**Cycles the planner hands on** (`planner.ocp.cycle_checks`, `planner.methods.periodic`,
`planner.methods.relaxation`):
- a cycle is refined until mesh doubling moves J by less than MESH_TOL and the re-integrated
  cycle's cost lies within REINTEGRATION_TOL of the NLP's: 5e-4 is a twentieth of the smallest
  gain the flights resolve (a periodic cycle flies within 0.05 % on the point mass);
- the minimum principle holds where tau minimises H within TAU_VIOLATION_LIMIT_PCT and H is flat
  within H_SPREAD_LIMIT_PCT of |mean H| (the transcription's own error is ~0.01-0.1 %), and H = J
  at the free period within H_MINUS_J_LIMIT_PCT; the switching function is ~0 at the bang-bang
  switches (SWITCH_LIMIT of its largest value: a switch falls between two midpoints, where it
  changes sign) and along the singular arcs (SINGULAR_LIMIT_PCT, the tau condition's own bound:
  on a singular arc tau minimises H only where the switching function vanishes);
- an averaging wave (the paper's frozen-energy method, checked for its throttle but not refined)
  passes its minimum-principle check with H flat within AVERAGING_H_SPREAD_LIMIT_PCT, twice the
  cycle's: its spread is 0.0002-0.23 % on both F-4s at both theta, so the bound only catches a
  wave whose costates are wrong; a sweep's free wavelength is where H = J within
  FREE_WAVELENGTH_TOL (the paper's figure 4: J falls toward the chattering bound as H -> J);
- a cycle beats steady flight when it is BEAT_REL_TOL cheaper (a hundredth of a percent, below
  which no flight tells them apart);
- a relaxation optimum within ON_BOUND_M of the dE bound, or within DEGENERATE_REL of the
  chattering cost at E1, is chattering in disguise, not a cycle;
- the hodograph's tangent is verified where |H_A - H_B| is within TANGENT_RESIDUAL_REL of c (the
  polish reaches ~1e-15; beyond this lambda_E is not verified).

**Flights** (`sim_validation.measure.status`), bounds over the measured cycles:
- Altitude-error bounds (m), per guidance law, over the measured cycles, chosen from the quick
  validation of both aircraft with margin over the flights that fly their plan:
  - hold: steady holds stay within 0.6 m (JSBSim and point mass); 10 m still means "holding";
  - track: averaging tracks follow their h(R) within 10 m, relaxation tracks A/C within 110 m
    (F4N optimum, F4PM paper 15.54 km cycle); 150 m;
  - command: the command-altitude lines of the relaxation cycles that fly as planned are followed
    within 85 m (F4N optimum 46 m, F4PM paper 15.54 km cycle 85 m); 150 m.
  The F4PM relaxation optimum (E1 8.2 km, dE 5.5 km) and the paper's 11.84 km cycle leave their
  command lines by 220-790 m in both simulators (the same guidance cannot turn onto the lines at
  the switches): what they measure is not the planned cycle, so they are `off-plan`.
- engine-lag when the fuel-flow lag moves the cost by more than MAX_LAG_SHARE_PP;
- pitch-loop when n misses its command by more than MAX_LOAD_FACTOR_ERROR_RMS_G: an error of RMS
  s adds about s^2 of the induced drag, about half the drag near the cruise optimum, so 0.14 g is
  ~1 % of the number (F4PM's tracked JSBSim flights fly 0.02-0.09 g, its command-law relaxation
  cycles, off-plan anyway, 0.15-0.24 g);
- and the switch energies below.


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


# -- cycles the planner hands on
MESH_TOL = 5e-4                # mesh doubling moves J by less than this (relative)
REINTEGRATION_TOL = 5e-4       # re-integrated cost within this of the NLP's (relative)
TAU_VIOLATION_LIMIT_PCT = 0.1  # tau minimises H within this (% of |mean H|)
TAU_CHECK_POINTS = 51          # ... on a grid of this many throttles over [0, 1] (a 2 % step: finer than BANG_TOL)
SWITCH_LIMIT = 0.05            # |switching function| at a bang-bang switch, of its largest |value| on the period
SINGULAR_LIMIT_PCT = 0.1       # |switching function| along a singular arc within this (% of |mean H|), as tau's
H_SPREAD_LIMIT_PCT = 0.5       # H flat within this (max - min, % of |mean H|)
H_MINUS_J_LIMIT_PCT = 0.1      # the free period's H = J within this (% of J)
AVERAGING_H_SPREAD_LIMIT_PCT = 1.0   # an averaging wave's H flat within this (% of |mean H|) ...
FREE_WAVELENGTH_TOL = 0.005    # ... and its H = J said to hold within this (relative): the free wavelength
BEAT_REL_TOL = 1e-4            # a cycle beats steady flight when it is this much cheaper
ON_BOUND_M = 5.0               # a relaxation optimum within this of the dE bound rests on it
DEGENERATE_REL = 1e-3          # ... or within this share of the chattering cost at E1
TANGENT_RESIDUAL_REL = 1e-9    # |H_A - H_B| / c accepted after the hodograph's polish

# -- flights
HOLD_MAX_ALTITUDE_ERROR_M = 10.0
TRACK_MAX_ALTITUDE_ERROR_M = 150.0
COMMAND_MAX_ALTITUDE_ERROR_M = 150.0
MAX_ALTITUDE_ERROR_M = {"hold": HOLD_MAX_ALTITUDE_ERROR_M, "track": TRACK_MAX_ALTITUDE_ERROR_M,
                        "command": COMMAND_MAX_ALTITUDE_ERROR_M}
MAX_LAG_SHARE_PP = 2.0          # |headline - unlagged| / predicted beyond which the lag dominates
MAX_LOAD_FACTOR_ERROR_RMS_G = 0.14
