"""Steady-state cruise-dash (DESIGN 5.1): c_ss(E) = min over h of (F + theta) / V in level flight.

Feasible only where 0 <= tau <= 1, CL <= CL_max and (h, M) inside the model's tables. Energies
without any level flight stay in the curve with feasible=False. A fine altitude grid, then a
bounded local polish (vectorised shrinking-stencil search) of each energy's best grid point.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from aircraft.fileio import strict_json
from aircraft.registry import DEFAULT_ENERGY_RANGE_M
from aircraft.units import G0_M_PER_S2

from ._eval import altitude_bounds, level_eval, zoom_search

DEFAULT_N_ENERGIES = 111
DEFAULT_N_ALTITUDES = 241


def default_energies(energy_range_m=DEFAULT_ENERGY_RANGE_M, n: int = DEFAULT_N_ENERGIES) -> np.ndarray:
    return np.linspace(float(energy_range_m[0]), float(energy_range_m[1]), n)


class CostUnits:
    """cost_N_per_m of a planner point shown in N/km and kg/km."""

    @property
    def cost_N_per_km(self) -> float:
        return self.cost_N_per_m * 1e3

    @property
    def cost_kg_per_km(self) -> float:
        return self.cost_N_per_m * 1e3 / G0_M_PER_S2


@dataclass
class SteadyStatePoint(CostUnits):
    energy_m: float
    feasible: bool
    cost_N_per_m: float          # NaN where infeasible
    altitude_m: float
    mach: float
    speed_m_s: float
    thrust_fraction: float
    fuel_flow_N_per_s: float
    lift_coefficient: float


    def to_json(self) -> dict:
        d = asdict(self)
        d.pop("cost_N_per_m")
        d["cost_N_per_km"] = self.cost_N_per_km
        d["cost_kg_per_km"] = self.cost_kg_per_km
        return {k: strict_json(v) for k, v in d.items()}


@dataclass
class SteadyStateCurve:
    theta_N_per_s: float
    weight_N: float
    points: list[SteadyStatePoint]
    best: SteadyStatePoint | None        # None when no energy has level flight
    n_altitudes: int = DEFAULT_N_ALTITUDES
    notes: list[str] = field(default_factory=list)

    def array(self, name: str) -> np.ndarray:
        return np.array([getattr(p, name) for p in self.points], float)

    @property
    def energy_m(self) -> np.ndarray:
        return self.array("energy_m")

    @property
    def cost_N_per_m(self) -> np.ndarray:
        return self.array("cost_N_per_m")

    @property
    def feasible(self) -> np.ndarray:
        return np.array([p.feasible for p in self.points], bool)


def steady_state_points(model, energies_m, theta_N_per_s: float,
                        n_altitudes: int = DEFAULT_N_ALTITUDES, polish_levels: int = 40) -> list[SteadyStatePoint]:
    """The steady-state optimum at each energy (vectorised over energies)."""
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
    """Polish the best energy of a sampled curve: shrinking 5-point search in E around the
    best sample with `points_fn(E_array) -> list of points` (cost_N_per_m, NaN if infeasible)."""
    c = np.where(np.isfinite(costs), costs, np.inf)
    if not np.any(np.isfinite(c)):
        return None
    i = int(np.argmin(c))
    e_lo, e_hi = energies_m[0], energies_m[-1]
    de = (energies_m[1] - energies_m[0]) if len(energies_m) > 1 else 0.0
    best_e, best_p = float(energies_m[i]), None
    w = de
    for _ in range(levels if de > 0 else 1):
        cand = np.clip(best_e + w * np.linspace(-1, 1, 5), e_lo, e_hi)
        pts = points_fn(cand)
        for p in pts:
            if p.feasible and np.isfinite(p.cost_N_per_m) and (best_p is None or p.cost_N_per_m < best_p.cost_N_per_m):
                best_p = p
        if best_p is not None:
            best_e = best_p.energy_m
        w *= 0.5
    return best_p


def steady_state_curve(model, theta_N_per_s: float, energies_m=None,
                       energy_range_m=DEFAULT_ENERGY_RANGE_M, n_energies: int = DEFAULT_N_ENERGIES,
                       n_altitudes: int = DEFAULT_N_ALTITUDES) -> SteadyStateCurve:
    """c_ss(E) over the energy range, with the best energy polished."""
    e = default_energies(energy_range_m, n_energies) if energies_m is None else np.asarray(energies_m, float)
    pts = steady_state_points(model, e, theta_N_per_s, n_altitudes)
    costs = np.array([p.cost_N_per_m for p in pts])
    best = best_energy(lambda ee: steady_state_points(model, ee, theta_N_per_s, n_altitudes), e, costs)
    notes = []
    n_inf = sum(not p.feasible for p in pts)
    if n_inf:
        notes.append(f"steady state: {n_inf} of {len(pts)} energies have no level flight")
    return SteadyStateCurve(theta_N_per_s, model.weight_N, pts, best, n_altitudes, notes)
