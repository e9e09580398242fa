"""The identified model against fresh JSBSim probes, and its numerics (numpy vs CasADi)."""
import math

import casadi as ca
import numpy as np
import pytest

from aircraft.identification import thrust_pitch_arm_ft, trimmed_point
from aircraft.session import Session
from aircraft.units import FT_TO_M, LBF_TO_N, PPS_TO_N_PER_S


def _off_grid(rng, model, n):
    """Random (h, M) points, each at least 20 % of a grid step away from the engine grid."""
    from aircraft.tables import RawTables

    raw = RawTables.load(model.name).arrays
    h_grid, m_grid = raw["eng_altitude_m"], raw["eng_mach"]
    out = []
    while len(out) < n:
        h = rng.uniform(h_grid[0] + 100, h_grid[-1] - 100)
        m = rng.uniform(m_grid[0] + 0.01, m_grid[-1] - 0.01)
        dh = np.min(np.abs(h_grid - h)) / (h_grid[1] - h_grid[0])
        dm = np.min(np.abs(m_grid - m)) / (m_grid[1] - m_grid[0])
        if dh > 0.2 and dm > 0.2:
            out.append((h, m))
    return out


def test_engine_against_fresh_jsbsim_probes(model):
    """Steady thrust and fuel flow at off-grid (h, M, lever), frozen airframe, lags settled."""
    rng = np.random.default_rng(7)
    s = Session(model.name)
    t_err, f_err, f_err_low = [], [], []
    for h, m in _off_grid(rng, model, 30):
        lever = rng.uniform(0.25, model.lever_grid[-1])
        s.set_ic(h, m, lever=lever)
        s.freeze()
        s.settle_engines()
        thrust = s.thrust_lbf() * LBF_TO_N
        fuel = s.fuel_flow_pps() * PPS_TO_N_PER_S
        tau = model.thrust_fraction(lever)
        t_err.append(model.thrust_N(h, m, tau) / thrust - 1)
        (f_err if tau >= 0.1 else f_err_low).append(model.fuel_flow_N_per_s(h, m, tau) / fuel - 1)
    assert np.max(np.abs(t_err)) < 0.005, np.max(np.abs(t_err))
    assert np.median(np.abs(f_err)) < 0.002
    assert np.max(np.abs(f_err)) < 0.005, np.max(np.abs(f_err))
    # below tau 0.1 the idle floor bends the curve between grid points: a looser bound
    assert np.max(np.abs(f_err_low), initial=0) < 0.03


def test_trimmed_polar_against_fresh_jsbsim_probes(model):
    """CD at off-grid (M, alpha): JSBSim's trimmed drag vs the model's polar at JSBSim's CL."""
    rng = np.random.default_rng(11)
    s = Session(model.name)
    arm = thrust_pitch_arm_ft(s)
    errs = []
    lo, hi = model.mach_range
    while len(errs) < 20:
        m = rng.uniform(lo + 0.003, hi - 0.003)
        alpha = math.radians(rng.uniform(-1.0, 9.0))
        r = trimmed_point(s, m, alpha, arm)
        assert r is not None
        cl, cd, _ = r
        if not model.cl_range[0] < cl < model.cl_range[1]:
            continue
        errs.append(model.drag_coefficient(m, cl) / cd - 1)
    assert np.max(np.abs(errs)) < 0.01, np.max(np.abs(errs))
    assert np.median(np.abs(errs)) < 0.003


def test_atmosphere_against_jsbsim(model):
    s = Session(model.name)
    for h in (137.0, 4321.0, 11000.0, 12345.0, 17001.0):
        s.set_ic(h, 0.6)
        a = s["atmosphere/a-fps"] * FT_TO_M
        rho = s["atmosphere/rho-slugs_ft3"] * 515.378818
        # the tropopause corner (11 km geopotential) is rounded over two 150 m knot spans
        assert model.sound_speed_m_s(h) == pytest.approx(a, rel=5e-4)
        assert model.density_kg_m3(h) == pytest.approx(rho, rel=2e-3)


def _envelope_points(model, n=200, seed=3):
    """Random (h, M, tau) where level flight needs a lift coefficient inside the table."""
    rng = np.random.default_rng(seed)
    (h0, h1), (m0, m1) = model.altitude_range_m, model.mach_range
    h, m, tau = rng.uniform(h0, h1, 4 * n), rng.uniform(m0, m1, 4 * n), rng.uniform(0, 1, 4 * n)
    cl = model.weight_N / (model.dynamic_pressure_Pa(h, m) * model.wing_area_m2)
    ok = cl < 0.9 * model.cl_range[1]
    return h[ok][:n], m[ok][:n], tau[ok][:n]


def test_numpy_and_casadi_agree(model):
    h, m, tau = _envelope_points(model)
    thrust, drag, excess, alpha = model.forces(h, m, tau, 1.0)
    H, M, TAU = (ca.MX.sym(s, 1, len(h)) for s in ("h", "M", "tau"))
    f = ca.Function("f", [H, M, TAU], [*model.forces(H, M, TAU, 1.0),
                                       model.fuel_flow_N_per_s(H, M, TAU)])
    out = [np.array(o).ravel() for o in f(h, m, tau)]
    for num, sym in zip((thrust, drag, excess, alpha, model.fuel_flow_N_per_s(h, m, tau)), out, strict=True):
        scale = np.maximum(np.abs(num), 1e-6 * np.max(np.abs(num)))
        assert np.max(np.abs(sym - num) / scale) < 1e-9


def test_numpy_tables_are_scipys_public_splines_bit_for_bit(model):
    """Every table's numpy call (scipy's routine called directly, on every array size and on
    Python floats, edges clipped) gives the public BSpline/NdBSpline values exactly; NaN and
    out-of-box points are refused on both the small-array and the large-array checks."""
    from aircraft.splines import SMALL_ARRAY, _DirectEvaluator

    rng = np.random.default_rng(7)
    for name, t in model.tables.items():
        assert isinstance(t._evaluate, _DirectEvaluator), f"{name}: the public path on this scipy"
        lo, hi = np.array(t.lows), np.array(t.highs)
        for n in (1, 3, SMALL_ARRAY, SMALL_ARRAY + 1, 200):
            pts = lo + (hi - lo) * rng.uniform(0.0, 1.0, (n, len(lo)))
            pts[0] = hi + 1e-12 * np.maximum(1.0, np.abs(hi))      # a rounding past the closed end: clipped
            public = t._np(np.clip(pts, lo, hi)) if len(lo) > 1 else t._np(np.clip(pts[:, 0], lo[0], hi[0]))
            assert np.array_equal(t(*pts.T), public), f"{name}, {n} points"
            if n > 1:   # Python floats: the scalar path
                assert t(*[float(v) for v in pts[1]]) == public[1], f"{name}: one point as floats"
            bad = pts.copy()
            bad[-1, 0] = np.nan
            with pytest.raises(ValueError, match="not finite"):
                t(*bad.T)
            bad[-1, 0] = hi[0] + 0.01 * (hi[0] - lo[0])
            with pytest.raises(ValueError, match="outside the table"):
                t(*bad.T)


def test_a_model_whose_tables_were_evaluated_pickles(model):
    """The evaluators the tables keep after a call travel with the model (pool and Dask workers
    get it by pickle) and give the same values there."""
    import pickle

    from aircraft.tables import load_model

    fresh = load_model(model.name)      # numpy only: the session's model also holds CasADi graphs
    h, m, tau = _envelope_points(fresh)
    before = fresh.fuel_flow_N_per_s(h, m, tau)
    again = pickle.loads(pickle.dumps(fresh))
    assert np.array_equal(again.fuel_flow_N_per_s(h, m, tau), before)


def test_tables_keep_scipys_public_call_where_its_routine_is_not_the_one_known(monkeypatch, capsys):
    """Where scipy's private routine is missing (another scipy), a table says so once on stderr
    and evaluates through the public spline: the same values."""
    from aircraft import splines

    def fresh():
        grid_x, grid_y = np.linspace(0, 1, 4), np.linspace(0, 2, 3)
        return (splines.SmoothTable.from_grid("t1", ("x",), ("-",), [grid_x], grid_x ** 2, [0.1]),
                splines.SmoothTable.from_grid("t2", ("x", "y"), ("-", "-"), [grid_x, grid_y],
                                              np.arange(12.0).reshape(4, 3) ** 1.5, [0.2, 0.5]))
    x, y = np.linspace(0, 1, 9), np.linspace(0, 2, 9)
    want = [t(*args) for t, args in zip(fresh(), ((x,), (x, y)), strict=True)]
    monkeypatch.setattr(splines, "_dierckx", None)
    monkeypatch.setattr(splines._DirectEvaluator, "_warned", False)
    got = [t(*args) for t, args in zip(fresh(), ((x,), (x, y)), strict=True)]
    assert all(np.array_equal(g, w) for g, w in zip(got, want, strict=True))
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "public splines (the same values, slower)" in err[0]


def test_casadi_gradients_finite_over_the_envelope(model):
    """Derivatives of every model output are finite on a dense grid including the table edges."""
    (h0, h1), (m0, m1) = model.altitude_range_m, model.mach_range
    hh, mm, tt = np.meshgrid(np.linspace(h0, h1, 25), np.linspace(m0, m1, 25), np.linspace(0, 1, 5))
    h, m, tau = hh.ravel(), mm.ravel(), tt.ravel()
    n = len(h)
    x = ca.MX.sym("x", 3, n)
    outs = [model.forces(x[0, :], x[1, :], x[2, :], 0.7)[k] for k in (1, 2)]
    outs.append(model.fuel_flow_N_per_s(x[0, :], x[1, :], x[2, :]))
    # where the lift needed leaves the CL table the spline is zero there, not NaN; still finite
    jac = ca.Function("j", [x], [ca.jacobian(ca.vertcat(*[ca.reshape(o, n, 1) for o in outs]), x)])
    g = jac(np.vstack([h, m, tau]))
    assert np.all(np.isfinite(np.array(g.nonzeros())))
    assert g.nnz() > 0


def test_out_of_range_query_names_variable_value_and_range(model):
    h1 = model.altitude_range_m[1]
    with pytest.raises(ValueError, match=r"altitude_m = 25000 m is outside the table, valid range 0 to \d+"):
        model.thrust_N(25000.0, 0.8, 0.5)
    with pytest.raises(ValueError, match=r"mach = 3.1 .*valid range"):
        model.fuel_flow_N_per_s(h1 / 2, 3.1, 0.5)
    with pytest.raises(ValueError, match=r"thrust_fraction = 1.2 .*valid range 0 to 1"):
        model.fuel_flow_N_per_s(h1 / 2, 0.8, 1.2)
    with pytest.raises(ValueError, match=r"lift_coefficient"):
        model.drag_N(h1, 0.25, 3.0)


def test_smooth_tables_do_not_overshoot(model):
    """The smoothing is shape-preserving: it stays inside the raw values of the cells it spans.

    Along a raw CL row the spline also weighs the neighbouring rows (the knots lie within one
    raw cell), so the bound is taken over rows j-1..j+1.
    """
    from aircraft.tables import RawTables

    raw = RawTables.load(model.name).arrays
    m = raw["aero_mach"]
    mm = np.linspace(m[0], m[-1], 4001)
    for j in range(1, len(raw["aero_cl"]) - 1, 7):
        cl = raw["aero_cl"][j]
        smooth = model.drag_coefficient(mm, cl)
        near = raw["aero_cd"][:, j - 1:j + 2]
        assert np.all(smooth >= near.min() - 1e-12)
        assert np.all(smooth <= near.max() + 1e-12)


def test_level_flight_balances_forces(model):
    """T cos(alpha) = D and L + T sin(alpha) = apparent weight, to the fixed point's precision."""
    h = np.array([3000.0, 8000.0, 11000.0])
    m = np.array([0.7, 0.85, 0.9])
    lf = model.level_flight(h, m)
    thrust, drag, excess, alpha = model.forces(h, m, lf.thrust_fraction, 1.0)
    assert np.all(np.abs(excess) / drag < 1e-4)
    assert np.allclose(thrust, lf.thrust_N, rtol=1e-6)


def test_trimmed_point_zeroes_the_pitching_moment(model):
    """The trim's elevator is a root of the total moment, evaluated apart by JSBSim at that elevator."""
    from aircraft.identification import aero_point, alphadot_terms

    s = Session(model.name)
    arm = thrust_pitch_arm_ft(s)
    adot = alphadot_terms(s)
    for mach, alpha_deg in ((0.6, 2.0), (0.9, 5.0), (1.3, 1.0)):
        alpha = math.radians(alpha_deg)
        cl, cd, e = trimmed_point(s, mach, alpha, arm)
        _, _, m, d = aero_point(s, mach, alpha, e, adot)
        _, _, m_off, d_off = aero_point(s, mach, alpha, e + 0.01, adot)
        total, total_off = m + arm * d / math.cos(alpha), m_off + arm * d_off / math.cos(alpha)
        # the residual moment is what 1e-5 of elevator would change it by, or less
        assert abs(total) < 1e-3 * abs(total_off - total), (mach, alpha_deg, total, total_off)


def test_thrust_lift_fixed_point_hand_worked():
    """q S CL + T sin(CL / a) = L with a linear lift slope a: the fixed point against the root by
    brentq, on floats (math.sin), numpy arrays and CasADi MX alike (the one written fixed point)."""
    from scipy.optimize import brentq

    from aircraft.model import thrust_lift_fixed_point

    # an F-4 at cruise: CL ~ 0.3, alpha ~ 4 deg, thrust up to 45 % of the weight. The pass
    # c -> (L - T sin(c / a)) / (q S) contracts by k = T / (q S a) at most, so after three passes
    # from c0 = L / (q S) the error is below k^3 |c0 - c*| (contraction mapping)
    slope, lift, qs = 4.0, 180e3, 600e3               # per rad; N; N
    thrust = np.array([10e3, 40e3, 80e3])

    def alpha(mach, cl):
        return cl / slope

    want = [brentq(lambda c, t=t: qs * c + t * math.sin(c / slope) - lift, 0.0, 1.0, xtol=1e-15) for t in thrust]
    floats = [thrust_lift_fixed_point(alpha, 0.8, lift, qs, math.sin, float(t))[0] for t in thrust]
    arrays = thrust_lift_fixed_point(alpha, 0.8, lift, qs, np.sin, thrust)[0]
    T = ca.MX.sym("T", 3)
    sym = ca.Function("f", [T], [thrust_lift_fixed_point(alpha, 0.8, lift, qs, ca.sin, T)[0]])(thrust)
    bound = (thrust / (qs * slope)) ** 3 * np.abs(lift / qs - np.array(want))
    assert np.all(np.abs(np.array(floats) - want) <= bound * (1 + 1e-9)), (np.abs(np.array(floats) - want), bound)
    assert np.all(np.abs(np.array(floats) - want) < 2e-6 * np.array(want))
    np.testing.assert_allclose(arrays, floats, rtol=1e-15)
    np.testing.assert_allclose(np.asarray(sym).ravel(), floats, rtol=1e-15)


def test_forces_carry_the_load_factor(model):
    """Aerodynamic lift plus thrust lift is n W_app: q S CL(alpha) + T sin(alpha) = n W_app, with
    CL read back from the model's own alpha table by bisection (independent of the fixed point)."""
    from scipy.optimize import brentq

    for h, mach, tau, n in ((3000.0, 0.7, 1.0, 1.5), (9000.0, 0.9, 0.5, 1.0), (12000.0, 0.85, 1.0, 2.0)):
        thrust, _, _, alpha = model.forces(h, mach, tau, n)
        qs = model.dynamic_pressure_Pa(h, mach) * model.wing_area_m2
        cl = brentq(lambda c, m_=mach, a_=alpha: model.alpha_rad(m_, c) - a_, *model.cl_range, xtol=1e-14)
        w_app = model.apparent_weight_N(h, mach * model.sound_speed_m_s(h))
        assert qs * cl + thrust * math.sin(alpha) == pytest.approx(n * w_app, rel=1e-6)
