"""The measurement of a flight (design §6): its costs, gaps and tracking over whole cycles.

The flight record it reads (`FlightResult`, `CHANNELS`) is `sim_validation.flight.flight_record`.

`measure(result, energy_cost, planned)` takes whole measured cycles (after the settling pass, cycle 0):
- headline `cost_sim_N_per_km` = (fuel + theta t) / range with the fuel the simulator's tanks
  lost: JSBSim's own tank drain on both aircraft (F4N: its J79s' lagged fuel flow; F4PM: its
  fuel system's thrust / Isp drain, no lag), the point mass: the model's steady fuel flow;
- `cost_sim_unlagged_N_per_km`: the same with the unlagged fuel JSBSim itself computes
  (`unlagged_fuel.UnlaggedFuelLaw`, integrated at every wake of the loop: thrust x tsfc floored at
  FGTurbine's idle fuel flow, plus F4PM's ideal-fuel-flow-pps); the point mass has no lag, its
  unlagged is its own fuel;
- `lag_share_pp` = 100 (headline - unlagged) / predicted: what the engine's fuel-flow lag
  alone moves the cost by, in percentage points of the prediction;
- the energy-drift correction: `energy_change_m` = E(end) - E(start) of the measured cycles,
  `energy_cost_N_per_m` = k = dc/dr of the plan's hull at r = 0 at the profile's planned mean
  energy `energy_cost_energy_m` (`planner.flight_brief`, computed once per plan, which also says
  why k = dc/dr), corrected cost (fuel + theta t - k dE) / range, and `energy_correction_pp` =
  100 (corrected - headline) / predicted; `mean_energy_m` is the flown mean energy beside it;
- `gap_pct` (`gap_finite_pct`) = corrected headline against the zeroth-order (finite-transient)
  prediction; `gap_raw_pct` the uncorrected headline's gap;
- `cost_model_check_N_per_km`: the identified model's steady fuel flow along the flown states (a
  check of the model against the flight, never the flight's cost);
- tracking: RMS and max altitude error over the measured cycles, the max per guidance law, the
  energy at each switch and the energy drift per cycle.

The split of a JSBSim gap into its point-mass and 6-DOF/engine parts is `pipeline.add_splits`;
the status of a measured flight is `status.flight_status`.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from aircraft.fileio import strict_json
from planner.flight_brief import EnergyCost
from planner.profiles.cycle_energies import PlannedEnergies
from planner.tolerances import switch_energy_tolerance_m
from sim_validation.flight.flight_record import FlightResult
from sim_validation.flight.guidance import SwitchEvent


def _cum_at(history: dict[str, np.ndarray], key: str, t: float) -> float:
    return float(np.interp(t, history["time_s"], history[key]))


def cycle_starts(result: FlightResult) -> list[SwitchEvent]:
    """The switches that open each measured cycle (segment 0 of cycle 1, 2, ...), in order."""
    return [s for s in result.switches if s.segment == 0 and s.cycle >= 1]


def measured_switches(result: FlightResult) -> tuple[SwitchEvent, SwitchEvent, int] | None:
    """The switches that open the first and close the last completed measured cycle, and the
    number of cycles between them; None when no measured cycle was completed."""
    starts = cycle_starts(result)
    n = min(result.cycles_completed, len(starts) - 1)
    if n < 1 or len(result.history["time_s"]) < 2:
        return None
    return starts[0], starts[n], n


def flown_mean_energy_m(result: FlightResult) -> float:
    """The range-weighted mean specific energy (m) over the measured cycles (NaN if none)."""
    w = measured_switches(result)
    if w is None:
        return math.nan
    a, b, _ = w
    h = result.history
    win = (h["time_s"] >= a.time_s) & (h["time_s"] <= b.time_s)
    r, e = h["range_m"][win], h["energy_m"][win]
    if r.size < 2 or r[-1] <= r[0]:
        return float(np.mean(e)) if e.size else math.nan
    return float(np.trapezoid(e, r) / (r[-1] - r[0]))


@dataclass
class Measurement:
    """Over measured cycles 1..cycles_completed (the settling pass, cycle 0, left out).

    Fuel in N (weight), time in s, range in m, costs in N/km, gaps in % of the prediction,
    shares and corrections in percentage points (pp) of the prediction, altitude errors and
    energies in m, k in N per m of energy. See the module docstring for each cost.
    """

    cycles: int
    fuel_N: float                     # the tanks' loss (JSBSim) / the model's fuel (point mass)
    unlagged_fuel_N: float            # the unlagged fuel JSBSim computes (point mass: = fuel_N)
    model_check_fuel_N: float         # the identified model's steady F along the flown states
    time_s: float
    range_m: float
    mean_energy_m: float
    energy_change_m: float            # E at the last measured switch - E at the first
    energy_cost_N_per_m: float        # k = dc/dr of the hull at r = 0 at energy_cost_energy_m
    energy_cost_energy_m: float       # the profile's planned mean energy, where k is taken
    cost_sim_N_per_km: float          # headline: (fuel + theta t) / range
    cost_sim_unlagged_N_per_km: float
    cost_sim_corrected_N_per_km: float
    cost_model_check_N_per_km: float
    cost_pred_N_per_km: float
    cost_pred_finite_N_per_km: float | None
    lag_share_pp: float
    energy_correction_pp: float
    gap_pct: float                    # corrected headline vs the zeroth-order prediction
    gap_finite_pct: float | None      # corrected headline vs the finite-transient prediction
    gap_raw_pct: float                # uncorrected headline vs the zeroth-order prediction
    altitude_err_rms_m: float
    altitude_err_max_m: float
    altitude_err_max_by_law_m: dict[str, float]
    load_factor_err_rms_g: float      # RMS of n - n_cmd (the load-factor loop's error) over the window
    switch_energies_m: list[float]
    energy_drift_per_cycle_m: float
    cycle_costs_N_per_km: list[float]
    # the flown cycle against the planned one (`cycle_energy_check`), m; None without a plan's energies
    energy_span_planned_m: float | None = None
    energy_span_flown_m: list[float] | None = None       # per measured cycle
    switch_energy_errors_m: dict[str, float] | None = None   # per planned switch, the largest |flown - planned|
    cycle_energy_error_m: float | None = None             # the largest of those and of the span's
    cycle_energy_tolerance_m: float | None = None         # `planner.tolerances.switch_energy_tolerance_m`

    def to_json(self) -> dict:
        """A JSON-ready dict (NaN as null)."""
        return strict_json(asdict(self))


def _altitude_errors(result: FlightResult, a: SwitchEvent, b: SwitchEvent) -> tuple[float, float, dict[str, float]]:
    """RMS and max |h - h_cmd| (m) over the window, and the max per guidance law flown there."""
    h = result.history
    win = (h["time_s"] >= a.time_s) & (h["time_s"] <= b.time_s)
    err = (h["altitude_m"] - h["altitude_cmd_m"])[win]
    seg = np.nan_to_num(h["segment"][win], nan=-1).astype(int)
    ok = np.isfinite(err)
    err, seg = err[ok], seg[ok]
    by_law: dict[str, float] = {}
    for i, law in enumerate(result.segment_laws):
        e = err[seg == i]
        if e.size:
            by_law[law] = max(by_law.get(law, 0.0), float(np.max(np.abs(e))))
    if not err.size:
        return math.nan, math.nan, by_law
    return float(np.sqrt(np.mean(err**2))), float(np.max(np.abs(err))), by_law


def _load_factor_error_rms(result: FlightResult, a: SwitchEvent, b: SwitchEvent) -> float:
    """RMS of n - n_cmd (g) over the window: the inner loop's error, whatever the path does."""
    h = result.history
    win = (h["time_s"] >= a.time_s) & (h["time_s"] <= b.time_s)
    err = (h["load_factor"] - h["load_factor_cmd"])[win]
    err = err[np.isfinite(err)]
    return float(np.sqrt(np.mean(err**2))) if err.size else math.nan


def cycle_energy_check(result: FlightResult, planned: PlannedEnergies, n: int) -> dict:
    """The flown energies of measured cycles 1..n against the plan's (`planner.profiles.cycle_energies`):
    each cycle's span (max - min of the recorded energy, and of the switches' exact energies), the
    energy at each planned switch (a segment start: the switch event's; inside a track: the energy
    at its range from the segment's start), the largest deviation and its bound (m)."""
    h = result.history
    spans = []
    for c in range(1, n + 1):
        e = h["energy_m"][h["cycle"] == c]
        e = np.concatenate([e[np.isfinite(e)], [s.energy_m for s in result.switches
                                                 if s.cycle == c or (s.cycle == c + 1 and s.segment == 0)]])
        spans.append(float(np.ptp(e)) if e.size else math.nan)
    errors = {}
    for sp in planned.switches:
        flown = []
        for c in range(1, n + 1):
            starts = [s for s in result.switches if s.cycle == c and s.segment == sp.segment]
            if not starts:
                continue
            if sp.offset_m is None:
                flown.append(starts[0].energy_m)
                continue
            rows = (h["cycle"] == c) & (h["segment"] == sp.segment)
            r, e = h["range_m"][rows], h["energy_m"][rows]
            if r.size >= 2:
                flown.append(float(np.interp(starts[0].range_m + sp.offset_m, r, e)))
        errors[sp.label] = max((abs(f - sp.energy_m) for f in flown), default=math.nan)
    span_err = max((abs(x - planned.span_m) for x in spans), default=math.nan)
    worst = max([span_err, *errors.values()])
    return {"energy_span_planned_m": planned.span_m, "energy_span_flown_m": spans, "switch_energy_errors_m": errors,
            "cycle_energy_error_m": worst, "cycle_energy_tolerance_m": switch_energy_tolerance_m(planned.span_m)}


def measure(result: FlightResult, energy_cost: EnergyCost,
            planned: PlannedEnergies | None = None) -> Measurement | None:
    """The flight's `Measurement` (units there); None when no measured cycle was completed.

    `energy_cost`: k (N per m of energy) at the profile's planned mean energy
    (`planner.flight_brief.profile_energy_costs`). `planned`: the profile's planned cycle
    energies, which the flown cycle is checked against.
    """
    w = measured_switches(result)
    if w is None:
        return None
    a, b, n = w
    h = result.history
    fuel = b.fuel_N - a.fuel_N
    unlagged = b.unlagged_fuel_N - a.unlagged_fuel_N
    check = _cum_at(h, "model_fuel_N", b.time_s) - _cum_at(h, "model_fuel_N", a.time_s)
    time_s, range_m = b.time_s - a.time_s, b.range_m - a.range_m
    th = result.theta_N_per_s
    e_mean = flown_mean_energy_m(result)
    d_e = b.energy_m - a.energy_m
    k = energy_cost.energy_cost_N_per_m
    c = (fuel + th * time_s) / range_m
    cu = (unlagged + th * time_s) / range_m
    cc = (fuel + th * time_s - k * d_e) / range_m
    cm = (check + th * time_s) / range_m
    jp = result.predicted_cost_N_per_m
    jf = result.predicted_finite_cost_N_per_m
    rms, emax, by_law = _altitude_errors(result, a, b)
    starts = cycle_starts(result)
    cyc = []
    for i in range(n):
        s0, s1 = starts[i], starts[i + 1]
        cyc.append(1e3 * (s1.fuel_N - s0.fuel_N + th * (s1.time_s - s0.time_s)) / (s1.range_m - s0.range_m))
    sw = [s.energy_m for s in result.switches if 1 <= s.cycle <= n + 1 and not (s.cycle == n + 1 and s.segment != 0)]
    return Measurement(
        cycles=n, fuel_N=fuel, unlagged_fuel_N=unlagged, model_check_fuel_N=check, time_s=time_s,
        range_m=range_m, mean_energy_m=e_mean, energy_change_m=d_e, energy_cost_N_per_m=k,
        energy_cost_energy_m=energy_cost.energy_m,
        cost_sim_N_per_km=1e3 * c, cost_sim_unlagged_N_per_km=1e3 * cu, cost_sim_corrected_N_per_km=1e3 * cc,
        cost_model_check_N_per_km=1e3 * cm,
        cost_pred_N_per_km=1e3 * jp, cost_pred_finite_N_per_km=None if jf is None else 1e3 * jf,
        lag_share_pp=100 * (c - cu) / jp, energy_correction_pp=100 * (cc - c) / jp,
        gap_pct=100 * (cc - jp) / jp, gap_finite_pct=None if jf is None else 100 * (cc - jf) / jf,
        gap_raw_pct=100 * (c - jp) / jp,
        altitude_err_rms_m=rms, altitude_err_max_m=emax, altitude_err_max_by_law_m=by_law,
        load_factor_err_rms_g=_load_factor_error_rms(result, a, b),
        switch_energies_m=sw, energy_drift_per_cycle_m=d_e / n, cycle_costs_N_per_km=cyc,
        **(cycle_energy_check(result, planned, n) if planned is not None else {}))

