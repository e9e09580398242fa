"""The one point-mass ODE (planner.ocp.dynamics): identities, conservation, equilibrium, numerics."""
import math

import casadi as ca
import numpy as np
import pytest
import synthetic_aircraft as syn
from scipy.integrate import solve_ivp

from aircraft.protocol import AircraftModelLike, PointMassForces
from aircraft.units import G0_M_PER_S2
from planner.ocp.dynamics import FrozenEnergyPointMass, PointMass, energy_rate_per_m, specific_energy_m


def _envelope_points(model, n=100, seed=5):
    """Random (E, h, gamma, n, tau) whose speed is inside the Mach range and lift inside the polar."""
    rng = np.random.default_rng(seed)
    (h0, h1), (m0, m1) = model.altitude_range_m, model.mach_range
    h = rng.uniform(h0 + 500, h1 - 500, 8 * n)
    mach = rng.uniform(m0 + 0.02, m1 - 0.02, 8 * n)
    v = mach * model.sound_speed_m_s(h)
    load = rng.uniform(0.3, 2.0, 8 * n)
    cl = load * model.weight_N / (model.dynamic_pressure_Pa(h, mach) * model.wing_area_m2)
    ok = cl < 0.8 * model.cl_range[1]
    gamma, tau = rng.uniform(-0.4, 0.4, 8 * n), rng.uniform(0, 1, 8 * n)
    e = specific_energy_m(h, v)
    return tuple(a[ok][:n] for a in (e, h, gamma, load, tau))


def test_frozen_form_is_the_full_form_at_its_speed(model):
    """At V = sqrt(2 g0 (E - h)) and g0 in the path equation, the frozen-energy rows are the full
    ODE's rows, and dE/dR rebuilt from the full ODE's dh/dR and dV/dR (E = h + V^2 / 2 g0) is the
    frozen form's energy-rate integrand excess / (W cos gamma)."""
    e, h, gamma, load, tau = _envelope_points(model)
    fz = FrozenEnergyPointMass(model, e, h, gamma, load, tau, theta_N_per_s=15.7)
    v = np.sqrt(2 * G0_M_PER_S2 * (e - h))
    full = PointMass(model, h, v, gamma, load, tau, theta_N_per_s=15.7, path_gravity="standard")
    np.testing.assert_allclose(fz.speed_m_s, v, rtol=1e-14)
    for name in ("altitude_rate", "gamma_rate_rad_per_m", "cost_N_per_m", "fuel_N_per_m", "time_s_per_m"):
        np.testing.assert_allclose(getattr(fz, name), getattr(full, name), rtol=1e-12, err_msg=name)
    dh, dv, _ = full.derivatives()
    rebuilt = dh + v / G0_M_PER_S2 * dv
    scale = np.max(np.abs(rebuilt))
    assert np.max(np.abs(rebuilt - fz.energy_rate_m_per_m)) < 1e-12 * max(scale, 1.0)
    np.testing.assert_array_equal(energy_rate_per_m(model, e, h, gamma, load, tau), fz.energy_rate_m_per_m)


def test_path_equation_hand_worked():
    """Flat earth (synthetic: W_app = W), gamma = 0, n = 2, V = 250 m/s: dgamma/dR = g0 / V^2;
    at gamma = 0.3 rad, n = cos(gamma): dgamma/dR = 0 and dh/dR = tan(0.3) = 0.30934."""
    ac = syn.convex_aircraft()
    for gravity in ("apparent", "standard"):
        pm = PointMass(ac, 8000.0, 250.0, 0.0, 2.0, 0.5, path_gravity=gravity)
        assert pm.gamma_rate_rad_per_m == pytest.approx(9.80665 / 62500.0, rel=1e-14)
        pm = PointMass(ac, 8000.0, 250.0, 0.3, math.cos(0.3), 0.5, path_gravity=gravity)
        assert abs(pm.gamma_rate_rad_per_m) < 1e-18
        assert pm.altitude_rate == pytest.approx(0.3093362496, rel=1e-9)


def test_apparent_gravity_in_the_path_equation(model):
    """The full form curves the path with the apparent gravity of JSBSim's rotating WGS84 earth,
    flying along the equator: against a hand estimate, the equatorial effective gravity
    9.7803 m/s^2 (rotation included) falling as 1 - 2 h / a, less V^2 / (a + h)."""
    e, h, gamma, load, tau = _envelope_points(model, n=20)
    v = np.sqrt(2 * G0_M_PER_S2 * (e - h))
    app = PointMass(model, h, v, gamma, load, tau).gamma_rate_rad_per_m
    std = PointMass(model, h, v, gamma, load, tau, path_gravity="standard").gamma_rate_rad_per_m
    a_m = 6378137.0
    hand = (9.7803253359 * (1 - 2 * h / a_m) - v**2 / (a_m + h)) / G0_M_PER_S2
    np.testing.assert_allclose(app / std, hand, rtol=1e-3)
    assert np.all(app / std < 0.998)


def _fly(ac, y0, range_m, law):
    """Integrate the full ODE over range with controls law(h, V, gamma) -> (n, tau); the state
    carries the integral of the energy-rate integrand as a fourth entry."""
    def rhs(r, y):
        n, tau = law(*y[:3])
        pm = PointMass(ac, y[0], y[1], y[2], n, tau)
        return [*pm.derivatives(), pm.energy_rate_m_per_m]

    out = solve_ivp(rhs, (0.0, range_m), [*y0, 0.0], method="DOP853", rtol=1e-11, atol=1e-9, dense_output=True)
    assert out.success, out.message
    return out


def test_full_ode_conserves_energy_without_excess():
    """Polar aircraft, no thrust lift, the throttle holding T = D (zero excess) and a constant-CL
    lift law: a phugoid that trades hundreds of metres of height for speed while E stays put."""
    ac = syn.convex_aircraft()
    h0, v0 = 8000.0, 250.0
    q0 = ac.density_kg_m3(h0) * v0**2

    def law(h, v, gamma):
        n = float(ac.density_kg_m3(h)) * v * v / q0
        mach = v / float(ac.sound_speed_m_s(h))
        return n, float(ac.drag_N(h, mach, n)) / syn.CONVEX["T1"]

    out = _fly(ac, (h0, v0, 0.04), 60e3, law)
    r = np.linspace(0.0, 60e3, 601)
    h, v = out.sol(r)[0], out.sol(r)[1]
    assert h.max() - h.min() > 300.0
    e = specific_energy_m(h, v)
    assert np.max(np.abs(e - e[0])) < 1e-5, np.max(np.abs(e - e[0]))


def test_energy_change_is_the_integral_of_the_energy_rate():
    """With excess (full throttle, a pull-up), E(R) - E(0) equals the integral of dE/dR."""
    ac = syn.generic_aircraft()
    out = _fly(ac, (6000.0, 300.0, 0.0), 10e3, lambda h, v, g: (1.1, 1.0))
    h, v, _, integral = out.y[:, -1]
    gained = specific_energy_m(h, v) - specific_energy_m(6000.0, 300.0)
    assert abs(gained) > 100.0
    assert gained == pytest.approx(integral, rel=1e-8)


def test_level_flight_is_an_equilibrium(model):
    """n = 1, gamma = 0 and the level-flight throttle: every state derivative vanishes."""
    h = np.array([3000.0, 8000.0, 11000.0])
    mach = np.array([0.7, 0.85, 0.9])
    lf = model.level_flight(h, mach)
    assert np.all(lf.feasible)
    pm = PointMass(model, h, lf.speed_m_s, 0.0, 1.0, lf.thrust_fraction)
    dh, dv, dgamma = pm.derivatives()
    assert np.all(dh == 0.0) and np.all(dgamma == 0.0)
    # the thrust-lift fixed point leaves |excess| < 1e-4 D: dV/dR below 1e-4 of the drag's own
    # deceleration g0 D / (W V)
    assert np.all(np.abs(dv) < 1e-4 * G0_M_PER_S2 * lf.drag_N / (model.weight_N * lf.speed_m_s))


def test_numpy_and_casadi_agree(model):
    """Every rate and integrand, numpy against CasADi MX, to 1e-9; clamping inactive inside."""
    e, h, gamma, load, tau = _envelope_points(model, n=60)
    names = ("altitude_rate", "speed_rate_per_s", "gamma_rate_rad_per_m", "energy_rate_m_per_m",
             "cost_N_per_m", "fuel_N_per_m", "time_s_per_m", "nominal_lift_coefficient")
    v = np.sqrt(2 * G0_M_PER_S2 * (e - h))
    num = PointMass(model, h, v, gamma, load, tau, 3.0)
    syms = [ca.MX.sym(s, len(h)) for s in "hvgnt"]
    for clamp in (False, True):
        sym = PointMass(model, *syms, 3.0, clamp_to_tables=clamp)
        f = ca.Function("f", syms, [getattr(sym, k) for k in names])
        got = f(h, v, gamma, load, tau)
        for k, g in zip(names, got, strict=True):
            want = np.asarray(getattr(num, k), float)
            scale = np.maximum(np.abs(want), 1e-6 * np.max(np.abs(want)))
            assert np.max(np.abs(np.asarray(g).ravel() - want) / scale) < 1e-9, (k, clamp)


def test_reintegrate_level_flight_hand_worked():
    """A 'solution' holding level flight: reintegration keeps h and gamma, balances energy and
    costs (F + theta) / V per metre, the hand-worked cost of steady flight."""
    from aircraft.tables import load_model
    from planner.ocp.collocation import CollocationSolution, reintegrate

    model = load_model("F4PM")
    h, mach, theta, rf, n_int = 8000.0, 0.85, 15.7, 10e3, 10
    lf = model.level_flight(h, mach)
    v = float(lf.speed_m_s)
    pts = 2 * n_int + 1
    sol = CollocationSolution(
        converged=True, status="hand", boundary="periodic", energy_m=float(specific_energy_m(h, v)),
        final_range_m=rf, theta_N_per_s=theta, h_start_m=h, h_end_m=h, n_intervals=n_int, iterations=0,
        solve_time_s=0.0, cost_N=math.nan, fuel_N=math.nan, time_s=math.nan, energy_balance_m=math.nan,
        abs_excess_integral_m=math.nan, energy_multiplier=math.nan, range_m=np.linspace(0.0, rf, pts),
        altitude_m=np.full(pts, h), gamma_rad=np.zeros(pts), load_factor=np.ones(pts),
        thrust_fraction=np.full(pts, float(lf.thrust_fraction)), mach=np.full(pts, mach))
    ri = reintegrate(model, sol)
    assert abs(ri.altitude_error_m) < 1e-6 and abs(ri.gamma_error_rad) < 1e-12
    assert abs(ri.energy_balance_m) < 1e-4 * rf * float(lf.drag_N) / model.weight_N
    assert ri.cost_N == pytest.approx((float(lf.fuel_flow_N_per_s) + theta) / v * rf, rel=1e-7)


def test_models_satisfy_the_protocols(model):
    from sim_validation.flight.fast_model import fast_model

    for ac in (model, syn.generic_aircraft(), syn.nonconvex_aircraft()):
        assert isinstance(ac, AircraftModelLike) and isinstance(ac, PointMassForces)
    fm = fast_model(model)
    assert isinstance(fm, PointMassForces)
    # the scalar fast model and the smooth model give the same forces (grids ~1e-5 relative)
    t, d, x, a = model.forces(8000.0, 0.85, 0.6, 1.3)
    ft, fd, fx, fa, w_app = fm.forces(8000.0, 0.85, 0.6, 1.3)
    assert (ft, fd) == pytest.approx((t, d), rel=1e-4)
    assert w_app == pytest.approx(float(model.apparent_weight_N(8000.0, 0.85 * model.sound_speed_m_s(8000.0))),
                                  rel=1e-5)


class _FastForces:
    """The runner's fast model seen through `planner.ocp.dynamics.PointMass`: the same forces, and the
    smooth model's fuel flow (which the rates do not read)."""

    def __init__(self, fm, model) -> None:
        self.fm, self.model = fm, model
        self.weight_N, self.wing_area_m2 = fm.weight_N, fm.wing_area_m2

    def sound_speed_m_s(self, h):
        return self.fm.sound_speed_m_s(float(h))

    def apparent_weight_N(self, h, v):
        return self.fm.apparent_weight_N(float(h), float(v))

    def forces(self, h, mach, tau, n):
        return self.fm.forces(float(h), float(mach), float(tau), float(n))[:4]

    def fuel_flow_N_per_s(self, h, mach, tau):
        return self.model.fuel_flow_N_per_s(h, mach, tau)


def test_pointmass_runner_flies_this_ode(model):
    """The runner integrates in time; divided by dR/dt = V cos(gamma) its rates are the dynamics'
    rates over range (dh/dR, dgamma/dR, dE/dR) on the same forces to 1e-8 (rounding: the two
    write the same ODE in time and in range), and on the smooth model to the grids' ~1e-5."""
    from sim_validation.flight.fast_model import fast_model
    from sim_validation.flight.pointmass_runner import PointMassODE

    fm = fast_model(model)
    pm_t, same_forces = PointMassODE(fm), _FastForces(fm, model)
    for e, h, gamma, n, tau in zip(*_envelope_points(model, n=40, seed=9), strict=True):
        (dR_dt, dh_dt, dg_dt, dE_dt), *_ = pm_t.rates(float(h), float(gamma), float(e), float(n), float(tau))
        v = float(np.sqrt(2 * G0_M_PER_S2 * (e - h)))
        exact = PointMass(same_forces, float(h), v, float(gamma), float(n), float(tau))
        assert dh_dt / dR_dt == pytest.approx(float(exact.altitude_rate), rel=1e-12)
        assert dg_dt / dR_dt == pytest.approx(float(exact.gamma_rate_rad_per_m), rel=1e-8, abs=1e-14)
        assert dE_dt / dR_dt == pytest.approx(float(exact.energy_rate_m_per_m), rel=1e-8, abs=1e-14)
        smooth = PointMass(model, h, v, gamma, n, tau)
        assert dg_dt / dR_dt == pytest.approx(float(smooth.gamma_rate_rad_per_m), rel=2e-4, abs=1e-10)
        assert dE_dt / dR_dt == pytest.approx(float(smooth.energy_rate_m_per_m), rel=2e-3, abs=2e-6)
