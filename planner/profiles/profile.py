"""Flyable profiles: what every planner method emits and every simulator flies (docs/design.md §5.6).

A profile is an ordered list of segments, flown once as a settling pass and then repeated for
the measured cycles. Each segment carries its guidance law, its end condition and the
predicted fuel, time and range, so the predicted cost of the whole profile follows from its
segments. JSON round-trips without loss (floats are written with repr precision).

Units are SI (docs/design.md §3): altitudes, specific energies E = h + V^2 / (2 g0) and ranges in m,
flight-path angle in rad, fuel as weight in N, time in s, the time weight theta in N/s, costs
per metre of range in N/m; thrust fraction tau and load factor n are dimensionless.

Guidance laws (`Segment.law`) and the end condition each must have:
- "hold": hold `altitude_m` and `mach` (autothrottle) until `end.range_m` (m) has been flown
  in the segment (end type "range");
- "command": follow the command altitude table h_c(E) (`energy_table_m` -> `altitude_table_m`,
  interpolated in E) at the fixed thrust fraction `thrust_fraction` until the energy reaches
  `end.energy_m`, rising (`end.direction` = +1) or falling (-1) (end type "energy");
- "track": follow h(R), gamma(R), tau(R) and optionally n(R) tables, R measured from the
  segment's start (`range_table_m`, strictly increasing), until `end.range_m` (m) has been flown
  (end type "range"); a transient or a whole averaging period, at the frozen energy `energy_m`,
  or, with a speed table V(R) (`speed_track_m_s`), a period of the exact periodic optimum, whose
  energy E(R) = h + V^2 / (2 g0) varies along the table (`energy_m` then unused).

Predicted cost of one cycle, from the segments' predicted fuel fuel_i (N, as weight), time t_i (s)
and range R_i (m):

    J_pred = sum_i (fuel_i + theta t_i) / sum_i R_i    (N/m)    (`Profile.cycle_cost_N_per_m`)

`predicted_cost_N_per_m` is the planner's own (zeroth-order) figure, which for a relaxation
cycle is not this sum: its transient segments carry a finite range, while the zeroth order
gives them none, so the sum is the finite-transient estimate `predicted_finite_cost_N_per_m`.
`validate` refuses a profile that breaks any of these rules, with a `ProfileError` that names
the segment and the field. Each field's type is its annotation here (`float | None` a number or
null, `list[float]` a list of numbers, `int` an integer, ...), checked for every field of every
dataclass (`_check_types`), so a field added to the schema is type-checked with it; the unit is
the field name's suffix (`UNIT_SUFFIXES`). A law's data fields are `LAW_FIELDS[law]` (required,
optional); a field of another law must stay empty (null or []), so a profile written for one law
and labelled another is refused instead of flown with its data ignored.
"""
from __future__ import annotations

import json
import math
import typing
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

from aircraft.fileio import write_atomic
from aircraft.units import G0_M_PER_S2 as G0

LAWS = ("hold", "command", "track")
END_TYPES = ("range", "energy")
FORMAT = "cruise-dash-profile/1"    # the JSON's "format" tag; from_dict refuses any other
# Longest range a segment may have (m): 10,000 km is a quarter of the Earth's circumference, far
# beyond any cruise the F-4s can fly on one tank (~3,000 km); a larger number is a typo or a
# corrupted file, and flying it would run the simulator for days.
MAX_SEGMENT_RANGE_M = 10_000e3
# Notes the runners read as numbers (m): a non-numeric one would fail deep inside a flight
NUMERIC_NOTES = ("settling_range_m",)
# A relaxation cycle's notes (m), read by the figures and the status rules and checked against its
# segments (`planner.profile_check`); every other note is the planner's record, read by no code
CYCLE_NOTES = ("E1_m", "E2_m", "dE_m")
# The unit a field's name ends in (longest suffix first: "_m_s" before "_s" and "_m")
UNIT_SUFFIXES = (("_N_per_s", "N/s"), ("_N_per_m", "N/m"), ("_m_s", "m/s"), ("_rad", "rad"), ("_m", "m"),
                 ("_N", "N"), ("_s", "s"))
# The data each guidance law flies (module docstring): (required, optional) fields; every other
# data field stays empty
LAW_FIELDS = {
    "hold": (("altitude_m", "mach"), ("thrust_fraction",)),
    "command": (("thrust_fraction", "energy_table_m", "altitude_table_m"), ()),
    "track": (("range_table_m", "altitude_track_m", "gamma_track_rad", "thrust_fraction_track"),
              ("load_factor_track", "energy_m", "speed_track_m_s")),
}


def law_data(law: str) -> tuple[str, ...]:
    """Every data field of guidance law `law`, required and optional."""
    return LAW_FIELDS[law][0] + LAW_FIELDS[law][1]


class ProfileError(ValueError):
    """A profile that cannot be flown: names what is wrong."""


@dataclass
class EndCondition:
    """When a segment ends: after a range flown in it, or when the energy crosses a value."""
    type: str                       # "range" (m flown in the segment) or "energy" (m reached)
    range_m: float | None = None    # for "range" (m, > 0)
    energy_m: float | None = None   # for "energy" (m)
    direction: int = 0              # +1 energy rising to energy_m, -1 falling

    def validate(self, where: str) -> None:
        """Raise ProfileError (prefixed with `where`) unless the fields fit the type."""
        _check_types(self, where, "end.")
        if self.type not in END_TYPES:
            raise ProfileError(f"{where}: end type {self.type!r} unknown; allowed: {', '.join(END_TYPES)}")
        if self.type == "range" and not (_finite(self.range_m) and 0 < self.range_m <= MAX_SEGMENT_RANGE_M):
            raise ProfileError(f"{where}: range end needs 0 < range_m <= {MAX_SEGMENT_RANGE_M:.0f} m, "
                               f"got {self.range_m!r}")
        if self.type == "energy":
            if not _finite(self.energy_m):
                raise ProfileError(f"{where}: energy end needs a finite energy_m, got {self.energy_m!r}")
            if self.direction not in (-1, 1):
                raise ProfileError(f"{where}: energy end needs direction +1 or -1, got {self.direction!r}")
            if self.range_m is not None:
                raise ProfileError(f"{where}: an energy end has no range_m (got {self.range_m!r}); leave it null")
        elif self.energy_m is not None or self.direction != 0:
            raise ProfileError(f"{where}: a range end has no energy_m or direction (got {self.energy_m!r}, "
                               f"{self.direction!r}); leave them null and 0")


@dataclass
class Prediction:
    """The planner's prediction for a segment or a cycle."""
    fuel_N: float                   # fuel burnt, as weight
    time_s: float
    range_m: float

    def cost_N(self, theta_N_per_s: float) -> float:
        """Total cost fuel + theta * time (N) at theta (N/s)."""
        return self.fuel_N + theta_N_per_s * self.time_s


@dataclass
class Segment:
    """One segment of a profile: its guidance law, the law's data, its end and its prediction.

    Only the fields of its own law are used (see the module docstring); the others stay empty."""
    label: str                       # "steady", "A", "B", "C", "D", "period"
    law: str
    end: EndCondition
    predicted: Prediction
    altitude_m: float | None = None  # hold
    mach: float | None = None        # hold
    thrust_fraction: float | None = None       # command: fixed tau
    energy_table_m: list[float] = field(default_factory=list)    # command: h_c(E)
    altitude_table_m: list[float] = field(default_factory=list)  # command: h_c at energy_table_m
    range_table_m: list[float] = field(default_factory=list)     # track: from segment start
    altitude_track_m: list[float] = field(default_factory=list)  # track: h at range_table_m
    gamma_track_rad: list[float] = field(default_factory=list)   # track: gamma
    thrust_fraction_track: list[float] = field(default_factory=list)   # track: tau in [0, 1]
    load_factor_track: list[float] = field(default_factory=list)       # track: n (optional)
    energy_m: float | None = None    # the (frozen) energy of a track segment
    speed_track_m_s: list[float] = field(default_factory=list)   # track: V (optional; E then varies)

    def track_energies_m(self) -> list[float]:
        """A track segment's specific energy at its table points (m): h + V^2 / (2 g0) with a
        speed table, else the frozen `energy_m` at every point."""
        if self.speed_track_m_s:
            return [h + v * v / (2.0 * G0) for h, v in zip(self.altitude_track_m, self.speed_track_m_s, strict=True)]
        return [self.energy_m] * len(self.altitude_track_m)

    def validate(self, where: str) -> None:
        """Raise ProfileError (prefixed with `where`) unless every field has its type, the law, its
        data, its end condition and a finite, non-negative prediction fit together, and the data
        fields of the other laws are empty."""
        if not isinstance(self.law, str) or self.law not in LAWS:
            raise ProfileError(f"{where}: guidance law {self.law!r} unknown; allowed: {', '.join(LAWS)}")
        _check_types(self, where, required=LAW_FIELDS[self.law][0])
        for name in (n for law in LAWS for n in law_data(law) if n not in law_data(self.law)):
            if getattr(self, name) not in (None, []):
                raise ProfileError(f"{where}: {name} is not data of the {self.law} law (it flies "
                                   f"{', '.join(law_data(self.law))}); leave it empty (null or [])")
        self.end.validate(where)
        if self.law == "hold":
            self._validate_hold(where)
        elif self.law == "command":
            self._validate_command(where)
        else:
            self._validate_track(where)
        _check_types(self.predicted, where, "predicted.")
        for k in ("fuel_N", "time_s", "range_m"):
            v = getattr(self.predicted, k)
            if not (_finite(v) and v >= 0):
                raise ProfileError(f"{where}: predicted {k} must be finite and >= 0, got {v!r}")
        if self.predicted.range_m > MAX_SEGMENT_RANGE_M:
            raise ProfileError(f"{where}: predicted range_m {self.predicted.range_m!r} is over the "
                               f"{MAX_SEGMENT_RANGE_M:.0f} m allowed")

    def _validate_hold(self, where: str) -> None:
        for name in ("altitude_m", "mach"):
            if not (_finite(getattr(self, name)) and getattr(self, name) > 0):
                raise ProfileError(f"{where}: hold needs {name} > 0{_unit(name)}, got {getattr(self, name)!r:.40}")
        # the planned tau of the hold (the autothrottle flies it): optional, a fraction when given
        if self.thrust_fraction is not None and not (_finite(self.thrust_fraction) and 0 <= self.thrust_fraction <= 1):
            raise ProfileError(f"{where}: thrust_fraction {self.thrust_fraction!r} leaves [0, 1]")
        if self.end.type != "range":
            raise ProfileError(f"{where}: hold ends on range")

    def _validate_command(self, where: str) -> None:
        if not (_finite(self.thrust_fraction) and 0 <= self.thrust_fraction <= 1):
            raise ProfileError(f"{where}: command needs thrust_fraction in [0, 1], got {self.thrust_fraction!r:.40}")
        _check_table(where, "energy_table_m", self.energy_table_m, increasing=True)
        _check_table(where, "altitude_table_m", self.altitude_table_m, n=len(self.energy_table_m))
        if self.end.type != "energy":
            raise ProfileError(f"{where}: command ends on energy")

    def _validate_track(self, where: str) -> None:
        _check_table(where, "range_table_m", self.range_table_m, increasing=True)
        n = len(self.range_table_m)
        for name in ("altitude_track_m", "gamma_track_rad", "thrust_fraction_track"):
            _check_table(where, name, getattr(self, name), n=n)
        if self.load_factor_track:
            _check_table(where, "load_factor_track", self.load_factor_track, n=n)
        if self.speed_track_m_s:
            _check_table(where, "speed_track_m_s", self.speed_track_m_s, n=n)
            if any(not v > 0 for v in self.speed_track_m_s):
                raise ProfileError(f"{where}: speed_track_m_s must be > 0")
        # the energy comes from one of them: a frozen energy, or h + V^2 / (2 g0) along the table
        if (self.energy_m is None) == (not self.speed_track_m_s):
            raise ProfileError(f"{where}: track needs exactly one of energy_m (a frozen energy) and "
                               f"speed_track_m_s, got energy_m {self.energy_m!r:.20} and "
                               f"{len(self.speed_track_m_s)} speeds")
        if self.energy_m is not None and not (_finite(self.energy_m) and self.energy_m > 0):
            raise ProfileError(f"{where}: track energy_m must be finite and > 0 (m), got {self.energy_m!r}")
        if any(not 0 <= t <= 1 for t in self.thrust_fraction_track):
            raise ProfileError(f"{where}: thrust_fraction_track leaves [0, 1]")
        if self.end.type != "range":
            raise ProfileError(f"{where}: track ends on range")


@dataclass
class Profile:
    """A flyable plan: the aircraft state to start from and the ordered segments of one cycle."""
    aircraft: str
    method: str                      # "steady", "relaxation", "averaging"
    theta_N_per_s: float             # time weight theta (N/s) the plan was made for
    weight_N: float                  # aircraft weight W (N) the plan was made for
    initial_altitude_m: float        # where the first segment starts
    initial_mach: float
    segments: list[Segment]
    cycles_default: int = 3          # measured cycles after one settling pass
    predicted_cost_N_per_m: float = math.nan        # the planner's (zeroth-order) figure
    predicted_finite_cost_N_per_m: float | None = None   # finite-transient estimate, if any
    notes: dict = field(default_factory=dict)
    # sha256 of the identified tables' provenance the plan was made from
    # (`planner.profile_check.tables_sha256`); None in profiles written before it existed
    tables_sha256: str | None = None

    # -- predictions --------------------------------------------------------------------
    def cycle_prediction(self) -> Prediction:
        """Fuel (N), time (s) and range (m) of one cycle: the segments' predictions summed."""
        return Prediction(sum(s.predicted.fuel_N for s in self.segments),
                          sum(s.predicted.time_s for s in self.segments),
                          sum(s.predicted.range_m for s in self.segments))

    def cycle_cost_N_per_m(self) -> float:
        """Cost of one cycle from its segments' predicted fuel, time and range."""
        p = self.cycle_prediction()
        return p.cost_N(self.theta_N_per_s) / p.range_m

    # -- validation and JSON ------------------------------------------------------------
    def validate(self) -> "Profile":
        """The profile itself if it can be flown, else ProfileError naming what is wrong."""
        if not isinstance(self.segments, list) or not self.segments:
            raise ProfileError(f"profile segments must be a non-empty list, got {self.segments!r:.60}")
        if not isinstance(self.notes, dict):
            raise ProfileError(f"profile notes must be an object (dict), got {self.notes!r:.60}")
        _check_types(self, "profile")
        if self.predicted_finite_cost_N_per_m is not None and not (
                _finite(self.predicted_finite_cost_N_per_m) and self.predicted_finite_cost_N_per_m > 0):
            raise ProfileError(f"profile predicted_finite_cost_N_per_m must be finite and > 0 (N/m) or null, "
                               f"got {self.predicted_finite_cost_N_per_m!r}")
        for k in ("theta_N_per_s", "weight_N", "initial_altitude_m", "initial_mach"):
            v = getattr(self, k)
            if not _finite(v) or v < 0 or (k != "theta_N_per_s" and v == 0):
                allowed = ">= 0" if k == "theta_N_per_s" else "> 0"
                raise ProfileError(f"profile {k} must be finite and {allowed}, got {v!r}")
        self._validate_notes()
        if not isinstance(self.cycles_default, int) or self.cycles_default < 1:
            raise ProfileError(f"cycles_default must be an integer >= 1, got {self.cycles_default!r}")
        for i, s in enumerate(self.segments):
            s.validate(f"segment {i} ({s.label})")
        return self

    def _validate_notes(self) -> None:
        for k in NUMERIC_NOTES:
            if k in self.notes and not (_finite(self.notes[k]) and 0 <= self.notes[k] <= MAX_SEGMENT_RANGE_M):
                raise ProfileError(f"profile notes {k} must be a number in [0, {MAX_SEGMENT_RANGE_M:.0f}] m, "
                                   f"got {self.notes[k]!r:.60}")

    def to_dict(self) -> dict:
        """Plain dict with the "format" tag, as written to JSON."""
        return {"format": FORMAT, **asdict(self)}

    def to_json(self) -> str:
        """JSON text (NaN allowed, for a missing predicted cost)."""
        return json.dumps(self.to_dict(), indent=1, allow_nan=False)   # strict: NaN is no profile value

    @classmethod
    def from_dict(cls, d: dict) -> "Profile":
        """The validated profile from `to_dict`'s form; ProfileError if malformed or invalid."""
        if isinstance(d, dict) and "format" not in d and {"steady_state", "chattering"} <= d.keys():
            raise ProfileError("this is a plan (the JSON of `cruise-dash plan --out`), not a profile; "
                               "write a profile with `cruise-dash plan --profile METHOD --out FILE`")
        if not isinstance(d, dict) or d.get("format") != FORMAT:
            found = d.get("format") if isinstance(d, dict) else None
            raise ProfileError(f"not a cruise-dash profile (format {found!r}, expected {FORMAT!r})")
        d = dict(d)
        d.pop("format")
        segments = d.pop("segments", None)
        if not isinstance(segments, list) or not segments:
            raise ProfileError(f"profile segments must be a non-empty list of objects, got {segments!r:.60}")
        try:
            segs = []
            for i, s in enumerate(segments):
                if not isinstance(s, dict) or not isinstance(s.get("end"), dict) \
                        or not isinstance(s.get("predicted"), dict):
                    raise ProfileError(f"segment {i}: must be an object with objects 'end' and 'predicted'")
                s = dict(s)
                s["end"] = EndCondition(**s["end"])
                s["predicted"] = Prediction(**s["predicted"])
                segs.append(Segment(**s))
            prof = cls(segments=segs, **d)
        except (TypeError, KeyError) as e:   # unknown or missing fields of the dataclasses
            raise ProfileError(f"profile is malformed: {e}") from None
        return prof.validate()

    @classmethod
    def from_json(cls, text: str) -> "Profile":
        """The validated profile from `to_json`'s text; ProfileError if it is not one."""
        try:
            d = json.loads(text)
        except json.JSONDecodeError as e:
            raise ProfileError(f"not valid JSON: {e.msg} at line {e.lineno} column {e.colno}") from None
        except RecursionError:  # the parser's own depth limit, not a programming error
            raise ProfileError("JSON nested too deeply; a profile is at most 4 levels deep") from None
        return cls.from_dict(d)

    @classmethod
    def load(cls, path: str | Path) -> "Profile":
        """The validated profile from a JSON file; ProfileError ("profile <path>: ...") if missing
        or invalid."""
        p = Path(path)
        try:
            return cls.from_json(_read_text(p))
        except ProfileError as e:
            raise ProfileError(f"profile {p}: {e}") from None

    def save(self, path: str | Path) -> None:
        """Validated, then written under a temporary name and renamed when complete."""
        self.validate()
        write_atomic(Path(path), self.to_json() + "\n")


def _read_text(p: Path) -> str:
    if p.is_dir():
        raise ProfileError("is a directory; expected a profile JSON file")
    if not p.is_file():
        raise ProfileError("file does not exist")
    try:
        return p.read_text(encoding="utf-8")
    except UnicodeDecodeError as e:
        raise ProfileError(f"is not UTF-8 text ({e.reason} at byte {e.start})") from None
    except OSError as e:
        raise ProfileError(f"cannot be read: {e.strerror}") from None


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def unit_of(name: str) -> str:
    """The unit a field's name ends in (`UNIT_SUFFIXES`), "" for a dimensionless one."""
    return next((u for suffix, u in UNIT_SUFFIXES if name.endswith(suffix)), "")


def _unit(name: str) -> str:
    u = unit_of(name)
    return f" ({u})" if u else ""


# What a value of each annotated type must be, and how a message says it
_KINDS = {float: (_is_number, "a number"), int: (lambda v: isinstance(v, int) and not isinstance(v, bool),
                                                   "an integer"),
          str: (lambda v: isinstance(v, str), "a string"), dict: (lambda v: isinstance(v, dict), "an object")}


def _kind(tp) -> tuple[typing.Callable, str]:
    """(test, description) of a value of the annotated type `tp`."""
    args = typing.get_args(tp)
    if type(None) in args:                                  # X | None
        (inner,) = [a for a in args if a is not type(None)]
        ok, what = _kind(inner)
        return (lambda v: v is None or ok(v)), f"{what} or null"
    if typing.get_origin(tp) is list:
        ok, what = _kind(args[0])
        return (lambda v: isinstance(v, list) and all(ok(x) for x in v)), f"a list of {what.split(' ', 1)[1]}s"
    if tp in _KINDS:
        return _KINDS[tp]
    return (lambda v: isinstance(v, tp)), f"an object ({tp.__name__})"


def _check_types(obj, where: str, prefix: str = "", required: tuple[str, ...] = ()) -> None:
    """ProfileError unless every field of the dataclass `obj` holds a value of its annotated type;
    the `required` ones (a law's data) not null either."""
    hints = typing.get_type_hints(type(obj))
    for f in fields(obj):
        tp = hints[f.name]
        if f.name in required and type(None) in typing.get_args(tp):
            (tp,) = [a for a in typing.get_args(tp) if a is not type(None)]
        ok, what = _kind(tp)
        v = getattr(obj, f.name)
        if not ok(v):
            raise ProfileError(f"{where}: {prefix}{f.name} must be {what}{_unit(f.name)}, got {v!r:.40}")


def _check_table(where, name, values, increasing=False, n=None) -> None:
    if not isinstance(values, list) or len(values) < 2 or not all(_finite(v) for v in values):
        raise ProfileError(f"{where}: {name} must be a list of >= 2 finite numbers")
    if n is not None and len(values) != n:
        raise ProfileError(f"{where}: {name} has {len(values)} entries, expected {n}")
    if increasing and any(b <= a for a, b in zip(values, values[1:], strict=False)):
        raise ProfileError(f"{where}: {name} must be strictly increasing")
