"""The energies a profile's cycle passes through, as planned: what a flight must match to be a
measurement of that plan (docs/design.md §5.6; the bound: `planner.tolerances`).

A flight can track its altitude commands and still fly another cycle: the command altitudes of a
relaxation cycle whose transients lose energy carry the aircraft through a larger energy swing
than planned. So every profile states the cycle's switch energies and its energy span, derived
from the profile itself:

- at the start of every segment, the planned energy there: a hold's energy in the model's
  atmosphere; a command segment starts at the energy the previous one ends on (the profile's
  initial state for the first); a track at its first point (h, V) where it has a speed table,
  else at its frozen energy;
- inside a track with a speed table, at every throttle switch (tau crossing THRUST_SPLIT):
  the energy there, at its range from the segment's start;
- the span: from the lowest to the highest planned energy of one cycle, a frozen-energy track
  widened by the energy excursion its flight is planned to swing through (an averaging profile's
  `notes["energy_excursion_m"]`).

Energies in m of specific energy E = h + V^2 / (2 g0); ranges in m.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.ocp.dynamics import specific_energy_m
from planner.ocp.switching import THRUST_SPLIT
from planner.profiles.profile import Profile, Segment


@dataclass(frozen=True)
class SwitchPoint:
    """One planned switch of a cycle: where it is and the energy (m) planned there."""

    label: str                 # e.g. "segment 2 (B) start", "segment 0 (period) throttle switch 1"
    segment: int               # the profile segment it lies in
    offset_m: float | None     # range from the segment's start (m); None: at the segment's start
    energy_m: float

    def to_json(self) -> dict:
        """JSON-safe dict."""
        return {"label": self.label, "segment": self.segment, "offset_m": self.offset_m, "energy_m": self.energy_m}


@dataclass(frozen=True)
class PlannedEnergies:
    """A cycle's planned switch energies and energy span (m)."""

    low_m: float
    high_m: float
    switches: tuple[SwitchPoint, ...]

    @property
    def span_m(self) -> float:
        """The planned energy span of one cycle (m)."""
        return self.high_m - self.low_m

    def to_json(self) -> dict:
        """JSON-safe dict."""
        return {"low_m": self.low_m, "high_m": self.high_m, "span_m": self.span_m,
                "switches": [s.to_json() for s in self.switches]}


def hold_energy_m(model, altitude_m: float, mach: float) -> float:
    """Specific energy (m) of flight at (altitude m, Mach) in the model's atmosphere."""
    return float(specific_energy_m(altitude_m, mach * float(model.sound_speed_m_s(altitude_m))))


def _throttle_switches(s: Segment, e: np.ndarray) -> list[tuple[float, float]]:
    """(range from the segment's start m, energy m) where the track's tau crosses THRUST_SPLIT."""
    r = np.asarray(s.range_table_m, float)
    above = np.asarray(s.thrust_fraction_track, float) > THRUST_SPLIT
    flips = np.nonzero(above[1:] != above[:-1])[0]
    return [(float(0.5 * (r[k] + r[k + 1]) - r[0]), float(0.5 * (e[k] + e[k + 1]))) for k in flips]


def planned_energies(profile: Profile, model) -> PlannedEnergies:
    """The profile's planned switch energies and span (module docstring)."""
    switches: list[SwitchPoint] = []
    lows, highs = [], []
    previous_end = hold_energy_m(model, profile.initial_altitude_m, profile.initial_mach)
    for i, s in enumerate(profile.segments):
        name = f"segment {i} ({s.label})"
        e_track = np.asarray(s.track_energies_m(), float) if s.law == "track" and s.speed_track_m_s else None
        if s.law == "hold":
            start = end = hold_energy_m(model, s.altitude_m, s.mach)
        elif s.law == "command":
            start, end = previous_end, float(s.end.energy_m)
        elif e_track is not None:
            start, end = float(e_track[0]), float(e_track[-1])
            lows.append(float(e_track.min()))
            highs.append(float(e_track.max()))
            switches += [SwitchPoint(f"{name} throttle switch {k + 1}", i, off, e)
                         for k, (off, e) in enumerate(_throttle_switches(s, e_track))]
        else:
            start = end = float(s.energy_m)
            half = 0.5 * float(profile.notes.get("energy_excursion_m", 0.0))
            lows.append(start - half)
            highs.append(start + half)
        switches.append(SwitchPoint(f"{name} start", i, None, float(start)))
        lows += [min(start, end)]
        highs += [max(start, end)]
        previous_end = end
    return PlannedEnergies(float(min(lows)), float(max(highs)), tuple(sorted(switches, key=_order)))


def _order(s: SwitchPoint) -> tuple:
    return s.segment, -1.0 if s.offset_m is None else s.offset_m
