"""What a flight of a planned profile is handed, computed by the planner once per plan: the
profile's planned mean energy and the energy cost k there (design §6).

A flight measures its cost over whole cycles and corrects it for the net energy change dE of
those cycles with the hull's marginal cost of energy, k = dc/dr of the lower convex hull of the
hodograph at r = 0 (`planner.methods.hodograph`: the hull's slope there is -lambda_E, so k = -lambda_E):
the corrected cost is (fuel + theta t - k dE) / range. Why k = dc/dr: over a range R flown with
a net energy change dE the mean energy rate is r = dE / R, and near r = 0 the cheapest cost per
metre at that r is the hull, c(r) = c(0) + (dc/dr) r; the flight's cost at r = 0, what the plan
predicts, is therefore c - (dc/dr) dE / R. k is positive where thrusting costs more than
coasting: a flight that gained energy (dE > 0) stored fuel and is credited k dE.

k is taken at the profile's planned mean energy (`planned_mean_energy_m`: the range-weighted mean
of the planned energy over one cycle), once per profile, so that a flight computes no hodograph.
Energies in m, k in N per m of energy.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from planner.errors import PlanningError
from planner.methods.hodograph import chattering_points
from planner.profiles.cycle_energies import hold_energy_m
from planner.profiles.profile import Profile, Segment


@dataclass(frozen=True)
class EnergyCost:
    """k (N per m of energy) at a planned energy (m); NaN with the planner's one-line `error` where
    the hull does not reach r = 0 there (the flight's status is then `no-energy-cost`)."""

    energy_m: float
    energy_cost_N_per_m: float
    error: str | None = None

    def to_json(self) -> dict:
        """JSON-safe dict (NaN as None)."""
        k = self.energy_cost_N_per_m
        return {"energy_m": self.energy_m, "energy_cost_N_per_m": k if math.isfinite(k) else None,
                "error": self.error}

    @classmethod
    def from_json(cls, d: dict) -> EnergyCost:
        """The inverse of `to_json`."""
        k = d["energy_cost_N_per_m"]
        return cls(energy_m=float(d["energy_m"]), energy_cost_N_per_m=math.nan if k is None else float(k),
                   error=d.get("error"))


def _segment_mean_energy_m(model, s: Segment, start_m: float) -> tuple[float, float]:
    """(mean planned energy over the segment in m, its end energy in m)."""
    if s.law == "hold":
        e = hold_energy_m(model, s.altitude_m, s.mach)
        return e, e
    if s.law == "command":
        end = float(s.end.energy_m)
        return 0.5 * (start_m + end), end
    if s.speed_track_m_s:
        e, r = np.asarray(s.track_energies_m(), float), np.asarray(s.range_table_m, float)
        mean = float(np.trapezoid(e, r) / (r[-1] - r[0])) if r[-1] > r[0] else float(np.mean(e))
        return mean, float(e[-1])
    return float(s.energy_m), float(s.energy_m)


def planned_mean_energy_m(profile: Profile, model) -> float:
    """The range-weighted mean planned energy (m) over one cycle of `profile`: each segment's mean
    energy (a hold's in the model's atmosphere, a command segment's midway between its end
    energies, a track's along its energies) weighted by its predicted range."""
    previous_end = hold_energy_m(model, profile.initial_altitude_m, profile.initial_mach)
    total, weight = 0.0, 0.0
    for s in profile.segments:
        mean, previous_end = _segment_mean_energy_m(model, s, previous_end)
        total += mean * s.predicted.range_m
        weight += s.predicted.range_m
    return total / weight


def energy_costs(model, theta_N_per_s: float, energies_m: Sequence[float]) -> list[EnergyCost]:
    """k at each energy (m) at theta (N/s): one hodograph computation for them all, or, where
    that raises the planner's error (`PlanningError`), one per energy, so that each energy gets
    its own outcome (NaN and the one line of its error where it has none)."""
    energies = [float(e) for e in energies_m]
    try:
        points = chattering_points(model, energies, theta_N_per_s) if energies else []
    except PlanningError:
        return [_energy_cost(model, theta_N_per_s, e) for e in energies]
    return [_of_point(e, p) for e, p in zip(energies, points, strict=True)]


def _energy_cost(model, theta_N_per_s: float, energy_m: float) -> EnergyCost:
    try:
        return _of_point(energy_m, chattering_points(model, [energy_m], theta_N_per_s)[0])
    except PlanningError as e:
        why = f"{type(e).__name__}: {e}".splitlines()[0]
        return EnergyCost(energy_m=energy_m, energy_cost_N_per_m=math.nan, error=why)


def _of_point(energy_m: float, p) -> EnergyCost:
    """k = -lambda_E of a chattering point; NaN where the hull does not reach r = 0 there."""
    return EnergyCost(energy_m=energy_m, energy_cost_N_per_m=-p.lambda_E if p.feasible else math.nan)


def profile_energy_costs(model, theta_N_per_s: float, profiles: Sequence[Profile]) -> list[EnergyCost]:
    """k at each profile's planned mean energy (`planned_mean_energy_m`), at theta (N/s)."""
    return energy_costs(model, theta_N_per_s, [planned_mean_energy_m(p, model) for p in profiles])
