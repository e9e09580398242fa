"""Identification sweeps: measure atmosphere, trimmed polar and engine of a JSBSim aircraft.

Every number the planner uses comes from JSBSim itself (DESIGN 4):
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

import datetime as _dt
import math
import re
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import jsbsim
import numpy as np
from scipy.interpolate import PchipInterpolator
from scipy.optimize import root_scalar

from .registry import facts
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
AERO_MACH = np.round(np.arange(0.2, 2.0 + 1e-9, 0.01), 4)
AERO_ALPHA_DEG = np.arange(-12.0, 30.0 + 1e-9, 0.5)
AERO_CL = np.round(np.arange(-0.8, 1.6 + 1e-9, 0.01), 4)
AERO_ALTITUDE_M = 9000.0


PROJECT_ROOT = Path(__file__).resolve().parents[1]
# the data file F4PM was written from, kept beside its XML (a copy of ../shared/data/)
DATA_FILE_REL = "aircraft/F4PM/f4-bryson-1969.json"
DATA_FILE = (PROJECT_ROOT / DATA_FILE_REL).resolve()


def dry_lever_max(session: Session) -> float:
    """0.99 for an augmented FGTurbine (the afterburner is a step above it), else 1."""
    for p in session.files.engine_xmls:
        if re.search(r"<augmented>\s*1\s*</augmented>", p.read_text()):
            return 0.99
    return 1.0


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
    """Pitching moment of the engines per lbf of thrust (frozen airframe, full lever)."""
    s.set_ic(AERO_ALTITUDE_M, 0.8, lever=dry_lever_max(s))
    s.freeze()
    s.settle_engines()
    t = s.thrust_lbf()
    arm = s["moments/m-prop-lbsft"] / t if t > 1 else 0.0
    s.freeze(False)
    return arm


def alphadot_moment_props(s: Session) -> list[str]:
    """Pitching-moment terms in the angle-of-attack rate.

    An IC at an arbitrary alpha is not in force balance, so JSBSim derives a spurious alpha-dot
    from the unbalanced lift and the Cm_alphadot term pollutes the moment (2 % at M 0.5 on the
    F4N). Level flight has alpha-dot = 0, so these terms are taken out of the trim.
    """
    cat = s.fdm.query_property_catalog("aero/coefficient/").split("\n")
    return [c.split(" ")[0] for c in cat if c.startswith("aero/coefficient/Cm") and "adot" in c]


def _aero_point(s: Session, mach: float, alpha_rad: float, elevator: float, adot_props=()):
    s.set_ic(AERO_ALTITUDE_M, mach, alpha_rad=alpha_rad, elevator_cmd_norm=elevator)
    qs = s["aero/qbar-psf"] * s["metrics/Sw-sqft"]
    m = s["moments/m-aero-lbsft"] - sum(s[p] for p in adot_props)
    return (s["forces/fwz-aero-lbs"] / qs, s["forces/fwx-aero-lbs"] / qs, m, s["forces/fwx-aero-lbs"])


class TrimError(RuntimeError):
    """The elevator trim of an identification point did not converge (not the same as
    untrimmable: that is a fact of the airframe and gives None)."""


ELEVATOR_LIMIT_NORM = 1.0   # JSBSim's normalised elevator command range is [-1, 1]
ELEVATOR_XTOL_NORM = 1e-7   # elevator resolution of the trim: CL moves ~1e-8 per step this small


def trimmed_point(s: Session, mach: float, alpha_rad: float, arm_ft: float):
    """(CL, CD, elevator) with total pitching moment zero in level flight, or None where the
    trimming elevator lies outside its range (the airframe cannot hold this alpha).

    The moment is linear in the elevator up to its |de| drag term, so a secant from 0 and 0.2
    converges in 3-4 evaluations; a secant that does not converge raises TrimError."""
    adot = alphadot_moment_props(s)

    def moment(e: float) -> float:
        cl, cd, m, d = _aero_point(s, mach, alpha_rad, e, adot)
        return m + arm_ft * d / math.cos(alpha_rad)

    sol = root_scalar(moment, method="secant", x0=0.0, x1=0.2, xtol=ELEVATOR_XTOL_NORM, maxiter=30)
    if abs(sol.root) > ELEVATOR_LIMIT_NORM and sol.converged:
        return None
    if not sol.converged:
        raise TrimError(f"{s.name}: elevator trim at M {mach:.3f}, alpha {math.degrees(alpha_rad):.2f} deg "
                        f"did not converge: {sol.flag}")
    cl, cd, _, _ = _aero_point(s, mach, alpha_rad, sol.root, adot)
    return cl, cd, sol.root


def sweep_aero(s: Session, arm_ft: float) -> dict[str, np.ndarray]:
    n_cl = len(AERO_CL)
    mach_grid = aero_mach(s.name)
    cd_tab = np.full((len(mach_grid), n_cl), np.nan)
    al_tab = np.full_like(cd_tab, np.nan)
    cl_max = np.zeros(len(mach_grid))
    for i, mach in enumerate(mach_grid):
        cls, cds, als = [], [], []
        for a_deg in AERO_ALPHA_DEG:
            r = trimmed_point(s, float(mach), math.radians(a_deg), arm_ft)
            if r is None:
                continue
            cls.append(r[0])
            cds.append(r[1])
            als.append(math.radians(a_deg))
        cls, cds, als = map(np.array, (cls, cds, als))
        # keep the rising branch of CL(alpha): past the stall the polar is not a function of CL
        k = int(np.argmax(cls))
        rising = np.concatenate([[True], np.diff(cls[:k + 1]) > 0])
        cls, cds, als = cls[:k + 1][rising], cds[:k + 1][rising], als[:k + 1][rising]
        cl_max[i] = cls[-1]
        inside = (AERO_CL >= cls[0]) & (AERO_CL <= cls[-1])
        # shape-preserving cubic, not chords: CD is convex in CL, and chords over the alpha
        # samples (CL steps of ~0.03) would put the polar 0.2 % high
        cd_tab[i, inside] = PchipInterpolator(cls, cds)(AERO_CL[inside])
        al_tab[i, inside] = PchipInterpolator(cls, als)(AERO_CL[inside])
    # rectangular table: CL range common to all Mach numbers
    full = ~np.any(np.isnan(cd_tab), axis=0)
    if not full.any():
        raise RuntimeError(f"{s.name}: no lift-coefficient range is trimmable at every Mach number")
    j0, j1 = np.flatnonzero(full)[[0, -1]]
    return {"aero_mach": mach_grid.astype(float), "aero_cl": AERO_CL[j0:j1 + 1].astype(float),
            "aero_cd": cd_tab[:, j0:j1 + 1], "aero_alpha_rad": al_tab[:, j0:j1 + 1],
            "aero_cl_max": cl_max}


# -- engines -------------------------------------------------------------------------------------
@dataclass
class EngineRow:
    thrust_lbf: np.ndarray     # (n_mach, n_lever)
    fuel_pps: np.ndarray
    ab_thrust_lbf: np.ndarray  # (n_mach,) afterburner, nan if none
    ab_fuel_pps: np.ndarray


def _mach_cap(name: str, table_end: float) -> float:
    """Highest Mach identified: the registry's cap (where the data end), else the grid's end."""
    cap = facts(name).mach_cap
    return table_end if cap is None else cap


def engine_mach(name: str) -> np.ndarray:
    return ENG_MACH[ENG_MACH <= _mach_cap(name, ENG_MACH[-1]) + 1e-9]


def aero_mach(name: str) -> np.ndarray:
    return AERO_MACH[AERO_MACH <= _mach_cap(name, AERO_MACH[-1]) + 1e-9]


def _engine_row(args) -> EngineRow:
    name, h_ft, levers = args
    mach_grid = engine_mach(name)
    s = Session(name)
    top = dry_lever_max(s)
    thr = np.zeros((len(mach_grid), len(levers)))
    ff = np.zeros_like(thr)
    ab_t = np.full(len(mach_grid), np.nan)
    ab_f = np.full(len(mach_grid), np.nan)
    for i, mach in enumerate(mach_grid):
        s.set_ic(h_ft * FT_TO_M, float(mach), lever=0.0)
        s.freeze()
        for j, lv in enumerate(levers):  # ascending: each step spools from the last one
            s.set_lever(float(lv))
            s.settle_engines()
            thr[i, j], ff[i, j] = s.thrust_lbf(), s.fuel_flow_pps()
        if top < 1.0:
            s.set_lever(1.0)
            s.settle_engines()
            ab_t[i], ab_f[i] = s.thrust_lbf(), s.fuel_flow_pps()
        s.freeze(False)
    return EngineRow(thr, ff, ab_t, ab_f)


def sweep_engines(name: str, workers: int = 2, progress=None) -> dict[str, np.ndarray]:
    s = Session(name)
    top = dry_lever_max(s)
    # N2 seeks idle + lever (max - idle) and thrust goes with N2norm^2, so these levers land near
    # the tau grid; the measured tau at each point is used, not this guess.
    levers = top * np.sqrt(ENG_TAU)
    jobs = [(name, float(h), levers) for h in ENG_ALTITUDE_FT]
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
    if np.any(span <= 0):
        raise RuntimeError(f"{name}: maximum dry thrust not above idle somewhere in the grid")
    tau_meas = (thr - t_idle[..., None]) / span[..., None]
    if np.any(np.diff(tau_meas, axis=-1) <= 0):
        raise RuntimeError(f"{name}: thrust is not increasing with lever everywhere")
    # fuel flow onto the uniform tau grid, per (h, M) point, through the measured tau
    ff_tau = np.empty_like(ff)
    for idx in np.ndindex(*ff.shape[:2]):
        ff_tau[idx] = np.interp(ENG_TAU, tau_meas[idx], ff[idx])
    tau_of_lever = tau_meas.reshape(-1, len(levers)).mean(axis=0)
    tau_of_lever[0], tau_of_lever[-1] = 0.0, 1.0
    out = {
        "eng_altitude_m": ENG_ALTITUDE_FT * FT_TO_M, "eng_mach": engine_mach(name).astype(float),
        "eng_tau": ENG_TAU.astype(float), "eng_thrust_idle_N": t_idle, "eng_thrust_mil_N": t_mil,
        "eng_fuel_flow_N_per_s": ff_tau, "eng_lever": levers, "eng_tau_of_lever": tau_of_lever,
        "eng_tau_spread": tau_meas.reshape(-1, len(levers)).std(axis=0),
        "eng_thrust_N_raw": thr, "eng_fuel_flow_N_per_s_raw": ff,
    }
    if top < 1.0:
        out["eng_thrust_ab_N"] = np.stack([r.ab_thrust_lbf for r in rows]) * LBF_TO_N
        out["eng_fuel_flow_ab_N_per_s"] = np.stack([r.ab_fuel_pps for r in rows]) * PPS_TO_N_PER_S
    return out


# -- all of it -----------------------------------------------------------------------------------
def identify(name: str, workers: int = 2, progress=None) -> RawTables:
    t0 = time.time()
    s = Session(name)
    arrays = {}
    arrays.update(sweep_atmosphere(s))
    arm = thrust_pitch_arm_ft(s)
    arrays.update(sweep_aero(s, arm))
    arrays.update(sweep_engines(name, workers=workers, progress=progress))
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
        "dry_lever_max": dry_lever_max(s),
        "date_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "identification_s": round(time.time() - t0, 2),
        "grids": {
            "atmosphere_altitude_m": [float(ATM_ALTITUDE_FT[0] * FT_TO_M), float(ATM_ALTITUDE_FT[-1] * FT_TO_M),
                                      len(ATM_ALTITUDE_FT)],
            "engine_altitude_m": [float(ENG_ALTITUDE_FT[0] * FT_TO_M), float(ENG_ALTITUDE_FT[-1] * FT_TO_M),
                                  len(ENG_ALTITUDE_FT)],
            "engine_mach": [float(arrays["eng_mach"][0]), float(arrays["eng_mach"][-1]), len(arrays["eng_mach"])],
            "engine_thrust_fraction": [0.0, 1.0, len(ENG_TAU)],
            "aero_mach": [float(arrays["aero_mach"][0]), float(arrays["aero_mach"][-1]), len(arrays["aero_mach"])],
            "aero_alpha_deg": [float(AERO_ALPHA_DEG[0]), float(AERO_ALPHA_DEG[-1]), len(AERO_ALPHA_DEG)],
            "aero_cl": [float(arrays["aero_cl"][0]), float(arrays["aero_cl"][-1]), len(arrays["aero_cl"])],
            "aero_altitude_m": AERO_ALTITUDE_M,
        },
        "tau_of_lever_spread_max": float(np.max(arrays["eng_tau_spread"])),
    }
    if name == "F4PM" and DATA_FILE.is_file():
        prov["data_file"] = {"path": DATA_FILE_REL, "sha256": sha256_file(DATA_FILE)}
    return RawTables(arrays, prov)
