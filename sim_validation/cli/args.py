"""Argument checks shared by the commands: each turns bad input into one UsageError line."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from aircraft import tables
from aircraft.model import AircraftModel
from aircraft.registry import DEFAULT_ENERGY_RANGE_M
from planner.theta import parse_theta

from .errors import UsageError

# "6,17": the default energy range as the command line writes it (km)
DEFAULT_ENERGY_RANGE_KM = ",".join(f"{e / 1e3:g}" for e in DEFAULT_ENERGY_RANGE_M)


def theta_N_per_s(text: str) -> float:
    """theta (N/s) from its command-line text with unit (`0`, `15.7N/s`, `1.6kg/s`)."""
    try:
        return parse_theta(text)
    except ValueError as e:
        raise UsageError(f"--theta: {e}") from None


def energy_range_m(text: str) -> tuple[float, float]:
    """(A, B) in m from `--energy-range-km A,B` (km), A < B, both finite."""
    parts = str(text).replace(" ", "").split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        a, b = float(parts[0]), float(parts[1])
    except ValueError:
        raise UsageError(f"--energy-range-km {text!r}: expected two numbers in km as A,B "
                         f"(e.g. {DEFAULT_ENERGY_RANGE_KM})") from None
    if not (np.isfinite(a) and np.isfinite(b)) or a >= b:
        raise UsageError(f"--energy-range-km {text!r}: need finite A < B")
    return a * 1e3, b * 1e3


def output_file(text: str | None, option: str = "--out") -> Path | None:
    """A file to write in an existing folder (None when not given)."""
    if not text:
        return None
    out = Path(text)
    if out.is_dir() or not out.parent.is_dir():
        raise UsageError(f"{option} {text}: not a file in an existing folder")
    return out


def output_folder(text: str | None, option: str) -> Path | None:
    """A folder to write into: absent (made later) or an existing folder (None when not given)."""
    if not text:
        return None
    out = Path(text)
    if out.exists() and not out.is_dir():
        raise UsageError(f"{option} {text}: exists and is not a folder")
    return out


def load_aircraft(name: str) -> AircraftModel:
    """The stored model of `name`; missing tables are one line naming `cruise-dash identify`."""
    try:
        return tables.load_model(name)
    except FileNotFoundError as e:
        raise UsageError(f"{name}: {e}") from None
