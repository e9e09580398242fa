"""The curves drawn through an identification sweep's points (aircraft.sweep_curves), against
hand-worked functions and JSBSim's own FGTurbine: the idle fuel floor and the polar's corners."""
import casadi as ca
import numpy as np
import pytest

from aircraft import sweep_curves as sc
from aircraft.identification import AERO_ALPHA_DEG, ENG_TAU, ENG_TAU_FINE, dry_lever_max
from aircraft.session import Session
from aircraft.units import LBF_TO_N, PPS_TO_N_PER_S

FLOOR = 1.2


def _rising(tau):
    """A concave thrust x TSFC(N2) curve, as FGTurbine's (N/s)."""
    return 0.4 + 2.4 * tau - 0.7 * tau ** 2


def _true_fuel(tau):
    return np.maximum(FLOOR, _rising(tau))


def test_floor_and_rising_part_rebuild_a_moving_corner():
    """max(floor, rising) sampled on the sweep's thrust fractions: the rising part on the fine
    grid and the floor, joined by the smooth maximum, are within 0.1 % at the corner (the
    maximum's half width, 0.05 %, and the rising part's straight continuation across the corner's
    interval) and 0.01 % elsewhere; the linear interpolant the F-4s keep misses the corner by more."""
    tau_m = ENG_TAU.astype(float)
    ff = _true_fuel(tau_m)
    assert sc.floor_points(ff) >= 2
    assert sc.common_floor_N_per_s(np.stack([ff, ff])) == pytest.approx(FLOOR, rel=1e-12)
    rising = sc.rising_on_grid(ENG_TAU_FINE, tau_m, ff, on_floor=True)
    fine = np.linspace(0.0, 1.0, 4001)
    model = sc.smooth_max(np.interp(fine, ENG_TAU_FINE, rising), FLOOR, sc.FLOOR_SMOOTHING_REL * FLOOR)
    err = np.abs(model / _true_fuel(fine) - 1)
    corner = (2.4 - np.sqrt(2.4 ** 2 - 4 * 0.7 * (FLOOR - 0.4))) / (2 * 0.7)   # the rising part meets the floor
    assert err.max() <= sc.FLOOR_SMOOTHING_REL
    assert np.all(err[np.abs(fine - corner) > 0.05] < 1e-4)
    linear = np.interp(fine, tau_m, ff)
    assert np.max(np.abs(linear / _true_fuel(fine) - 1)) > 5 * err.max()


def test_floors_that_disagree_are_no_floor():
    ff = _true_fuel(ENG_TAU.astype(float))
    assert sc.common_floor_N_per_s(np.stack([ff, ff * 1.001])) is None
    assert sc.common_floor_N_per_s(np.stack([_rising(ENG_TAU.astype(float))])) is None   # never reaches one


def test_smooth_max_is_the_same_on_casadi_symbols():
    a = np.array([0.5, 1.19, 1.2, 1.21, 3.0])
    x = ca.MX.sym("x", 5)
    f = ca.Function("f", [x], [sc.smooth_max(x, FLOOR, 1e-3)])
    np.testing.assert_allclose(np.asarray(f(a)).ravel(), sc.smooth_max(a, FLOOR, 1e-3), rtol=1e-15)
    assert sc.smooth_max(FLOOR, FLOOR, 1e-3) == pytest.approx(FLOOR + 0.5e-3)


def _v_polar(cl):
    """A polar of straight pieces, as JSBSim's tables make: a V at CL 0.1 and a kink at CL 0.5."""
    return 0.021 + np.where(cl < 0.1, -0.08 * (cl - 0.1), 0.06 * (cl - 0.1)) + np.where(cl > 0.5, 0.3 * (cl - 0.5), 0)


def test_the_polar_is_the_chord_at_its_corners():
    """Samples every 0.04 in CL with corners at samples: PCHIP's zero slope at the V puts it
    ~1 % low there; the chords at the corners are exact; a smooth polar has no corner."""
    cl = np.round(np.arange(-0.3, 0.9 + 1e-9, 0.04), 6)
    cd = _v_polar(cl)
    np.testing.assert_array_equal(cl[sc.polar_corners(cl, cd)], [0.1, 0.5])
    grid = np.linspace(-0.3, 0.9, 601)
    pchip = sc.polar_on_grid(grid, cl, cd, corners=False)
    chords = sc.polar_on_grid(grid, cl, cd, corners=True)
    assert np.max(np.abs(pchip / _v_polar(grid) - 1)) > 0.01
    np.testing.assert_allclose(chords, _v_polar(grid), rtol=1e-12)
    smooth = 0.02 + 0.05 * cl ** 2
    assert sc.polar_corners(cl, smooth).size == 0


def test_refinement_closes_on_a_corner_between_samples():
    """A corner between samples: halving the intervals at it twice, the chords come within a
    quarter of what one 0.5 deg interval leaves."""
    alpha = np.radians(AERO_ALPHA_DEG[:41])
    cl_of = lambda a: 0.1 + 4.2 * a     # noqa: E731
    cd_of = lambda a: _v_polar(cl_of(a) - 0.017)     # noqa: E731  (the V at a CL no sample holds)
    a = alpha
    threshold = sc.corner_threshold(cl_of(a), cd_of(a))
    grid = np.linspace(cl_of(a[0]), cl_of(a[-1]), 2001)
    before = np.max(np.abs(sc.polar_on_grid(grid, cl_of(a), cd_of(a), True, threshold) / cd_of((grid - 0.1) / 4.2) - 1))
    for _ in range(sc.REFINE_ROUNDS):
        a = np.sort(np.concatenate([a, sc.refine_near_corners(a, cl_of(a), cd_of(a), threshold)]))
    after = np.max(np.abs(sc.polar_on_grid(grid, cl_of(a), cd_of(a), True, threshold) / cd_of((grid - 0.1) / 4.2) - 1))
    assert len(a) <= len(alpha) + 4 * 2 * sc.REFINE_ROUNDS
    assert after <= 0.26 * before


def test_jsbsims_idle_fuel_floor_is_fgturbines_idleff():
    """The T-38's two J85s at 6,800 m, M 0.6 (JSBSim itself): the sweep's floor is FGTurbine's
    IdleFF = 107 x milthrust^0.2 lb/h per engine (milthrust 2,050 lbf), 1.2153 N/s for both."""
    s = Session("T38")
    top = dry_lever_max(s)
    s.set_ic(6800.0, 0.6, lever=0.0)
    s.freeze()
    ff = []
    for lever in top * np.sqrt(ENG_TAU):
        s.set_lever(float(lever))
        s.settle_engines(chunk=12)
        ff.append(s.fuel_flow_pps() * PPS_TO_N_PER_S)
    idle_ff = 2 * 107.0 * 2050.0 ** 0.2 / 3600.0 * LBF_TO_N     # lb/h -> lb/s, pounds of fuel as lbf
    assert sc.floor_points(np.array(ff)) >= 10
    assert sc.common_floor_N_per_s(np.array([ff])) == pytest.approx(idle_ff, rel=1e-4)


@pytest.mark.parametrize("name, pitch, lift", [
    ("F4N", ("aero/coefficient/Cmadot",), ()),
    ("global5000", ("aero/moment/Pitch_alphadot",), ()),     # not under aero/coefficient/
    ("f15", ("aero/coefficient/Cmadot",), ("aero/coefficient/CLadot",)),
])
def test_alphadot_terms_are_read_from_the_aircrafts_own_axes(name, pitch, lift):
    """The alpha-dot terms the identification's ICs take out: every PITCH and LIFT function of
    the aircraft XML that reads aero/alphadot, whatever it is named."""
    from aircraft.identification import alphadot_terms

    t = alphadot_terms(Session(name))
    assert (t.pitch, t.lift) == (pitch, lift)


def test_two_points_above_the_floor_make_the_line_through_them():
    """The T-37 near full thrust: the floor up to tau 0.9, a straight burn above it through the last
    two points; the rising part is that line, and the maximum with the floor rebuilds the corner
    inside the last interval within the maximum's half width."""
    tau_m = ENG_TAU.astype(float)
    ff = np.maximum(FLOOR, FLOOR + 2.0 * (tau_m - 0.92))
    assert len(ff) - sc.floor_points(ff) == 2
    rising = sc.rising_on_grid(ENG_TAU_FINE, tau_m, ff, on_floor=True)
    np.testing.assert_allclose(rising, FLOOR + 2.0 * (ENG_TAU_FINE - 0.92), rtol=1e-12)
    model = sc.smooth_max(rising, FLOOR, sc.FLOOR_SMOOTHING_REL * FLOOR)
    true = np.maximum(FLOOR, FLOOR + 2.0 * (ENG_TAU_FINE - 0.92))
    assert np.max(np.abs(model / true - 1)) <= 0.5 * sc.FLOOR_SMOOTHING_REL + 1e-12
