"""A profile checked against itself and the aircraft model it will be flown on, before flying.

`Profile.validate` checks each segment's form; this module checks what only the whole profile
and the model can say (docs/design.md §5.6): that the profile was planned for this aircraft and these
identified tables, that its predictions are consistent with each other and physically possible,
that every target lies in the model's envelope, that each segment starts where the previous
one ended (the first where the initial altitude and Mach put it), and that each segment's
predicted range, time and fuel are what its own guidance law gives on the model (`law_prediction`:
a hold's range / V and level-flight fuel flow, a command segment's W / (T - D) over its energies
at its thrust fraction, a track's dR / (V cos gamma) along its tables, whose altitude, flight-path
angle and load factor must obey dh/dR = tan gamma and dgamma/dR = g0 / V^2 (n / cos gamma - 1)).
`check_against(profile, model)` raises one `ProfileError` line naming what is wrong and what is
allowed; the simulator calls it once, before anything flies.

Units as in `planner.profiles.profile`: m, s, N (fuel as weight), N/m costs.
"""
from __future__ import annotations

import numpy as np

from aircraft.model import AircraftModel, tables_sha256
from aircraft.units import G0_M_PER_S2
from planner.ocp.dynamics import specific_energy_m
from planner.profiles.profile import Prediction, Profile, ProfileError, Segment
from planner.tolerances import switch_energy_tolerance_m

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
# Relative tolerance of a track segment's fuel against its fuel flow F(h, M, tau) / (V cos gamma)
# integrated over its range table (planned profiles agree to <= 1.8 %: the collocation's energy
# is not quite frozen); 5 % refuses a fuel wrong by anything that matters.
FUEL_REL_TOL = 0.05
# Relative tolerance of a range the planner writes more than once (a hold's or a track's end.range_m,
# predicted range_m and the end of its range table): one float written two or three times; 0.1 %
# allows a hand-rounded file and refuses any slip of a digit or a unit.
RANGE_REL_TOL = 1e-3
# Relative tolerance of a hold's and a track's predicted time against range / V at the hold's (h, M)
# and against dR / (V cos gamma) integrated over the track's tables: planned profiles agree to
# 4e-5 (F4PM and F4N, theta 0 and 1.6 kg/s, quick plans); 1 % allows rounding and refuses a slip.
TIME_REL_TOL = 0.01
# Relative tolerance of a command segment's predicted range, time and fuel against W / (T - D)
# integrated over its energies at its fixed thrust fraction, the law it flies. The planner
# integrated along tau_c(E) and writes the mean of tau_c over the segment: F4N's partial-thrust
# command points then differ by 0.75 % in range and 3.4 % in fuel (theta 0, quick plan), F4PM's
# tau = 0 and 1 by < 1e-4; 10 % is beyond that and refuses a slip of a digit or of a unit.
COMMAND_LAW_REL_TOL = 0.10
# Fuel (N) below which the relative fuel tolerances are not applied: a coast at tau = 0 burns F4PM's
# identified idle flow (~3e-4 N/s), ~0.1 N in a few minutes; 0.01 N (1 g) is rounding.
FUEL_ABS_TOL_N = 0.01
# How far a relaxation profile's notes dE_m may be from E2_m - E1_m (m): the planner writes E2_m as
# E1_m + dE_m; 1 m allows values rounded to metres.
NOTES_SPAN_TOL_M = 1.0
# Energy points at which a command segment's law is integrated (trapezoid): the planner's tables
# (PCHIP on a 10 m grid) and this agree to < 1e-5 relative over a few km of energy.
COMMAND_LAW_POINTS = 401
# A hold's planned thrust fraction against the model's level-flight tau at its (h, M): the planner
# writes that tau itself (agreement to float rounding); 0.02 allows a value rounded to two
# decimals and refuses a slip (2.54 or 0.0254 for 0.254).
HOLD_TAU_TOL = 0.02
# Largest departure of a track's altitude table from h(0) + integral of tan(gamma) dR (m): a fixed
# part plus a share of the table's altitude span. Planned tracks (Hermite-Simpson nodes,
# trapezoid here) depart by <= 7.4 m on a 6.4 km span (the periodic optimum's quick mesh) and
# < 1 m elsewhere; 10 m + 1 % refuses a gamma scaled by 10, 0.1 or a unit (deg) on any of them.
GAMMA_ALTITUDE_TOL_M = 10.0
GAMMA_ALTITUDE_TOL_SHARE = 0.01
# The same for the flight-path angle against gamma(0) + integral of g0 / V^2 (n / cos gamma - 1) dR
# (rad): planned tracks depart by <= 0.0025 rad on a 0.68 rad span.
LOAD_FACTOR_GAMMA_TOL_RAD = 0.01
LOAD_FACTOR_GAMMA_TOL_SHARE = 0.02


def check_against(profile: Profile, model: AircraftModel) -> Profile:
    """The profile itself if it can be honestly flown on `model`, else ProfileError (one line)."""
    profile.validate()
    _check_identity(profile, model)
    _check_predictions(profile, model)
    start = _initial_state(profile, model)
    ends = [_check_envelope(f"segment {i} ({s.label})", s, model) for i, s in enumerate(profile.segments)]
    _check_continuity(profile, start, ends)
    for i, seg in enumerate(profile.segments):  # after the envelope: the model is read inside it
        _check_law(f"segment {i} ({seg.label})", seg, model)
    if profile.method == "relaxation" or profile.predicted_finite_cost_N_per_m is not None:
        _check_cycle_notes(profile, ends)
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


def law_prediction(where: str, s: Segment, model: AircraftModel) -> Prediction:
    """Fuel (N), time (s) and range (m) of a segment as its own guidance law flies it on `model`
    (module docstring); ProfileError where the law cannot fly it (a command segment whose thrust
    fraction cannot move the energy toward its end). The segment is in the envelope (checked before)."""
    if s.law == "hold":
        lf = model.level_flight(s.altitude_m, s.mach)
        t = s.end.range_m / (s.mach * float(model.sound_speed_m_s(s.altitude_m)))
        return Prediction(fuel_N=float(np.asarray(lf.fuel_flow_N_per_s)) * t, time_s=t, range_m=s.end.range_m)
    if s.law == "command":
        return _command_law(where, s, model)
    h, mach = _segment_states(s, model)
    r = np.asarray(s.range_table_m, float)
    # dt/dR = 1 / (V cos(gamma)): the periodic optimum climbs and dives at up to 0.4 rad (8 %)
    ground_speed = mach * np.asarray(model.sound_speed_m_s(h), float) * np.cos(np.asarray(s.gamma_track_rad, float))
    flow = np.asarray(model.fuel_flow_N_per_s(h, mach, np.asarray(s.thrust_fraction_track, float)), float)
    return Prediction(fuel_N=float(np.trapezoid(flow / ground_speed, r)),
                      time_s=float(np.trapezoid(1 / ground_speed, r)), range_m=float(r[-1] - r[0]))


def _command_law(where: str, s: Segment, model: AircraftModel) -> Prediction:
    """Level flight along h_c(E) at the segment's fixed tau from its start energy to end.energy_m:
    dR/dE = W / |T cos(alpha) - D|, dt = dR / V, dfuel = F dt (planner.methods.transitions' law)."""
    es, hs = np.asarray(s.energy_table_m, float), np.asarray(s.altitude_table_m, float)
    e_from = es[0] if s.end.direction > 0 else es[-1]
    e = np.linspace(e_from, s.end.energy_m, COMMAND_LAW_POINTS)
    h = np.interp(e, es, hs)
    v = np.sqrt(2 * G0_M_PER_S2 * (e - h))
    mach = v / np.asarray(model.sound_speed_m_s(h), float)
    tau = np.full_like(e, s.thrust_fraction)
    _, _, excess, _ = model.forces(h, mach, tau, 1.0)
    excess = np.asarray(excess, float)
    if np.any(s.end.direction * excess <= 0):
        k = int(np.flatnonzero(s.end.direction * excess <= 0)[0])
        way = "rise" if s.end.direction > 0 else "fall"
        raise ProfileError(f"{where}: at thrust_fraction {s.thrust_fraction:.3f} the energy cannot {way} along "
                           f"its table (T - D = {excess[k]:.4g} N at E {e[k]:.0f} m, h {h[k]:.0f} m); allowed: a "
                           f"thrust fraction that moves the energy toward end.energy_m {s.end.energy_m:.0f} m")
    dr_de = float(model.weight_N) / np.abs(excess)
    de = np.abs(e - e_from)
    flow = np.asarray(model.fuel_flow_N_per_s(h, mach, tau), float)
    return Prediction(fuel_N=float(np.trapezoid(dr_de * flow / v, de)), time_s=float(np.trapezoid(dr_de / v, de)),
                      range_m=float(np.trapezoid(dr_de, de)))


# (tolerance on range, on time, on fuel) of each law's predictions against law_prediction, and how
# the law computes them (for the message)
LAW_TOLERANCES = {"hold": (RANGE_REL_TOL, TIME_REL_TOL, HOLD_FUEL_REL_TOL),
                  "command": (COMMAND_LAW_REL_TOL, COMMAND_LAW_REL_TOL, COMMAND_LAW_REL_TOL),
                  "track": (RANGE_REL_TOL, TIME_REL_TOL, FUEL_REL_TOL)}
LAW_HOW = {"hold": "range end.range_m, time range / V at its h and Mach, fuel level-flight fuel flow x time",
           "command": "W / (T - D) over its energies at its thrust_fraction: range dR, time dR / V, fuel F dR / V",
           "track": "its range table: time dR / (V cos gamma), fuel F(h, M, tau) dR / (V cos gamma)"}


def _check_law(where: str, s: Segment, model: AircraftModel) -> None:
    """The segment's predicted range, time and fuel against its own law (`law_prediction`); a
    hold's planned tau against level flight; a track's tables against the point-mass kinematics."""
    if s.law == "hold" and s.thrust_fraction is not None:
        tau = float(np.asarray(model.level_flight(s.altitude_m, s.mach).thrust_fraction))
        if abs(s.thrust_fraction - tau) > HOLD_TAU_TOL:
            raise ProfileError(f"{where}: thrust_fraction {s.thrust_fraction:.4g} differs from level flight's "
                               f"{tau:.4f} at h {s.altitude_m:.0f} m, Mach {s.mach:.3f}; allowed: within "
                               f"{HOLD_TAU_TOL:g}")
    if s.law != "command":
        flown = s.end.range_m
        if abs(flown - s.predicted.range_m) > RANGE_REL_TOL * flown:
            raise ProfileError(f"{where}: end.range_m {flown:.6g} m (the range flown) differs from predicted "
                               f"range_m {s.predicted.range_m:.6g} m; allowed: within {RANGE_REL_TOL:.1%}")
        if s.law == "track" and abs(flown - (s.range_table_m[-1] - s.range_table_m[0])) > RANGE_REL_TOL * flown:
            raise ProfileError(f"{where}: end.range_m {flown:.6g} m differs from its range_table_m "
                               f"({s.range_table_m[0]:.6g} to {s.range_table_m[-1]:.6g} m); allowed: within "
                               f"{RANGE_REL_TOL:.1%}")
    if s.law == "track":
        _check_track_kinematics(where, s, model)
    law = law_prediction(where, s, model)
    for (name, unit), rel in zip((("range_m", "m"), ("time_s", "s"), ("fuel_N", "N")), LAW_TOLERANCES[s.law],
                                 strict=True):
        got, want = getattr(s.predicted, name), getattr(law, name)
        slack = rel * abs(want) + (FUEL_ABS_TOL_N if name == "fuel_N" else 0.0)
        if not abs(got - want) <= slack:
            raise ProfileError(f"{where}: predicted {name} {got:.6g} {unit} disagrees with its {s.law} law "
                               f"({want:.6g} {unit}; {LAW_HOW[s.law]}); allowed: within {rel:.1%}")


def _check_track_kinematics(where: str, s: Segment, model: AircraftModel) -> None:
    """dh/dR = tan(gamma) and dgamma/dR = g0 / V^2 (n / cos(gamma) - 1) along a track's tables,
    integrated by trapezoids from the table's first point."""
    r = np.asarray(s.range_table_m, float)
    h = np.asarray(s.altitude_track_m, float)
    gam = np.asarray(s.gamma_track_rad, float)
    if np.any(np.abs(gam) >= 0.5 * np.pi):
        raise ProfileError(f"{where}: gamma_track_rad reaches {np.max(np.abs(gam)):.4g} rad; allowed: |gamma| "
                           "< pi / 2 (in radians, not degrees)")
    dev = np.max(np.abs(h[0] + _cumulative(np.tan(gam), r) - h))
    allowed = GAMMA_ALTITUDE_TOL_M + GAMMA_ALTITUDE_TOL_SHARE * float(np.ptp(h))
    if dev > allowed:
        raise ProfileError(f"{where}: altitude_track_m and gamma_track_rad disagree: h(0) + integral of "
                           f"tan(gamma) dR departs from the altitude table by {dev:.0f} m; allowed: "
                           f"{allowed:.0f} m ({GAMMA_ALTITUDE_TOL_M:g} m + {GAMMA_ALTITUDE_TOL_SHARE:.0%} of its span)")
    if not s.load_factor_track:
        return
    e = np.asarray(s.track_energies_m(), float)
    v2 = 2 * G0_M_PER_S2 * (e - h)
    rate = G0_M_PER_S2 / v2 * (np.asarray(s.load_factor_track, float) / np.cos(gam) - 1.0)
    dev = np.max(np.abs(gam[0] + _cumulative(rate, r) - gam))
    allowed = LOAD_FACTOR_GAMMA_TOL_RAD + LOAD_FACTOR_GAMMA_TOL_SHARE * float(np.ptp(gam))
    if dev > allowed:
        raise ProfileError(f"{where}: load_factor_track and gamma_track_rad disagree: gamma(0) + integral of "
                           f"g0 / V^2 (n / cos gamma - 1) dR departs from the gamma table by {dev:.3g} rad; "
                           f"allowed: {allowed:.3g} rad ({LOAD_FACTOR_GAMMA_TOL_RAD:g} rad + "
                           f"{LOAD_FACTOR_GAMMA_TOL_SHARE:.0%} of its span)")


def _cumulative(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Trapezoid integral of y over x from x[0] at every x."""
    return np.concatenate([[0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(x))])


def _check_cycle_notes(profile: Profile, ends) -> None:
    """A relaxation profile's notes E1_m, E2_m (and dE_m) are its cycle's lowest and highest
    energies (the figures read them): at the segments' ends, and along every track's energies.

    The command-law cycle switches at its segments' ends (its tracks A and C hold one energy
    each). The realisable cycle (`planner.flyable.realisable_profile`) is one track over the whole
    period: both its ends lie at the period's start energy, and E1, E2 are pinned inside it at the
    thrust arc's ends, with every energy of the cycle within `switch_energy_tolerance_m(E2 - E1)`
    of [E1, E2] (`planner.methods.realisable.energy_window`): the allowed difference is that bound where
    it is the larger (F4PM's optimum, dE 5.6 km: 278 m)."""
    e1, e2 = profile.notes.get("E1_m"), profile.notes.get("E2_m")
    if not (_is_number(e1) and _is_number(e2) and e1 < e2):
        raise ProfileError(f"relaxation profile notes need numbers E1_m < E2_m (m), got {e1!r:.30} and {e2!r:.30}")
    energies = [e for (_, e_start), (_, e_end) in ends for e in (e_start, e_end)]
    energies += [float(e) for s in profile.segments if s.law == "track" for e in s.track_energies_m()]
    lo, hi = min(energies), max(energies)
    allowed = max(CONTINUITY_TOL_M, switch_energy_tolerance_m(e2 - e1))
    if abs(e1 - lo) > allowed or abs(e2 - hi) > allowed:
        raise ProfileError(f"profile notes E1_m {e1:.6g} m and E2_m {e2:.6g} m are not its cycle's energies "
                           f"({lo:.0f} to {hi:.0f} m at the segments' ends and along its tracks); allowed: within "
                           f"{allowed:.0f} m")
    de = profile.notes.get("dE_m")
    if de is not None and not (_is_number(de) and abs(de - (e2 - e1)) <= NOTES_SPAN_TOL_M):
        raise ProfileError(f"profile notes dE_m {de!r:.30} is not E2_m - E1_m ({e2 - e1:.6g} m); allowed: within "
                           f"{NOTES_SPAN_TOL_M:g} m")


def _check_zeroth_order(profile: Profile, model: AircraftModel) -> None:
    """A relaxation profile's zeroth-order cost between min c_ch over its cycle's energies (a
    closed cycle cannot beat the chattering bound) and ZEROTH_ORDER_MAX_RATIO x its finite cost."""
    from planner.methods.hodograph import chattering_points  # the hull is loaded only for relaxation profiles

    e1, e2 = profile.notes["E1_m"], profile.notes["E2_m"]   # numbers E1_m < E2_m (_check_cycle_notes)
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


def _initial_state(profile: Profile, model: AircraftModel) -> tuple[float, float]:
    """(h, E) in m where the flight starts: the initial altitude and Mach, in the model's envelope."""
    h, mach = profile.initial_altitude_m, profile.initial_mach
    h_lo, h_hi = model.altitude_range_m
    floor = max(h_lo, ALTITUDE_FLOOR_M)
    m_lo, m_hi = model.mach_range
    if not (floor <= h <= h_hi and m_lo <= mach <= m_hi):
        raise ProfileError(f"profile initial state h {h:.0f} m, Mach {mach:.3f} leaves the {model.name} envelope; "
                           f"allowed h {floor:.0f} to {h_hi:.0f} m, Mach {m_lo:.3f} to {m_hi:.3f}")
    return h, float(specific_energy_m(h, mach * float(model.sound_speed_m_s(h))))


def _check_continuity(profile: Profile, start: tuple[float, float], ends) -> None:
    """Each segment starts where the previous ended, the first where the profile starts (its
    initial altitude and the energy of its initial Mach there), and the cycle closes (the last
    ends where the first starts: the cycle is flown repeatedly)."""
    segs = profile.segments
    checks = [("the profile's initial state", *start, 0)]
    checks += [(f"segment {i - 1} ({segs[i - 1].label})'s end", ends[i - 1][1][0], ends[i - 1][1][1], i)
               for i in range(1, len(segs))]
    if len(segs) > 1:
        checks.append((f"the last segment ({segs[-1].label})'s end", ends[-1][1][0], ends[-1][1][1], 0))
    for what, h, e, i in checks:
        hs, es = ends[i][0]
        if abs(hs - h) > CONTINUITY_TOL_M or abs(es - e) > CONTINUITY_TOL_M:
            raise ProfileError(f"segment {i} ({segs[i].label}) starts at h {hs:.0f} m, E {es:.0f} m, not at "
                               f"{what} (h {h:.0f} m, E {e:.0f} m); allowed: within {CONTINUITY_TOL_M:g} m")
