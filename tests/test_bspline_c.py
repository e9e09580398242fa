"""The compiled tables (aircraft.bspline_c) against casadi.bspline, a hand-worked spline and one
NLP solved both ways; and the plain path where the library cannot be had."""
import shutil

import casadi as ca
import numpy as np
import pytest

from aircraft import bspline_c
from aircraft.splines import SmoothTable, TableGroup

HAVE_COMPILER = bspline_c._compiler() is not None
needs_compiler = pytest.mark.skipif(not HAVE_COMPILER, reason="no C compiler: only the plain path exists here")


def _groups(model) -> list[TableGroup]:
    return list({id(g): g for g in model._groups.values()}.values())


def _value_grad_hess(group: TableGroup, pts: np.ndarray, weights: np.ndarray, compiled: bool):
    """(values, gradient and Hessian of sum(weights * values) by the points) through one path."""
    d, n = pts.shape
    X = ca.MX.sym("X", d, n)
    args = [X[i, :] for i in range(d)]
    if compiled:
        tid = group.compiled_id()
        assert tid is not None, bspline_c.backend()
        Y = bspline_c.evaluate(tid, d, len(group.tables), X)
    else:
        from aircraft.splines import call_mapped
        Y = call_mapped(group.function, args, group.name)
    L = ca.sum1(ca.sum2(weights * Y))
    g = ca.gradient(L, ca.vec(X))
    H = ca.hessian(L, ca.vec(X))[0]
    return [np.array(v) for v in ca.Function("f", [X], [Y, g, H])(pts)]


def _assert_paths_agree(grp: TableGroup, pts: np.ndarray, w: np.ndarray) -> None:
    """Compiled against casadi.bspline at `pts`: values to 1e-13 and derivatives to 1e-9 of their
    largest entry. Where a derivative is ~0 (a linear stretch) both are rounding: the floor is
    rounding of the coefficients over the finest knot spacing, to the derivative's order."""
    got = _value_grad_hess(grp, pts, w, compiled=True)
    ref = _value_grad_hess(grp, pts, w, compiled=False)
    inv_h = max(1.0 / np.min(np.diff(np.unique(k))) for k in grp.tables[0].knots)
    c_max = np.max(np.abs(grp.coefficients)) * np.sum(w)
    for order, (what, a, b, tol) in enumerate(zip(("value", "gradient", "Hessian"), got, ref, (1e-13, 1e-9, 1e-9),
                                                  strict=True)):
        err, allowed = np.max(np.abs(a - b)), tol * np.max(np.abs(b)) + 1e-13 * c_max * inv_h**order
        assert err <= allowed, f"{grp.name} {what}: |difference| {err:.2e} > {allowed:.2e}"


def _points(group: TableGroup, n: int, seed: int) -> np.ndarray:
    t = group.tables[0]
    lo, hi = np.array(t.lows), np.array(t.highs)
    pts = lo[:, None] + (hi - lo)[:, None] * np.random.default_rng(seed).random((len(lo), n))
    pts[:, 0], pts[:, 1] = lo, hi                 # both corners of the box
    inner = [k[4:-4] for k in t.knots]            # and a point on interior knots
    pts[:, 2] = [k[len(k) // 2] if len(k) else (a + b) / 2 for k, a, b in zip(inner, lo, hi, strict=True)]
    return pts


@needs_compiler
@pytest.mark.parametrize("n", [1, 5, 33, 241, 300])
def test_compiled_tables_match_casadi_bspline(model, n):
    """Every table group of both aircraft: values to rounding, first and second derivatives to
    1e-9 of their largest entry, at random points, the box's corners and a knot, for point
    counts that fill one chunk, pad one, or take several."""
    for k, grp in enumerate(_groups(model)):
        pts = _points(grp, max(n, 3), seed=k)[:, :n]
        w = np.random.default_rng(100 + k).random((len(grp.tables), n))
        _assert_paths_agree(grp, pts, w)


@needs_compiler
def test_compiled_tables_kept_chunks_never_answer_for_other_points(model):
    """The library keeps the chunks it evaluated (IPOPT asks at the same iterate several times):
    two point sets that differ in one coordinate of one point by 1e-9, evaluated in turn, and a
    function that calls the table at both in one graph, each give casadi.bspline's numbers."""
    grp = max(_groups(model), key=lambda g: len(g.tables[0].knots))     # the 3-D fuel table
    pts = _points(grp, 70, seed=3)
    other = pts.copy()
    other[-1, -1] *= 1.0 + 1e-9
    w = np.ones((len(grp.tables), 70))
    for p in (pts, other, pts, other):
        _assert_paths_agree(grp, p, w)
    X = ca.MX.sym("X", pts.shape[0], 70)
    both = []
    for compiled in (True, False):
        f = (lambda Z: bspline_c.evaluate(grp.compiled_id(), pts.shape[0], 1, Z)) if compiled \
            else (lambda Z: grp.function.map(70)(Z))
        y = f(X) - f(X * (1.0 + 1e-9))
        both.append(np.array(ca.Function("d", [X], [y])(pts)))
    np.testing.assert_allclose(both[0], both[1], rtol=1e-6, atol=1e-12 * np.max(np.abs(grp.coefficients)))
    assert np.any(both[0] != 0.0)     # the two calls were not answered from one kept chunk


@needs_compiler
def test_compiled_spline_of_linear_data_is_exact():
    """A Schoenberg spline reproduces linear data: f = 2 x - 3 y + 0.5 z + 1 on a 3-D grid has
    exactly that value and gradient and a zero Hessian (hand-worked), inside and on the box."""
    grids = [np.linspace(0, 1, 5), np.linspace(-2, 3, 7), np.linspace(10, 20, 4)]
    X, Y, Z = np.meshgrid(*grids, indexing="ij")
    t = SmoothTable.from_grid("lin", ("x", "y", "z"), ("-", "-", "-"), grids, 2 * X - 3 * Y + 0.5 * Z + 1,
                              (0.1, 0.5, 2.0))
    grp = TableGroup((t,))
    pts = _points(grp, 40, seed=7)
    val, grad, hess = _value_grad_hess(grp, pts, np.ones((1, 40)), compiled=True)
    np.testing.assert_allclose(val.ravel(), 2 * pts[0] - 3 * pts[1] + 0.5 * pts[2] + 1, rtol=0, atol=1e-12)
    np.testing.assert_allclose(grad.reshape(40, 3), np.tile([2.0, -3.0, 0.5], (40, 1)), rtol=0, atol=1e-11)
    assert np.max(np.abs(hess)) < 1e-9


@needs_compiler
def test_compiled_table_is_zero_outside_its_knots_like_casadi():
    grids = [np.linspace(0, 1, 6)]
    t = SmoothTable.from_grid("sq", ("x",), ("-",), grids, grids[0] ** 2 + 1, (0.1,))
    grp = TableGroup((t,))
    pts = np.array([[-0.5, 1.5, 0.25]])
    got, _, _ = _value_grad_hess(grp, pts, np.ones((1, 3)), compiled=True)
    ref, _, _ = _value_grad_hess(grp, pts, np.ones((1, 3)), compiled=False)
    np.testing.assert_array_equal(got[0, :2], [0.0, 0.0])
    np.testing.assert_allclose(got, ref, rtol=1e-14, atol=0)


@needs_compiler
def test_transient_nlp_solves_alike_on_both_paths(monkeypatch):
    """F4PM constant-energy transients (40 km) solved through the compiled tables and through
    casadi.bspline: the same IPOPT iterations, the same cost to 1e-12. (Rounding-level
    differences can send IPOPT down another path on a badly conditioned transient, as any change
    of rounding can: these two are well conditioned.)"""
    from aircraft.tables import load_model
    from planner.ocp.collocation import CollocationSolver

    cases = ((13000.0, 9000.0, 11000.0), (12000.0, 8000.0, 10000.0))   # E, h0, hf in m
    sols = {}
    for path in ("compiled", "casadi"):
        monkeypatch.setenv(bspline_c.BACKEND_ENV, "auto" if path == "compiled" else "casadi")
        bspline_c.reset()
        model = load_model("F4PM")     # a model of its own: its groups' memos hold one path's graphs
        model.prepare_symbolic()
        assert bspline_c.available() is (path == "compiled")
        solver = CollocationSolver(model)
        sols[path] = [solver.solve(E, 40e3, h0, hf, 0.0) for E, h0, hf in cases]
    bspline_c.reset()
    for a, b in zip(sols["compiled"], sols["casadi"], strict=True):
        assert a.converged and b.converged, (a.status, b.status)
        assert a.iterations == b.iterations
        assert abs(a.cost_N - b.cost_N) <= 1e-12 * abs(b.cost_N)


def test_plain_path_when_asked_or_without_a_compiler(monkeypatch, tmp_path, capsys):
    """CRUISE_DASH_SPLINES=casadi, or a compiler that fails: no library, the reason in
    `backend()` (which each plan records), and the tables evaluate through casadi.bspline; the
    path not asked for is said in one line on stderr, the one asked for is not."""
    grids = [np.linspace(0, 1, 6)]
    t = SmoothTable.from_grid("sq", ("x",), ("-",), grids, grids[0] ** 2 + 1, (0.1,))
    try:
        monkeypatch.setenv(bspline_c.BACKEND_ENV, "casadi")
        bspline_c.reset()
        assert not bspline_c.available() and bspline_c.backend() == f"casadi.bspline ({bspline_c.BACKEND_ENV}=casadi)"
        assert bspline_c.table_id("k", t.knots, t.coeffs, 1) is None
        assert capsys.readouterr().err == ""

        monkeypatch.delenv(bspline_c.BACKEND_ENV)
        monkeypatch.setenv("CC", shutil.which("false") or "/bin/false")
        monkeypatch.setenv(bspline_c.BUILD_DIR_ENV, str(tmp_path))
        bspline_c.reset()
        assert not bspline_c.available()
        assert bspline_c.backend().startswith("casadi.bspline (the compiled tables could not be built:")
        (line,) = capsys.readouterr().err.splitlines()
        assert line.startswith("cruise-dash: the tables take the plain casadi.bspline path: the compiled tables")
        x = ca.MX.sym("x", 1, 3)
        f = ca.Function("f", [x], [TableGroup((t,)).call(t, x)])
        x_num = np.array([0.2, 0.5, 0.9])
        np.testing.assert_allclose(np.array(f(x_num[None, :])).ravel(), t(x_num), rtol=1e-14)   # scipy's evaluation
        assert list(tmp_path.iterdir()) == []      # nothing half-written where the build failed
    finally:
        bspline_c.reset()


def test_plan_records_how_its_tables_were_evaluated(monkeypatch):
    """A plan that asks for a method says in its JSON which path its NLPs took; one without a
    method says it solved none."""
    import planner.plan as plan_mod
    from aircraft.tables import load_model
    from planner import stages
    from planner.errors import InfeasibleError

    def infeasible(*a, **k):
        raise InfeasibleError("no energy interval where both transitions are possible")

    monkeypatch.setattr(stages, "plan_relaxation", infeasible)
    model = load_model("F4PM")
    ask = plan_mod.PlanRequest(theta_N_per_s=0.0, n_energies=9, methods=("relaxation",))
    doc = plan_mod.compute_plan(model, ask).to_json()
    assert doc["table_evaluation"] == bspline_c.backend()
    assert doc["table_evaluation"].startswith("compiled C" if HAVE_COMPILER else "casadi.bspline")
    none = plan_mod.PlanRequest(theta_N_per_s=0.0, n_energies=9, methods=())
    assert plan_mod.compute_plan(model, none).to_json()["table_evaluation"] == "no NLP (no method planned)"
