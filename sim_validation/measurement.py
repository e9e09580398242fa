"""The flight record shared by both simulators, and its measurement (DESIGN 6).

`FlightResult` is what `jsbsim_runner.fly_jsbsim` and `pointmass_runner.fly_pointmass` return:
status ("ok" / "failed") with a named `failure_reason`, the time histories at a reduced rate
(`history`: a dict of equal-length numpy arrays, see `CHANNELS`), the segment switches with the
exact cumulative fuel, time and range at each, and the loop's speed.

`measure(result)` takes whole measured cycles (after the settling pass, cycle 0) and gives:
- `cost_sim_N_per_km`: (fuel + theta time) / range with the simulator's OWN fuel flow (JSBSim:
  what drained its tank, FGTurbine's lagged `fuel-flow-rate-pps`; point mass: the model's);
- `cost_sim_steady_fuel_N_per_km`: the same with the MODEL's steady fuel flow F(h, M, tau)
  integrated along the flown states (tau = the thrust fraction JSBSim actually produced), i.e.
  without the engine's fuel-flow lag;
- `cost_sim_ideal_fuel_N_per_km` (F4PM only): with JSBSim's `ideal-fuel-flow-pps` (thrust/Isp of
  the same step, no lag);
- gaps against the profile's zeroth-order `predicted_cost_N_per_m` and, when present,
  `predicted_finite_cost_N_per_m`, both with the own fuel (`gap_pct`, `gap_finite_pct`) and with
  the steady fuel (`gap_steady_fuel_pct`); `fuel_lag_pct` = (own - steady) / predicted is the
  share of the gap due to the fuel-flow lag;
- tracking: RMS and max altitude error over the measured cycles, the energy at each switch and
  the energy drift per cycle.

`build_flight_result(...)` is the one place both runners assemble their `FlightResult`. The
split of a JSBSim gap into its point-mass and 6-DOF/engine parts is `pipeline.add_splits`.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from aircraft.fileio import strict_json
from planner.profile import Profile

from .envelope import Failure
from .guidance import Guidance, SwitchEvent

# a long flight's rows are preallocated for at most this long; the recorder grows beyond it
PREALLOCATED_FLIGHT_S = 2e4
PREALLOCATED_ROWS_MAX = 400_000

# history channels, in column order of the recorder
CHANNELS = (
    "time_s", "range_m", "altitude_m", "energy_m", "mach", "speed_m_s", "gamma_rad", "alpha_rad",
    "thrust_N", "lever", "fuel_flow_N_per_s", "ideal_fuel_flow_N_per_s",
    "altitude_cmd_m", "gamma_cmd_rad", "thrust_fraction_cmd", "mach_cmd", "load_factor_cmd",
    "load_factor", "elevator_cmd_norm", "segment", "cycle", "fuel_N",
)
# derived after the flight (vectorised through the model): thrust_fraction (what the engine
# produced), model_fuel_flow_N_per_s (the model's steady F there), model_fuel_N (cumulative)
DERIVED = ("thrust_fraction", "model_fuel_flow_N_per_s", "model_fuel_N")


class Recorder:
    """History rows (`CHANNELS`, SI units as named) into a preallocated array, grown by doubling
    only if the estimate was short."""

    def __init__(self, capacity: int) -> None:
        self.data = np.full((max(int(capacity), 16), len(CHANNELS)), np.nan)
        self.n = 0

    @classmethod
    def for_flight(cls, time_limit_s: float, rows_per_s: float) -> Recorder:
        """A recorder sized for a flight of up to `time_limit_s` (s) at `rows_per_s` (1/s)."""
        rows = int(min(time_limit_s, PREALLOCATED_FLIGHT_S) * rows_per_s) + 64
        return cls(min(rows, PREALLOCATED_ROWS_MAX))

    def add(self, row: tuple) -> int:
        """Append one row (values in `CHANNELS` order); returns its index."""
        if self.n >= self.data.shape[0]:
            grown = np.full((2 * self.data.shape[0], len(CHANNELS)), np.nan)
            grown[: self.n] = self.data
            self.data = grown
        self.data[self.n] = row
        self.n += 1
        return self.n - 1

    def history(self) -> dict[str, np.ndarray]:
        """The rows so far as {channel: array}, copies."""
        d = self.data[: self.n]
        return {k: d[:, i].copy() for i, k in enumerate(CHANNELS)}


@dataclass
class FlightResult:
    """One flight: status, failure, histories (SI units as named), switches and loop speed."""

    status: str                       # "ok" or "failed"
    failure_reason: str | None        # the human text of the failure
    failure_kind: str | None          # one of envelope.FAILURE_KINDS (None when ok)
    simulator: str                    # "jsbsim" or "pointmass"
    aircraft: str
    theta_N_per_s: float
    cycles: int                       # measured cycles asked for
    cycles_completed: int             # measured cycles flown to their end
    burn_fuel: bool
    predicted_cost_N_per_m: float
    predicted_finite_cost_N_per_m: float | None
    history: dict[str, np.ndarray]    # CHANNELS + DERIVED, at `record_hz`
    switches: list[SwitchEvent]       # cumulative fuel etc. exact at every switch
    time_s: float                     # flown in total (settling included)
    steps: int                        # simulator steps (JSBSim: 120 Hz steps)
    wall_s: float                     # of the flight loop
    steps_per_s: float
    record_hz: float
    control_hz: float
    notes: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True when the flight flew all its cycles inside the envelope."""
        return self.status == "ok"


def build_flight_result(*, simulator: str, aircraft: str, profile: Profile, guidance: Guidance, model,
                        history: dict[str, np.ndarray], failure: Failure | None, burn_fuel: bool, steps: int,
                        dt_s: float, wall_s: float, control_hz: float, record_hz: float,
                        notes: dict | None = None) -> FlightResult:
    """The `FlightResult` of a flight of `steps` steps of `dt_s` (s), loop wall time `wall_s` (s),
    with the model's channels derived into `history` (`derive_model_channels`)."""
    derive_model_channels(history, model)
    cycles = guidance.cycles
    return FlightResult(
        status="ok" if failure is None else "failed",
        failure_reason=None if failure is None else failure.reason,
        failure_kind=None if failure is None else failure.kind,
        simulator=simulator, aircraft=aircraft, theta_N_per_s=profile.theta_N_per_s, cycles=cycles,
        cycles_completed=max(0, min(guidance.cycle - 1, cycles)), burn_fuel=burn_fuel,
        predicted_cost_N_per_m=profile.predicted_cost_N_per_m,
        predicted_finite_cost_N_per_m=profile.predicted_finite_cost_N_per_m,
        history=history, switches=guidance.switches, time_s=steps * dt_s, steps=steps, wall_s=wall_s,
        steps_per_s=steps / wall_s if wall_s > 0 else math.nan, record_hz=record_hz, control_hz=control_hz,
        notes=notes or {})


def _cum_at(history: dict[str, np.ndarray], key: str, t: float) -> float:
    return float(np.interp(t, history["time_s"], history[key]))


@dataclass
class Measurement:
    """Over measured cycles 1..cycles_completed (the settling pass, cycle 0, left out).

    Fuel in N (weight), time in s, range in m, costs in N/km, gaps and shares in % of the
    prediction, altitude errors and energies in m.
    """

    cycles: int
    fuel_N: float                     # simulator's own fuel (JSBSim: its tank)
    steady_fuel_N: float              # the model's steady fuel flow along the flown states
    ideal_fuel_N: float               # JSBSim ideal-fuel-flow-pps (F4PM), NaN if none
    time_s: float
    range_m: float
    cost_sim_N_per_km: float
    cost_sim_steady_fuel_N_per_km: float
    cost_sim_ideal_fuel_N_per_km: float
    cost_pred_N_per_km: float
    cost_pred_finite_N_per_km: float | None
    gap_pct: float
    gap_finite_pct: float | None
    gap_steady_fuel_pct: float
    fuel_lag_pct: float               # (own - steady fuel cost) / predicted, in %
    altitude_err_rms_m: float
    altitude_err_max_m: float
    switch_energies_m: list[float]
    energy_drift_per_cycle_m: float
    cycle_costs_N_per_km: list[float]

    def to_json(self) -> dict:
        """A JSON-ready dict (NaN as null)."""
        return strict_json(asdict(self))


def measure(result: FlightResult) -> Measurement | None:
    """The flight's `Measurement` (units there); None when no measured cycle was completed
    (a failed flight before cycle 1 ended)."""
    h = result.history
    starts = [s for s in result.switches if s.segment == 0 and s.cycle >= 1]
    n = min(result.cycles_completed, len(starts) - 1)
    if n < 1 or len(h["time_s"]) < 2:
        return None
    a, b = starts[0], starts[n]
    fuel = b.fuel_N - a.fuel_N
    steady = _cum_at(h, "model_fuel_N", b.time_s) - _cum_at(h, "model_fuel_N", a.time_s)
    ideal = b.ideal_fuel_N - a.ideal_fuel_N
    time_s, range_m = b.time_s - a.time_s, b.range_m - a.range_m
    th = result.theta_N_per_s
    c = (fuel + th * time_s) / range_m
    cs = (steady + th * time_s) / range_m
    ci = (ideal + th * time_s) / range_m if math.isfinite(ideal) else math.nan
    jp = result.predicted_cost_N_per_m
    jf = result.predicted_finite_cost_N_per_m
    win = (h["time_s"] >= a.time_s) & (h["time_s"] <= b.time_s)
    err = (h["altitude_m"] - h["altitude_cmd_m"])[win]
    err = err[np.isfinite(err)]
    cyc = []
    for i in range(n):
        s0, s1 = starts[i], starts[i + 1]
        cyc.append(1e3 * (s1.fuel_N - s0.fuel_N + th * (s1.time_s - s0.time_s)) / (s1.range_m - s0.range_m))
    sw = [s.energy_m for s in result.switches if 1 <= s.cycle <= n + 1 and not (s.cycle == n + 1 and s.segment != 0)]
    drift = (b.energy_m - a.energy_m) / n
    return Measurement(
        cycles=n, fuel_N=fuel, steady_fuel_N=steady, ideal_fuel_N=ideal, time_s=time_s, range_m=range_m,
        cost_sim_N_per_km=1e3 * c, cost_sim_steady_fuel_N_per_km=1e3 * cs, cost_sim_ideal_fuel_N_per_km=1e3 * ci,
        cost_pred_N_per_km=1e3 * jp, cost_pred_finite_N_per_km=None if jf is None else 1e3 * jf,
        gap_pct=100 * (c - jp) / jp, gap_finite_pct=None if jf is None else 100 * (c - jf) / jf,
        gap_steady_fuel_pct=100 * (cs - jp) / jp, fuel_lag_pct=100 * (c - cs) / jp,
        altitude_err_rms_m=float(np.sqrt(np.mean(err**2))) if err.size else math.nan,
        altitude_err_max_m=float(np.max(np.abs(err))) if err.size else math.nan,
        switch_energies_m=sw, energy_drift_per_cycle_m=drift, cycle_costs_N_per_km=cyc)


def derive_model_channels(history: dict, model) -> None:
    """Fill thrust_fraction (-), model_fuel_flow_N_per_s (N/s) and model_fuel_N (N, cumulative
    trapezoid) in place, from the recorded altitude, Mach and thrust through the model."""
    n = len(history["time_s"])
    if n == 0:
        for k in DERIVED:
            history[k] = np.zeros(0)
        return
    hmin, hmax = model.altitude_range_m
    mmin, mmax = model.mach_range
    hh = np.clip(np.nan_to_num(history["altitude_m"], nan=hmin), hmin, hmax)
    mm = np.clip(np.nan_to_num(history["mach"], nan=mmin), mmin, mmax)
    ti, tm = model.thrust_idle_N(hh, mm), model.thrust_mil_N(hh, mm)
    tau = (np.nan_to_num(history["thrust_N"]) - ti) / (tm - ti)
    ff = model.fuel_flow_N_per_s(hh, mm, np.clip(tau, 0.0, 1.0))
    t = history["time_s"]
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (ff[1:] + ff[:-1]) * np.diff(t))])
    history["thrust_fraction"] = tau
    history["model_fuel_flow_N_per_s"] = ff
    history["model_fuel_N"] = cum
