"""Planner core: theta parsing, steady state, hodograph hull, chattering, command altitudes, CLI.

Known answers come from the synthetic aircraft of `synthetic_aircraft.py`, whose hulls are worked
out by hand there (closed form); property tests run on the generic synthetic aircraft and on
every stored aircraft model.
"""
import json
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent
for p in (str(ROOT), str(HERE)):
    if p not in sys.path:
        sys.path.insert(0, p)

import synthetic_aircraft as syn  # noqa: E402

from aircraft.registry import AIRCRAFT_NAMES, DEFAULT_ENERGY_RANGE_M  # noqa: E402
from aircraft.tables import TABLES_DIR  # noqa: E402
from aircraft.units import G0_M_PER_S2  # noqa: E402
from planner.methods.command_altitudes import command_altitudes_from_curve  # noqa: E402
from planner.methods.hodograph import (  # noqa: E402
    chattering_curve,
    chattering_points,
    hodograph,
    hodographs,
    lower_hull,
    lower_hull_monotone,
)
from planner.methods.steady_state import steady_state_curve, steady_state_points  # noqa: E402
from planner.theta import parse_theta  # noqa: E402

STORED = [n for n in AIRCRAFT_NAMES if (TABLES_DIR / f"{n}.npz").is_file()]
THETA_16 = 1.6 * G0_M_PER_S2


# -- theta -------------------------------------------------------------------------------------

@pytest.mark.parametrize("text, expected", [
    ("0", 0.0), ("15.7", 15.7), ("15.7N/s", 15.7), ("15.7 N/s", 15.7), ("15.7n/s", 15.7),
    ("1.6kg/s", 1.6 * G0_M_PER_S2), ("1.6 kg/s", 1.6 * G0_M_PER_S2), ("2e1", 20.0), (3, 3.0), (0.5, 0.5),
])
def test_theta_parsing(text, expected):
    assert parse_theta(text) == pytest.approx(expected, rel=1e-15)


@pytest.mark.parametrize("text", ["-1", "-0.5kg/s", "1.6lb/s", "1.6 kg", "abc", "", "nan", "inf", "1,6", -2.0])
def test_theta_errors_say_what_is_allowed(text):
    with pytest.raises(ValueError) as e:
        parse_theta(text)
    msg = str(e.value)
    assert "allowed" in msg and "N/s" in msg and "kg/s" in msg and "\n" not in msg


# -- lower hull --------------------------------------------------------------------------------

def test_lower_hull_against_brute_force():
    rng = np.random.default_rng(1)
    for _ in range(20):
        x, y = rng.normal(size=300), rng.normal(size=300)
        x[:20] = np.round(x[:20], 1)   # some equal abscissae
        hv = lower_hull(x, y)
        assert np.array_equal(hv, lower_hull_monotone(x, y))
        assert np.all(np.diff(x[hv]) > 0)
        for a, b in zip(hv[:-1], hv[1:], strict=True):   # no point below any hull edge's line
            s = (y[b] - y[a]) / (x[b] - x[a])
            assert np.all(y - (y[a] + s * (x - x[a])) >= -1e-12)
        # every vertex is strictly convex (collinear points dropped)
        for o, a, b in zip(hv[:-2], hv[1:-1], hv[2:], strict=True):
            assert (x[a] - x[o]) * (y[b] - y[o]) - (y[a] - y[o]) * (x[b] - x[o]) > 0


# -- known answers -----------------------------------------------------------------------------

@pytest.mark.parametrize("energy_m", [10000.0, 12000.0, 14000.0])
def test_convex_known_answer(energy_m):
    ac = syn.convex_aircraft()
    ans = syn.convex_answer(ac, energy_m)
    ss = steady_state_points(ac, [energy_m], 0.0)[0]
    assert ss.feasible
    assert ss.cost_N_per_m == pytest.approx(ans["cost_N_per_m"], rel=1e-9)
    assert ss.thrust_fraction == pytest.approx(ans["thrust_fraction"], rel=1e-6)
    assert ss.altitude_m == pytest.approx(ans["altitude_m"], abs=2.0)
    ch = chattering_points(ac, [energy_m], 0.0, steady=[ss])[0]
    assert ch.feasible and ch.convex
    assert ch.cost_N_per_m == ss.cost_N_per_m
    assert ch.coast == ch.thrust and ch.coast.altitude_m == ss.altitude_m
    # lambda_E = -dc/dr along the min-drag curve: -(f1 + 2 f2 tau) W / T1
    p = syn.CONVEX
    lam = -(p["f1"] + 2 * p["f2"] * ans["thrust_fraction"]) * ac.weight_N / p["T1"]
    assert ch.lambda_E == pytest.approx(lam, rel=1e-4)


@pytest.mark.parametrize("energy_m", [10000.0, 12000.0, 14000.0])
def test_nonconvex_known_answer(energy_m):
    ac = syn.nonconvex_aircraft()
    ans = syn.nonconvex_answer(ac)
    ss = steady_state_points(ac, [energy_m], 0.0)[0]
    assert ss.cost_N_per_m == pytest.approx(ans["steady_cost_N_per_m"], rel=1e-9)
    assert ss.altitude_m == pytest.approx(ans["steady_altitude_m"], abs=1.0)
    ch = chattering_points(ac, [energy_m], 0.0, steady=[ss])[0]
    assert ch.feasible and not ch.convex
    assert ch.cost_N_per_m == pytest.approx(ans["chattering_cost_N_per_m"], rel=1e-9)
    assert ch.thrust_share == pytest.approx(ans["thrust_share"], rel=1e-9)
    assert ch.lambda_E == pytest.approx(ans["lambda_E"], rel=1e-7)
    for got, want in ((ch.coast, ans["coast"]), (ch.thrust, ans["thrust"])):
        assert got.altitude_m == pytest.approx(want["altitude_m"], abs=1.0)
        assert got.thrust_fraction == pytest.approx(want["thrust_fraction"], abs=1e-6)
        assert got.energy_rate_m_per_m == pytest.approx(want["energy_rate_m_per_m"], rel=1e-9)
    assert ch.coast.energy_rate_m_per_m < 0 < ch.thrust.energy_rate_m_per_m
    assert ch.coast.altitude_m > ch.thrust.altitude_m and ch.coast.speed_m_s < ch.thrust.speed_m_s


def test_hodograph_object_at_one_energy():
    ac = syn.nonconvex_aircraft()
    hg = hodograph(ac, 12000.0, 0.0)
    assert hg.energy_rate_m_per_m.shape == (len(hg.altitude_m), len(hg.thrust_fraction))
    assert np.all(np.diff(hg.hull_energy_rate) > 0)
    assert hg.chattering.cost_N_per_m < hg.steady.cost_N_per_m


def test_hodographs_over_energies_are_each_energys_own():
    # the vectorised grid must not let one energy's rows leak into another's hull or polish
    ac = syn.nonconvex_aircraft()
    energies = [9000.0, 12000.0, 14500.0]
    for one, many in zip((hodograph(ac, e, 0.0) for e in energies), hodographs(ac, energies, 0.0), strict=True):
        assert many.energy_m == one.energy_m
        np.testing.assert_array_equal(many.cost_N_per_m, one.cost_N_per_m)
        np.testing.assert_array_equal(many.hull_cost_N_per_m, one.hull_cost_N_per_m)
        assert many.chattering.cost_N_per_m == pytest.approx(one.chattering.cost_N_per_m, rel=1e-12)


@pytest.mark.parametrize("theta", [0.0, THETA_16])
def test_curves_computed_in_two_processes_are_those_of_one(theta):
    """A plan on two processes computes most energies' chattering points in a forked process
    (`planner.stages.CHATTERING_SPLIT`) and joins them to its own: every number of both curves
    (points, hull grid, polished optima, command altitudes) is the one process's."""
    from aircraft.tables import load_model
    from planner.plan import PlanRequest, compute_plan

    model = load_model("F4PM")

    def curves(processes):
        ask = PlanRequest(theta_N_per_s=theta, energy_range_m=DEFAULT_ENERGY_RANGE_M, n_energies=23, methods=())
        doc = compute_plan(model, ask, processes=processes).to_json()
        return {k: doc[k] for k in ("steady_state", "chattering", "command_altitudes")}

    one, two = curves(1), curves(2)
    assert json.dumps(two, sort_keys=True) == json.dumps(one, sort_keys=True)
    assert one["chattering"]["best"] is not None and len(one["chattering"]["curve"]) == 23


# -- properties: c_ch <= c_ss, hull exact, infeasible kept ------------------------------------

def _models(stored_marks=()):
    """The synthetic aircraft and the stored ones; `stored_marks` mark the stored ones (e.g. slow)."""
    return [("SYN-GENERIC", syn.generic_aircraft)] + [pytest.param(n, None, marks=stored_marks) for n in STORED]


def _load(name, factory):
    if factory is not None:
        return factory()
    from aircraft.tables import load_model
    return load_model(name)


@pytest.mark.parametrize("theta", [0.0, THETA_16])
@pytest.mark.parametrize("name, factory", _models(pytest.mark.slow))   # 7-8 s per stored aircraft
def test_chattering_never_above_steady_state(name, factory, theta):
    m = _load(name, factory)
    ss = steady_state_curve(m, theta, n_energies=45)
    ch = chattering_curve(m, theta, energies_m=ss.energy_m, steady=ss.points)
    assert not [n for n in ch.notes if "bug" in n]
    for s, c in zip(ss.points, ch.points, strict=True):
        assert s.energy_m == c.energy_m
        if s.feasible:
            assert c.feasible
            assert c.cost_N_per_m <= s.cost_N_per_m
            if c.convex:
                assert c.cost_N_per_m == s.cost_N_per_m
                assert c.coast.altitude_m == c.thrust.altitude_m
            else:
                assert c.coast.energy_rate_m_per_m < 0 < c.thrust.energy_rate_m_per_m
                assert 0 < c.thrust_share < 1
                # A is usually higher and slower, but not always: on the F4N the idle fuel floor
                # makes part of the gain throttle chattering at one altitude (A and B level)
                # and at a thrust-limited dash (F4N, theta 1.6 kg/s, E 17 km) both are at tau = 1
                assert c.coast.thrust_fraction <= c.thrust.thrust_fraction
    assert ss.best.cost_N_per_m <= np.nanmin(ss.cost_N_per_m) + 1e-15
    assert ch.best.cost_N_per_m <= np.nanmin(ch.array("cost_N_per_m")) + 1e-15
    assert ch.best.cost_N_per_m <= ss.best.cost_N_per_m


@pytest.mark.parametrize("name, factory", _models())
def test_hull_is_exact_against_a_finer_grid(name, factory):
    """No point of a 4x finer (h, tau) grid lies below the polished tangent line."""
    from planner.methods.level_eval import altitude_bounds, hodograph_eval

    m = _load(name, factory)
    energies = np.array([7000.0, 10000.0, 13000.0, 16000.0])
    pts = chattering_points(m, energies, 0.0)
    for p in pts:
        if not p.feasible:
            continue
        lo, hi = altitude_bounds(m, p.energy_m)
        h = np.linspace(lo, hi, 481)
        t = np.linspace(0, 1, 81)
        ev = hodograph_eval(m, p.energy_m, h[:, None], t[None, :], 0.0)
        H = ev.cost_N_per_m + p.lambda_E * ev.energy_rate_m_per_m
        Hstar = p.cost_N_per_m     # the tangent line at r = 0
        assert np.nanmin(H) >= Hstar * (1 - 1e-9), (name, p.energy_m, np.nanmin(H), Hstar)
        if not p.convex:   # both tangency points are on the line
            for q in (p.coast, p.thrust):
                assert q.cost_N_per_m + p.lambda_E * q.energy_rate_m_per_m == pytest.approx(Hstar, rel=1e-9)


def test_a_tangent_the_narrow_steps_leave_unconverged_is_finished_by_exact_steps():
    """Two narrow Newton steps leave F4PM's 8 km tangent at 2e-9 of c, above the accepted residual
    (a narrow valley at A, as the 737's at 12.2 km and the f16's at 8.9 km after all twelve): the
    exact steps that follow for that energy alone finish it, at the hull the default polish finds,
    with A and B local minima of H = c + lambda r on a fine grid around them; the energies the
    narrow steps converged keep their answer bit for bit."""
    from planner.methods.level_eval import hodograph_eval
    from planner.tolerances import TANGENT_RESIDUAL_REL

    m = _load("F4PM", None)
    e = np.linspace(6000.0, 17000.0, 12)
    ref = chattering_points(m, e, 0.0)
    two = chattering_points(m, e, 0.0, newton_iterations=2)
    for a, b in zip(two, ref, strict=True):
        assert a.cost_N_per_m == pytest.approx(b.cost_N_per_m, rel=1e-10), a.energy_m
        if a.convex:
            continue
        assert a.tangent_residual_N_per_m <= TANGENT_RESIDUAL_REL * a.cost_N_per_m
        for q in (a.coast, a.thrust):
            h = q.altitude_m + np.linspace(-20.0, 20.0, 41)[:, None]
            t = np.clip(q.thrust_fraction + np.linspace(-2e-3, 2e-3, 41)[None, :], 0.0, 1.0)
            ev = hodograph_eval(m, a.energy_m, h, t, 0.0)
            H = ev.cost_N_per_m + a.lambda_E * ev.energy_rate_m_per_m
            assert np.nanmin(H) >= a.cost_N_per_m * (1 - 1e-10), (a.energy_m, q)
    assert sum(a.cost_N_per_m == b.cost_N_per_m for a, b in zip(two, ref, strict=True)) >= 6


def test_infeasible_energies_are_kept_not_dropped():
    ac = syn.generic_aircraft()
    weak = syn.SyntheticAircraft(**{**ac.__dict__, "thrust_mil_fn": lambda h, m: 1e3 + 0 * h * m,
                                    "thrust_idle_fn": lambda h, m: 0 * h * m})
    e = np.linspace(6000, 17000, 12)
    ss = steady_state_curve(weak, 0.0, energies_m=e)
    assert len(ss.points) == len(e) and not np.any(ss.feasible) and ss.best is None
    ch = chattering_curve(weak, 0.0, energies_m=e, steady=ss.points)
    assert len(ch.points) == len(e) and not any(p.feasible for p in ch.points) and ch.best is None


def test_energies_beyond_the_tables_do_not_crash():
    """Part of each constant-energy line lies outside the Mach table: those points are skipped."""
    ac = syn.generic_aircraft()        # Mach 0.3 to 1.8, altitude 0 to 16 km
    ss = steady_state_curve(ac, 0.0, energies_m=[1500.0, 6000.0, 30000.0])
    assert ss.points[1].feasible
    for p in ss.points:
        if p.feasible:
            assert 0.3 <= p.mach <= 1.8 and 0 <= p.altitude_m <= 16000


# -- command altitudes -------------------------------------------------------------------------

def test_command_altitudes():
    ac = syn.nonconvex_aircraft()
    # from E = 9.2 km on, hA = 9 km is inside the band (Mach >= 0.2 needs E - h >= 184 m)
    ch = chattering_curve(ac, 0.0, energy_range_m=(9200.0, 14000.0), n_energies=21)
    cmd = command_altitudes_from_curve(ch)
    e = np.linspace(9200, 14000, 7)
    assert np.allclose(cmd.h_c0(e), 9000.0, atol=1.0)
    assert np.allclose(cmd.h_c1(e), 6000.0, atol=1.0)
    assert np.allclose(cmd.tau_c0(e), 0.0, atol=1e-6) and np.allclose(cmd.tau_c1(e), 1.0, atol=1e-6)
    assert isinstance(cmd.h_c0(10000.0), float)
    assert len(cmd.raw_points()) == 21 and cmd.max_spline_error_m() < 1.0
    with pytest.raises(ValueError, match="outside"):
        cmd.h_c1(20000.0)


@pytest.mark.parametrize("name", STORED)
def test_command_altitudes_stored_models(name):
    from aircraft.tables import load_model

    m = load_model(name)
    cmd = command_altitudes_from_curve(chattering_curve(m, 0.0, n_energies=45))
    e = np.linspace(6500, 16500, 21)
    # A is above B except where the gain is throttle chattering at one altitude (F4N idle floor:
    # there B sits a few tens of metres above A)
    assert np.all(cmd.h_c0(e) >= cmd.h_c1(e) - 100.0)
    assert np.mean(cmd.h_c0(e) >= cmd.h_c1(e) - 1.0) > 0.7
    assert np.all((cmd.tau_c0(e) >= 0) & (cmd.tau_c1(e) <= 1))
    assert cmd.max_spline_error_m() < 50.0


# -- CLI ---------------------------------------------------------------------------------------

def _cli(argv, capsys):
    from sim_validation.cli import main

    code = main(argv)
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize("argv", [
    ["plan", "--theta", "-1"],
    ["plan", "--theta", "1.6lb/s"],
    ["plan", "--theta", "abc"],
    ["plan", "--theta", "0", "--energy-range-km", "17,6"],
    ["plan", "--theta", "0", "--energy-range-km", "6,6"],
    ["plan", "--theta", "0", "--energy-range-km", "six,17"],
    ["plan", "--theta", "0", "--energy-range-km", "6"],
    ["plan", "--theta", "0", "--energy-range-km", "0.01,17"],
    ["plan", "--theta", "0", "--energy-range-km", "6,90"],
    ["plan", "--theta", "0", "--aircraft", "F5"],
    ["plan"],
])
def test_cli_bad_input_exits_2_with_one_line_and_writes_nothing(argv, capsys, tmp_path):
    out = tmp_path / "plan.json"
    figs = tmp_path / "figs"
    needs_model = any(a.startswith(("0.01", "6,90")) for a in argv)
    if needs_model and not STORED:
        pytest.skip("no stored tables")
    aircraft = ["--aircraft", STORED[0]] if STORED and "--aircraft" not in argv and len(argv) > 1 else []
    code, stdout, stderr = _cli(argv + aircraft + ["--out", str(out), "--figures", str(figs)], capsys)
    assert code == 2
    assert stdout == ""
    assert len(stderr.strip().splitlines()) == 1 and stderr.startswith("error:")
    assert not out.exists() and not figs.exists()
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
@pytest.mark.skipif(not STORED, reason="no stored tables")
def test_cli_plan_json_out_and_figures(tmp_path, capsys):
    name = STORED[-1]
    out, figs = tmp_path / "plan.json", tmp_path / "figs"
    code, stdout, stderr = _cli(["plan", "--aircraft", name, "--theta", "1.6kg/s", "--n-energies", "23",
                                 "--methods", "none", "--json", "--out", str(out), "--figures", str(figs)], capsys)
    assert code == 0, stderr
    doc = json.loads(stdout)                 # exactly one JSON object
    assert doc["aircraft"] == name
    assert doc["theta_N_per_s"] == pytest.approx(1.6 * G0_M_PER_S2)
    assert doc["energy_range_m"] == list(DEFAULT_ENERGY_RANGE_M) == [6000.0, 17000.0] and doc["weight_N"] > 0
    b = doc["steady_state"]["best"]
    for k in ("energy_m", "altitude_m", "mach", "thrust_fraction", "cost_N_per_km", "cost_kg_per_km"):
        assert isinstance(b[k], float), k
    assert len(doc["steady_state"]["curve"]) == 23
    for row in doc["steady_state"]["curve"]:
        assert {"energy_m", "cost_N_per_km", "altitude_m", "mach", "feasible"} <= set(row)
    c = doc["chattering"]["best"]
    assert {"energy_m", "cost_N_per_km", "thrust_share"} <= set(c)
    assert "altitude_m" in c["coast"] and "altitude_m" in c["thrust"]
    for row in doc["chattering"]["curve"]:
        assert {"energy_m", "cost_N_per_km", "coast_altitude_m", "thrust_altitude_m", "thrust_share"} <= set(row)
    assert c["cost_N_per_km"] <= b["cost_N_per_km"]
    assert json.loads(out.read_text()) == doc
    assert len(doc["figures"]) == 3
    pngs = sorted(p.name for p in figs.iterdir())
    assert pngs == ["command_altitudes.png", "cost_vs_energy.png", "hodograph.png"]
    assert all((figs / p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)


@pytest.mark.slow
@pytest.mark.skipif(not STORED, reason="no stored tables")
def test_cli_readable_table(capsys):
    code, stdout, stderr = _cli(["plan", "--aircraft", STORED[0], "--theta", "0", "--n-energies", "12",
                                 "--methods", "none"], capsys)
    assert code == 0, stderr
    assert "steady state best" in stdout and "chattering best" in stdout and "N/km" in stdout


def test_cli_missing_tables_is_one_error_line(monkeypatch, capsys, tmp_path):
    import aircraft.tables

    def missing(name, *a, **k):
        raise FileNotFoundError(f"no identified tables for {name}; run `cruise-dash identify --aircraft {name}`")

    monkeypatch.setattr(aircraft.tables, "load_model", missing)
    out = tmp_path / "p.json"
    code, stdout, stderr = _cli(["plan", "--theta", "0", "--out", str(out)], capsys)
    assert code == 2 and stdout == "" and not out.exists()
    assert len(stderr.strip().splitlines()) == 1 and "identify" in stderr and "F4PM" in stderr


def test_hodograph_points_beyond_the_polar_are_infeasible_not_an_error():
    """A level flight whose lift coefficient leaves the polar (the F-16 at tau = 0: its negative
    idle thrust tilted by alpha asks the wing for more than W / q S) is an infeasible hodograph
    point, as one outside the envelope mask is; every other point is what it is alone."""
    from aircraft.splines import OutsideTableError
    from aircraft.tables import load_model
    from planner.methods.level_eval import hodograph_eval

    model = load_model("F4PM")

    class PolarEndsEarly:
        def __getattr__(self, name):
            return getattr(model, name)

        def forces(self, h, mach, tau, n):
            if np.any(np.asarray(tau) == 0.0):
                raise OutsideTableError("drag_coefficient: lift_coefficient is outside the table",
                                        variable="lift_coefficient")
            return model.forces(h, mach, tau, n)

    h = np.array([7000.0, 8000.0, 9000.0, 10000.0])
    tau = np.array([0.0, 0.4, 0.0, 0.8])
    got = hodograph_eval(PolarEndsEarly(), 12000.0, h, tau, 0.0)
    want = hodograph_eval(model, 12000.0, h, tau, 0.0)
    assert list(got.feasible) == [False, True, False, True]
    assert np.all(np.isnan(got.cost_N_per_m[[0, 2]])) and np.all(np.isnan(got.energy_rate_m_per_m[[0, 2]]))
    np.testing.assert_array_equal(got.cost_N_per_m[[1, 3]], want.cost_N_per_m[[1, 3]])
    np.testing.assert_array_equal(got.energy_rate_m_per_m[[1, 3]], want.energy_rate_m_per_m[[1, 3]])

    class MachLeaves(PolarEndsEarly):
        def forces(self, h, mach, tau, n):
            raise OutsideTableError("thrust_mil: mach is outside the table", variable="mach")

    with pytest.raises(OutsideTableError, match="mach"):     # the mask keeps Mach inside: a bug, loud
        hodograph_eval(MachLeaves(), 12000.0, h, tau, 0.0)


def test_energy_polish_finds_a_known_minimum_and_evaluates_each_energy_once():
    """best_energy on c(E) = 1 + (E - E*)^2 sampled every 1 km: the stencil halved 9 times lands
    within a grid step / 2^9 of E* (hand-worked: 1000 m / 512 < 2 m), and no energy is evaluated
    twice although each stencil shares its centre and two points with the one before."""
    from types import SimpleNamespace

    from planner.methods.steady_state import best_energy

    e_star = 11_337.0
    calls: list[float] = []

    def points(ee):
        calls.extend(float(x) for x in ee)
        return [SimpleNamespace(feasible=True, energy_m=float(x), cost_N_per_m=1.0 + ((x - e_star) / 1e3) ** 2)
                for x in ee]

    grid = np.arange(6e3, 17e3 + 1.0, 1e3)
    best = best_energy(points, grid, 1.0 + ((grid - e_star) / 1e3) ** 2, levels=9)
    assert abs(best.energy_m - e_star) < 1e3 / 2**9
    assert len(calls) == len(set(calls))
    assert len(calls) < 5 * 9
