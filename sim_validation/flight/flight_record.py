"""The flight record both simulators return (design §6): `FlightResult` and its `Recorder`.

`FlightResult` is what `jsbsim_runner.fly_jsbsim` and `pointmass_runner.fly_pointmass` return:
status ("ok" / "failed") with a named `failure_reason`, the time histories at a reduced rate
(`history`: a dict of equal-length numpy arrays, see `CHANNELS`), the segment switches with the
exact cumulative fuel (headline and unlagged), time and range at each, and the loop's speed.
`build_flight_result(...)` is the one place both runners assemble it; `derive_model_channels`
adds the identified model's channels (the model check, never the flight's fuel). Measuring a
flight is `sim_validation.measure.measurement`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from planner.profiles.profile import Profile

from .envelope import Failure
from .guidance import Guidance, SwitchEvent

# the recorder keeps its rows as tuples in chunks of this many, each then made one array
RECORDER_CHUNK_ROWS = 65536
# a produced thrust fraction this far outside [0, 1] is the tables' identification error (its
# fuel is taken at the bound); beyond it the model check has no fuel flow for the row
MODEL_TAU_TOLERANCE = 0.01

# history channels, in column order of the recorder: fuel flows in N/s, fuel in N (cumulative)
CHANNELS = (
    "time_s", "range_m", "altitude_m", "energy_m", "mach", "speed_m_s", "gamma_rad", "alpha_rad",
    "thrust_N", "lever", "fuel_flow_N_per_s", "unlagged_fuel_flow_N_per_s",
    "altitude_cmd_m", "gamma_cmd_rad", "thrust_fraction_cmd", "mach_cmd", "load_factor_cmd",
    "load_factor", "elevator_cmd_norm", "segment", "cycle", "fuel_N", "unlagged_fuel_N",
)
# derived after the flight (vectorised through the model): thrust_fraction (what the engine
# produced), model_thrust_fraction (the one the model's fuel flow is taken at: the produced one
# clipped to [0, 1]), model_fuel_flow_N_per_s (the model's steady F there), model_fuel_N
# (cumulative): the model check, never the flight's fuel
DERIVED = ("thrust_fraction", "model_thrust_fraction", "model_fuel_flow_N_per_s", "model_fuel_N")


class Recorder:
    """History rows (`CHANNELS`, SI units as named), appended as tuples.

    A tuple appended to a list is the cheapest store inside the flight loops (writing a numpy
    row from a tuple costs more); every `RECORDER_CHUNK_ROWS` rows the tuples become one
    array, so a long flight holds 8 bytes per value rather than a Python float object each."""

    def __init__(self) -> None:
        self._chunks: list[np.ndarray] = []
        self._rows: list[tuple] = []
        self._n_done = 0                 # rows already in the chunks

    def add(self, row: tuple) -> int:
        """Append one row (values in `CHANNELS` order); returns its index."""
        rows = self._rows
        rows.append(row)
        if len(rows) >= RECORDER_CHUNK_ROWS:
            self._chunks.append(np.array(rows, float))
            self._n_done += len(rows)
            rows.clear()
            return self._n_done - 1
        return self._n_done + len(rows) - 1

    @property
    def n(self) -> int:
        """Rows recorded so far."""
        return self._n_done + len(self._rows)

    def history(self) -> dict[str, np.ndarray]:
        """The rows so far as {channel: array}, copies."""
        parts = self._chunks + ([np.array(self._rows, float)] if self._rows else [])
        d = np.concatenate(parts) if parts else np.zeros((0, len(CHANNELS)))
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
    segment_laws: list[str] = field(default_factory=list)   # guidance law of each profile segment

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
        notes=notes or {}, segment_laws=[s.law for s in profile.segments])


def derive_model_channels(history: dict, model) -> None:
    """Fill thrust_fraction (-, produced), model_thrust_fraction (-, where the model's fuel is
    taken), model_fuel_flow_N_per_s (N/s) and model_fuel_N (N, cumulative trapezoid) in place,
    from the recorded altitude, Mach and thrust through the model; NaN on rows outside the
    model's tables or its thrust span (and the cumulative fuel from there on)."""
    n = len(history["time_s"])
    if n == 0:
        for k in DERIVED:
            history[k] = np.zeros(0)
        return
    hmin, hmax = model.table_altitude_range_m
    mmin, mmax = model.mach_range
    h, mach, thrust = (np.asarray(history[k], float) for k in ("altitude_m", "mach", "thrust_N"))
    # the tables are queried on clipped states only so that a row outside them can be marked: such
    # a row (a diverged last step, a NaN) gets NaN, never a model value invented at the table edge
    valid = np.isfinite(h) & np.isfinite(mach) & np.isfinite(thrust) & (h >= hmin) & (h <= hmax) \
        & (mach >= mmin) & (mach <= mmax)
    hh = np.clip(np.nan_to_num(h, nan=hmin), hmin, hmax)
    mm = np.clip(np.nan_to_num(mach, nan=mmin), mmin, mmax)
    ti, tm = model.thrust_idle_N(hh, mm), model.thrust_mil_N(hh, mm)
    tau = np.where(valid, (np.nan_to_num(thrust) - ti) / (tm - ti), np.nan)
    # the model has no fuel flow beyond its thrust span: a row produced beyond it by more than the
    # identification's own error (an afterburner, a spool overshoot) gets none rather than the
    # fuel at the bound beside a thrust fraction that is not there
    inside = valid & (tau >= -MODEL_TAU_TOLERANCE) & (tau <= 1.0 + MODEL_TAU_TOLERANCE)
    tau_fuel = np.clip(np.nan_to_num(tau), 0.0, 1.0)
    ff = np.where(inside, model.fuel_flow_N_per_s(hh, mm, tau_fuel), np.nan)
    t = history["time_s"]
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (ff[1:] + ff[:-1]) * np.diff(t))])
    history["thrust_fraction"] = tau
    history["model_thrust_fraction"] = np.where(inside, tau_fuel, np.nan)
    history["model_fuel_flow_N_per_s"] = ff
    history["model_fuel_N"] = cum
