"""Flyable profiles: what every planner method emits and every simulator flies (DESIGN 5.6).

A profile is an ordered list of segments, flown once as a settling pass and then repeated for
the measured cycles. Each segment carries its guidance law, its end condition and the
predicted fuel, time and range, so the predicted cost of the whole profile follows from its
segments. JSON round-trips without loss (floats are written with repr precision).

Guidance laws (`Segment.law`):
- "hold": hold `altitude_m` and `mach` (autothrottle) for `end.range_m`;
- "command": follow the command altitude table h_c(E) (`energy_table_m` -> `altitude_table_m`) at
  the fixed thrust fraction `thrust_fraction` until `end.energy_m` is crossed;
- "track": follow h(R), gamma(R), tau(R) tables over `end.range_m` (a transient or a period).
"""
from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

from aircraft.fileio import write_atomic

LAWS = ("hold", "command", "track")
END_TYPES = ("range", "energy")
FORMAT = "cruise-dash-profile/1"


class ProfileError(ValueError):
    """A profile that cannot be flown: names what is wrong."""


@dataclass
class EndCondition:
    type: str                       # "range" (m flown in the segment) or "energy" (m reached)
    range_m: float | None = None
    energy_m: float | None = None
    direction: int = 0              # +1 energy rising to energy_m, -1 falling

    def validate(self, where: str) -> None:
        if self.type not in END_TYPES:
            raise ProfileError(f"{where}: end type {self.type!r} unknown; allowed: {', '.join(END_TYPES)}")
        if self.type == "range" and not (_finite(self.range_m) and self.range_m > 0):
            raise ProfileError(f"{where}: range end needs range_m > 0, got {self.range_m!r}")
        if self.type == "energy":
            if not _finite(self.energy_m):
                raise ProfileError(f"{where}: energy end needs a finite energy_m, got {self.energy_m!r}")
            if self.direction not in (-1, 1):
                raise ProfileError(f"{where}: energy end needs direction +1 or -1, got {self.direction!r}")


@dataclass
class Prediction:
    fuel_N: float
    time_s: float
    range_m: float

    def cost_N(self, theta_N_per_s: float) -> float:
        return self.fuel_N + theta_N_per_s * self.time_s


@dataclass
class Segment:
    label: str                       # "steady", "A", "B", "C", "D", "period"
    law: str
    end: EndCondition
    predicted: Prediction
    altitude_m: float | None = None  # hold
    mach: float | None = None        # hold
    thrust_fraction: float | None = None       # command: fixed tau
    energy_table_m: list[float] = field(default_factory=list)    # command: h_c(E)
    altitude_table_m: list[float] = field(default_factory=list)
    range_table_m: list[float] = field(default_factory=list)     # track: from segment start
    altitude_track_m: list[float] = field(default_factory=list)
    gamma_track_rad: list[float] = field(default_factory=list)
    thrust_fraction_track: list[float] = field(default_factory=list)
    load_factor_track: list[float] = field(default_factory=list)
    energy_m: float | None = None    # the (frozen) energy of a track segment

    def validate(self, where: str) -> None:
        if self.law not in LAWS:
            raise ProfileError(f"{where}: guidance law {self.law!r} unknown; allowed: {', '.join(LAWS)}")
        self.end.validate(where)
        if self.law == "hold":
            if not (_finite(self.altitude_m) and self.altitude_m > 0 and _finite(self.mach) and self.mach > 0):
                raise ProfileError(f"{where}: hold needs altitude_m > 0 and mach > 0")
            if self.end.type != "range":
                raise ProfileError(f"{where}: hold ends on range")
        elif self.law == "command":
            if not (_finite(self.thrust_fraction) and 0 <= self.thrust_fraction <= 1):
                raise ProfileError(f"{where}: command needs thrust_fraction in [0, 1]")
            _check_table(where, "energy_table_m", self.energy_table_m, increasing=True)
            _check_table(where, "altitude_table_m", self.altitude_table_m, n=len(self.energy_table_m))
            if self.end.type != "energy":
                raise ProfileError(f"{where}: command ends on energy")
        else:
            _check_table(where, "range_table_m", self.range_table_m, increasing=True)
            n = len(self.range_table_m)
            for name in ("altitude_track_m", "gamma_track_rad", "thrust_fraction_track"):
                _check_table(where, name, getattr(self, name), n=n)
            if self.load_factor_track:
                _check_table(where, "load_factor_track", self.load_factor_track, n=n)
            if any(not 0 <= t <= 1 for t in self.thrust_fraction_track):
                raise ProfileError(f"{where}: thrust_fraction_track leaves [0, 1]")
            if self.end.type != "range":
                raise ProfileError(f"{where}: track ends on range")
        for k in ("fuel_N", "time_s", "range_m"):
            v = getattr(self.predicted, k)
            if not (_finite(v) and v >= 0):
                raise ProfileError(f"{where}: predicted {k} must be finite and >= 0, got {v!r}")


@dataclass
class Profile:
    aircraft: str
    method: str                      # "steady", "relaxation", "averaging"
    theta_N_per_s: float
    weight_N: float
    initial_altitude_m: float
    initial_mach: float
    segments: list[Segment]
    cycles_default: int = 3          # measured cycles after one settling pass
    predicted_cost_N_per_m: float = math.nan        # the planner's (zeroth-order) figure
    predicted_finite_cost_N_per_m: float | None = None   # finite-transient estimate, if any
    notes: dict = field(default_factory=dict)

    # -- predictions --------------------------------------------------------------------
    def cycle_prediction(self) -> Prediction:
        return Prediction(sum(s.predicted.fuel_N for s in self.segments),
                          sum(s.predicted.time_s for s in self.segments),
                          sum(s.predicted.range_m for s in self.segments))

    def cycle_cost_N_per_m(self) -> float:
        """Cost of one cycle from its segments' predicted fuel, time and range."""
        p = self.cycle_prediction()
        return p.cost_N(self.theta_N_per_s) / p.range_m

    # -- validation and JSON ------------------------------------------------------------
    def validate(self) -> "Profile":
        if not self.segments:
            raise ProfileError("profile has no segments")
        for k in ("theta_N_per_s", "weight_N", "initial_altitude_m", "initial_mach"):
            v = getattr(self, k)
            if not _finite(v) or v < 0 or (k != "theta_N_per_s" and v == 0):
                raise ProfileError(f"profile {k} must be finite and positive, got {v!r}")
        if not isinstance(self.cycles_default, int) or self.cycles_default < 1:
            raise ProfileError(f"cycles_default must be an integer >= 1, got {self.cycles_default!r}")
        for i, s in enumerate(self.segments):
            s.validate(f"segment {i} ({s.label})")
        return self

    def to_dict(self) -> dict:
        return {"format": FORMAT, **asdict(self)}

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=1, allow_nan=True)

    @classmethod
    def from_dict(cls, d: dict) -> "Profile":
        if not isinstance(d, dict) or d.get("format") != FORMAT:
            found = d.get("format") if isinstance(d, dict) else None
            raise ProfileError(f"not a cruise-dash profile (format {found!r}, expected {FORMAT!r})")
        d = dict(d)
        d.pop("format")
        try:
            segs = []
            for s in d.pop("segments"):
                s = dict(s)
                s["end"] = EndCondition(**s["end"])
                s["predicted"] = Prediction(**s["predicted"])
                segs.append(Segment(**s))
            return cls(segments=segs, **d).validate()
        except (TypeError, KeyError) as e:
            raise ProfileError(f"profile is malformed: {e}") from None

    @classmethod
    def from_json(cls, text: str) -> "Profile":
        try:
            d = json.loads(text)
        except json.JSONDecodeError as e:
            raise ProfileError(f"profile is not valid JSON: {e.msg} at line {e.lineno} column {e.colno}") from None
        return cls.from_dict(d)

    @classmethod
    def load(cls, path: str | Path) -> "Profile":
        p = Path(path)
        if not p.is_file():
            raise ProfileError(f"profile file {p} does not exist")
        return cls.from_json(p.read_text())

    def save(self, path: str | Path) -> None:
        """Validated, then written under a temporary name and renamed when complete."""
        self.validate()
        write_atomic(Path(path), self.to_json() + "\n")


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _check_table(where, name, values, increasing=False, n=None) -> None:
    if not isinstance(values, list) or len(values) < 2 or not all(_finite(v) for v in values):
        raise ProfileError(f"{where}: {name} must be a list of >= 2 finite numbers")
    if n is not None and len(values) != n:
        raise ProfileError(f"{where}: {name} has {len(values)} entries, expected {n}")
    if increasing and any(b <= a for a, b in zip(values, values[1:], strict=False)):
        raise ProfileError(f"{where}: {name} must be strictly increasing")
