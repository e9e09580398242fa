"""Energy hodograph, its exact lower convex hull, and the chattering bound (docs/design.md §5.2).

At a specific energy E (m) the hodograph is the set of level-flight (gamma = 0, n = 1) points

    r = dE/dR = (T cos(alpha) - D) / W    (m/m),        c = (F + theta) / V    (N/m)

over altitude h (which fixes V = sqrt(2 g0 (E - h))) and thrust fraction tau in [0, 1]. r is the
energy gained per metre of range, c the cost per metre (fuel weight flow F and time weight theta
in N/s). Steady state is the hodograph's points with r = 0, so c_ss(E) = min c over them.

Flying a share s of the range at a point B with r_B > 0 and 1 - s at a point A with r_A < 0, in
the limit of fast switching (chattering), holds the energy when (1 - s) r_A + s r_B = 0 and
costs (1 - s) c_A + s c_B per metre. The cheapest such mixture is the lower convex hull of the
hodograph (the greatest convex function below all its points) evaluated at r = 0:

    c_ch(E) = hull(0) <= c_ss(E),    s = -r_A / (r_B - r_A)  (range share at B, `thrust_share`).

A (r < 0) is the coasting point, higher and slower; B (r > 0) the thrusting point, lower and
faster; they are the command altitudes h_c0(E), h_c1(E) of the relaxation oscillation
(`command_altitudes`). The hull edge A-B has slope dc/dr = -lambda_E, so lambda_E (N/m per m/m,
i.e. N/m) is the energy costate of the energy-state problem. It is normally negative (B costs
more than A and gains energy): -lambda_E is what an energy rate of one metre per metre of range
is worth in cost per metre. Equivalently lambda_E is the value for which

    H(h, tau) = c + lambda_E r

has its minimum over (h, tau) at two points with r of opposite sign; that minimum is c_ch(E).
Method:

1. evaluate a fine (h, tau) grid (vectorised over all energies at once);
2. lower convex hull of the grid points (Qhull; Andrew's monotone chain where Qhull refuses the
   points); the hull edge that straddles r = 0 gives the grid tangency points A (r < 0, coast)
   and B (r > 0, thrust) and the slope -lambda;
3. polish: for fixed lambda minimise H = c + lambda r over (h, tau) locally around A and around B
   (bounded shrinking-stencil search, vectorised over energies), then move lambda by Newton on
   H_A - H_B = 0 (d min H / d lambda = r at the minimiser, so the step is exact to first order),
   until both minimisers give the same H: that common tangent is the hull, exact to the
   optimiser's tolerance, not to the grid's. A final check that no grid point lies below the
   tangent line (else restart from that point) guards against a missed hull vertex.

Where the hull at r = 0 is a hodograph point itself (convex case, both polished points merge
into the steady-state point), c_ch = c_ss and A = B = the steady-state point.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize

from aircraft.fileio import strict_json
from aircraft.model import AircraftModel
from planner.errors import SolverError
from planner.methods.level_eval import altitude_bounds, hodograph_eval, zoom_search
from planner.methods.steady_state import (
    DEFAULT_ENERGY_RANGE_M,
    DEFAULT_N_ENERGIES,
    CostUnits,
    SteadyStatePoint,
    best_energy,
    default_energies,
    steady_state_points,
)
from planner.tolerances import TANGENT_RESIDUAL_REL

DEFAULT_N_ALT = 121     # altitude grid points per energy (from the lowest altitude to min(ceiling, E))
DEFAULT_N_TAU = 21      # thrust-fraction grid points on [0, 1]
# relative tolerance under which chattering is said to gain nothing (convex at r = 0)
CONVEX_REL_TOL = 1e-7


@dataclass
class HullPoint:
    """A hodograph point: level flight at (h, tau) with its energy rate and cost."""
    altitude_m: float
    mach: float
    speed_m_s: float
    thrust_fraction: float      # tau in [0, 1]
    energy_rate_m_per_m: float          # r = dE/dR, m per m
    cost_N_per_m: float         # c = (F + theta) / V

    def to_json(self) -> dict:
        """JSON-safe dict, cost in N/km."""
        return {k: strict_json(v) for k, v in dict(
            altitude_m=self.altitude_m, mach=self.mach, speed_m_s=self.speed_m_s,
            thrust_fraction=self.thrust_fraction, energy_rate_m_per_m=self.energy_rate_m_per_m,
            cost_N_per_km=self.cost_N_per_m * 1e3).items()}


@dataclass
class ChatteringPoint(CostUnits):
    """The chattering bound at one energy: hull value at r = 0, its tangency points and lambda_E.

    feasible=False (all values NaN, no points) where the grid's hull does not reach r = 0, i.e.
    no (h, tau) both gains and loses energy in level flight at this E."""

    energy_m: float              # specific energy E (m)
    feasible: bool
    convex: bool                 # hull at r = 0 is a hodograph point: c_ch = c_ss, A = B
    cost_N_per_m: float          # c_ch(E), NaN if infeasible
    lambda_E: float              # hull slope at r = 0 is -lambda_E (N/m per m/m)
    thrust_share: float          # share of range at B (NaN when convex or infeasible)
    coast: HullPoint | None      # A: r < 0
    thrust: HullPoint | None     # B: r > 0
    steady_cost_N_per_m: float   # c_ss(E) at the same energy (NaN if no level flight)
    tangent_residual_N_per_m: float = 0.0   # |H_A - H_B| after polishing (diagnostic)

    @property
    def gain_fraction(self) -> float:
        """(c_ss - c_ch) / c_ss: what chattering saves against steady state."""
        return (self.steady_cost_N_per_m - self.cost_N_per_m) / self.steady_cost_N_per_m

    def to_json(self) -> dict:
        """JSON-safe dict, costs in N/km (and kg/km), lambda_E in N/m."""
        return {
            "energy_m": self.energy_m, "feasible": bool(self.feasible), "convex": bool(self.convex),
            "cost_N_per_km": strict_json(self.cost_N_per_km), "cost_kg_per_km": strict_json(self.cost_kg_per_km),
            "steady_cost_N_per_km": strict_json(self.steady_cost_N_per_m * 1e3),
            "gain_fraction": strict_json(self.gain_fraction),
            "lambda_E_N_per_m": strict_json(self.lambda_E),
            "thrust_share": strict_json(self.thrust_share),
            "coast": self.coast.to_json() if self.coast else None,
            "thrust": self.thrust.to_json() if self.thrust else None,
            "tangent_residual_N_per_km": strict_json(self.tangent_residual_N_per_m * 1e3),
        }


@dataclass
class ChatteringCurve:
    """c_ch(E) over an energy grid at one theta and weight, with its polished best energy."""

    theta_N_per_s: float                 # time weight theta (N/s)
    weight_N: float                      # aircraft weight W (N)
    points: list[ChatteringPoint]        # one per energy, increasing E, infeasible ones included
    best: ChatteringPoint | None         # minimum of c_ch over E (polished); None if none feasible
    n_altitudes: int = DEFAULT_N_ALT
    n_thrust_fractions: int = DEFAULT_N_TAU
    notes: list[str] = field(default_factory=list)
    # every energy's grid lower-hull vertices as flat arrays (E, h, tau, r, c, V; m, m, -, m/m, N/m,
    # m/s): no other grid point can be a vertex of the global relaxed bound's hull (a point above
    # its own energy's hull is above the hull of all energies), so the bound reuses them
    grid_hull_points: list[np.ndarray] | None = field(default=None, repr=False)

    def array(self, name: str) -> np.ndarray:
        """Field `name` of every point as a float array (in the field's own unit)."""
        return np.array([getattr(p, name) for p in self.points], float)

    def side(self, which: str, name: str) -> np.ndarray:
        """Field `name` of the `which` ("coast" = A or "thrust" = B) hull point at every energy,
        NaN where there is none."""
        return np.array([getattr(getattr(p, which), name) if getattr(p, which) else np.nan
                         for p in self.points], float)


@dataclass
class Hodograph:
    """The hodograph at one energy on its grid, with its lower hull and the chattering point."""
    energy_m: float
    theta_N_per_s: float
    altitude_m: np.ndarray          # (n_alt,) grid altitudes h (m)
    thrust_fraction: np.ndarray     # (n_tau,) grid thrust fractions tau
    energy_rate_m_per_m: np.ndarray         # (n_alt, n_tau) r (m/m), NaN where infeasible
    cost_N_per_m: np.ndarray        # (n_alt, n_tau) c (N/m), NaN where infeasible
    hull_energy_rate: np.ndarray    # r of the grid points' lower hull vertices, increasing
    hull_cost_N_per_m: np.ndarray   # c of the same vertices (N/m)
    chattering: ChatteringPoint
    steady: SteadyStatePoint


def lower_hull_monotone(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Indices of the lower convex hull of points (x, y), by increasing x (Andrew's monotone chain).

    Collinear middle points are dropped; of equal-x points only the lowest can be a vertex."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    order = np.lexsort((y, x))
    hull: list[int] = []
    for i in order:
        xi, yi = x[i], y[i]
        if hull and x[hull[-1]] == xi:   # same x, higher y: never a lower-hull vertex
            continue
        while len(hull) >= 2:
            o, a = hull[-2], hull[-1]
            cross = (x[a] - x[o]) * (yi - y[o]) - (y[a] - y[o]) * (xi - x[o])
            if cross <= 0:   # a is not strictly below the chord o-i
                hull.pop()
            else:
                break
        hull.append(int(i))
    return np.array(hull, int)


def lower_hull(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Lower convex hull indices by increasing x: Qhull (fast), monotone chain if Qhull refuses
    (fewer than three points, all collinear). Both give the same vertices; tests check it."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    if x.size < 3:
        return lower_hull_monotone(x, y)
    try:
        from scipy.spatial import ConvexHull, QhullError

        v = ConvexHull(np.column_stack([x, y])).vertices    # counter-clockwise in 2-D
    except (QhullError, ValueError):
        return lower_hull_monotone(x, y)
    vx, vy = x[v], y[v]
    i0 = int(np.lexsort((vy, vx))[0])                      # leftmost, lowest
    v = np.roll(v, -i0)
    xmax = x[v].max()
    chain = []
    for i in v:                                            # counter-clockwise: the lower chain first
        chain.append(int(i))
        if x[i] == xmax:
            break
    return np.array(chain, int)


def _grid(model, energies, theta, n_alt, n_tau, window=None):
    """The (n_alt x n_tau) grid of altitude fractions and tau at each energy and its hodograph;
    `window` (boolean masks over the fractions and the tau values): only those grid points."""
    lo, hi = altitude_bounds(model, energies)
    frac = np.linspace(0.0, 1.0, n_alt)
    tgrid = np.linspace(0.0, 1.0, n_tau)
    if window is not None:
        frac, tgrid = frac[window[0]], tgrid[window[1]]
    hgrid = lo[:, None] + (hi - lo)[:, None] * frac[None, :]             # (k, n_alt)
    ev = hodograph_eval(model, energies[:, None, None], hgrid[:, :, None], tgrid[None, None, :], theta)
    return lo, hi, hgrid, tgrid, ev


def _edge_at_zero(r, c):
    """Grid lower hull and the vertices (iA, iB) of its edge at r = 0 (flat indices), or None."""
    ok = np.isfinite(r) & np.isfinite(c)
    idx = np.flatnonzero(ok)
    if idx.size == 0:
        return None, None
    hv = idx[lower_hull(r.flat[idx], c.flat[idx])]
    hr = r.flat[hv]
    if hr[0] > 0 or hr[-1] < 0:
        return hv, None
    j = int(np.searchsorted(hr, 0.0, side="right"))  # hr[j-1] <= 0 < hr[j]
    if j >= len(hv):          # last vertex exactly at r = 0
        return hv, (hv[-1], hv[-1])
    if hr[j - 1] == 0.0:
        return hv, (hv[j - 1], hv[j - 1])
    return hv, (hv[j - 1], hv[j])


def _grid_tangents(ev, hgrid, tgrid, shape):
    """Per energy: the grid hull's vertices, its edge at r = 0 as starting (h, tau) pairs for A and
    B, and the edge's slope -lambda (N/m per m/m). `active` is False where no edge crosses r = 0."""
    k = len(hgrid)
    start = np.zeros((k, 2, 2))   # energy, A/B, (h, tau)
    lam = np.zeros(k)
    active = np.zeros(k, bool)
    hulls = []
    for i in range(k):
        hv, edge = _edge_at_zero(ev.energy_rate_m_per_m[i], ev.cost_N_per_m[i])
        hulls.append(hv)
        if edge is None:
            continue
        active[i] = True
        for s, f in enumerate(edge):
            a, b = np.unravel_index(f, shape)
            start[i, s] = hgrid[i, a], tgrid[b]
        ra, rb = ev.energy_rate_m_per_m[i].flat[edge[0]], ev.energy_rate_m_per_m[i].flat[edge[1]]
        ca, cb = ev.cost_N_per_m[i].flat[edge[0]], ev.cost_N_per_m[i].flat[edge[1]]
        lam[i] = -(cb - ca) / (rb - ra) if rb > ra else 0.0
    return start, lam, active, hulls


class _TangentPolish:
    """Newton on lambda for the energies that have a hull edge at r = 0: at each lambda, the local
    minimisers of H = c + lambda r near A and B (a zoom search in (h, tau) within the grid box),
    then lambda moves until H_A = H_B. State per energy: xs (A/B, (h, tau)), la, r, c, g = H_A - H_B."""

    def __init__(self, model, theta_N_per_s, energies_m, start, lam, lo, hi, width):
        self.model, self.theta = model, theta_N_per_s
        self.e, self.lo, self.hi, self.width = energies_m, lo, hi, width
        self.xs, self.la = start.copy(), lam.copy()
        m = len(energies_m)
        self.r, self.c, self.g = np.full((m, 2), np.nan), np.full((m, 2), np.nan), np.zeros(m)

    def local_minima(self, rows, first: bool):
        """Local minimisers of H near A and B of `rows` at their lambda: (xs, r, c) of those rows."""
        e2, lam2 = np.repeat(self.e[rows], 2), np.repeat(self.la[rows], 2)
        lo2 = np.stack([np.repeat(self.lo[rows], 2), np.zeros(2 * rows.size)], -1)
        hi2 = np.stack([np.repeat(self.hi[rows], 2), np.ones(2 * rows.size)], -1)
        w = np.repeat(self.width[rows], 2, axis=0) * (1.0 if first else 0.25)

        def fun(x):
            he = hodograph_eval(self.model, e2[:, None], x[..., 0], x[..., 1], self.theta)
            return _finite(he.cost_N_per_m + lam2[:, None] * he.energy_rate_m_per_m)

        x, _ = zoom_search(fun, self.xs[rows].reshape(-1, 2), lo2, hi2, w, levels=18 if first else 12, points=3)
        he = hodograph_eval(self.model, e2, x[:, 0], x[:, 1], self.theta)
        return x.reshape(-1, 2, 2), he.energy_rate_m_per_m.reshape(-1, 2), he.cost_N_per_m.reshape(-1, 2)

    def exact_minima(self, rows):
        """Local minimisers of H near A and B of `rows` at their lambda to the optimiser's
        tolerance: the wide zoom search, then L-BFGS-B in (h scaled to the box, tau) from its
        answer. A stencil search crawls along a narrow valley that runs across both axes; the
        quasi-Newton step follows it. Returns (xs, r, c) like `local_minima`."""
        xs, _, _ = self.local_minima(rows, True)
        for j, q in enumerate(rows):
            span = self.hi[q] - self.lo[q]

            def H(u, q=q, span=span):
                he = hodograph_eval(self.model, self.e[q], self.lo[q] + u[0] * span, u[1], self.theta)
                v = float(he.cost_N_per_m + self.la[q] * he.energy_rate_m_per_m)
                return v if np.isfinite(v) else np.inf

            for side in range(2):
                u0 = np.array([(xs[j, side, 0] - self.lo[q]) / span, xs[j, side, 1]])
                res = minimize(H, u0, method="L-BFGS-B", bounds=[(0.0, 1.0), (0.0, 1.0)],
                               options={"ftol": 1e-15, "gtol": 1e-13, "maxiter": 200})
                # at a 1e-15 ftol L-BFGS-B often ends in a line-search stop at the floor: its step is
                # kept where it lowers H, and the tangent's residual (`_accepted`, then
                # `_chattering_point`) is what accepts or refuses the row
                if np.isfinite(res.fun) and res.fun <= H(u0):
                    xs[j, side] = self.lo[q] + res.x[0] * span, res.x[1]
        e2 = np.repeat(self.e[rows], 2)
        he = hodograph_eval(self.model, e2, xs[..., 0].ravel(), xs[..., 1].ravel(), self.theta)
        return xs, he.energy_rate_m_per_m.reshape(-1, 2), he.cost_N_per_m.reshape(-1, 2)

    def newton(self, todo, iterations: int) -> None:
        """Move lambda of the rows `todo` until H_A = H_B (to 1e-13 of c) or A and B stop straddling
        r = 0: `iterations` steps whose local searches after the first are narrow, then, for the rows
        still above the accepted residual (TANGENT_RESIDUAL_REL), as many again with exact ones
        (`exact_minima`). Where H has a narrow valley at A or B across both axes (the 737's coast
        point at 12.2 km, the f16's at 8.9 km drift along h and tau together at each step), the
        stencil searches crawl along it; a row within the accepted residual keeps its first answer."""
        todo = self._steps(todo, iterations, exact=False)
        todo = todo[~self._accepted(todo)]
        if todo.size:
            self._steps(todo, iterations, exact=True)

    def _accepted(self, rows) -> np.ndarray:
        """Whether each row's residual is one `_chattering_point` accepts: |H_A - H_B| within
        TANGENT_RESIDUAL_REL of the interpolated cost (rows whose A and B no longer straddle
        r = 0 are judged there, not here)."""
        r, c = self.r[rows], self.c[rows]
        straddle = (r[:, 0] < 0) & (r[:, 1] > 0)
        with np.errstate(invalid="ignore", divide="ignore"):
            c_int = c[:, 0] + (c[:, 1] - c[:, 0]) * (-r[:, 0] / (r[:, 1] - r[:, 0]))
        return ~straddle | (np.abs(self.g[rows]) <= TANGENT_RESIDUAL_REL * np.abs(c_int))

    def _steps(self, todo, iterations: int, exact: bool):
        """Up to `iterations` Newton steps on lambda of the rows `todo`; returns the rows not done."""
        for it in range(iterations):
            if todo.size == 0:
                break
            self.xs[todo], self.r[todo], self.c[todo] = (self.exact_minima(todo) if exact
                                                         else self.local_minima(todo, it == 0))
            H = self.c[todo] + self.la[todo, None] * self.r[todo]
            self.g[todo] = H[:, 0] - H[:, 1]
            straddle = (self.r[todo, 0] < 0) & (self.r[todo, 1] > 0)
            done = (np.abs(self.g[todo]) <= 1e-13 * np.abs(self.c[todo]).max(axis=1)) | ~straddle
            move = todo[~done]
            self.la[move] -= self.g[move] / (self.r[move, 0] - self.r[move, 1])
            todo = move
        return todo

    def rows_below_tangent(self, ev_act, hgrid, tgrid, shape):
        """Rows where a grid point lies below the tangent c = H* - lambda r; their A or B is moved
        onto that grid point for a restart."""
        Hstar = np.min(self.c + self.la[:, None] * self.r, axis=1)
        Hg = ev_act.cost_N_per_m + self.la[:, None, None] * ev_act.energy_rate_m_per_m
        Hg = np.where(np.isfinite(Hg), Hg, np.inf).reshape(len(self.e), -1)
        jmin = np.argmin(Hg, axis=1)
        below = Hg[np.arange(len(self.e)), jmin] < Hstar - 1e-9 * np.abs(Hstar)
        for q in np.flatnonzero(below):
            a, b = np.unravel_index(jmin[q], shape)
            side = 0 if ev_act.energy_rate_m_per_m[q][a, b] <= 0 else 1
            self.xs[q, side] = hgrid[q, a], tgrid[b]
        return np.flatnonzero(below)


def _chattering_point(model, theta_N_per_s, energy_m, ss: SteadyStatePoint, xs, r, c, la, g) -> ChatteringPoint:
    """The chattering point of one active energy from its polished tangent points."""
    c_ss = ss.cost_N_per_m if ss.feasible else np.nan
    straddle = r[0] < 0 < r[1]
    if straddle:
        share = -r[0] / (r[1] - r[0])
        c_int = c[0] + (c[1] - c[0]) * share
    else:
        share, c_int = np.nan, np.nan
    convex = (not straddle) or (np.isfinite(c_ss) and c_int >= c_ss * (1 - CONVEX_REL_TOL))
    if convex and ss.feasible:
        hp = HullPoint(ss.altitude_m, ss.mach, ss.speed_m_s, ss.thrust_fraction, 0.0, ss.cost_N_per_m)
        lam_ss = _local_slope(model, ss, theta_N_per_s)
        return ChatteringPoint(float(energy_m), True, True, c_ss, lam_ss, np.nan, hp, hp, c_ss, 0.0)
    if not straddle:
        # the grid's hull crossed r = 0 (the energy is active) and there is no steady state
        # to fall back on, yet the polished tangent points no longer straddle it
        raise SolverError(f"hodograph at E = {energy_m:.1f} m: the polished tangent points do not straddle "
                          f"r = 0 (r = {r[0]:.3g}, {r[1]:.3g}) and no level flight exists there")
    if abs(g) > TANGENT_RESIDUAL_REL * abs(c_int):
        raise SolverError(f"hodograph at E = {energy_m:.1f} m: the tangent's Newton polish did not converge "
                          f"(|H_A - H_B| = {abs(g):.3g} N/m, {abs(g) / abs(c_int):.1e} of c)")
    he = hodograph_eval(model, energy_m, xs[:, 0], xs[:, 1], theta_N_per_s)
    pts = [HullPoint(float(xs[s, 0]), float(he.mach[s]), float(he.speed_m_s[s]), float(xs[s, 1]),
                     float(r[s]), float(c[s])) for s in range(2)]
    return ChatteringPoint(float(energy_m), True, False, float(c_int), float(la), float(share),
                           pts[0], pts[1], c_ss, float(abs(g)))


def chattering_points(model, energies_m, theta_N_per_s: float, n_alt: int = DEFAULT_N_ALT,
                      n_tau: int = DEFAULT_N_TAU, steady: list[SteadyStatePoint] | None = None,
                      newton_iterations: int = 12, return_grid: bool = False):
    """The chattering bound at each energy of `energies_m` (m), vectorised over energies.

    theta in N/s. `steady` (the steady-state points at the same energies) is computed if not
    given: it decides the convex case and gives c_ss beside c_ch. The grid hull is exact on the
    (n_alt x n_tau) grid; the Newton polish on lambda (at most `newton_iterations` steps, up to
    three restarts when a grid point falls below the polished tangent) makes it exact to the
    local optimiser's tolerance. Returns a list of ChatteringPoint, and with `return_grid` also
    (altitude grid (k, n_alt), tau grid (n_tau,), the grid's HodographEval, hull vertex indices).
    Raises SolverError if an energy's grid tangency points straddle r = 0 but the polished ones
    do not while there is no steady state to fall back on."""
    e = np.atleast_1d(np.asarray(energies_m, float))
    if steady is None:
        steady = steady_state_points(model, e, theta_N_per_s)
    lo, hi, hgrid, tgrid, ev = _grid(model, e, theta_N_per_s, n_alt, n_tau)
    shape = (n_alt, n_tau)
    start, lam, active, hulls = _grid_tangents(ev, hgrid, tgrid, shape)
    act = np.flatnonzero(active)
    if act.size:
        width = np.stack([((hi - lo) / (n_alt - 1))[act], np.full(act.size, 1.0 / (n_tau - 1))], -1)
        pol = _TangentPolish(model, theta_N_per_s, e[act], start[act], lam[act], lo[act], hi[act], width)
        ev_act = type(ev)(**{k: v[act] for k, v in vars(ev).items()})
        todo = np.arange(act.size)
        for _ in range(3):                         # restarts if the grid check finds a point below
            pol.newton(todo, newton_iterations)
            todo = pol.rows_below_tangent(ev_act, hgrid[act], tgrid, shape)
            if todo.size == 0:
                break
        if todo.size:
            raise SolverError(f"hodograph: grid points still below the polished tangent after three restarts "
                              f"at E = {[round(float(x), 1) for x in e[act][todo][:5]]} m")
    out, pos = [], {int(i): j for j, i in enumerate(act)}
    for i in range(len(e)):
        if not active[i]:
            c_ss = steady[i].cost_N_per_m if steady[i].feasible else np.nan
            out.append(ChatteringPoint(float(e[i]), False, False, np.nan, np.nan, np.nan, None, None, c_ss))
            continue
        j = pos[i]
        out.append(_chattering_point(model, theta_N_per_s, e[i], steady[i], pol.xs[j], pol.r[j], pol.c[j],
                                     pol.la[j], pol.g[j]))
    if return_grid:
        return out, (hgrid, tgrid, ev, hulls)
    return out


def joined_points(parts):
    """`chattering_points(..., return_grid=True)` of consecutive energy ranges, in order, as one
    call over all of them would give it: each energy's points, grid and hull are its own (the
    evaluation is vectorised energy by energy, nothing is shared between energies)."""
    pts = [p for part, _ in parts for p in part]
    grids = [g for _, g in parts]
    evs = [g[2] for g in grids]
    ev = type(evs[0])(**{k: np.concatenate([vars(x)[k] for x in evs]) for k in vars(evs[0])})
    return pts, (np.concatenate([g[0] for g in grids]), grids[0][1], ev, [h for g in grids for h in g[3]])


def _finite(v):
    return np.where(np.isfinite(v), v, np.inf)


def _local_slope(model, ss: SteadyStatePoint, theta: float, d: float = 1e-4) -> float:
    """-dc/dr along tau at the steady-state point: lambda_E where the hodograph is convex."""
    t = np.clip(ss.thrust_fraction + np.array([-d, d]), 0.0, 1.0)
    he = hodograph_eval(model, ss.energy_m, ss.altitude_m, t, theta)
    dr = he.energy_rate_m_per_m[1] - he.energy_rate_m_per_m[0]
    return float(-(he.cost_N_per_m[1] - he.cost_N_per_m[0]) / dr) if dr else float("nan")


def hodograph(model, energy_m: float, theta_N_per_s: float, n_alt: int = DEFAULT_N_ALT,
              n_tau: int = DEFAULT_N_TAU) -> Hodograph:
    """Grid, lower hull and chattering point at one energy E (m), theta (N/s), for figures and
    inspection."""
    return hodographs(model, [energy_m], theta_N_per_s, n_alt, n_tau)[0]


def hodographs(model, energies_m, theta_N_per_s: float, n_alt: int = DEFAULT_N_ALT,
               n_tau: int = DEFAULT_N_TAU) -> list[Hodograph]:
    """`hodograph` at each energy of `energies_m` (m), vectorised over the energies (one grid
    evaluation for all: a dozen energies cost little more than one)."""
    e = np.atleast_1d(np.asarray(energies_m, float))
    ss = steady_state_points(model, e, theta_N_per_s)
    pts, (hgrid, tgrid, ev, hulls) = chattering_points(model, e, theta_N_per_s, n_alt, n_tau,
                                                        steady=ss, return_grid=True)
    out = []
    for i, energy in enumerate(e):
        hv = hulls[i] if hulls[i] is not None else np.array([], int)
        r, c = ev.energy_rate_m_per_m[i], ev.cost_N_per_m[i]
        out.append(Hodograph(float(energy), theta_N_per_s, hgrid[i], tgrid, r, c, r.flat[hv], c.flat[hv],
                             pts[i], ss[i]))
    return out


def chattering_curve(model, theta_N_per_s: float, energies_m=None, energy_range_m=DEFAULT_ENERGY_RANGE_M,
                     n_energies: int = DEFAULT_N_ENERGIES, n_alt: int = DEFAULT_N_ALT, n_tau: int = DEFAULT_N_TAU,
                     steady: list[SteadyStatePoint] | None = None, points=None) -> ChatteringCurve:
    """c_ch(E) at one theta (N/s) over `energies_m` (m), or `n_energies` evenly spaced energies
    over `energy_range_m`, best energy polished. Pass the steady-state points at the same
    energies as `steady` to reuse them, and `chattering_points(..., return_grid=True)` at them
    as `points` if already computed (`joined_points`: in parts). Raises SolverError where the
    hull value came out above c_ss, which a lower convex hull cannot do: the hull is wrong there."""
    e = default_energies(energy_range_m, n_energies) if energies_m is None else np.asarray(energies_m, float)
    pts, grid = points if points is not None else chattering_points(model, e, theta_N_per_s, n_alt, n_tau,
                                                                     steady=steady, return_grid=True)
    costs = np.array([p.cost_N_per_m for p in pts])
    best = best_energy(lambda ee: chattering_points(model, ee, theta_N_per_s, n_alt, n_tau), e, costs, levels=7)
    notes = []
    n_inf = sum(not p.feasible for p in pts)
    if n_inf:
        notes.append(f"chattering: {n_inf} of {len(pts)} energies have no hull at r = 0")
    bad = [p.energy_m for p in pts if p.feasible and np.isfinite(p.steady_cost_N_per_m)
           and p.cost_N_per_m > p.steady_cost_N_per_m * (1 + 1e-9)]
    if bad:  # a lower convex hull cannot lie above one of its own points
        raise SolverError(f"chattering cost above the steady-state cost at {len(bad)} energies "
                          f"(first {[round(b, 1) for b in bad[:5]]} m): the hull is wrong there")
    return ChatteringCurve(theta_N_per_s, model.weight_N, pts, best, n_alt, n_tau, notes,
                           _grid_hull_points(e, *grid))


def _grid_hull_points(energies, hgrid, tgrid, ev, hulls) -> list[np.ndarray]:
    """The grid lower-hull vertices of every energy as flat arrays (E, h, tau, r, c, V)."""
    rows = []
    for i, hv in enumerate(hulls):
        if hv is None or len(hv) == 0:
            continue
        a, b = np.unravel_index(hv, (hgrid.shape[1], len(tgrid)))
        h = hgrid[i, a]
        rows.append((np.full(len(hv), energies[i]), h, tgrid[b], ev.energy_rate_m_per_m[i].flat[hv],
                     ev.cost_N_per_m[i].flat[hv], AircraftModel.speed_from_energy_m_s(energies[i], h)))
    return [np.concatenate(c) for c in zip(*rows, strict=True)] if rows else [np.array([])] * 6


# -- the global relaxed bound ---------------------------------------------------------------------
GLOBAL_COARSE = (DEFAULT_N_ALT, DEFAULT_N_TAU)    # altitudes and tau of the first pass over every energy
GLOBAL_FINE_FACTOR = 3      # the polish grid: this many times finer in h and tau ...
GLOBAL_POLISH_PASSES = 1   # polish passes, each around the latest vertices
GLOBAL_FINE_ENERGIES = 5    # ... at this many energies across one coarse step around each vertex,
GLOBAL_FINE_WINDOW = 6      # ... within this many coarse steps of altitude fraction and tau of it


@dataclass
class GlobalBound:
    """The lower convex hull at r = 0 of the hodographs of ALL energies together: what a
    periodic cruise that mixes energies could reach at best, in the same relaxed sense as the
    chattering bound (which mixes altitudes at one energy). Its two vertices and the share of
    range at the thrusting one; exact to the polish grid's resolution."""
    theta_N_per_s: float
    cost_N_per_m: float
    coast_energy_m: float
    coast: HullPoint
    thrust_energy_m: float
    thrust: HullPoint
    thrust_share: float
    grid: str

    def to_json(self) -> dict:
        """JSON-safe dict, costs in N/km."""
        return {"cost_N_per_km": strict_json(self.cost_N_per_m * 1e3), "thrust_share": strict_json(self.thrust_share),
                "coast_energy_m": strict_json(self.coast_energy_m), "coast": self.coast.to_json(),
                "thrust_energy_m": strict_json(self.thrust_energy_m), "thrust": self.thrust.to_json(),
                "grid": self.grid}


def _flat_points(model, energies, theta, n_alt, n_tau, window=None):
    """Every grid point (in `window`, see `_grid`) of the hodographs at `energies` as flat arrays
    (E, h, tau, r, c, V)."""
    _, _, hgrid, tgrid, ev = _grid(model, np.asarray(energies, float), theta, n_alt, n_tau, window)
    k, na, nt = len(energies), hgrid.shape[1], len(tgrid)
    E = np.broadcast_to(np.asarray(energies, float)[:, None, None], (k, na, nt))
    H = np.broadcast_to(hgrid[:, :, None], (k, na, nt))
    T = np.broadcast_to(tgrid[None, None, :], (k, na, nt))
    V = AircraftModel.speed_from_energy_m_s(E, H)
    return [np.ravel(a) for a in (E, H, T, ev.energy_rate_m_per_m, ev.cost_N_per_m, V)]


def _coarse_points(model, energies, theta, n_alt, n_tau, curve: ChatteringCurve | None) -> list[np.ndarray]:
    """The coarse pass's candidates: the chattering curve's grid hull vertices where it was made
    on this very grid (same energies, altitudes, tau; the same hull), else every grid point."""
    if (curve is not None and curve.grid_hull_points is not None and curve.theta_N_per_s == theta
            and (curve.n_altitudes, curve.n_thrust_fractions) == (n_alt, n_tau)
            and np.array_equal([p.energy_m for p in curve.points], energies)):
        return curve.grid_hull_points
    return _flat_points(model, energies, theta, n_alt, n_tau)


def _fine_window(model, energy_m, altitude_m, tau, n_alt, n_tau):
    """The fine grid's points within GLOBAL_FINE_WINDOW coarse steps (of altitude fraction and of
    tau) of a vertex at (E, h, tau): the polish looks where the vertex can move, not everywhere."""
    lo, hi = (float(v) for v in altitude_bounds(model, energy_m))
    f0 = (altitude_m - lo) / (hi - lo) if hi > lo else 0.0
    frac = np.linspace(0.0, 1.0, GLOBAL_FINE_FACTOR * n_alt)
    tgrid = np.linspace(0.0, 1.0, GLOBAL_FINE_FACTOR * n_tau)
    return (np.abs(frac - f0) <= GLOBAL_FINE_WINDOW / (n_alt - 1),
            np.abs(tgrid - tau) <= GLOBAL_FINE_WINDOW / (n_tau - 1))


def _chattering_vertices(curve: ChatteringCurve | None) -> list[np.ndarray]:
    """The polished hull vertices A and B of every feasible energy as flat point arrays."""
    rows = []
    for p in (curve.points if curve is not None else []):
        if p.feasible:
            rows += [(p.energy_m, q.altitude_m, q.thrust_fraction, q.energy_rate_m_per_m, q.cost_N_per_m, q.speed_m_s)
                     for q in (p.coast, p.thrust) if q is not None]
    return [np.array(c, float) for c in zip(*rows, strict=True)] if rows else [np.array([])] * 6


def global_relaxed_bound(model, theta_N_per_s: float, energies_m, n_alt: int = GLOBAL_COARSE[0],
                         n_tau: int = GLOBAL_COARSE[1], chattering: ChatteringCurve | None = None) -> GlobalBound:
    """The global relaxed bound at theta [N/s] over `energies_m` [m]: the hull of every grid point
    of every energy's hodograph (of the grid hull vertices `chattering` kept, where it was made on
    this grid: the same hull), then again (GLOBAL_POLISH_PASSES times) with the points of a
    GLOBAL_FINE_FACTOR finer grid added at energies around its latest two vertices (near them),
    and the polished vertices of `chattering` (the plan's curve) added from the start.
    SolverError if no hull edge crosses r = 0."""
    e = np.asarray(energies_m, float)
    # the chattering curve's polished vertices join the grid: the global hull then holds every
    # energy's chord A-B exactly, so it never lies above the chattering bound by grid resolution
    pts = [np.concatenate([a, b]) for a, b in zip(_coarse_points(model, e, theta_N_per_s, n_alt, n_tau, chattering),
                                                   _chattering_vertices(chattering), strict=True)]
    step = float(np.max(np.diff(e))) if len(e) > 1 else 0.0
    for polish in range(GLOBAL_POLISH_PASSES + 1):
        _, edge = _edge_at_zero(pts[3], pts[4])
        if edge is None:
            raise SolverError("global relaxed bound: no hull edge of the hodographs crosses r = 0")
        if polish == GLOBAL_POLISH_PASSES:
            break
        w = step / (1 + polish)     # each pass around the vertices found so far, narrower
        for i in edge:
            near = np.clip(np.linspace(pts[0][i] - w, pts[0][i] + w, GLOBAL_FINE_ENERGIES), e.min(), e.max())
            fine = _flat_points(model, near, theta_N_per_s, GLOBAL_FINE_FACTOR * n_alt, GLOBAL_FINE_FACTOR * n_tau,
                                _fine_window(model, pts[0][i], pts[1][i], pts[2][i], n_alt, n_tau))
            pts = [np.concatenate([a, b]) for a, b in zip(pts, fine, strict=True)]
    ia, ib = edge
    E, H, T, R, C, V = pts
    share = float(-R[ia] / (R[ib] - R[ia])) if R[ib] > R[ia] else 0.0
    cost = float((1.0 - share) * C[ia] + share * C[ib])

    def point(i):
        return HullPoint(float(H[i]), float(V[i] / float(model.sound_speed_m_s(H[i]))), float(V[i]), float(T[i]),
                         float(R[i]), float(C[i]))
    return GlobalBound(float(theta_N_per_s), cost, float(E[ia]), point(ia), float(E[ib]), point(ib), share,
                       f"{len(e)} energies x {n_alt} altitudes x {n_tau} tau, polished x{GLOBAL_FINE_FACTOR} "
                       f"at {GLOBAL_FINE_ENERGIES} energies around each vertex (within {GLOBAL_FINE_WINDOW} coarse "
                       f"steps of it), {GLOBAL_POLISH_PASSES} passes")
