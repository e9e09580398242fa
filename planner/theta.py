"""The time weight theta of the cruise-dash cost, parsed with its unit in one place.

theta is a weight flow in N/s inside the project. Users may give it as
  `0` or a bare number (read as N/s), `15.7N/s`, or `1.6kg/s` (a mass flow, times g0).
"""
from __future__ import annotations

import math
import re

from aircraft.units import G0_M_PER_S2

# unit (lower case, spaces removed) -> factor to N/s
THETA_UNITS = {"n/s": 1.0, "kg/s": G0_M_PER_S2}
ALLOWED = "a number >= 0 in N/s, optionally with a unit: e.g. 0, 15.7N/s, 1.6kg/s"

_RE = re.compile(r"^\s*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*([A-Za-z/ ]*?)\s*$")


def parse_theta(text: str | float | int) -> float:
    """theta in N/s from `text`; raises ValueError (one clear line) for bad input."""
    if isinstance(text, (int, float)) and not isinstance(text, bool):
        value, unit = float(text), ""
    else:
        m = _RE.match(str(text))
        if not m:
            raise ValueError(f"theta {text!r} is not understood; allowed: {ALLOWED}")
        value, unit = float(m.group(1)), m.group(2).replace(" ", "").lower()
    if unit and unit not in THETA_UNITS:
        raise ValueError(f"theta {text!r}: unknown unit {unit!r}; allowed: {ALLOWED}")
    if not math.isfinite(value) or value < 0:
        raise ValueError(f"theta {text!r} must be finite and >= 0; allowed: {ALLOWED}")
    return value * THETA_UNITS.get(unit, 1.0)


def theta_tag(theta_N_per_s: float) -> str:
    """theta as every folder, file and recording name writes it, in N/s with its unit:
    `theta15.69N_per_s` (1.6 kg/s), `theta0.00N_per_s`."""
    return f"theta{theta_N_per_s:.2f}N_per_s"


def plan_tag(aircraft: str, theta_N_per_s: float) -> str:
    """One plan's name in folders, files and recordings: `F4PM_theta15.69N_per_s`."""
    return f"{aircraft}_{theta_tag(theta_N_per_s)}"


def plan_title(aircraft: str, theta_N_per_s: float) -> str:
    """One plan's name in views and legends, theta in both units: `F4PM, θ 15.69 N/s (1.60 kg/s)`."""
    return f"{aircraft}, θ {theta_N_per_s:.2f} N/s ({theta_N_per_s / G0_M_PER_S2:.2f} kg/s)"
