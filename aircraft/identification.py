"""Identification sweeps: measure atmosphere, trimmed polar and engine of a JSBSim aircraft.

Every number the planner uses comes from JSBSim itself (docs/design.md §4):
- atmosphere: JSBSim's standard atmosphere against altitude;
- aerodynamics: lift and drag against angle of attack and Mach with the elevator set so the
  pitching moment (aerodynamic plus the thrust moment of level flight, T = D / cos(alpha)) is
  zero, giving the level-flight trimmed polar CD(M, CL);
- engines: steady thrust and fuel flow of all engines against (altitude, Mach, lever) with the
  airframe frozen and the spool and fuel-flow lags settled; dry lever range only, the
  afterburner (lever above 0.99 on an augmented engine) tabulated apart. Fuel flow is what the
  tanks lose (Session.fuel_flow_pps: the engines' fuel-flow-rate-pps plus the drain through the
  tanks' external flow, which is how F4PM burns T / Isp).
"""
from __future__ import annotations

import dataclasses
import datetime as _dt
import math
import re
import time
import warnings
import xml.etree.ElementTree as ET
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import jsbsim
import numpy as np
from scipy.interpolate import PchipInterpolator
from scipy.optimize import root_scalar

from . import sweep_curves
from .envelope import Domain, identification_domain, measure_envelope, reference_point
from .pitch_path import PitchPath, gains_from_static_gain, measure_path, static_gain_g_per_unit
from .pitch_response import gains_within_response, measure_short_period
from .registry import AIRCRAFT, facts
from .session import Session, sha256_file
from .tables import RawTables
from .units import FT2_TO_M2, FT_TO_M, LBF_TO_N, PPS_TO_N_PER_S, RANKINE_TO_K, SLUG_FT3_TO_KG_M3

# Grids. Altitudes are multiples of 2,500 ft so the breakpoints of JSBSim's own tables (5,000 or
# 10,000 ft) are on the grid; Mach steps of 0.05 hold JSBSim's 0.1/0.2 breakpoints.
ATM_ALTITUDE_FT = np.arange(0.0, 60000.0 + 1, 500.0)
ENG_ALTITUDE_FT = np.arange(0.0, 60000.0 + 1, 2500.0)
ENG_MACH = np.round(np.arange(0.2, 2.0 + 1e-9, 0.05), 4)
# dense at the bottom, where F4N's idle fuel floor meets T * TSFC and bends the curve (F4PM's
# fuel is T / Isp plus a 5.9e-5 lb/s floor: straight, the points do no harm)
ENG_TAU = np.round(np.concatenate([[0.0, 0.005, 0.01, 0.015, 0.02, 0.03, 0.04, 0.05, 0.0625, 0.075, 0.0875],
                                   np.arange(0.1, 1.0 + 1e-9, 0.05)]), 4)
# the fuel table's thrust fractions of an aircraft the registry does not hold (aircraft.sweep_curves):
# ENG_TAU's bottom, then 0.0125 steps, where the monotone cubic through the measured points
# follows the thrust x TSFC curve the linear interpolant cut short
ENG_TAU_FINE = np.round(np.concatenate([ENG_TAU[ENG_TAU < 0.1], np.arange(0.1, 1.0 + 1e-9, 0.0125)]), 4)
AERO_MACH = np.round(np.arange(0.2, 2.0 + 1e-9, 0.01), 4)
AERO_ALPHA_DEG = np.arange(-12.0, 30.0 + 1e-9, 0.5)
AERO_CL = np.round(np.arange(-0.8, 1.6 + 1e-9, 0.01), 4)
AERO_ALTITUDE_M = 9000.0
# the polar's lift coefficients of an aircraft the registry does not hold: a trimmed polar can
# have a corner (the F-16's CD is a V in alpha and elevator about 0), which the smooth model
# rounds over about two CL steps (0.94 % of the F-16's drag at 0.01 steps)
AERO_CL_FINE = np.round(np.arange(-0.8, 1.6 + 1e-9, 0.005), 4)


PROJECT_ROOT = Path(__file__).resolve().parents[1]


class IdentificationError(RuntimeError):
    """An identification that cannot go on: one line naming the aircraft, the stage and the point."""

    def __init__(self, name: str, stage: str, point: str, what: str) -> None:
        super().__init__(f"{name}: identification failed in {stage} at {point}: {what}")


AUGMENTED_DRY_TOP = 0.99    # FGTurbine augmethod 1 lights the afterburner above this throttle position


def dry_throttle_top(session: Session) -> float:
    """The highest throttle position (FGTurbine's, after the FCS) that stays dry: 0.99 for an
    augmented engine lit by the throttle (augmethod 1: the afterburner is a step above it), else 1
    (augmethod 2 lights it above 1, augmethod 0 only by its own property)."""
    for p in session.files.engine_xmls:
        text = p.read_text()
        if re.search(r"<augmented>\s*1\s*</augmented>", text) and \
                not re.search(r"<augmethod>\s*[02]\s*</augmethod>", text):
            return AUGMENTED_DRY_TOP
    return 1.0


def dry_lever_max(session: Session) -> float:
    """The highest lever (fcs/throttle-cmd-norm, every engine) that keeps every engine dry,
    measured through the FCS: the throttle position an IC gives at lever 0 and 1 (the F-16 and
    T-38 double the lever: their afterburners start at lever 0.5), linear in between (checked at
    0.5), inverted at `dry_throttle_top`."""
    top = dry_throttle_top(session)
    pos = {}
    for lever in (0.0, 0.5, 1.0):
        session.set_ic(AERO_ALTITUDE_M, 0.6, lever=lever)
        pos[lever] = [session[f"fcs/throttle-pos-norm[{i}]"] for i in range(session.n_engines)]
    a, b = np.array(pos[0.0]), np.array(pos[1.0]) - np.array(pos[0.0])
    if np.any(b <= 0) or np.any(np.abs(a + 0.5 * b - np.array(pos[0.5])) > 1e-9 * np.abs(b)):
        raise IdentificationError(session.name, "the throttle map", "levers 0, 0.5, 1",
                                  f"throttle positions {pos} are not an increasing linear map of the lever")
    return float(np.min(np.clip((top - a) / b, 0.0, 1.0)))


# -- atmosphere ---------------------------------------------------------------------------------
def sweep_atmosphere(s: Session) -> dict[str, np.ndarray]:
    T, rho, a, g, r = [], [], [], [], []
    for h_ft in ATM_ALTITUDE_FT:
        s.set_ic(h_ft * FT_TO_M, 0.5)
        T.append(s["atmosphere/T-R"] * RANKINE_TO_K)
        rho.append(s["atmosphere/rho-slugs_ft3"] * SLUG_FT3_TO_KG_M3)
        a.append(s["atmosphere/a-fps"] * FT_TO_M)
        g.append(s["accelerations/gravity-ft_sec2"] * FT_TO_M)
        r.append(s["position/radius-to-vehicle-ft"] * FT_TO_M)
    return {"atm_altitude_m": ATM_ALTITUDE_FT * FT_TO_M, "atm_temperature_K": np.array(T),
            "atm_density_kg_m3": np.array(rho), "atm_sound_speed_m_s": np.array(a),
            "atm_gravity_m_s2": np.array(g), "atm_radius_m": np.array(r)}


# -- aerodynamics --------------------------------------------------------------------------------
def thrust_pitch_arm_ft(s: Session) -> float:
    """Pitching moment of the engines per lbf of thrust (frozen airframe, every lever at the
    engine file's dry throttle top: the ratio is the thrust line's geometry, the same at any
    thrust, afterburner included where an FCS doubles the lever)."""
    s.set_ic(AERO_ALTITUDE_M, 0.8, lever=dry_throttle_top(s))
    s.freeze()
    s.settle_engines()
    t = s.thrust_lbf()
    arm = s["moments/m-prop-lbsft"] / t if t > 1 else 0.0
    s.freeze(False)
    return arm


@dataclass(frozen=True)
class AlphadotTerms:
    """The aerodynamic functions (property names) of the PITCH and LIFT axes that read the angle
    of attack's rate (aero/alphadot-*): their values (lbf ft, lbf) are taken out of an IC's moment
    and lift."""

    pitch: tuple[str, ...]
    lift: tuple[str, ...]


_ALPHADOT: dict[Path, AlphadotTerms] = {}


def alphadot_terms(s: Session) -> AlphadotTerms:
    """The alpha-dot terms of the session's aircraft, read from the aircraft XML JSBSim loads.

    An IC at an arbitrary alpha is not in force balance, so JSBSim derives a spurious alpha-dot
    from the unbalanced lift and the Cm_alphadot term pollutes the moment (2 % at M 0.5 on the
    F4N; the Global 5000's, named aero/moment/Pitch_alphadot, made its trimmed drag depend on
    altitude by 0.5 %), a CL_alphadot term (the F-15's) the lift. Level flight has alpha-dot = 0,
    so these terms are taken out of the trim."""
    xml = s.files.aircraft_xml
    if xml not in _ALPHADOT:
        axes: dict[str, list[str]] = {"PITCH": [], "LIFT": []}
        aero = ET.parse(xml).getroot().find("aerodynamics")
        for axis in aero.iter("axis") if aero is not None else ():
            for fn in axis.findall("function"):
                if axis.get("name") in axes and any("aero/alphadot" in (e.text or "") for e in fn.iter()):
                    axes[axis.get("name")].append(fn.get("name"))
        _ALPHADOT[xml] = AlphadotTerms(tuple(axes["PITCH"]), tuple(axes["LIFT"]))
    return _ALPHADOT[xml]


def aero_point(s: Session, mach: float, alpha_rad: float, elevator: float,
                adot: AlphadotTerms = AlphadotTerms((), ()), settle_actuators: bool = False, light: bool = False):
    """(CL and the pitching moment [lbf ft] less their alpha-dot terms `adot`, CD, drag [lbf]) in an IC at
    AERO_ALTITUDE_M. `light`: through `Session.set_attitude_ic` where the last IC was at this
    Mach (the same numbers to rounding, a fifth of the cost)."""
    if light and s.last_ic == (AERO_ALTITUDE_M, mach):
        s.set_attitude_ic(alpha_rad, elevator, settle_actuators)
    else:
        s.set_ic(AERO_ALTITUDE_M, mach, alpha_rad=alpha_rad, elevator_cmd_norm=elevator,
                 settle_actuators=settle_actuators)
    qs = s["aero/qbar-psf"] * s["metrics/Sw-sqft"]
    m = s["moments/m-aero-lbsft"] - sum(s[p] for p in adot.pitch)
    lift = s["forces/fwz-aero-lbs"] - sum(s[p] for p in adot.lift)
    return (lift / qs, s["forces/fwx-aero-lbs"] / qs, m, s["forces/fwx-aero-lbs"])


class TrimError(RuntimeError):
    """The elevator trim of an identification point did not converge (not the same as
    untrimmable: that is a fact of the airframe and gives None)."""


ELEVATOR_XTOL_NORM = 1e-7   # elevator resolution of the trim: CL moves ~1e-8 per step this small
BRACKET_POINTS = 11         # commands sampled across the limits to bracket a trim the secant missed
SECANT_MAXITER = 10         # a linear moment converges in 2 (every F4PM point); a clip's flat never
UNTRIMMABLE_RUN_END = 2     # this many untrimmable alphas after trimmable ones end a Mach's sweep
DIRECT = PitchPath()        # a static map over JSBSim's full command range [-1, 1] (both F-4s)


def trimmed_point(s: Session, mach: float, alpha_rad: float, arm_ft: float, path: PitchPath = DIRECT,
                  light: bool = False):
    """(CL, CD, elevator) with total pitching moment zero in level flight, or None where no
    elevator inside `path.command_limits` trims it (the airframe cannot hold this alpha).

    The moment is linear in the elevator up to its |de| drag term and a clip, so a secant from 0
    and 0.2 converges in 3-4 evaluations. Where it leaves the limits or does not converge (a clip
    inside them flattens the moment, an elevator whose effect reverses at large deflection), the
    trim is bracketed on BRACKET_POINTS commands inside the limits (the sign change nearest 0)
    and found by Brent's method; no sign change inside them is untrimmable. A bracketed solve
    that does not converge raises TrimError. `light`: the ICs of `aero_point`'s light path."""
    adot = alphadot_terms(s)
    lo, hi = path.command_limits

    def moment(e: float) -> float:
        cl, cd, m, d = aero_point(s, mach, alpha_rad, e, adot, path.settle_in_ic, light)
        return m + arm_ft * d / math.cos(alpha_rad)

    with warnings.catch_warnings():   # a secant run onto a clip's flat diverges; its flag says so
        warnings.simplefilter("ignore", RuntimeWarning)
        sol = root_scalar(moment, method="secant", x0=0.0, x1=0.2, xtol=ELEVATOR_XTOL_NORM,
                          maxiter=SECANT_MAXITER)
    if not (sol.converged and lo <= sol.root <= hi):
        sol = _bracketed_trim(moment, lo, hi)
        if sol is None:
            return None
        if not sol.converged:
            raise TrimError(f"{s.name}: elevator trim at M {mach:.3f}, alpha {math.degrees(alpha_rad):.2f} deg "
                            f"did not converge: {sol.flag}")
    cl, cd, _, _ = aero_point(s, mach, alpha_rad, sol.root, adot, path.settle_in_ic, light)
    return cl, cd, sol.root


def _bracketed_trim(moment, lo: float, hi: float):
    """Brent's root of `moment` in the sign change nearest command 0 on a grid over [lo, hi], or
    None where the moment keeps its sign across the limits."""
    grid = np.linspace(lo, hi, BRACKET_POINTS)
    m = np.array([moment(float(e)) for e in grid])
    change = np.flatnonzero(np.sign(m[:-1]) != np.sign(m[1:]))
    if change.size == 0:
        return None
    k = change[np.argmin(np.abs(grid[change] + grid[change + 1]))]
    return root_scalar(moment, method="brentq", bracket=(float(grid[k]), float(grid[k + 1])),
                       xtol=ELEVATOR_XTOL_NORM, maxiter=100)


@dataclass
class TrimmedSweep:
    """What the aerodynamic sweep trimmed at each Mach of its grid, beside the tables: the
    trimmable angles of attack and the elevator that trims each (on the rising branch of CL)."""

    mach: np.ndarray
    alpha_rad: list[np.ndarray]
    cl: list[np.ndarray]
    elevator: list[np.ndarray]

    def alpha_range_deg(self) -> tuple[float, float]:
        """The angles of attack trimmable at every Mach of the grid [deg]."""
        return (float(np.degrees(max(a[0] for a in self.alpha_rad))),
                float(np.degrees(min(a[-1] for a in self.alpha_rad))))


def _trimmed_at_mach(s: Session, mach: float, arm_ft: float, path: PitchPath, stage: str, light: bool):
    """(CL, CD, alpha, elevator) arrays of the trimmable alphas at one Mach, increasing alpha."""
    cls, cds, als, els = [], [], [], []
    misses = 0
    if light:
        s.set_ic(AERO_ALTITUDE_M, mach, settle_actuators=path.settle_in_ic)
    for a_deg in AERO_ALPHA_DEG:
        try:
            r = trimmed_point(s, mach, math.radians(a_deg), arm_ft, path, light)
        except TrimError as e:
            raise IdentificationError(s.name, stage, f"M {mach:.3f}, alpha {a_deg:.1f} deg", str(e)) from None
        misses = misses + 1 if r is None and cls else 0
        if misses == UNTRIMMABLE_RUN_END:   # past the top of the trimmable range: more alpha trims less
            break
        if r is not None:
            cls.append(r[0])
            cds.append(r[1])
            als.append(math.radians(a_deg))
            els.append(r[2])
    if len(cls) < 2:
        raise IdentificationError(s.name, stage, f"M {mach:.3f}", f"{len(cls)} trimmable angles of attack "
                                  f"from {AERO_ALPHA_DEG[0]:g} to {AERO_ALPHA_DEG[-1]:g} deg; need 2 or more")
    return map(np.array, (cls, cds, als, els))


def _refined_at_corners(s: Session, mach: float, arm_ft: float, path: PitchPath, stage: str, light: bool,
                        samples, threshold: float):
    """The samples (CL, CD, alpha, elevator arrays, increasing alpha) with the intervals at the
    polar's corners (turns above `threshold`, on the rising branch of CL) halved
    sweep_curves.REFINE_ROUNDS times."""
    cls, cds, als, els = samples
    for _ in range(sweep_curves.REFINE_ROUNDS):
        k = int(np.argmax(cls))
        rows = [(cls, cds, als, els)]
        for a in sweep_curves.refine_near_corners(als[:k + 1], cls[:k + 1], cds[:k + 1], threshold):
            try:
                r = trimmed_point(s, mach, float(a), arm_ft, path, light)
            except TrimError as e:
                raise IdentificationError(s.name, stage, f"M {mach:.3f}, alpha {math.degrees(a):.3f} deg",
                                          str(e)) from None
            if r is not None:
                rows.append(tuple(np.array([v]) for v in (r[0], r[1], a, r[2])))
        if len(rows) == 1:
            break
        cls, cds, als, els = (np.concatenate(col) for col in zip(*rows, strict=True))
        order = np.argsort(als)
        cls, cds, als, els = cls[order], cds[order], als[order], els[order]
    return cls, cds, als, els


@dataclass
class _MachSamples:
    """The trimmed samples of one Mach on the rising branch of CL (increasing alpha and CL), and
    the turn above which a sample is a corner of the polar (None: the registry's plain PCHIP)."""

    cl: np.ndarray
    cd: np.ndarray
    alpha_rad: np.ndarray
    elevator: np.ndarray
    threshold: float | None


def _samples_at_mach(s: Session, mach: float, arm_ft: float, path: PitchPath, light: bool,
                     refine: bool) -> _MachSamples:
    """One Mach's trimmed samples: the alpha sweep, its corners refined where `refine`, the rising
    branch of CL(alpha) kept (past the stall the polar is not a function of CL)."""
    cls, cds, als, els = _trimmed_at_mach(s, mach, arm_ft, path, "the trimmed polar", light)
    threshold = None
    if refine:
        k = int(np.argmax(cls))
        threshold = sweep_curves.corner_threshold(cls[:k + 1], cds[:k + 1])
        cls, cds, als, els = _refined_at_corners(s, mach, arm_ft, path, "the trimmed polar", light,
                                                 (cls, cds, als, els), threshold)
    k = int(np.argmax(cls))
    # each point above every one before it: a dip and a partial recovery, as on the A320, would
    # leave a polar that folds back
    head = cls[:k + 1]
    rising = head > np.maximum.accumulate(np.concatenate([[-np.inf], head[:-1]]))
    cls, cds, als, els = (x[:k + 1][rising] for x in (cls, cds, als, els))
    return _MachSamples(cls, cds, als, els, threshold)


def _samples_of_machs(args) -> list[_MachSamples]:
    """A worker of the polar sweep: its Mach numbers' samples on a session of its own."""
    name, machs, arm_ft, path, light, refine = args
    s = Session(name)
    return [_samples_at_mach(s, float(m), arm_ft, path, light, refine) for m in machs]


def sweep_aero(s: Session, arm_ft: float, mach_grid: np.ndarray | None = None, path: PitchPath = DIRECT,
               trimmed: TrimmedSweep | None = None, light: bool = False, workers: int = 1) -> dict[str, np.ndarray]:
    """The trimmed polar on `mach_grid` (default: the registry's, `aero_mach`); `trimmed`, when
    given, receives what each Mach trimmed; `light`: the light ICs (`aero_point`). An aircraft the
    registry does not hold is swept on `workers` processes (every Mach is its own sweep from its
    own IC); the registry's F-4s on `s`, in order, as their stored tables were made."""
    refine = s.name not in AIRCRAFT
    cl_grid = AERO_CL_FINE if refine else AERO_CL
    mach_grid = aero_mach(s.name) if mach_grid is None else mach_grid
    if refine and workers > 1:
        jobs = [(s.name, mach_grid[w::workers], arm_ft, path, light, refine) for w in range(workers)]
        with ProcessPoolExecutor(max_workers=workers) as ex:
            parts = list(ex.map(_samples_of_machs, jobs))
        samples = [parts[i % workers][i // workers] for i in range(len(mach_grid))]
    else:
        samples = [_samples_at_mach(s, float(m), arm_ft, path, light, refine) for m in mach_grid]
    cd_tab = np.full((len(mach_grid), len(cl_grid)), np.nan)
    al_tab = np.full_like(cd_tab, np.nan)
    cl_max = np.zeros(len(mach_grid))
    for i, smp in enumerate(samples):
        if trimmed is not None:
            trimmed.alpha_rad.append(smp.alpha_rad)
            trimmed.cl.append(smp.cl)
            trimmed.elevator.append(smp.elevator)
        cl_max[i] = smp.cl[-1]
        inside = (cl_grid >= smp.cl[0]) & (cl_grid <= smp.cl[-1])
        # shape-preserving cubic, chords at the polar's corners (aircraft.sweep_curves)
        cd_tab[i, inside] = sweep_curves.polar_on_grid(cl_grid[inside], smp.cl, smp.cd, corners=refine,
                                                       corners_threshold=smp.threshold)
        al_tab[i, inside] = PchipInterpolator(smp.cl, smp.alpha_rad)(cl_grid[inside])
    # rectangular table: CL range common to all Mach numbers
    full = ~np.any(np.isnan(cd_tab), axis=0)
    if not full.any():
        raise IdentificationError(s.name, "the trimmed polar", f"M {mach_grid[0]:.2f} to {mach_grid[-1]:.2f}",
                                  "no lift-coefficient range is trimmable at every Mach number")
    j0, j1 = np.flatnonzero(full)[[0, -1]]
    return {"aero_mach": mach_grid.astype(float), "aero_cl": cl_grid[j0:j1 + 1].astype(float),
            "aero_cd": cd_tab[:, j0:j1 + 1], "aero_alpha_rad": al_tab[:, j0:j1 + 1],
            "aero_cl_max": cl_max}


# -- engines -------------------------------------------------------------------------------------
@dataclass
class EngineRow:
    thrust_lbf: np.ndarray     # (n_mach, n_lever)
    fuel_pps: np.ndarray
    ab_thrust_lbf: np.ndarray  # (n_mach,) afterburner, nan if none
    ab_fuel_pps: np.ndarray


@dataclass(frozen=True)
class Grids:
    """The identification grids inside a Domain: Mach of the polar and of the engine, engine altitudes [ft]."""

    aero_mach: np.ndarray
    engine_mach: np.ndarray
    engine_altitude_ft: np.ndarray

    @classmethod
    def inside(cls, domain: Domain) -> "Grids":
        return cls(AERO_MACH[AERO_MACH <= domain.mach_hi + 1e-9], ENG_MACH[ENG_MACH <= domain.mach_hi + 1e-9],
                   ENG_ALTITUDE_FT[ENG_ALTITUDE_FT * FT_TO_M <= domain.altitude_top_m + 1e-6])


def domain_of(s: Session) -> Domain:
    """The identification domain of the session's aircraft (aircraft.envelope), the registry's
    caps where it has them."""
    f = facts(s.name)
    return identification_domain(s.files, f.mach_cap, f.altitude_top_m, float(ENG_MACH[-1]),
                                 float(ENG_ALTITUDE_FT[-1] * FT_TO_M))


def aero_mach(name: str) -> np.ndarray:
    """The polar's Mach grid of aircraft `name`."""
    return Grids.inside(domain_of(Session(name))).aero_mach


# Steps between the readings of a settle (Session.settle_engines): the registry's F-4s were
# identified at 24 (a shorter chunk moves their tables by the settle tolerance, 2e-5); any other
# aircraft at 12, which halves the engine sweep (it is most of an identification)
SETTLE_CHUNK_STEPS = {"registered": 24, "other": 12}


def _engine_row(args) -> EngineRow:
    name, h_ft, levers, mach_grid, top = args
    chunk = SETTLE_CHUNK_STEPS["registered" if name in AIRCRAFT else "other"]
    s = Session(name)
    thr = np.zeros((len(mach_grid), len(levers)))
    ff = np.zeros_like(thr)
    ab_t = np.full(len(mach_grid), np.nan)
    ab_f = np.full(len(mach_grid), np.nan)
    for i, mach in enumerate(mach_grid):
        s.set_ic(h_ft * FT_TO_M, float(mach), lever=0.0)
        s.freeze()
        try:
            for j, lv in enumerate(levers):  # ascending: each step spools from the last one
                s.set_lever(float(lv))
                s.settle_engines(chunk=chunk)
                thr[i, j], ff[i, j] = s.thrust_lbf(), s.fuel_flow_pps()
            if top < 1.0:
                s.set_lever(1.0)
                s.settle_engines(chunk=chunk)
                ab_t[i], ab_f[i] = s.thrust_lbf(), s.fuel_flow_pps()
        except RuntimeError as e:
            raise IdentificationError(name, "the engine sweep", f"h {h_ft * FT_TO_M:.0f} m, M {mach:.2f}",
                                      str(e)) from None
        s.freeze(False)
    return EngineRow(thr, ff, ab_t, ab_f)


def _span_failure(name: str, span: np.ndarray, alt_ft: np.ndarray, mach: np.ndarray) -> str | None:
    """The first (h, M) grid point where the full dry thrust is not above idle, or None."""
    bad = np.argwhere(span <= 0)
    if bad.size == 0:
        return None
    i, j = bad[0]
    return f"h {alt_ft[i] * FT_TO_M:.0f} m, M {mach[j]:.2f} (and {len(bad) - 1} more)"


def sweep_engines(name: str, workers: int = 2, progress=None, grids: Grids | None = None,
                  top: float | None = None) -> dict[str, np.ndarray]:
    """Steady thrust and fuel flow on `grids` (default: the aircraft's domain) up to the dry lever `top`."""
    s = Session(name)
    grids = grids or Grids.inside(domain_of(s))
    top = dry_lever_max(s) if top is None else top
    # N2 seeks idle + lever (max - idle) and thrust goes with N2norm^2, so these levers land near
    # the tau grid; the measured tau at each point is used, not this guess.
    levers = top * np.sqrt(ENG_TAU)
    jobs = [(name, float(h), levers, grids.engine_mach, top) for h in grids.engine_altitude_ft]
    rows: list[EngineRow] = []
    with ProcessPoolExecutor(max_workers=workers) as ex:
        for k, row in enumerate(ex.map(_engine_row, jobs)):
            rows.append(row)
            if progress:
                progress(k + 1, len(jobs))
    thr = np.stack([r.thrust_lbf for r in rows]) * LBF_TO_N           # (h, M, lever)
    ff = np.stack([r.fuel_pps for r in rows]) * PPS_TO_N_PER_S
    t_idle, t_mil = thr[..., 0], thr[..., -1]
    span = t_mil - t_idle
    where = _span_failure(name, span, grids.engine_altitude_ft, grids.engine_mach)
    if where is not None:
        raise IdentificationError(name, "the engine sweep", where, "the full dry thrust is not above idle")
    tau_meas = (thr - t_idle[..., None]) / span[..., None]
    if np.any(np.diff(tau_meas, axis=-1) <= 0):
        i, j, _ = np.argwhere(np.diff(tau_meas, axis=-1) <= 0)[0]
        raise IdentificationError(name, "the engine sweep", f"h {grids.engine_altitude_ft[i] * FT_TO_M:.0f} m, "
                                  f"M {grids.engine_mach[j]:.2f}", "thrust does not rise with the lever")
    fuel = fuel_on_tau(name, ff, tau_meas, grids)
    tau_of_lever = tau_meas.reshape(-1, len(levers)).mean(axis=0)
    tau_of_lever[0], tau_of_lever[-1] = 0.0, 1.0
    out = {
        "eng_altitude_m": grids.engine_altitude_ft * FT_TO_M, "eng_mach": grids.engine_mach.astype(float),
        **fuel, "eng_thrust_idle_N": t_idle, "eng_thrust_mil_N": t_mil, "eng_lever": levers,
        "eng_tau_of_lever": tau_of_lever,
        "eng_tau_spread": tau_meas.reshape(-1, len(levers)).std(axis=0),
        "eng_thrust_N_raw": thr, "eng_fuel_flow_N_per_s_raw": ff,
    }
    if top < 1.0:
        out["eng_thrust_ab_N"] = np.stack([r.ab_thrust_lbf for r in rows]) * LBF_TO_N
        out["eng_fuel_flow_ab_N_per_s"] = np.stack([r.ab_fuel_pps for r in rows]) * PPS_TO_N_PER_S
    return out


def fuel_on_tau(name: str, ff: np.ndarray, tau_meas: np.ndarray, grids: Grids) -> dict[str, np.ndarray]:
    """The fuel table's arrays from the sweep's fuel flow `ff` at its measured thrust fractions
    (both (h, M, lever)): the registry's F-4s linear onto ENG_TAU; any other aircraft its rising
    part on ENG_TAU_FINE, and its idle fuel floor where the engines have one (aircraft.sweep_curves)."""
    if name in AIRCRAFT:
        table = np.empty_like(ff)
        for idx in np.ndindex(*ff.shape[:2]):
            table[idx] = sweep_curves.linear_on_grid(ENG_TAU, tau_meas[idx], ff[idx])
        return {"eng_tau": ENG_TAU.astype(float), "eng_fuel_flow_N_per_s": table}
    floor = sweep_curves.common_floor_N_per_s(ff.reshape(-1, ff.shape[-1]))
    table = np.empty(ff.shape[:2] + (len(ENG_TAU_FINE),))
    for idx in np.ndindex(*ff.shape[:2]):
        table[idx] = sweep_curves.rising_on_grid(ENG_TAU_FINE, tau_meas[idx], ff[idx], on_floor=floor is not None)
    out = {"eng_tau": ENG_TAU_FINE.astype(float), "eng_fuel_flow_N_per_s": table}
    if floor is not None:
        out["eng_fuel_floor_N_per_s"] = np.array(floor)
    return out


# -- all of it -----------------------------------------------------------------------------------
PATH_PROBE_MACH = 0.6   # the pitch path is measured here (or at the domain's top Mach, if lower)


def measured_pitch_path(s: Session, domain: Domain) -> PitchPath:
    """The pitch path of the session's aircraft (aircraft.pitch_path), one IdentificationError line
    for an FCS the harness cannot drive."""
    mach = min(PATH_PROBE_MACH, domain.mach_hi)
    try:
        return measure_path(s, mach, AERO_ALTITUDE_M)
    except ValueError as e:
        raise IdentificationError(s.name, "the pitch path", f"M {mach:g}, h {AERO_ALTITUDE_M:g} m",
                                  str(e).split(": ", 1)[-1]) from None


def _first_ic(s: Session) -> None:
    """JSBSim's first IC of the aircraft, or IdentificationError where JSBSim cannot run it as it
    is (the stock f104's radar system reads a property nothing defines)."""
    try:
        s.set_ic(AERO_ALTITUDE_M, 0.6)
    except jsbsim.BaseError as e:
        first = (str(e).splitlines() or [type(e).__name__])[0]
        raise IdentificationError(s.name, "loading the aircraft", f"its first IC (h {AERO_ALTITUDE_M:.0f} m, M 0.6)",
                                  f"JSBSim cannot run it as its files are: {first}") from None


def identify(name: str, workers: int = 2, progress=None) -> RawTables:
    """Identify aircraft `name` from JSBSim: its tables and their provenance (module docstring)."""
    t0 = time.time()
    s = Session(name)
    _first_ic(s)
    domain = domain_of(s)
    grids = Grids.inside(domain)
    # measured on sessions of their own: the sweeps' session sees the same JSBSim history as ever
    top = dry_lever_max(Session(name))
    path = measured_pitch_path(Session(name), domain)
    stages = {"pitch path and throttle map": time.time() - t0}
    arrays = {}
    arrays.update(sweep_atmosphere(s))
    arm = thrust_pitch_arm_ft(s)
    trimmed = TrimmedSweep(grids.aero_mach, [], [], [])
    t1 = time.time()
    # the registry's F-4s keep a full IC at every point: their stored tables were made so, and the
    # light IC moves their numbers by rounding
    arrays.update(sweep_aero(s, arm, grids.aero_mach, path, trimmed, light=name not in AIRCRAFT, workers=workers))
    stages["trimmed polar"] = time.time() - t1
    t1 = time.time()
    arrays.update(sweep_engines(name, workers=workers, progress=progress, grids=grids, top=top))
    stages["engines"] = time.time() - t1
    s.set_ic(AERO_ALTITUDE_M, 0.8)
    weight_lbf = s["inertia/weight-lbs"]
    prov = {
        "aircraft": name,
        "jsbsim_version": jsbsim.__version__,
        "xml_sha256": s.files.hashes(),
        "weight_N": weight_lbf * LBF_TO_N,
        "weight_lbf": weight_lbf,
        "wing_area_m2": s["metrics/Sw-sqft"] * FT2_TO_M2,
        "thrust_pitch_arm_m": arm * FT_TO_M,
        "dry_lever_max": top,
        "date_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "grids": _grids_record(arrays, grids),
        "tau_of_lever_spread_max": float(np.max(arrays["eng_tau_spread"])),
        "fuel_floor_N_per_s": (float(arrays["eng_fuel_floor_N_per_s"]) if "eng_fuel_floor_N_per_s" in arrays
                               else None),
        "domain": domain.as_dict(),
    }
    data_file = AIRCRAFT[name].data_file if name in AIRCRAFT else None
    if data_file is not None:
        prov["data_file"] = {"path": data_file, "sha256": sha256_file(_source_data(name, data_file))}
    t1 = time.time()
    prov.update(_measured_envelope_and_pitch(name, RawTables(arrays, prov), trimmed, path))
    stages["envelope and gains"] = time.time() - t1
    prov["identification_s"] = round(time.time() - t0, 2)
    prov["identification_stages_s"] = {k: round(v, 2) for k, v in stages.items()}
    return RawTables(arrays, prov)


def _source_data(name: str, data_file: str) -> Path:
    """The registry's source data file of `name` (`AircraftFacts.data_file`); IdentificationError
    if it is missing: its hash belongs in the tables' provenance."""
    path = (PROJECT_ROOT / data_file).resolve()
    if not path.is_file():
        raise IdentificationError(f"{name}'s source data {data_file} is missing (the registry names it); "
                                  "restore it from the repository")
    return path


def _grids_record(arrays: dict, grids: Grids) -> dict:
    alt = grids.engine_altitude_ft * FT_TO_M
    return {
        "atmosphere_altitude_m": [float(ATM_ALTITUDE_FT[0] * FT_TO_M), float(ATM_ALTITUDE_FT[-1] * FT_TO_M),
                                  len(ATM_ALTITUDE_FT)],
        "engine_altitude_m": [float(alt[0]), float(alt[-1]), len(alt)],
        "engine_mach": [float(arrays["eng_mach"][0]), float(arrays["eng_mach"][-1]), len(arrays["eng_mach"])],
        "engine_thrust_fraction": [0.0, 1.0, len(arrays["eng_tau"])],
        "aero_mach": [float(arrays["aero_mach"][0]), float(arrays["aero_mach"][-1]), len(arrays["aero_mach"])],
        "aero_alpha_deg": [float(AERO_ALPHA_DEG[0]), float(AERO_ALPHA_DEG[-1]), len(AERO_ALPHA_DEG)],
        "aero_cl": [float(arrays["aero_cl"][0]), float(arrays["aero_cl"][-1]), len(arrays["aero_cl"])],
        "aero_altitude_m": AERO_ALTITUDE_M,
    }


TRIM_LIMIT_MACH_STEP = 0.01
TRIM_REFERENCE_TRIES = 4


def trimmable_reference(s: Session, model, ref: dict) -> dict:
    """The reference point `ref` (envelope.reference_point), or the first of the next
    TRIM_REFERENCE_TRIES - 1 Mach steps below it where JSBSim's full trim succeeds, with
    "moved_from_mach" saying so. JSBSim's trimmer steps on finite differences and fails on a
    breakpoint of its tables, and the best level flight of a polar made of straight pieces lies
    on one (the F-16's alpha 5 deg at M 0.915). ValueError where none trims."""
    h = ref["altitude_m"]
    for step in range(TRIM_REFERENCE_TRIES):
        mach = ref["mach"] - step * TRIM_LIMIT_MACH_STEP
        lf = model.level_flight(h, mach)
        s.set_ic(h, float(mach), alpha_rad=float(lf.alpha_rad), lever=float(lf.lever))
        try:
            s.trim()
        except RuntimeError:
            continue
        if step == 0:
            return ref
        return {"altitude_m": h, "mach": float(mach), "lift_coefficient": float(lf.lift_coefficient),
                "dynamic_pressure_Pa": float(model.dynamic_pressure_Pa(h, mach)),
                "fuel_per_distance_N_per_km": float(1e3 * lf.fuel_flow_N_per_s / lf.speed_m_s),
                "moved_from_mach": float(ref["mach"])}
    raise ValueError(f"{model.name}: JSBSim's trim fails at h {h:.0f} m from M {ref['mach']:.3f} down to "
                     f"M {ref['mach'] - (TRIM_REFERENCE_TRIES - 1) * TRIM_LIMIT_MACH_STEP:.3f} (the reference point)")


def jsbsim_trim_limit(s: Session, model, ref: dict) -> dict:
    """The slowest level flight JSBSim's own full trim reaches at the reference altitude, stepping
    down in Mach from the reference point (the model's alpha and lever as the trim's start): its
    Mach, angle of attack and lift coefficient. JSBSim's trimmer gives up well before the polar's
    top on some aircraft (the 737 near 8 deg of alpha, where the accelerations at the identified
    trim are ~1e-2 ft/s^2): above this CL the harness's checks and flights cannot start from a
    JSBSim trim."""
    h, last = ref["altitude_m"], None
    for mach in np.arange(ref["mach"], model.mach_range[0], -TRIM_LIMIT_MACH_STEP):
        lf = model.level_flight(h, mach)
        if not bool(lf.feasible):
            break
        s.set_ic(h, float(mach), alpha_rad=float(lf.alpha_rad), lever=float(lf.lever))
        try:
            s.trim()
        except RuntimeError:
            break
        last = {"altitude_m": h, "mach": float(mach), "alpha_deg": s["aero/alpha-deg"],
                "lift_coefficient": float(lf.lift_coefficient)}
    if last is None:
        raise ValueError(f"{model.name}: JSBSim's trim fails at the reference point h {h:.0f} m, M {ref['mach']:.3f}")
    return last


def _measured_envelope_and_pitch(name: str, raw: RawTables, trimmed: TrimmedSweep, path: PitchPath) -> dict:
    """The provenance's "envelope" and "pitch" records, measured on the model the tables make."""
    from .tables import build_model

    model = build_model(raw, name)
    try:
        env = measure_envelope(model, trimmed.alpha_range_deg())
        session = Session(name)
        ref = trimmable_reference(session, model, reference_point(model, env["plan_altitude_max_m"]))
        env["jsbsim_trim"] = jsbsim_trim_limit(session, model, ref)
        k = static_gain_g_per_unit(model, trimmed, ref)
        short_period = measure_short_period(session, model, ref)
        gains = gains_within_response(gains_from_static_gain(k, ref["dynamic_pressure_Pa"]), short_period)
    except ValueError as e:
        raise IdentificationError(name, "the envelope and pitch gains", "the identified model", str(e)) from None
    kind = "surface" if facts(name).pitch_path == "surface" else "direct"
    pitch = {"path": kind, "fcs_settings": [list(x) for x in facts(name).fcs_settings], **path.as_dict(),
             "reference_point": ref, "g_per_unit_command": k, "short_period": short_period.as_dict(),
             "gains": dataclasses.asdict(gains),
             "how": "static gain of the trimmed polar at the reference point (best theta = 0 level flight), "
                    "F4PM's gains scaled to it (aircraft.pitch_path), the integral gain capped by the "
                    "measured elevator step response there (aircraft.pitch_response)"}
    return {"envelope": env, "pitch": pitch}
