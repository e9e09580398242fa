"""A profile checked against itself and the aircraft model it will be flown on, before flying.

`Profile.validate` checks each segment's form; this module checks what only the whole profile
and the model can say (DESIGN 5.6): that the profile was planned for this aircraft and these
identified tables, that its predictions are consistent with each other and physically possible,
that every target lies in the model's envelope, and that each segment starts where the previous
one ended. `check_against(profile, model)` raises one `ProfileError` line naming what is wrong
and what is allowed; the simulator calls it once, before anything flies.

Units as in `planner.profile`: m, s, N (fuel as weight), N/m costs.
"""
from __future__ import annotations

import hashlib
import json

import numpy as np

from aircraft.model import AircraftModel
from aircraft.units import G0_M_PER_S2

from .dynamics import specific_energy_m
from .profile import Profile, ProfileError, Segment

# Relative tolerance of the top-level cost against its segments' sum: the planner writes both
# from the same floats in repr precision, so only summation order differs (~1e-15); 1e-6 leaves
# room for a hand-rounded file without letting a changed number through.
COST_REL_TOL = 1e-6
# Relative tolerance of weight_N against the model's weight: both come from the same identified
# provenance (one float); 1e-6 allows a rounded file, not another loading (1 lb in 41,000 is 2.4e-5).
WEIGHT_REL_TOL = 1e-6
# Lowest altitude a target may have (m): JSBSim's ground is at 0 m, and the guidance laws'
# transient altitude errors reach about 100 m (a 300 m altitude step); 300 m keeps them airborne.
ALTITUDE_FLOOR_M = 300.0
# How far a segment may start from the previous segment's end (m of altitude and of specific
# energy): the planner makes consecutive segments meet at the same command altitude, up to the
# collocation's end tolerance and the command tables' interpolation (metres); 250 m is beyond any
# planner rounding and well below a real jump (a hold at 100 m after an 8.9 km start).
CONTINUITY_TOL_M = 250.0
# Slack on the mean speed R / t of a segment against the speeds the model's Mach range allows at
# its altitudes: a climbing or diving path flies slower over the ground than along it (cos gamma)
# and the energy varies within a segment; a factor of 2 keeps the check to nonsense (1 s for 60 km).
SPEED_SLACK = 2.0
# Relative slack of a relaxation cycle's zeroth-order cost under min c_ch over [E1, E2]: the
# chattering bound is exact only to the hull's resolution (grid hull, Newton-polished tangent:
# ~1e-5 relative); 0.1 % is beyond that and far below any tampering that matters.
CHATTERING_REL_TOL = 1e-3
# Energies (m) at which c_ch is evaluated over [E1, E2] (0.4-0.6 s for the five, vectorised): c_ch(E) is
# smooth over a cycle's few km, so its minimum there is within the tolerance above of the grid's.
CHATTERING_SAMPLES = 5
# Largest ratio of the zeroth-order cost to the finite-transient one. The zeroth order gives the
# transients A and C no range and charges only their zero-range cost, so it lies below the finite
# figure by the transients' share (their range is a few % of the cycle's; the planner's optima
# differ by < 5 %); it can lie above only by what the finite transients save on that range, which
# is bounded by the whole transient cost. A factor 1.5 is beyond any planned cycle and refuses a
# tampered figure (x 2 or more) without needing the planner's transient tables.
ZEROTH_ORDER_MAX_RATIO = 1.5
# Relative tolerance of a hold segment's predicted fuel against level-flight fuel flow x time:
# the planner's steady state is the same model's level flight at the same (h, M) (agreement to
# ~1e-6, its own solver tolerance); 2 % leaves room for a hold planned with a rounded Mach or
# altitude in a hand-made file, and refuses a fuel that is wrong by any amount that would matter.
HOLD_FUEL_REL_TOL = 0.02
# Relative tolerance of command and track segments' fuel against the model. The brief's idle
# floor (fuel flow at tau = 0 x time) is physically right but empty for these models: their
# identified idle fuel flow is ~3e-4 N/s, so 1 N over a minute passes it. Each law flies a known
# thrust fraction, which gives a real bound: a command segment flies its fixed thrust_fraction,
# so it burns at least the least fuel flow at that tau over its table's states x time (a tau = 0
# segment reduces to the idle floor); a track segment flies its tau(R) table, so its fuel is
# close to the integral of F(h, M, tau) / V over its range table (planned profiles agree to
# <= 1.8 %: the collocation's energy is not quite frozen). 5 % is beyond both and refuses a
# fuel wrong by anything that matters.
FUEL_REL_TOL = 0.05


def tables_sha256(model: AircraftModel) -> str:
    """sha256 (hex) of the model's identification provenance, canonical JSON (sorted keys).

    The provenance holds the hashes of the XML files and data the tables were identified from,
    the jsbsim version, the grids and the identification time: a re-identification or another
    aircraft gives another hash."""
    text = json.dumps(model.provenance, sort_keys=True, separators=(",", ":"))   # strict: a value JSON
    # cannot hold would hash as its str() and make two different provenances equal
    return hashlib.sha256(text.encode()).hexdigest()


def check_against(profile: Profile, model: AircraftModel) -> Profile:
    """The profile itself if it can be honestly flown on `model`, else ProfileError (one line)."""
    profile.validate()
    _check_identity(profile, model)
    _check_predictions(profile, model)
    ends = [_check_envelope(f"segment {i} ({s.label})", s, model) for i, s in enumerate(profile.segments)]
    _check_continuity(profile, ends)
    for i, seg in enumerate(profile.segments):  # after the envelope: the model is read inside it
        _check_fuel(f"segment {i} ({seg.label})", seg, model)
    if profile.predicted_finite_cost_N_per_m is not None:
        _check_zeroth_order(profile, model)
    return profile


def _check_identity(profile: Profile, model: AircraftModel) -> None:
    if profile.aircraft != model.name:
        raise ProfileError(f"profile was planned for {profile.aircraft!r}, not for {model.name!r}; "
                           f"fly it on {profile.aircraft} or plan one for {model.name}")
    # an old profile without the hash is refused, not accepted on its name: the name alone cannot
    # tell a profile of the current tables from one of tables identified before a change of the
    # XML files, and a fresh profile costs one `plan --profile` (seconds for a steady one)
    if profile.tables_sha256 is None:
        raise ProfileError("profile has no tables_sha256 (written before profiles carried it); "
                           f"re-plan it with `cruise-dash plan --aircraft {model.name} --profile ...`")
    want = tables_sha256(model)
    if profile.tables_sha256 != want:
        raise ProfileError(f"profile tables_sha256 {profile.tables_sha256[:12]}... differs from the "
                           f"{model.name} tables installed ({want[:12]}...); re-plan it on these tables")
    w = float(model.weight_N)
    if abs(profile.weight_N - w) > WEIGHT_REL_TOL * w:
        raise ProfileError(f"profile weight_N {profile.weight_N!r} differs from the {model.name} weight "
                           f"{w:.3f} N (allowed: within {WEIGHT_REL_TOL:g} relative)")


def _check_predictions(profile: Profile, model: AircraftModel) -> None:
    for i, s in enumerate(profile.segments):
        p = s.predicted
        if not (p.range_m > 0 and p.time_s > 0):
            raise ProfileError(f"segment {i} ({s.label}): predicted range_m and time_s must be > 0, "
                               f"got {p.range_m!r} m and {p.time_s!r} s")
        v_lo, v_hi = _speed_range_m_s(s, model)
        v = p.range_m / p.time_s
        if not (v_lo / SPEED_SLACK <= v <= v_hi * SPEED_SLACK):
            raise ProfileError(f"segment {i} ({s.label}): predicted mean speed {v:.4g} m/s (range / time) "
                               f"is outside {v_lo / SPEED_SLACK:.0f} to {v_hi * SPEED_SLACK:.0f} m/s "
                               f"(the model's Mach range at the segment's altitudes, x/÷ {SPEED_SLACK:g})")
    total = profile.cycle_cost_N_per_m()
    # a relaxation profile's own figure is the zeroth order; the sum of its segments is the
    # finite-transient figure, so that is the one that must agree
    name, top = ("predicted_finite_cost_N_per_m", profile.predicted_finite_cost_N_per_m)
    if top is None:
        name, top = "predicted_cost_N_per_m", profile.predicted_cost_N_per_m
    if not (np.isfinite(top) and abs(top - total) <= COST_REL_TOL * abs(total)):
        raise ProfileError(f"profile {name} {top!r} disagrees with its segments' sum {total!r} N/m "
                           f"(allowed: within {COST_REL_TOL:g} relative)")


def _segment_states(s: Segment, model: AircraftModel) -> tuple[np.ndarray, np.ndarray]:
    """(altitudes m, Mach numbers) at a segment's table points (in the envelope: checked before)."""
    hs = np.asarray(_altitudes_m(s), float)
    if s.law == "hold":
        return hs, np.array([s.mach])
    es = np.asarray(s.energy_table_m if s.law == "command" else s.track_energies_m(), float)
    return hs, np.sqrt(2 * G0_M_PER_S2 * (es - hs)) / np.asarray(model.sound_speed_m_s(hs), float)


def _check_fuel(where: str, s: Segment, model: AircraftModel) -> None:
    """A segment's predicted fuel (N) against the model: a hold burns level-flight fuel flow x
    time; a command segment at least its thrust fraction's least fuel flow over its table x time;
    a track segment its fuel flow integrated over its range table (see FUEL_REL_TOL)."""
    p = s.predicted
    h, mach = _segment_states(s, model)
    if s.law == "hold":
        want = float(np.asarray(model.level_flight(h[0], mach[0]).fuel_flow_N_per_s)) * p.time_s
        if abs(p.fuel_N - want) > HOLD_FUEL_REL_TOL * want:
            raise ProfileError(f"{where}: predicted fuel {p.fuel_N:.6g} N differs from level flight at "
                               f"h {h[0]:.0f} m, Mach {mach[0]:.3f} for {p.time_s:.6g} s ({want:.6g} N); "
                               f"allowed: within {HOLD_FUEL_REL_TOL:.0%}")
        return
    tau = np.asarray(s.thrust_fraction_track if s.law == "track" else [s.thrust_fraction] * len(h), float)
    flow = np.asarray(model.fuel_flow_N_per_s(h, mach, tau), float)
    if s.law == "command":
        least = float(np.min(flow)) * p.time_s * (1 - FUEL_REL_TOL)
        if p.fuel_N < least:
            raise ProfileError(f"{where}: predicted fuel {p.fuel_N:.6g} N is below the least fuel flow at "
                               f"tau {s.thrust_fraction:.3f} over its table ({np.min(flow):.4g} N/s) x "
                               f"{p.time_s:.6g} s; allowed: >= {least:.6g} N (less {FUEL_REL_TOL:.0%})")
        return
    # dt/dR = 1 / (V cos(gamma)): the periodic optimum climbs and dives at up to 0.4 rad (8 %)
    ground_speed = mach * np.asarray(model.sound_speed_m_s(h), float) * np.cos(np.asarray(s.gamma_track_rad, float))
    want = float(np.trapezoid(flow / ground_speed, np.asarray(s.range_table_m, float)))
    if abs(p.fuel_N - want) > FUEL_REL_TOL * want:
        raise ProfileError(f"{where}: predicted fuel {p.fuel_N:.6g} N differs from the model's fuel along its "
                           f"track ({want:.6g} N, F(h, M, tau) / (V cos gamma) over range); allowed: within "
                           f"{FUEL_REL_TOL:.0%}")


def _check_zeroth_order(profile: Profile, model: AircraftModel) -> None:
    """A relaxation profile's zeroth-order cost between min c_ch over its cycle's energies (a
    closed cycle cannot beat the chattering bound) and ZEROTH_ORDER_MAX_RATIO x its finite cost."""
    from .hodograph import chattering_points  # the hull is loaded only for relaxation profiles

    e1, e2 = profile.notes.get("E1_m"), profile.notes.get("E2_m")
    if not (_is_number(e1) and _is_number(e2) and e1 < e2):
        raise ProfileError(f"relaxation profile notes need numbers E1_m < E2_m (m), got {e1!r:.30} and {e2!r:.30}")
    j, finite = profile.predicted_cost_N_per_m, profile.predicted_finite_cost_N_per_m
    pts = chattering_points(model, np.linspace(e1, e2, CHATTERING_SAMPLES), profile.theta_N_per_s)
    c_ch = min((p.cost_N_per_m for p in pts if p.feasible), default=np.nan)
    if not np.isfinite(c_ch):
        raise ProfileError(f"relaxation cycle {e1:.0f} to {e2:.0f} m: no chattering bound there "
                           "(the hodograph has no hull at r = 0); allowed: a cycle where chattering exists")
    lo = c_ch * (1 - CHATTERING_REL_TOL)
    if not (np.isfinite(j) and j >= lo):
        raise ProfileError(f"profile predicted_cost_N_per_m {j!r} is below the chattering bound "
                           f"{c_ch:.6g} N/m over E {e1:.0f} to {e2:.0f} m; allowed: >= {lo:.6g} N/m")
    hi = ZEROTH_ORDER_MAX_RATIO * finite
    if j > hi:
        raise ProfileError(f"profile predicted_cost_N_per_m {j!r} is over {ZEROTH_ORDER_MAX_RATIO:g} x its "
                           f"finite-transient cost {finite:.6g} N/m; allowed: <= {hi:.6g} N/m")


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and bool(np.isfinite(v))


def _altitudes_m(s: Segment) -> list[float]:
    if s.law == "hold":
        return [s.altitude_m]
    if s.law == "command":
        return list(s.altitude_table_m)
    return list(s.altitude_track_m)


def _speed_range_m_s(s: Segment, model: AircraftModel) -> tuple[float, float]:
    """Least and greatest true airspeed (m/s) the model's Mach range allows at the segment's altitudes."""
    h = np.clip(np.asarray(_altitudes_m(s), float), *model.altitude_range_m)
    a = np.asarray(model.sound_speed_m_s(h), float)
    m_lo, m_hi = model.mach_range
    return float(np.min(a) * m_lo), float(np.max(a) * m_hi)


def _check_envelope(where: str, s: Segment, model: AircraftModel) -> tuple[tuple[float, float], tuple[float, float]]:
    """Raise ProfileError if a target leaves the model's tables; ((h, E) at start, (h, E) at end) in m."""
    h_lo, h_hi = model.altitude_range_m
    floor = max(h_lo, ALTITUDE_FLOOR_M)
    hs = np.asarray(_altitudes_m(s), float)
    if hs.min() < floor or hs.max() > h_hi:
        raise ProfileError(f"{where}: altitudes {hs.min():.0f} to {hs.max():.0f} m leave the {model.name} "
                           f"envelope; allowed {floor:.0f} to {h_hi:.0f} m")
    if s.law == "hold":
        machs = np.array([s.mach])
        e = float(specific_energy_m(s.altitude_m, s.mach * float(model.sound_speed_m_s(s.altitude_m))))
        ends = ((s.altitude_m, e), (s.altitude_m, e))
    else:
        if s.law == "track" and not s.speed_track_m_s and not np.isfinite(
                s.energy_m if s.energy_m is not None else np.nan):
            raise ProfileError(f"{where}: track needs a finite energy_m (or a speed_track_m_s)")
        es = np.asarray(s.energy_table_m if s.law == "command" else s.track_energies_m(), float)
        if np.any(es <= hs):
            raise ProfileError(f"{where}: altitude at or above the specific energy (no speed left); "
                               "allowed: altitude < energy everywhere")
        machs = np.sqrt(2 * G0_M_PER_S2 * (es - hs)) / np.asarray(model.sound_speed_m_s(hs), float)
        ends = _command_ends(where, s, es, hs) if s.law == "command" else ((hs[0], es[0]), (hs[-1], es[-1]))
    m_lo, m_hi = model.mach_range
    if machs.min() < m_lo or machs.max() > m_hi:
        raise ProfileError(f"{where}: Mach {machs.min():.3f} to {machs.max():.3f} leaves the {model.name} "
                           f"tables; allowed {m_lo:.3f} to {m_hi:.3f}")
    return ends


def _command_ends(where, s: Segment, es, hs):
    """A command segment runs along its table toward end.energy_m: start at the other end."""
    e_end = s.end.energy_m
    if not es[0] <= e_end <= es[-1]:
        raise ProfileError(f"{where}: end energy {e_end:.0f} m is outside its command table "
                           f"({es[0]:.0f} to {es[-1]:.0f} m)")
    e_start = es[0] if s.end.direction > 0 else es[-1]
    return ((float(np.interp(e_start, es, hs)), e_start), (float(np.interp(e_end, es, hs)), e_end))


def _check_continuity(profile: Profile, ends) -> None:
    """Each segment starts where the previous ended, the first where the profile starts, and the
    cycle closes (the last ends where the first starts: the cycle is flown repeatedly)."""
    segs = profile.segments
    h0 = profile.initial_altitude_m
    checks = [("the profile's initial altitude", h0, None, 0)]
    checks += [(f"segment {i - 1} ({segs[i - 1].label})'s end", ends[i - 1][1][0], ends[i - 1][1][1], i)
               for i in range(1, len(segs))]
    if len(segs) > 1:
        checks.append((f"the last segment ({segs[-1].label})'s end", ends[-1][1][0], ends[-1][1][1], 0))
    for what, h, e, i in checks:
        hs, es = ends[i][0]
        if abs(hs - h) > CONTINUITY_TOL_M or (e is not None and abs(es - e) > CONTINUITY_TOL_M):
            raise ProfileError(f"segment {i} ({segs[i].label}) starts at h {hs:.0f} m, E {es:.0f} m, not at "
                               f"{what} (h {h:.0f} m" + (f", E {e:.0f} m" if e is not None else "")
                               + f"); allowed: within {CONTINUITY_TOL_M:g} m")
