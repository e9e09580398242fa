"""The fault suite (issue 15): every bad input one line on stderr and exit 2, Ctrl-C exit 130,
nothing left under the final output names, and no flight of a refused profile.

Table-driven: each case is (id, argv or profile corruption, text the one line must contain).
Profile faults corrupt a valid steady profile made once per session (a steady plan is cheap).
Everything runs in-process through `sim_validation.cli.main` except the Ctrl-C case.
"""
from __future__ import annotations

import copy
import errno
import functools
import importlib
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time

import psutil
import pytest
from conftest import ROOT, TERMINAL_CLI
from scipy.integrate import quad

import sim_validation.cli.plan as cli_plan
from planner.profile_check import check_against
from planner.profiles.profile import Profile
from sim_validation.cli import main

G0 = 9.80665   # m/s^2, standard gravity (docs/design.md §3)


@functools.lru_cache(maxsize=1)
def f4pm():
    """The stored F4PM model (loaded once per worker)."""
    from aircraft.tables import load_model

    return load_model("F4PM")


def one_error_line(capfd) -> str:
    """stderr holds exactly one line, "error: ..."; that line."""
    out, err = capfd.readouterr()
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, f"stderr is not one line: {err!r}"
    assert lines[0].startswith("error: "), lines[0]
    assert out == "", f"stdout not empty: {out!r}"
    return lines[0]


def leftovers(folder) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


# -- plan ---------------------------------------------------------------------------------------
# the one message of an unknown aircraft name, in every command (issue 35)
UNKNOWN_AIRCRAFT = ("--aircraft {0}: unknown aircraft '{0}' (did you mean f16?); allowed: a JSBSim aircraft "
                    "(`cruise-dash aircraft list`) or a folder path holding NAME/NAME.xml")
PLAN_CASES = [
    ("theta-negative", ["--theta", "-1"], ">= 0"),
    ("theta-negative-unit", ["--theta", "-1.6kg/s"], ">= 0"),
    ("theta-word", ["--theta", "fast"], "not understood"),
    ("theta-unit", ["--theta", "1.6lb/s"], "unknown unit"),
    ("theta-nan", ["--theta", "nan"], "allowed: a number >= 0"),
    ("theta-inf", ["--theta", "inf"], "allowed: a number >= 0"),
    ("range-one-number", ["--theta", "0", "--energy-range-km", "6"], "two numbers"),
    ("range-reversed", ["--theta", "0", "--energy-range-km", "17,6"], "A < B"),
    ("range-words", ["--theta", "0", "--energy-range-km", "a,b"], "two numbers"),
    ("range-inf", ["--theta", "0", "--energy-range-km", "6,inf"], "finite"),
    ("range-outside-model", ["--theta", "0", "--energy-range-km", "1,100"], "outside the F4PM model"),
    ("n-energies-small", ["--theta", "0", "--n-energies", "2"], "from 3 to 1001"),
    ("n-energies-huge", ["--theta", "0", "--n-energies", "20000"], "from 3 to 1001"),
    ("n-energies-word", ["--theta", "0", "--n-energies", "many"], "invalid int"),
    ("workers-zero", ["--theta", "0", "--workers", "0"], "--workers 0: must be an integer from 1 to 64"),
    ("steady-range-inf", ["--theta", "0", "--profile", "steady", "--steady-range-km", "inf", "--out", "{out}"],
     "finite"),
    ("steady-range-1e300", ["--theta", "0", "--profile", "steady", "--steady-range-km", "1e300",
                            "--out", "{out}"], "<= 5000"),
    ("steady-range-zero", ["--theta", "0", "--profile", "steady", "--steady-range-km", "0", "--out", "{out}"],
     "> 0"),
    ("steady-range-negative", ["--theta", "0", "--profile", "steady", "--steady-range-km", "-5",
                               "--out", "{out}"], "> 0"),
    ("steady-range-without-profile", ["--theta", "0", "--steady-range-km", "60"], "only with --profile steady"),
    ("wavelength-inf", ["--theta", "0", "--methods", "averaging", "--wavelength-km", "inf"], "finite"),
    ("wavelength-zero", ["--theta", "0", "--methods", "averaging", "--wavelength-km", "0"], "> 0"),
    ("wavelength-without-averaging", ["--theta", "0", "--methods", "none", "--wavelength-km", "40"],
     "includes averaging"),
    ("cycles-zero", ["--theta", "0", "--profile", "averaging", "--cycles", "0", "--out", "{out}"],
     "from 1 to 50"),
    ("cycles-huge", ["--theta", "0", "--profile", "averaging", "--cycles", "1000", "--out", "{out}"],
     "from 1 to 50"),
    ("cycles-without-profile", ["--theta", "0", "--cycles", "3"], "only with --profile averaging"),
    ("methods-unknown", ["--theta", "0", "--methods", "magic"],
     "allowed: relaxation, averaging, periodic (comma-separated), all, both, none"),
    ("methods-empty", ["--theta", "0", "--methods", ","], "empty"),
    ("E1-with-none", ["--theta", "0", "--methods", "none", "--E1-km", "8", "--dE-km", "1"], "includes relaxation"),
    ("E1-without-dE", ["--theta", "0", "--methods", "relaxation", "--E1-km", "8"], "go together"),
    ("dE-negative", ["--theta", "0", "--methods", "relaxation", "--E1-km", "8", "--dE-km", "-1"], "> 0"),
    ("averaging-energy-with-none", ["--theta", "0", "--methods", "none", "--averaging-energy-km", "10"],
     "includes averaging"),
    ("averaging-energy-outside", ["--theta", "0", "--methods", "averaging", "--averaging-energy-km", "99"],
     "outside the energy range"),
    ("hodograph-without-figures", ["--theta", "0", "--hodograph-energy-km", "10"], "only with --figures"),
    ("profile-without-out", ["--theta", "0", "--profile", "steady"], "needs --out"),
    ("profile-method-not-planned", ["--theta", "0", "--profile", "relaxation", "--methods", "none",
                                    "--out", "{out}"], "needs --methods to include"),
    ("out-empty", ["--theta", "0", "--out", ""], "empty path"),
    ("out-is-folder", ["--theta", "0", "--out", "{tmp}"], "is a folder"),
    ("out-below-file", ["--theta", "0", "--out", "{file}/plan.json"], "is a file, not a folder"),
    ("figures-below-file", ["--theta", "0", "--figures", "{file}/figs"], "is a file, not a folder"),
    ("figures-is-file", ["--theta", "0", "--figures", "{file}"], "not a folder"),
    ("aircraft-unknown", ["--theta", "0", "--aircraft", "F16"], "unknown aircraft 'F16' (did you mean f16?)"),
    ("aircraft-piston", ["--theta", "0", "--aircraft", "c172p"], "is a piston with a propeller thruster"),
    ("aircraft-not-identified", ["--theta", "0", "--aircraft", "A4"], "cruise-dash identify --aircraft A4"),
    ("aircraft-folder-missing", ["--theta", "0", "--aircraft", "{tmp}/nowhere/X"], "does not exist"),
    ("option-unknown", ["--theta", "0", "--speed", "9"], "unrecognized"),
    ("theta-missing", [], "required"),
]


def _fill(argv, tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    return [a.format(out=tmp_path / "out.json", tmp=tmp_path, file=blocker) for a in argv]


@pytest.mark.parametrize("argv,expect", [c[1:] for c in PLAN_CASES], ids=[c[0] for c in PLAN_CASES])
def test_plan_refuses(argv, expect, tmp_path, capfd):
    assert main(["plan", *_fill(argv, tmp_path)]) == 2
    assert expect in one_error_line(capfd)
    assert leftovers(tmp_path) == ["a-file"]


def _disk_full(*_args, **_kw):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


DISK_FULL_CASES = [
    ("out-json", ["--out", "{out}"], ("sim_validation.cli.plan", "write_json_atomic")),
    ("out-profile", ["--profile", "steady", "--steady-range-km", "60", "--out", "{out}"],
     ("planner.profiles.profile", "write_atomic")),
    ("figures", ["--figures", "{tmp}/figs"], ("planner.plots.figures", "write_figures")),
]


@pytest.mark.slow
@pytest.mark.parametrize("argv,target", [c[1:] for c in DISK_FULL_CASES], ids=[c[0] for c in DISK_FULL_CASES])
def test_plan_disk_full_is_one_line(argv, target, tmp_path, capfd, monkeypatch):
    """A disk that fills while the plan is written is found only then, after the plan's progress
    lines: the error is one line after them, nothing else on stderr."""
    monkeypatch.setattr(importlib.import_module(target[0]), target[1], _disk_full)
    assert main(["plan", "--theta", "0", "--methods", "none", "--n-energies", "11", *_fill(argv, tmp_path)]) == 2
    out, err = capfd.readouterr()
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert out == "" and all(ln.startswith("plan F4PM") for ln in lines[:-1]), err
    assert lines[-1].startswith("error: ") and "No space left on device" in lines[-1], err
    assert not (tmp_path / "out.json").exists()
    assert list((tmp_path / "figs").glob("*.png")) == [] if (tmp_path / "figs").exists() else True


# -- identify and validate: refused before any JSBSim or pipeline work ----------------------------
IDENTIFY_CASES = [
    ("points-few", ["--check", "--points", "5"], "from 25 to 2000"),
    ("points-many", ["--check", "--points", "100000"], "from 25 to 2000"),
    ("points-without-check", ["--points", "30"], "only with --check"),
    ("aircraft-unknown", ["--aircraft", "F16"], "unknown aircraft 'F16'"),
    ("aircraft-turboprop", ["--aircraft", "C130"], "with a propeller thruster; allowed: FGTurbine"),
    ("points-word", ["--check", "--points", "x"], "invalid int"),
]


@pytest.mark.parametrize("argv,expect", [c[1:] for c in IDENTIFY_CASES], ids=[c[0] for c in IDENTIFY_CASES])
def test_identify_refuses(argv, expect, capfd):
    assert main(["identify", *argv]) == 2
    assert expect in one_error_line(capfd)


VALIDATE_CASES = [
    ("out-is-file", ["--out", "{file}"], "not a folder"),
    ("out-below-file", ["--out", "{file}/run"], "is a file, not a folder"),
    ("out-empty", ["--out", ""], "empty path"),
    ("workers-zero", ["--workers", "0"], ">= 1"),
    ("aircraft-unknown", ["--aircraft", "F16"], UNKNOWN_AIRCRAFT.format("F16")),
    ("theta-negative-unit", ["--theta", "-1.6kg/s"], ">= 0"),
]


@pytest.mark.parametrize("argv,expect", [c[1:] for c in VALIDATE_CASES], ids=[c[0] for c in VALIDATE_CASES])
def test_validate_refuses_before_work(argv, expect, tmp_path, capfd, monkeypatch):
    import sim_validation.cli.validate as cli_validate

    monkeypatch.setattr(cli_validate, "run_pipeline", lambda *a, **k: pytest.fail("pipeline started"))
    assert main(["validate", *_fill(argv, tmp_path)]) == 2
    assert expect in one_error_line(capfd)
    assert leftovers(tmp_path) == ["a-file"]


# -- simulate: refused profiles, never flown ------------------------------------------------------
@pytest.fixture(scope="session")
def steady_doc(tmp_path_factory) -> dict:
    """A valid quick steady profile of F4PM (60 km), as its JSON dict; beside it (key "plan", popped
    by `plan_doc`) the whole plan it was made from, as `plan --out` writes it: one plan, planned once
    through a plan cache of its own (the suite's is off)."""
    folder = tmp_path_factory.mktemp("profile")
    cache = os.environ.get("CRUISE_DASH_CACHE")
    os.environ["CRUISE_DASH_CACHE"] = str(folder / "cache")
    try:
        assert main(["plan", "--theta", "0", "--methods", "none", "--out", str(folder / "plan.json")]) == 0
        assert main(["plan", "--theta", "0", "--profile", "steady", "--methods", "none", "--steady-range-km", "60",
                     "--out", str(folder / "steady.json")]) == 0
    finally:
        os.environ["CRUISE_DASH_CACHE"] = cache if cache is not None else "off"
    _PLANS["F4PM theta 0"] = json.loads((folder / "plan.json").read_text())
    return json.loads((folder / "steady.json").read_text())


_PLANS: dict[str, dict] = {}   # plans the session fixtures made, by what they are


def _seg(d):
    return d["segments"][0]


def _level(d) -> tuple[float, float, float]:
    """(altitude m, speed m/s, specific energy m) of the steady hold in the model's atmosphere."""
    s = _seg(d)
    v = s["mach"] * float(f4pm().sound_speed_m_s(s["altitude_m"]))
    return s["altitude_m"], v, s["altitude_m"] + v * v / (2 * G0)


def _recost(d) -> None:
    """The top-level predicted cost made the segments' sum again (after a change of theta or of a
    segment's predictions): only the change itself can then refuse the profile."""
    segs = [s["predicted"] for s in d["segments"]]
    cost = sum(p["fuel_N"] + d["theta_N_per_s"] * p["time_s"] for p in segs) / sum(p["range_m"] for p in segs)
    d["predicted_finite_cost_N_per_m" if d.get("predicted_finite_cost_N_per_m") else "predicted_cost_N_per_m"] = cost


def _as_track(d, h=None, speed_table=False, load_factor=False):
    """The steady hold as one level "track" segment (a valid profile): at its frozen energy, or
    with a constant speed table; optionally with a load-factor table (n = 1 keeps gamma 0)."""
    s = _seg(d)
    h0, v, e = _level(d)
    r = s["end"]["range_m"]
    s.update(law="track", range_table_m=[0.0, r / 2, r], altitude_track_m=[h or h0] * 3,
             gamma_track_rad=[0.0] * 3, thrust_fraction_track=[s["thrust_fraction"]] * 3,
             energy_m=None if speed_table else e, speed_track_m_s=[v] * 3 if speed_table else [],
             load_factor_track=[1.0] * 3 if load_factor else [], altitude_m=None, mach=None, thrust_fraction=None)


def _command_law_by_quadrature(h, e_lo, e_hi, tau) -> dict:
    """Range (m), time (s) and fuel (N) of level flight at altitude h (m) and thrust fraction tau
    while the energy rises from e_lo to e_hi (m): dR/dE = W / (T cos(alpha) - D), dt = dR / V,
    dfuel = F dt, by adaptive quadrature (an integration independent of the check's trapezoids)."""
    model = f4pm()

    def rate(e, what):
        v = math.sqrt(2 * G0 * (e - h))
        mach = v / float(model.sound_speed_m_s(h))
        _, _, excess, _ = model.forces(h, mach, tau, 1.0)
        dr = float(model.weight_N) / float(excess)
        return {"range_m": dr, "time_s": dr / v,
                "fuel_N": dr * float(model.fuel_flow_N_per_s(h, mach, tau)) / v}[what]

    return {k: quad(rate, e_lo, e_hi, args=(k,), epsrel=1e-10)[0] for k in ("range_m", "time_s", "fuel_N")}


def _as_command(d, h=None):
    """The steady hold as a "command" segment at full thrust, its energy rising 200 m along a flat
    table from the hold's energy, its predictions those of that law (a valid profile)."""
    s = _seg(d)
    h0, _, e = _level(d)
    s.update(law="command", end={"type": "energy", "range_m": None, "energy_m": e + 200.0, "direction": 1},
             energy_table_m=[e, e + 200.0], altitude_table_m=[h or h0] * 2, thrust_fraction=1.0,
             altitude_m=None, mach=None, predicted=_command_law_by_quadrature(h0, e, e + 200.0, 1.0))
    _recost(d)


def _set(path, value):
    def f(d):
        *head, last = path
        for k in head:
            d = d[k]
        d[last] = value
    return f


def _scale(path, factor):
    def f(d):
        *head, last = path
        for k in head:
            d = d[k]
        d[last] = [v * factor for v in d[last]] if isinstance(d[last], list) else d[last] * factor
    return f


def _both(*fs):
    def f(d):
        for g in fs:
            g(d)
    return f


def _all_predictions(v):
    return lambda d: _seg(d)["predicted"].update(fuel_N=v, time_s=v, range_m=v)


def _fuel(value=None, factor=None, shape=None):
    """Segment 0's predicted fuel set (or scaled), the top-level cost kept consistent with it:
    only the fuel against the model can refuse it."""
    def f(d):
        if shape:
            shape(d)
        p = _seg(d)["predicted"]
        p["fuel_N"] = value if value is not None else p["fuel_N"] * factor
        d["predicted_cost_N_per_m"] = (p["fuel_N"] + d["theta_N_per_s"] * p["time_s"]) / p["range_m"]
    return f


def _as_relaxation(zeroth_factor=1.0, notes=True):
    """The steady profile dressed as a relaxation one: its finite-transient cost the segments' sum,
    a cycle of +-100 m around its energy in the notes (within the continuity tolerance of the hold's
    energy, so the notes are the cycle's energies), its zeroth-order cost `zeroth_factor` x the
    finite one (1: a plausible cycle, which the check accepts)."""
    def f(d):
        _, _, e = _level(d)
        d["method"] = "relaxation"
        d["predicted_finite_cost_N_per_m"] = d["predicted_cost_N_per_m"]
        d["predicted_cost_N_per_m"] *= zeroth_factor
        if notes:
            d["notes"].update(E1_m=e - 100.0, E2_m=e + 100.0, dE_m=200.0)
    return f


SEG = ("segments", 0)
PROFILE_CASES = [
    # class: inconsistent predictions
    ("cost-disagrees", _scale(("predicted_cost_N_per_m",), 4.21), "disagrees with its segments"),
    ("cost-nan", _set(("predicted_cost_N_per_m",), math.nan), "disagrees with its segments"),
    ("predictions-1N", _all_predictions(1.0), "mean speed"),
    ("predictions-zero", _all_predictions(0.0), "must be > 0"),
    ("time-zero", _set((*SEG, "predicted", "time_s"), 0.0), "must be > 0"),
    ("time-tiny", _set((*SEG, "predicted", "time_s"), 1.0), "mean speed"),
    ("fuel-negative", _set((*SEG, "predicted", "fuel_N"), -5.0), "finite and >= 0"),
    ("fuel-nan", _set((*SEG, "predicted", "fuel_N"), math.nan), "finite and >= 0"),
    ("range-1e12", _both(_set((*SEG, "predicted", "range_m"), 1e12), _set((*SEG, "end", "range_m"), 1e12)),
     "10000000 m"),
    # class: fuel the model cannot burn (top-level cost kept consistent)
    ("hold-fuel-1N", _fuel(1.0), "predicted fuel_N 1 N disagrees with its hold law"),
    ("hold-fuel-x1.05", _fuel(factor=1.05), "within 2.0%"),
    ("hold-fuel-x0.9", _fuel(factor=0.9), "fuel level-flight fuel flow x time"),
    ("command-fuel-1N", _fuel(1.0, shape=_as_command), "predicted fuel_N 1 N disagrees with its command law"),
    ("command-fuel-half", _fuel(factor=0.5, shape=_as_command), "within 10.0%"),
    ("command-fuel-x2", _fuel(factor=2.0, shape=_as_command), "disagrees with its command law"),
    ("track-fuel-1N", _fuel(1.0, shape=_as_track), "predicted fuel_N 1 N disagrees with its track law"),
    ("track-fuel-x2", _fuel(factor=2.0, shape=_as_track), "within 5.0%"),
    # class: a segment's range or time against its own law (issue 35)
    ("hold-end-range-x10", _set((*SEG, "end", "range_m"), 600e3), "end.range_m 600000 m (the range flown) differs "
     "from predicted range_m 60000 m"),
    ("hold-time-x1.5", lambda d: (_scale((*SEG, "predicted", "time_s"), 1.5)(d), _recost(d)),
     "predicted time_s"),
    ("track-end-range-x10", lambda d: (_as_track(d), _set((*SEG, "end", "range_m"), 600e3)(d)), "end.range_m"),
    ("track-table-x10", lambda d: (_as_track(d), _scale((*SEG, "range_table_m"), 10.0)(d)), "range_table_m"),
    ("command-range-x1.3", lambda d: (_as_command(d), _scale((*SEG, "predicted", "range_m"), 1.3)(d), _recost(d)),
     "predicted range_m"),
    ("command-tau-cannot-climb", lambda d: (_as_command(d), _set((*SEG, "thrust_fraction"), 0.0)(d)),
     "the energy cannot rise"),
    ("track-gamma-not-dh", lambda d: (_as_track(d), _set((*SEG, "gamma_track_rad"), [0.05] * 3)(d)),
     "altitude_track_m and gamma_track_rad disagree"),
    ("track-load-factor-x2", lambda d: (_as_track(d, load_factor=True), _set((*SEG, "load_factor_track"),
                                                                           [2.0] * 3)(d)),
     "load_factor_track and gamma_track_rad disagree"),
    # class: thrust fractions on every law (issue 35: a hold's 0.254 typed 2.54 flew ok)
    ("hold-tau-2.54", _set((*SEG, "thrust_fraction"), 2.54), "thrust_fraction 2.54 leaves [0, 1]"),
    ("hold-tau-0.0254", _set((*SEG, "thrust_fraction"), 0.0254), "differs from level flight's"),
    ("command-tau-1.5", lambda d: (_as_command(d), _set((*SEG, "thrust_fraction"), 1.5)(d)),
     "thrust_fraction in [0, 1]"),
    ("track-tau-1.5", lambda d: (_as_track(d), _set((*SEG, "thrust_fraction_track"), [1.5] * 3)(d)),
     "thrust_fraction_track leaves [0, 1]"),
    # class: relaxation zeroth-order cost outside its physical bounds
    ("zeroth-below-chattering", _as_relaxation(0.5), "below the chattering bound"),
    ("zeroth-zero", _as_relaxation(0.0), "below the chattering bound"),
    ("zeroth-over-1.5x-finite", _as_relaxation(2.0), "over 1.5 x its finite-transient cost"),
    ("zeroth-nan", _as_relaxation(math.nan), "below the chattering bound"),
    ("relaxation-notes-no-cycle", _as_relaxation(1.0, notes=False), "need numbers E1_m < E2_m"),
    # class: foreign aircraft, tables or weight
    ("weight-differs", _scale(("weight_N",), 1.1), "differs from the F4PM weight"),
    ("flown-as-F4N", _set(("aircraft",), "F4N"), "tables_sha256"),
    ("aircraft-unknown", _set(("aircraft",), "F16"), "unknown"),
    ("hash-missing", lambda d: d.pop("tables_sha256"), "no tables_sha256"),
    ("hash-wrong", _set(("tables_sha256",), "0" * 64), "differs from the F4PM tables"),
    # class: outside the envelope
    ("hold-mach-4", _set((*SEG, "mach"), 4.0), "leaves the F4PM tables"),
    ("hold-100m", _both(_set((*SEG, "altitude_m"), 100.0), _set(("initial_altitude_m",), 100.0)), "300 to"),
    ("hold-30km", _both(_set((*SEG, "altitude_m"), 30000.0), _set(("initial_altitude_m",), 30000.0)),
     "envelope"),
    ("track-minus-500m", lambda d: _as_track(d, h=-500.0), "envelope"),
    ("track-30km", lambda d: _as_track(d, h=30000.0), "envelope"),
    ("command-minus-500m", lambda d: _as_command(d, h=-500.0), "envelope"),
    ("command-30km", lambda d: _as_command(d, h=30000.0), "envelope"),
    ("command-end-outside-table", lambda d: (_as_command(d), _set((*SEG, "end", "energy_m"), 1e5)(d)),
     "outside its command table"),
    # class: discontinuous
    ("hold-after-8.9km-start", _both(_set((*SEG, "altitude_m"), 4000.0)), "starts at h 4000 m"),
    ("initial-altitude-elsewhere", _scale(("initial_altitude_m",), 0.5), "initial state"),
    ("initial-mach-elsewhere", _scale(("initial_mach",), 0.7), "not at the profile's initial state"),
    # class: malformed file
    ("segments-string", _set(("segments",), "x"), "segments must be a non-empty list"),
    ("segments-empty", _set(("segments",), []), "segments must be a non-empty list"),
    ("segments-number", _set(("segments",), [1]), "must be an object"),
    ("notes-null", _set(("notes",), None), "notes must be an object"),
    ("settling-word", _set(("notes", "settling_range_m"), "far"), "settling_range_m must be a number"),
    ("settling-huge", _set(("notes", "settling_range_m"), 1e300), "settling_range_m must be a number"),
    ("law-unknown", _set((*SEG, "law"), "fly"), "guidance law"),
    ("end-unknown", _set((*SEG, "end", "type"), "time"), "end type"),
    ("cycles-zero", _set(("cycles_default",), 0), "cycles_default"),
    ("theta-negative", _set(("theta_N_per_s",), -1.0), "finite and >= 0"),
    ("mach-zero", _set(("initial_mach",), 0.0), "finite and > 0"),
    ("method-number", _set(("method",), 5), "method must be a string"),
    ("format-wrong", _set(("format",), "other/2"), "not a cruise-dash profile"),
    ("field-unknown", _set(("colour",), "red"), "malformed"),
    ("end-missing", lambda d: _seg(d).pop("end"), "must be an object"),
    # a field of the wrong type names the field and the file (issue 35: "hold needs altitude_m > 0")
    ("altitude-string", _set((*SEG, "altitude_m"), "8921"), "bad.json: segment 0 (steady): altitude_m must be a "
     "number (m), got '8921'"),
    ("label-number", _set((*SEG, "label"), 3), "label must be a string"),
    ("cycles-float", _set(("cycles_default",), 1.0), "cycles_default must be an integer"),
    ("finite-cost-word", _set(("predicted_finite_cost_N_per_m",), "low"), "predicted_finite_cost_N_per_m must be"),
    # data of another law: refused, never silently ignored
    ("hold-with-command-table", _set((*SEG, "energy_table_m"), [1e4, 1.1e4]), "energy_table_m is not data of the "
     "hold law"),
    ("track-with-hold-mach", lambda d: (_as_track(d), _set((*SEG, "mach"), 0.8)(d)), "mach is not data of the "
     "track law"),
    ("track-energy-and-speeds", lambda d: (_as_track(d, speed_table=True), _set((*SEG, "energy_m"), 1e4)(d)),
     "exactly one of energy_m"),
    ("range-end-with-energy", _set((*SEG, "end", "energy_m"), 1e4), "a range end has no energy_m"),
    ("relaxation-notes-elsewhere", lambda d: (_as_relaxation()(d), d["notes"].update(E1_m=1e4, E2_m=1.2e4)),
     "are not its cycle's energies"),
    ("relaxation-dE-wrong", lambda d: (_as_relaxation()(d), d["notes"].update(dE_m=2000.0)), "dE_m"),
]


@pytest.fixture
def no_flight(monkeypatch):
    """Any flight attempted fails the test."""
    import sim_validation.flight.jsbsim_runner as jr
    import sim_validation.flight.pointmass_runner as pr

    monkeypatch.setattr(jr, "fly_jsbsim", lambda *a, **k: pytest.fail("a refused profile was flown"))
    monkeypatch.setattr(pr, "fly_pointmass", lambda *a, **k: pytest.fail("a refused profile was flown"))


def _simulate(path, capfd, *extra) -> str:
    assert main(["simulate", str(path), "--sim", "pointmass", *extra]) == 2
    return one_error_line(capfd)


@pytest.mark.parametrize("corrupt,expect", [c[1:] for c in PROFILE_CASES], ids=[c[0] for c in PROFILE_CASES])
def test_simulate_refuses_profile(corrupt, expect, steady_doc, tmp_path, capfd, no_flight):
    d = copy.deepcopy(steady_doc)
    corrupt(d)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(d))
    assert expect in _simulate(path, capfd)


FILE_CASES = [
    ("missing", lambda p: None, "does not exist"),
    ("directory", lambda p: p.mkdir(), "is a directory"),
    ("not-json", lambda p: p.write_text("{segments"), "not valid JSON"),
    ("not-utf8", lambda p: p.write_bytes(b"\xff\xfe\x00{"), "not UTF-8"),
    ("nested-deep", lambda p: p.write_text("[" * 200000 + "]" * 200000), "nested too deeply"),
    ("json-list", lambda p: p.write_text("[1, 2]"), "not a cruise-dash profile"),
]


@pytest.mark.parametrize("make,expect", [c[1:] for c in FILE_CASES], ids=[c[0] for c in FILE_CASES])
def test_simulate_refuses_file(make, expect, tmp_path, capfd, no_flight):
    path = tmp_path / "p.json"
    make(path)
    assert expect in _simulate(path, capfd)


@pytest.mark.parametrize("cycles,expect", [("0", "from 1 to 50"), ("51", "from 1 to 50"), ("x", "integer")])
def test_simulate_refuses_cycles(cycles, expect, steady_doc, tmp_path, capfd, no_flight):
    path = tmp_path / "ok.json"
    path.write_text(json.dumps(steady_doc))
    assert expect in _simulate(path, capfd, "--cycles", cycles)


@pytest.mark.parametrize("shape", [None, _as_track, lambda d: _as_track(d, speed_table=True, load_factor=True),
                                   _as_command, _as_relaxation(), _as_relaxation(0.97),
                                   _fuel(factor=1.015), _fuel(factor=1.04, shape=_as_track),
                                   _fuel(factor=1.08, shape=_as_command)],
                         ids=["steady", "track", "track-speed-table", "command", "relaxation",
                              "relaxation-zeroth-below-finite", "hold-fuel-within-2pc", "track-fuel-within-5pc",
                              "command-fuel-within-10pc"])
def test_valid_profiles_pass_the_check(shape, steady_doc):
    """The controls: the untouched profile, its track, command and relaxation forms, and fuels
    within the stated tolerances are accepted."""
    d = copy.deepcopy(steady_doc)
    if shape:
        shape(d)
    check_against(Profile.from_dict(d), f4pm())


def test_a_planned_profiles_refusal_is_checked_once_and_flown_nowhere(steady_doc, tmp_path, monkeypatch, no_flight):
    """The planner checks each profile it makes (`flyable.refusal`, what `check_against` says),
    and a saved profile is checked when it becomes a flight's (`saved_planned_profile`); `fly_one`
    then refuses a refused one on that line and checks nothing itself."""
    import sim_validation.runs.pipeline as pl
    from aircraft.tables import load_model
    from planner.flyable import refusal

    model = load_model("F4PM")
    assert refusal(Profile.from_dict(steady_doc), model) is None
    d = copy.deepcopy(steady_doc)
    d["tables_sha256"] = None
    why = refusal(Profile.from_dict(d), model)
    assert why is not None and "no tables_sha256" in why
    pp = pl.saved_planned_profile(model, "steady", "tampered", 0.0, Profile.from_dict(d), 1)
    assert (pp.refusal, pp.energy_cost) == (why, None)     # refused: no k computed for it
    monkeypatch.setattr(pl, "refusal", lambda *a: pytest.fail("a flight checked its profile"))
    row = pl.fly_one(pl.FlightJob(pp, "pointmass", str(tmp_path / "recordings" / "x_pointmass.rrd")))
    assert (row["status"], row["failure_reason"]) == ("refused", why) and row["rrd"] is None


def test_a_flight_is_handed_k_loads_the_model_once_and_computes_no_hodograph(steady_doc, tmp_path, monkeypatch):
    """`fly_one` flies with the k its planned profile carries (computed once per plan, at the
    planned mean energy): the flight loads its model once and never evaluates a hodograph."""
    import planner.flight_brief as fb
    import planner.methods.hodograph as hg
    import sim_validation.runs.pipeline as pl
    from aircraft.tables import load_model

    model = load_model("F4PM")
    prof = Profile.from_dict(steady_doc)
    pp = pl.saved_planned_profile(model, "steady", "handed", 0.0, prof, 1)
    # a hold's planned mean energy is its energy in the model's atmosphere
    seg = prof.segments[0]
    v = seg.mach * float(model.sound_speed_m_s(seg.altitude_m))
    assert pp.energy_cost.energy_m == pytest.approx(seg.altitude_m + v * v / (2 * G0), rel=1e-12)
    assert pp.refusal is None and pp.energy_cost.energy_cost_N_per_m > 0
    loads = []
    monkeypatch.setattr(pl, "load_model", lambda name: loads.append(name) or model)
    for mod in (hg, fb):
        monkeypatch.setattr(mod, "chattering_points", lambda *a, **k: pytest.fail("a flight computed a hodograph"))
    monkeypatch.setattr(hg, "hodographs", lambda *a, **k: pytest.fail("a flight computed a hodograph"))
    row = pl.fly_one(pl.FlightJob(pp, "pointmass", str(tmp_path / "recordings" / "x_pointmass.rrd")))
    assert row["status"] == "ok", row.get("status_reason")
    assert loads == ["F4PM"]
    assert (row["energy_cost_N_per_m"], row["energy_cost_energy_m"]) == (pp.energy_cost.energy_cost_N_per_m,
                                                                         pp.energy_cost.energy_m)


# -- JSBSim prints and Ctrl-C -------------------------------------------------------------------
def test_failed_trim_prints_nothing_on_stdout(capfd):
    from aircraft.session import Session

    s = Session("F4PM")
    s.set_ic(1000.0, 1.8)    # supersonic at 1 km: no trim (JSBSim says "Sorry, udot ...")
    with pytest.raises(RuntimeError):
        s.trim()
    out, err = capfd.readouterr()
    assert out == ""
    assert "trimmable" in err


@pytest.mark.slow
def test_ctrl_c_inside_ipopt_exits_130_quickly(tmp_path):
    out = tmp_path / "plan.json"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    p = subprocess.Popen([*TERMINAL_CLI, "plan", "--theta", "0", "--quick",
                          "--methods", "relaxation", "--workers", "2", "--out", str(out)], cwd=ROOT, env=env,
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    # wait for the plan's own word that the transients' IPOPT solves have started (a fixed sleep
    # was too short on a loaded machine: the signal then landed in the imports)
    started = threading.Event()

    def drain() -> None:
        for line in p.stderr:                # progress lines end in "\r": universal newlines
            if "relaxation transients" in line:
                started.set()

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    assert started.wait(120.0), "the plan never reached its transients"
    deadline = time.monotonic() + 60.0
    while not (forked := psutil.Process(p.pid).children(recursive=True)) and time.monotonic() < deadline:
        time.sleep(0.1)      # the transients' second process, forked once their NLPs are built
    assert forked, "the plan never forked its second planning process"
    time.sleep(0.5)          # inside the solves
    assert p.poll() is None, "the plan ended before it could be interrupted"
    t0 = time.monotonic()
    p.send_signal(signal.SIGINT)   # as a terminal does it: to the child too (same process group)
    for q in forked:
        q.send_signal(signal.SIGINT)
    p.wait(timeout=30)
    reader.join(timeout=5.0)
    assert p.returncode == 130
    assert time.monotonic() - t0 < 3.0
    assert psutil.wait_procs(forked, timeout=3.0)[1] == [], "a forked planning process outlived the plan"
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_cli_plan_module_is_the_patched_one():
    # the disk-full cases patch names looked up in these modules at call time (`plan_figures`
    # imports write_figures from planner.plots.figures when it draws)
    assert hasattr(cli_plan, "write_json_atomic") and hasattr(importlib.import_module("planner.plots.figures"),
                                                              "write_figures")


# -- simulate --out and a failed flight's reason ----------------------------------------------------
SIMULATE_OUT_CASES = [
    ("out-empty", "", "empty path"),
    ("out-is-folder", "{tmp}", "is a folder"),
    ("out-below-file", "{file}/r.json", "is a file, not a folder"),
]


@pytest.mark.parametrize("out,expect", [c[1:] for c in SIMULATE_OUT_CASES], ids=[c[0] for c in SIMULATE_OUT_CASES])
def test_simulate_out_checked_before_the_flight(out, expect, steady_doc, tmp_path, capfd, no_flight):
    path = tmp_path / "ok.json"
    path.write_text(json.dumps(steady_doc))
    assert expect in _simulate(path, capfd, "--out", _fill([out], tmp_path)[0])
    assert leftovers(tmp_path) == ["a-file", "ok.json"]


def test_simulate_out_is_the_json_report(steady_doc, tmp_path, capfd):
    path = tmp_path / "ok.json"
    path.write_text(json.dumps(steady_doc))
    out = tmp_path / "new" / "report.json"
    assert main(["simulate", str(path), "--sim", "pointmass", "--json", "--out", str(out)]) == 0
    printed, err = capfd.readouterr()
    assert json.loads(out.read_text()) == json.loads(printed)
    assert err == "" and leftovers(tmp_path) == ["new", "new/report.json", "ok.json"]


def test_simulate_failed_flight_reason_on_stderr(steady_doc, tmp_path, capfd, monkeypatch):
    """A failed flight: exit 1, its kind and reason one line on stderr, the table on stdout,
    the report (status failed) still written to --out."""
    import dataclasses

    import sim_validation.flight.pointmass_runner as pr

    fly = pr.fly_pointmass

    def failing(*a, **k):
        return dataclasses.replace(fly(*a, **k), status="failed", failure_kind="envelope",
                                   failure_reason="Mach 1.9 above the\ntables' 1.8")
    monkeypatch.setattr(pr, "fly_pointmass", failing)
    path = tmp_path / "ok.json"
    path.write_text(json.dumps(steady_doc))
    out = tmp_path / "r.json"
    assert main(["simulate", str(path), "--sim", "pointmass", "--out", str(out)]) == 1
    printed, err = capfd.readouterr()
    assert err.splitlines() == ["flight failed: envelope: Mach 1.9 above the tables' 1.8"]
    assert printed.startswith("F4PM steady on pointmass: failed")
    assert json.loads(out.read_text())["status"] == "failed"


# -- validate: an unfinished run folder says so ----------------------------------------------------
def test_validate_interrupted_leaves_the_incomplete_marker(tmp_path, capfd, monkeypatch):
    """Ctrl-C while flying (the pipeline stubbed): exit 130, `interrupted: <out> is incomplete`,
    and <out>/INCOMPLETE (one line: when started, what was asked) written before any work."""
    import sim_validation.cli.validate as cli_validate

    out = tmp_path / "run"

    def interrupted(*a, **k):
        assert (out / "INCOMPLETE").is_file(), "marker not written before the work"
        raise KeyboardInterrupt
    monkeypatch.setattr(cli_validate, "run_pipeline", interrupted)
    assert main(["validate", "--quick", "--theta", "0", "--out", str(out)]) == 130
    _, err = capfd.readouterr()
    assert err.splitlines() == [f"interrupted: {out} is incomplete (marked by {out / 'INCOMPLETE'})"]
    lines = (out / "INCOMPLETE").read_text().splitlines()
    assert len(lines) == 1 and "started" in lines[0] and "theta_N_per_s [0.0]" in lines[0]
    assert leftovers(tmp_path) == ["run", "run/INCOMPLETE"]


def test_completed_validation_removes_the_marker(tmp_path, monkeypatch):
    """write_validation removes INCOMPLETE only after report.json (its writers stubbed: no flights)."""
    import sim_validation.report.report as report

    seen = []
    monkeypatch.setattr(report, "build_report", lambda result, inputs: {"runs": []})
    monkeypatch.setattr(report, "write_plan_recording", lambda path, plans: None)
    monkeypatch.setattr(report, "write_report", lambda out, rep: seen.append(
        ((out / "INCOMPLETE").exists(), (out / "report.json").write_text("{}"))))
    report.mark_incomplete(tmp_path, "now", "validate theta 0")
    report.write_validation(tmp_path, {"plans": [], "figures": False}, {})
    assert seen == [(True, 2)]        # the marker was there while report.json was written
    assert leftovers(tmp_path) == ["report.json"]
    report.clear_incomplete(tmp_path)  # absent is fine


# -- progress on long work: the averaging wavelength sweep ---------------------------------------
@pytest.mark.slow
def test_averaging_sweep_reports_progress(monkeypatch):
    """plan_averaging calls progress(done, total) before the sweep and after each wavelength
    (the solves stubbed as failed: no IPOPT); a further energy tried extends the total."""
    from types import SimpleNamespace

    from aircraft.tables import load_model
    from planner.errors import SolverError
    from planner.methods.averaging import AveragingSolver, plan_averaging

    model = load_model("F4PM")
    solver = AveragingSolver(model)
    monkeypatch.setattr(solver, "solve", lambda cp, rf, theta, last: SimpleNamespace(converged=False,
                                                                                    wavelength_m=rf))
    calls = []
    plan_averaging(model, 0.0, energy_m=6000.0, wavelengths_m=(10e3, 20e3, 40e3), solver=solver,
                   progress=lambda d, t: calls.append((d, t)))
    assert calls == [(0, 3), (1, 3), (2, 3), (3, 3)]
    calls.clear()
    with pytest.raises(SolverError, match="no solvable energy"):   # every energy fails: all tried
        plan_averaging(model, 0.0, wavelengths_m=(10e3, 20e3), solver=solver, max_energy_tries=2,
                       progress=lambda d, t: calls.append((d, t)))
    assert calls == [(0, 2), (1, 2), (2, 2), (2, 4), (3, 4), (4, 4)]


def test_progress_stages_restart_their_clock():
    """Each stage callback shows its own note and counts (a log gets a line at each stage's start
    and end)."""
    import io

    from sim_validation.runs.progress import Progress

    stream = io.StringIO()
    bar = Progress("plan F4PM", stream=stream)
    relax, avg = bar.stage("relaxation transients"), bar.stage("averaging wavelengths")
    for d in range(1, 4):
        relax(d, 3)
    for d in range(0, 3):
        avg(d, 2)
    lines = stream.getvalue().splitlines()
    assert [ln.split("] ")[1].split()[0] for ln in lines] == ["1/3", "3/3", "0/2", "2/2"]
    assert lines[0].endswith("relaxation transients") and lines[-1].endswith("averaging wavelengths")


def test_the_process_beside_the_relaxation_says_when_it_goes_on_to_the_periodic_starts():
    """The averaging count of the process beside the relaxation is relayed as it is; once it is
    complete, one stage line says the process is at the periodic method's starts (they report no
    count of their own), not a count that sits at 8/8."""
    from planner.plan import PlanProgress, _then_periodic_starts

    seen = []
    progress = PlanProgress(averaging=lambda d, t: seen.append((d, t)), stage=lambda name: seen.append(name))
    update = _then_periodic_starts(progress)
    for d in (0, 3, 8, 8):
        update(d, 8)
    assert seen == [(0, 8), (3, 8), (8, 8), "periodic optimum: starts and polish (beside)", (8, 8)]


# -- issue 35: nothing lost, nothing run twice into one folder, names in any case -----------------
@pytest.mark.parametrize("spelling", ["{p}", "{tmp}/./p.json", "{link}"], ids=["same", "dot", "symlink"])
def test_simulate_out_onto_its_own_profile_is_refused(spelling, steady_doc, tmp_path, capfd, no_flight):
    """`simulate p.json --out p.json` wrote the report over the profile (exit 0): refused, the
    profile untouched, nothing else written."""
    path = tmp_path / "p.json"
    text = json.dumps(steady_doc)
    path.write_text(text)
    (tmp_path / "link.json").symlink_to(path)
    out = spelling.format(p=path, tmp=tmp_path, link=tmp_path / "link.json")
    assert main(["simulate", str(path), "--sim", "pointmass", "--out", out]) == 2
    assert one_error_line(capfd) == (f"error: --out {out}: is the profile being flown, which the output would "
                                     "overwrite; allowed: another path")
    assert path.read_text() == text and leftovers(tmp_path) == ["link.json", "p.json"]


@pytest.fixture(scope="session")
def plan_doc(steady_doc) -> dict:
    """The whole plan's JSON (`plan --out`) the steady profile was made from."""
    return _PLANS["F4PM theta 0"]


def test_a_plan_given_to_simulate_is_named_a_plan(plan_doc, tmp_path, capfd, no_flight):
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(plan_doc))
    assert _simulate(path, capfd) == (f"error: profile {path}: this is a plan (the JSON of `cruise-dash plan --out`), "
                                      "not a profile; write a profile with `cruise-dash plan --profile METHOD --out "
                                      "FILE`")


# every command that takes --aircraft, as far as its aircraft is read (each refuses or parses before work)
AIRCRAFT_COMMANDS = {"identify": ["identify"], "plan": ["plan", "--theta", "0"], "validate": ["validate"],
                     "sweep-theta": ["sweep", "theta", "--theta", "0"],
                     "sweep-monte-carlo": ["sweep", "monte-carlo", "--samples", "1", "--seed", "1"]}


@pytest.mark.parametrize("cmd", AIRCRAFT_COMMANDS)
def test_aircraft_names_in_any_case_and_one_message(cmd, capfd):
    """`--aircraft f4pm` was refused in three wordings: every command takes a registry name in any
    case (all too, for validate) and refuses an unknown one with the same line (the catalog's,
    which names the nearest JSBSim aircraft)."""
    from sim_validation.cli import build_parser

    argv = AIRCRAFT_COMMANDS[cmd]
    for spelled, name in (("f4pm", "F4PM"), ("F4pm", "F4PM"), ("f4n", "F4N"), ("F4N", "F4N")):
        assert build_parser().parse_args([*argv, "--aircraft", spelled]).aircraft == name
    assert main([*argv, "--aircraft", "F16"]) == 2
    assert one_error_line(capfd) == f"error: {UNKNOWN_AIRCRAFT.format('F16')}"


@pytest.mark.parametrize("argv,allowed", [(["simulate", "p.json"], "jsbsim, pointmass"),
                                          (["sweep", "theta", "--theta", "0"], "both, jsbsim, pointmass")],
                         ids=["simulate", "sweep"])
def test_simulator_names_in_any_case_and_one_message(argv, allowed, capfd):
    from sim_validation.cli import build_parser

    for spelled, name in (("PointMass", "pointmass"), ("JSBSim", "jsbsim")):
        assert build_parser().parse_args([*argv, "--sim", spelled]).sim == name
    assert main([*argv, "--sim", "wind-tunnel"]) == 2
    assert one_error_line(capfd) == f"error: --sim 'wind-tunnel': unknown simulator; allowed: {allowed} (in any case)"


HOLDER = """
import sys, time
from pathlib import Path
from sim_validation.runs.folder_lock import folder_lock
with folder_lock(Path(sys.argv[1]), "validate theta_N_per_s [15.69] (the first run)"):
    print("held", flush=True)
    time.sleep(120)
"""


@pytest.fixture
def held_folder(tmp_path):
    """A folder whose lock another process holds (as a running validate would): (folder, process)."""
    out = tmp_path / "run"
    out.mkdir()
    p = subprocess.Popen([sys.executable, "-c", HOLDER, str(out)], env=dict(os.environ, PYTHONPATH=str(ROOT)),
                         stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "held"
    yield out, p
    p.kill()
    p.wait(10)


@pytest.mark.parametrize("argv", [["validate", "--quick", "--theta", "0"],
                                  ["sweep", "monte-carlo", "--samples", "2", "--seed", "1", "--methods", "steady"]],
                         ids=["validate", "sweep"])
def test_a_second_run_into_a_busy_folder_is_refused(argv, held_folder, capfd, monkeypatch):
    """Two validate runs at once wrote one folder (theta 0 recordings beside a theta 1.6-only
    report): the second is refused with one line naming the first, and writes nothing."""
    import sim_validation.cli.validate as cli_validate

    out, holder = held_folder
    monkeypatch.setattr(cli_validate, "run_pipeline", lambda *a, **k: pytest.fail("pipeline started"))
    before = {f: f.read_bytes() for f in out.iterdir()}
    assert main([*argv, "--out", str(out)]) == 2
    line = one_error_line(capfd)
    assert line.startswith(f"error: --out {out}: is being written by another cruise-dash run (pid {holder.pid}: "
                           "validate theta_N_per_s [15.69] (the first run), started ")
    assert line.endswith("; wait for it to finish or choose another folder")
    assert {f: f.read_bytes() for f in out.iterdir()} == before   # the lock file alone, untouched


def test_a_killed_runs_lock_is_free(held_folder):
    """The kernel drops a dead holder's lock: its stale file is taken over and removed after."""
    from sim_validation.runs.folder_lock import LOCK_NAME, folder_lock

    out, holder = held_folder
    holder.kill()
    holder.wait(10)
    assert (out / LOCK_NAME).exists()
    with folder_lock(out, "the next run"):
        assert "the next run" in (out / LOCK_NAME).read_text()
    assert leftovers(out) == []


@pytest.fixture
def recorded_sweep(tmp_path, monkeypatch):
    """A Monte Carlo folder as a started sweep leaves it (its sweep.json through the CLI, one row),
    the work stubbed: (argv of that sweep, folder, stub calls)."""
    import sim_validation.cli.sweep as cli_sweep

    calls = []
    monkeypatch.setattr(cli_sweep, "_sweep", lambda *a: calls.append(a) or 0)
    out = tmp_path / "mc"
    argv = ["sweep", "monte-carlo", "--samples", "4", "--seed", "1", "--methods", "steady", "--sim", "pointmass",
            "--quick", "--out", str(out)]
    assert main(argv) == 0
    (out / "results.jsonl").write_text(json.dumps({"task_id": "F4PM/quick/theta0/plan/steady", "kind": "plan"}) + "\n")
    return argv, out, calls


RESUME_CHANGES = [
    ("seed", ["--seed", "2"]), ("samples", ["--samples", "5"]), ("sample", ["--sample", "2"]),
    ("methods", ["--methods", "steady,relaxation"]), ("aircraft", ["--aircraft", "F4N"]), ("sims", ["--sim", "both"]),
    ("theta_N_per_s", ["--theta", "1.6kg/s"]),
]


@pytest.mark.parametrize("field,change", [*RESUME_CHANGES, ("preset", None)],
                         ids=[c[0] for c in RESUME_CHANGES] + ["preset"])
def test_resume_under_other_inputs_is_refused(field, change, recorded_sweep, capfd):
    """`--resume` with another --seed appended seed-2 rows to seed-1's results: a resume whose
    inputs differ from the recorded ones is refused naming the field, nothing touched."""
    argv, out, calls = recorded_sweep
    capfd.readouterr()
    before = {f.name: f.read_bytes() for f in out.iterdir()}
    argv = [a for a in argv if a != "--quick"] if change is None else argv + change
    assert main(argv + ["--resume"]) == 2
    line = one_error_line(capfd)
    assert line.startswith(f"error: --resume: {field} ") and f"differs from the sweep in {out} ({field} " in line
    # another aircraft is other identified tables too; every other change is that field alone
    assert line.endswith(("; tables_sha256 differ too" if field == "aircraft" else "")
                         + "; allowed: the same inputs, or another --out")
    assert {f.name: f.read_bytes() for f in out.iterdir()} == before and len(calls) == 1


@pytest.mark.parametrize("fn", ["planner_version", "tables_sha256"])
def test_resume_under_another_plan_version_is_refused(fn, recorded_sweep, capfd, monkeypatch):
    import sim_validation.cli.sweep as cli_sweep

    argv, out, calls = recorded_sweep
    capfd.readouterr()
    monkeypatch.setattr(cli_sweep, fn, lambda *a: "0" * 64)
    assert main(argv + ["--resume"]) == 2
    assert one_error_line(capfd).startswith(f"error: --resume: {fn} \"000000000000...\" differs from the sweep")
    assert len(calls) == 1


def test_resume_with_the_same_inputs_runs(recorded_sweep, capfd):
    """The control: the same command with --resume passes the check (where it runs may differ)."""
    argv, out, calls = recorded_sweep
    assert main(argv + ["--resume", "--workers", "1"]) == 0 and len(calls) == 2


def test_resume_of_a_folder_without_inputs_is_refused(recorded_sweep, capfd):
    argv, out, calls = recorded_sweep
    (out / "sweep.json").unlink()
    capfd.readouterr()
    assert main(argv + ["--resume"]) == 2
    assert "has no sweep.json" in one_error_line(capfd) and len(calls) == 1


# -- the schema-derived fault suite (issue 35) -------------------------------------------------------
# Every field of the profile schema (the dataclasses of planner.profiles.profile, walked with
# dataclasses.fields, and the JSON's format tag) on every law, mutated as a person mistypes it: a
# wrong type, x10, x0.1, the slip its name's unit invites (ft for m, deg for rad, ...), a wrong
# sign, and a value in a field its law leaves empty. Each mutation must be refused before anything
# flies (a one-line ProfileError; a wrong type names the field), or be listed in HARMLESS with why
# it is still an honest profile -- and then it must pass the check, so the list cannot rot. A field
# added to the schema is mutated with the others: the suite fails until it is checked or listed.
UNIT_SLIPS = {"m": ("ft", 1 / 0.3048), "rad": ("deg", 180 / math.pi), "N": ("lbf", 1 / 4.4482216152605),
              "m/s": ("kt", 1 / 0.514444), "s": ("min", 1 / 60), "N/s": ("kg/s", 1 / G0), "N/m": ("kg/km", 1e3 / G0)}
# (field, mutation) -> why the mutated profile is still an honest one
HARMLESS = {
    ("cycles_default", "x10"): "a free choice: more measured cycles (at most 50, the CLI's bound)",
    ("notes.settling_range_m", "x10"): "a free choice: a longer settling hold before the measured pass",
    ("notes.settling_range_m", "x0.1"): "a free choice: a shorter settling hold",
    ("notes.settling_range_m", "ft for m"): "a free choice: a longer settling hold",
}


def _informational(key: str) -> bool:
    """A note no code reads (the planner's record of how it made the profile): any value is harmless."""
    from planner.profiles.profile import CYCLE_NOTES, NUMERIC_NOTES

    return key not in NUMERIC_NOTES + CYCLE_NOTES


def _mutations(name: str, v) -> list[tuple[str, object]]:
    """(what, value) of every mistyping of field `name` holding `v` (JSON values); no-ops left out."""
    from planner.profiles.profile import unit_of

    out: list[tuple[str, object]] = []
    number = isinstance(v, (int, float)) and not isinstance(v, bool)
    numbers = isinstance(v, list) and bool(v) and all(isinstance(x, (int, float)) for x in v)
    if v is None:
        out += [("wrong type", "x"), ("set", 1.0)]
    elif isinstance(v, str):
        out.append(("wrong type", 5))
    elif isinstance(v, dict):
        out.append(("wrong type", "x"))
    elif isinstance(v, list):
        out.append(("wrong type", "x"))
        if not v:
            out.append(("set", [1.0, 2.0]))
        elif numbers:
            out.append(("wrong element type", [str(v[0]), *v[1:]]))
    if number or numbers:
        scale = (lambda f: v * f) if number else (lambda f: [x * f for x in v])
        if number:
            out.append(("wrong type", str(v)))
        out += [("x10", scale(10)), ("x0.1", scale(0.1))]
        unit = unit_of(name)
        if unit in UNIT_SLIPS:
            out.append((f"{UNIT_SLIPS[unit][0]} for {unit}", scale(UNIT_SLIPS[unit][1])))
        out.append(("sign", scale(-1)))
    return [(what, m) for what, m in out if m != v]


def _schema_paths(doc: dict) -> list[tuple]:
    """The path of every schema field in a profile JSON: its top-level fields (format included),
    each segment's fields and those of its end and predicted, each note."""
    from dataclasses import fields

    from planner.profiles.profile import EndCondition, Prediction, Profile, Segment

    paths = [("format",)] + [(f.name,) for f in fields(Profile)]
    for i in range(len(doc["segments"])):
        paths += [("segments", i, f.name) for f in fields(Segment)]
        paths += [("segments", i, "end", f.name) for f in fields(EndCondition)]
        paths += [("segments", i, "predicted", f.name) for f in fields(Prediction)]
    return paths + [("notes", k) for k in doc["notes"]]


def _label(path: tuple) -> str:
    """The field's name as HARMLESS and the messages write it ("notes.settling_range_m", "end.range_m")."""
    parts = [str(p) for p in path if not isinstance(p, int) and p != "segments"]
    return ".".join(parts)


def _refusal(doc: dict) -> str | None:
    """The one line check_against refuses `doc` with, or None if it passes."""
    from planner.profiles.profile import ProfileError

    try:
        check_against(Profile.from_dict(doc), f4pm())
    except ProfileError as e:
        return str(e)
    return None


def run_schema_suite(base: dict, paths: list[tuple]) -> tuple[int, list[str]]:
    """Every mutation of every field at `paths` of `base`: (cases run, what went wrong)."""
    n, wrong = 0, []
    for path in paths:
        *head, last = path
        for what, value in _mutations(str(last), functools.reduce(lambda d, k: d[k], path, base)):
            d = copy.deepcopy(base)
            functools.reduce(lambda d, k: d[k], head, d)[last] = value
            why = _refusal(d)
            n += 1
            label = _label(path)
            case = f"{'/'.join(map(str, path))} {what} ({value!r:.40})"
            harmless = (label, what) in HARMLESS or (len(path) == 2 and path[0] == "notes" and _informational(last))
            if harmless:
                if why is not None:
                    wrong.append(f"{case}: listed harmless but refused: {why}")
            elif why is None:
                wrong.append(f"{case}: passed the check")
            elif "\n" in why:
                wrong.append(f"{case}: refused in more than one line: {why!r}")
            elif what.startswith("wrong") and str(last) not in why:
                wrong.append(f"{case}: refused without naming {last}: {why}")
    return n, wrong


def _at_theta(d: dict, theta_N_per_s: float) -> dict:
    """The profile made for another theta (a hold is flyable at any): theta mutations then count."""
    d["theta_N_per_s"] = theta_N_per_s
    _recost(d)
    return d


THETA_16 = 1.6 * G0          # N/s: 1.6 kg/s
# the fast tier's bases: the steady hold at theta 1.6 kg/s in each law's form; one segment each
FAST_BASES = {"hold": lambda d: None, "command": _as_command, "track": _as_track,
              "track-speed-table": lambda d: _as_track(d, speed_table=True, load_factor=True),
              "relaxation-top": _as_relaxation()}


@pytest.fixture(scope="session")
def fast_bases(steady_doc) -> dict[str, dict]:
    out = {}
    for name, shape in FAST_BASES.items():
        d = _at_theta(copy.deepcopy(steady_doc), THETA_16)
        shape(d)
        assert _refusal(d) is None, f"base {name} is not a valid profile: {_refusal(d)}"
        out[name] = d
    return out


def test_schema_paths_cover_every_field(steady_doc):
    """The walked paths are exactly the JSON's keys: no field of the schema escapes the suite."""
    d = copy.deepcopy(steady_doc)
    keys = {("format",)} | {(k,) for k in d} | {("segments", 0, k) for k in d["segments"][0]} | \
        {("segments", 0, o, k) for o in ("end", "predicted") for k in d["segments"][0][o]} | \
        {("notes", k) for k in d["notes"]}
    assert set(_schema_paths(d)) == keys


@pytest.fixture
def hull_memo(monkeypatch):
    """chattering_points (a pure function of the model, energies and theta) remembered across the
    suite's cases: most mutations leave a relaxation's energies alone, and each hull costs ~0.5 s."""
    import planner.methods.hodograph as hodograph

    real, memo = hodograph.chattering_points, {}

    def remembered(model, energies_m, theta_N_per_s, *a, **k):
        key = (id(model), tuple(float(e) for e in energies_m), float(theta_N_per_s), a, tuple(sorted(k.items())))
        if key not in memo:
            memo[key] = real(model, energies_m, theta_N_per_s, *a, **k)
        return memo[key]
    monkeypatch.setattr(hodograph, "chattering_points", remembered)


@pytest.mark.parametrize("base", FAST_BASES)
def test_schema_fault_suite(base, fast_bases, hull_memo):
    """Fast tier: every field of every law's form of the steady profile; the top-level fields of a
    relaxation profile on the dressed one (its segment fields are the hold's)."""
    d = fast_bases[base]
    paths = _schema_paths(d)
    if base == "relaxation-top":
        paths = [p for p in paths if p[0] != "segments"]
    n, wrong = run_schema_suite(d, paths)
    assert not wrong, f"{len(wrong)} of {n} mutations of the {base} base:\n" + "\n".join(wrong)


@pytest.fixture(scope="session")
def planned_profiles(tmp_path_factory) -> dict[str, dict]:
    """Real quick profiles of F4PM: the relaxation cycle at theta 1.6 kg/s (theta mutations then
    count; its A and C are frozen-energy tracks, as an averaging period is) and its realisable
    cycle (one track over the period, from the same plan: a plan cache of its own), the periodic
    optimum at theta 0 (where it beats steady; a track with speed and load-factor tables)."""
    folder = tmp_path_factory.mktemp("planned")
    out = {}
    cache = os.environ.get("CRUISE_DASH_CACHE")
    os.environ["CRUISE_DASH_CACHE"] = str(folder / "cache")
    try:
        for name, method, theta, law in (("relaxation", "relaxation", "1.6kg/s", []),
                                         ("relaxation-realisable", "relaxation", "1.6kg/s", ["--law", "realisable"]),
                                         ("periodic", "periodic", "0", [])):
            path = folder / f"{name}.json"
            assert main(["plan", "--theta", theta, "--quick", "--methods", method, "--profile", method, *law,
                         "--out", str(path)]) == 0
            out[name] = json.loads(path.read_text())
    finally:
        os.environ["CRUISE_DASH_CACHE"] = cache if cache is not None else "off"
    return out


@pytest.mark.slow
@pytest.mark.parametrize("method", ["relaxation", "relaxation-realisable", "periodic"])
def test_schema_fault_suite_on_planned_profiles(method, planned_profiles, hull_memo):
    """test-all: the same suite on the planner's own profiles, every segment (relaxation D, A, B, C)."""
    d = planned_profiles[method]
    n, wrong = run_schema_suite(d, _schema_paths(d))
    assert not wrong, f"{len(wrong)} of {n} mutations of the planned {method} profile:\n" + "\n".join(wrong)


def test_a_plan_whose_curves_fail_is_one_line_and_exit_1(monkeypatch, tmp_path, capfd):
    """A PlanningError in what every method needs (here the steady-state curve, as the 737's
    chattering polish once failed) is a failed run: one line naming the aircraft, theta and the
    planner's reason, exit 1, nothing written."""
    import planner.stages
    from planner.errors import SolverError

    def fails(*args, **kwargs):
        raise SolverError("hodograph at E = 12163.6 m: the tangent's Newton polish did not converge")

    monkeypatch.setattr(planner.stages, "steady_state_curve", fails)
    out = tmp_path / "plan.json"
    assert main(["plan", "--theta", "0", "--quick", "--json", "--methods", "none", "--out", str(out)]) == 1
    assert one_error_line(capfd) == ("error: plan F4PM at theta 0 N/s failed: hodograph at E = 12163.6 m: "
                                     "the tangent's Newton polish did not converge")
    assert leftovers(tmp_path) == []
