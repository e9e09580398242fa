"""Check the identified model against JSBSim trims at random points of the level-flight envelope."""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from .model import AircraftModel
from .registry import DEFAULT_ENERGY_RANGE_M, facts
from .session import Session
from .units import FT_TO_M, LBF_TO_N, PPS_TO_N_PER_S


@dataclass
class TrimComparison:
    altitude_m: float
    mach: float
    trimmed: bool
    fuel_flow_jsbsim_N_per_s: float = math.nan
    fuel_flow_model_N_per_s: float = math.nan
    drag_jsbsim_N: float = math.nan
    drag_model_N: float = math.nan
    lever_jsbsim: float = math.nan
    lever_model: float = math.nan
    alpha_jsbsim_rad: float = math.nan
    alpha_model_rad: float = math.nan
    failure: str = ""

    @property
    def fuel_flow_err_pct(self) -> float:
        return 100 * (self.fuel_flow_model_N_per_s / self.fuel_flow_jsbsim_N_per_s - 1)

    @property
    def drag_err_pct(self) -> float:
        return 100 * (self.drag_model_N / self.drag_jsbsim_N - 1)


JSBSIM_TRIM_CL_SHARE = 0.97   # the check's points keep this far below the CL JSBSim's trim reached


def sample_envelope(model: AircraftModel, n: int, seed: int = 20261212,
                    energy_range_m=DEFAULT_ENERGY_RANGE_M, tau_margin: float = 0.03):
    """`n` seeded random (h, M) points where the model says dry level flight exists.

    Points are drawn uniformly in (E, h) over the energy range, and kept when the model's level
    flight is feasible with the thrust fraction and CL away from their limits: below 0.9 CL_max,
    and where the identification measured the lift coefficient JSBSim's own trim reaches
    (`envelope.jsbsim_trim`, aircraft.identification.jsbsim_trim_limit), below
    JSBSIM_TRIM_CL_SHARE of it.
    """
    rng = np.random.default_rng(seed)
    trim = (model.provenance.get("envelope") or {}).get("jsbsim_trim")
    cl_trim = JSBSIM_TRIM_CL_SHARE * trim["lift_coefficient"] if trim else np.inf
    h_lo, h_hi = model.altitude_range_m
    m_lo, m_hi = model.mach_range
    out = []
    while len(out) < n:
        e = rng.uniform(*energy_range_m, 400)
        h = rng.uniform(h_lo, np.minimum(h_hi, e))
        mach = model.speed_from_energy_m_s(e, h) / model.sound_speed_m_s(h)
        ok = (mach > m_lo + 0.02) & (mach < m_hi - 0.02)
        h, mach = h[ok], mach[ok]
        lf = model.level_flight(h, mach)
        good = lf.feasible & (lf.thrust_fraction > tau_margin) & (lf.thrust_fraction < 1 - tau_margin) \
            & (lf.lift_coefficient < np.minimum(0.9 * model.cl_max(mach), cl_trim))
        out.extend(zip(h[good], mach[good], strict=True))
    return out[:n]


def trim_and_measure(session: Session, altitude_m: float, mach: float, lever_guess: float = 0.5) -> dict:
    """Full JSBSim trim in level flight, then fuel flow settled with the airframe frozen.

    SI out. The fuel flow is what the tanks lose (Session.fuel_flow_pps: engines plus the tanks'
    external drain, F4PM's T / Isp), read after settling because JSBSim computes no fuel in trim.
    """
    session.set_ic(altitude_m, mach, lever=lever_guess)
    session.trim()  # raises RuntimeError (jsbsim.TrimFailureError) on failure
    session.freeze()
    session.settle_engines()
    out = {
        "fuel_flow_N_per_s": session.fuel_flow_pps() * PPS_TO_N_PER_S,
        "drag_N": session["forces/fwx-aero-lbs"] * LBF_TO_N,
        "lever": session["fcs/throttle-cmd-norm[0]"],
        "alpha_rad": session["aero/alpha-rad"],
        "speed_m_s": session["velocities/vt-fps"] * FT_TO_M,
        "thrust_N": session.thrust_lbf() * LBF_TO_N,
    }
    session.freeze(False)
    return out


def check_model(model: AircraftModel, points: int = 25, seed: int = 20261212) -> list[TrimComparison]:
    """The model against `points` JSBSim trims drawn inside its plans' envelope (the registry's
    energy range, else the measured one, and below the plans' altitude cap)."""
    s = Session(model.name)
    results = []
    for h, mach in sample_envelope(model, points, seed, energy_range_m=facts(model.name).energy_range_m):
        lf = model.level_flight(h, mach)
        c = TrimComparison(float(h), float(mach), False, fuel_flow_model_N_per_s=float(lf.fuel_flow_N_per_s),
                           drag_model_N=float(lf.drag_N), lever_model=float(lf.lever),
                           alpha_model_rad=float(lf.alpha_rad))
        try:
            j = trim_and_measure(s, h, mach, float(lf.lever))
        except RuntimeError as e:
            c.failure = f"trim failed: {str(e).splitlines()[0] if str(e) else type(e).__name__}"
            results.append(c)
            continue
        c.trimmed = True
        c.fuel_flow_jsbsim_N_per_s = j["fuel_flow_N_per_s"]
        c.drag_jsbsim_N = j["drag_N"]
        c.lever_jsbsim = j["lever"]
        c.alpha_jsbsim_rad = j["alpha_rad"]
        results.append(c)
    return results


def summarise(name: str, results: list[TrimComparison]) -> dict:
    import jsbsim

    ok = [r for r in results if r.trimmed]
    ff = np.array([abs(r.fuel_flow_err_pct) for r in ok])
    dr = np.array([abs(r.drag_err_pct) for r in ok])
    lv = np.array([abs(r.lever_model - r.lever_jsbsim) for r in ok])
    al = np.array([abs(r.alpha_model_rad - r.alpha_jsbsim_rad) for r in ok])
    return {
        "aircraft": name,
        "points": len(ok),
        "trim_failures": len(results) - len(ok),
        "fuel_flow_err_median_pct": float(np.median(ff)) if ok else math.nan,
        "fuel_flow_err_max_pct": float(np.max(ff)) if ok else math.nan,
        "drag_err_max_pct": float(np.max(dr)) if ok else math.nan,
        "drag_err_median_pct": float(np.median(dr)) if ok else math.nan,
        "lever_err_max": float(np.max(lv)) if ok else math.nan,
        "alpha_err_max_deg": float(np.degrees(np.max(al))) if ok else math.nan,
        "jsbsim_version": jsbsim.__version__,
        "comparisons": [dict(asdict(r), fuel_flow_err_pct=r.fuel_flow_err_pct if r.trimmed else None,
                             drag_err_pct=r.drag_err_pct if r.trimmed else None) for r in results],
    }
