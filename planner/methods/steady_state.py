"""Steady-state cruise (docs/design.md §5.1): the best level flight at each specific energy.

Units are SI throughout (docs/design.md §3): specific energy E = h + V^2 / (2 g0) in m, g0 = 9.80665 m/s^2,
so at an altitude h the speed is fixed, V = sqrt(2 g0 (E - h)). Fuel flow F is a weight flow in
N/s and the time weight theta is in N/s as well, so that (F + theta) / V is a cost per metre of
range in N/m (reports show N/km and kg/km = N/km / g0). Steady state is level, unaccelerated
flight (gamma = 0, n = 1, T cos(alpha) = D, so dE/dR = 0), and at each energy

    c_ss(E) = min over h of (F(h, M, tau_level) + theta) / V,    M = V / a(h),

where tau_level(h, M) is the thrust fraction that balances drag. A point is feasible only where
0 <= tau_level <= 1, CL <= CL_max and (h, M) lies inside the model's tables. Energies without any
level flight stay in the curve with feasible=False and NaN values; they are not dropped, so the
curve keeps the energy grid it was asked for.

Method: a fine altitude grid per energy, then a bounded local polish (a vectorised
shrinking-stencil search, `_eval.zoom_search`) of each energy's best grid point. The best energy
of the curve is polished the same way in E (`best_energy`).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from aircraft.fileio import strict_json
from aircraft.registry import DEFAULT_ENERGY_RANGE_M
from aircraft.units import G0_M_PER_S2
from planner.methods.level_eval import altitude_bounds, level_eval, zoom_search

DEFAULT_N_ENERGIES = 111      # 100 m steps over the default 6-17 km energy range
DEFAULT_N_ALTITUDES = 241     # altitude grid per energy before the polish


def default_energies(energy_range_m=DEFAULT_ENERGY_RANGE_M, n: int = DEFAULT_N_ENERGIES) -> np.ndarray:
    """`n` evenly spaced specific energies (m) over `energy_range_m` = (E_low, E_high), ends included."""
    return np.linspace(float(energy_range_m[0]), float(energy_range_m[1]), n)


class CostUnits:
    """Mixin for planner points with a `cost_N_per_m` field: the same cost in report units.

    kg/km is the fuel-mass reading of a weight cost: N/km divided by g0 (docs/design.md §3)."""

    @property
    def cost_N_per_km(self) -> float:
        """The cost in N/km."""
        return self.cost_N_per_m * 1e3

    @property
    def cost_kg_per_km(self) -> float:
        """The cost in kg/km (N/km / g0)."""
        return self.cost_N_per_m * 1e3 / G0_M_PER_S2


@dataclass
class SteadyStatePoint(CostUnits):
    """The best level flight at one specific energy; if infeasible, every quantity but E is NaN."""

    energy_m: float              # specific energy E (m)
    feasible: bool               # some altitude has level flight inside the envelope
    cost_N_per_m: float          # c_ss(E) = (F + theta) / V; NaN where infeasible
    altitude_m: float            # the minimising altitude h
    mach: float
    speed_m_s: float             # V = sqrt(2 g0 (E - h))
    thrust_fraction: float       # tau in [0, 1] that balances drag
    fuel_flow_N_per_s: float     # F, weight flow
    lift_coefficient: float      # CL of the trimmed level flight (-)

    def to_json(self) -> dict:
        """The point as a JSON-safe dict, costs in N/km and kg/km (non-finite values as null)."""
        d = asdict(self)
        d.pop("cost_N_per_m")
        d["cost_N_per_km"] = self.cost_N_per_km
        d["cost_kg_per_km"] = self.cost_kg_per_km
        return {k: strict_json(v) for k, v in d.items()}


@dataclass
class SteadyStateCurve:
    """c_ss(E) over an energy grid at one theta and weight, with its polished best energy."""

    theta_N_per_s: float                 # time weight theta (N/s)
    weight_N: float                      # aircraft weight W (N), held constant
    points: list[SteadyStatePoint]       # one per energy, increasing E, infeasible ones included
    best: SteadyStatePoint | None        # minimum over E (polished); None when no energy has level flight
    n_altitudes: int = DEFAULT_N_ALTITUDES
    notes: list[str] = field(default_factory=list)   # what a reader of the report should know

    def array(self, name: str) -> np.ndarray:
        """Field `name` of every point as a float array (in the field's own unit)."""
        return np.array([getattr(p, name) for p in self.points], float)

    @property
    def energy_m(self) -> np.ndarray:
        """Specific energies E of the points (m)."""
        return self.array("energy_m")

    @property
    def cost_N_per_m(self) -> np.ndarray:
        """c_ss(E) at the points (N/m), NaN where infeasible."""
        return self.array("cost_N_per_m")

    @property
    def feasible(self) -> np.ndarray:
        """Boolean mask of the energies with level flight."""
        return np.array([p.feasible for p in self.points], bool)


def steady_state_points(model, energies_m, theta_N_per_s: float,
                        n_altitudes: int = DEFAULT_N_ALTITUDES, polish_levels: int = 40) -> list[SteadyStatePoint]:
    """The steady-state optimum c_ss(E) at each energy in `energies_m` (m), vectorised over energies.

    theta in N/s. `n_altitudes` grid points per energy between the model's lowest altitude and
    min(ceiling, E), then `polish_levels` halvings of a 5-point stencil, one grid step wide at
    first, around the best grid point. The polish is local: the grid decides which altitude
    branch wins, the polish only refines the altitude within it."""
    e = np.atleast_1d(np.asarray(energies_m, float))
    lo, hi = altitude_bounds(model, e)
    frac = np.linspace(0.0, 1.0, n_altitudes)
    hgrid = lo[:, None] + (hi - lo)[:, None] * frac[None, :]
    ev = level_eval(model, e[:, None], hgrid, theta_N_per_s)
    j = np.argmin(ev.cost_N_per_m, axis=1)
    feasible = np.isfinite(ev.cost_N_per_m[np.arange(len(e)), j])
    h0 = hgrid[np.arange(len(e)), j]
    step = (hi - lo) / (n_altitudes - 1)

    def fun(x):  # x (k, m, 1)
        return level_eval(model, e[:, None], x[..., 0], theta_N_per_s).cost_N_per_m

    x, _ = zoom_search(fun, h0[:, None], lo[:, None], hi[:, None], step[:, None], levels=polish_levels)
    hbest = np.where(feasible, x[:, 0], np.nan)
    out = level_eval(model, e, np.where(feasible, hbest, lo), theta_N_per_s)
    pts = []
    for i in range(len(e)):
        f = bool(feasible[i] and out.feasible[i])
        g = (lambda a, i=i, f=f: float(a[i]) if f else float("nan"))  # noqa: E731
        pts.append(SteadyStatePoint(float(e[i]), f, g(out.cost_N_per_m), g(hbest), g(out.mach),
                                    g(out.speed_m_s), g(out.thrust_fraction),
                                    g(out.fuel_flow_N_per_s), g(out.lift_coefficient)))
    return pts


def best_energy(points_fn, energies_m: np.ndarray, costs: np.ndarray, levels: int = 9):
    """The best point of a sampled cost curve, polished in energy; None if no sample is feasible.

    `energies_m` (m, evenly spaced, increasing) and `costs` (N/m, NaN where infeasible) are the
    samples; `points_fn(E_array) -> list of points` evaluates points with `feasible`, `energy_m`
    and `cost_N_per_m`. A 5-point stencil, first one grid step wide, is centred on the best point
    found so far and halved `levels` times, clipped to the sampled range. The cost curves are not
    smooth where the optimum jumps between altitude branches, hence no derivatives."""
    c = np.where(np.isfinite(costs), costs, np.inf)
    if not np.any(np.isfinite(c)):
        return None
    i = int(np.argmin(c))
    e_lo, e_hi = energies_m[0], energies_m[-1]
    de = (energies_m[1] - energies_m[0]) if len(energies_m) > 1 else 0.0
    best_e, best_p = float(energies_m[i]), None
    w = de
    seen: dict[float, object] = {}   # a stencil shares its centre and two points with the one before
    for _ in range(levels if de > 0 else 1):
        cand = np.clip(best_e + w * np.linspace(-1, 1, 5), e_lo, e_hi)
        new = np.array(sorted({float(x) for x in cand} - set(seen)))
        if len(new):
            seen.update(zip(new.tolist(), points_fn(new), strict=True))
        for p in (seen[float(x)] for x in cand):
            if p.feasible and np.isfinite(p.cost_N_per_m) and (best_p is None or p.cost_N_per_m < best_p.cost_N_per_m):
                best_p = p
        if best_p is not None:
            best_e = best_p.energy_m
        w *= 0.5
    return best_p


def steady_state_curve(model, theta_N_per_s: float, energies_m=None,
                       energy_range_m=DEFAULT_ENERGY_RANGE_M, n_energies: int = DEFAULT_N_ENERGIES,
                       n_altitudes: int = DEFAULT_N_ALTITUDES,
                       points: list[SteadyStatePoint] | None = None) -> SteadyStateCurve:
    """c_ss(E) at one theta (N/s) over `energies_m` (m), or `n_energies` evenly spaced energies
    over `energy_range_m`, with the best energy polished (`best_energy`); `points`: the
    `steady_state_points` at those energies, if already computed."""
    e = default_energies(energy_range_m, n_energies) if energies_m is None else np.asarray(energies_m, float)
    pts = steady_state_points(model, e, theta_N_per_s, n_altitudes) if points is None else points
    costs = np.array([p.cost_N_per_m for p in pts])
    best = best_energy(lambda ee: steady_state_points(model, ee, theta_N_per_s, n_altitudes), e, costs)
    notes = []
    n_inf = sum(not p.feasible for p in pts)
    if n_inf:
        notes.append(f"steady state: {n_inf} of {len(pts)} energies have no level flight")
    return SteadyStateCurve(theta_N_per_s, model.weight_N, pts, best, n_altitudes, notes)
