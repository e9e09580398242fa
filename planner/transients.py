"""Constant-energy transients A and C (DESIGN 5.4, paper "Constant Energy Transient").

A at a frozen specific energy E (m): states h (m) and gamma (rad), controls load factor n and
thrust fraction tau, range R (m) the independent variable, V = sqrt(2 g0 (E - h)):

    dh/dR = tan(gamma),    dgamma/dR = (g0 / V^2) (n / cos(gamma) - 1)
    minimise  J(E; R_f) = integral over [0, R_f] of (F + theta) / (V cos(gamma)) dR    (N)
    subject to  integral of (T cos(alpha) - D) / (W cos(gamma)) dR = 0    (no net energy change)
                h(0) = h_c1(E) (thrust point),  h(R_f) = h_c0(E) (coast point),  gamma = 0 at both ends

solved by `collocation` (endpoints mode, total cost). C is A mirrored (h(R) -> h(R_f - R),
gamma -> -gamma), with the same cost; `solve_c_direct` solves it as its own problem for
verification.

Zeroth order: the total cost is linear in R_f from about 20 km on, its slope the chattering
cost (a long transient is itself an averaging oscillation). The least-squares line over the
fit ranges R_f,i (default 20 to 60 km),

    J(E; R_f,i) ~ J_A(E) + k(E) R_f,i      (J_A in N, k in N/m),

extrapolated to R_f = 0 gives the zero-range transition cost J_A(E) = J_C(E) that the splice
(`relaxation`) adds per cycle. The intercept depends on which ranges are fitted, so every sweep
reports the fit residual (RMS, N) and a sensitivity (the largest change of the intercept when
the shortest or the longest fit range is dropped, N). Any failed solve among the fit ranges
leaves the intercept NaN (never a number from a partial fit). A negative intercept is fit error
(the average cost of a transient is not below the hull) and is clipped to zero in the
`TransientTable`, with a note.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import PchipInterpolator

from aircraft.fileio import finite_or_none
from aircraft.splines import LinearInterpolant

from .collocation import MESH_STEP_M, CollocationSolution, CollocationSolver, Phase, intervals_for_range
from .errors import SolverError
from .parallel import map_forked

DEFAULT_FIT_RANGES_M = (20e3, 30e3, 40e3, 50e3, 60e3)   # final ranges R_f the line is fitted to
DEFAULT_EXTRA_RANGES_M = ()     # e.g. (10e3,): solved and reported, not fitted (below the linear part)
# a fit point more than max(OUTLIER_FLOOR_N, 3 rms, OUTLIER_REL cost) above the line through the
# others is re-solved; where the intercept still comes out below zero beyond its uncertainty,
# every point more than STRICT_OUTLIER_FLOOR_N above is (N)
OUTLIER_FLOOR_N = 1.0
OUTLIER_REL = 2e-4
STRICT_OUTLIER_FLOOR_N = 0.05
DEFAULT_N_TRANSIENT_ENERGIES = 12   # energies swept across the transitions' feasible span


@dataclass
class TransientSweep:
    """One transient at one energy solved over several final ranges R_f, and its linear fit."""
    energy_m: float
    h_start_m: float
    h_end_m: float
    final_ranges_m: np.ndarray       # every R_f solved, increasing (fitted and extra)
    solutions: list[CollocationSolution] = field(repr=False)   # parallel to final_ranges_m
    fit_ranges_m: tuple              # the R_f (m) the line is fitted to
    intercept_N: float               # J_A(E): zero-range cost, NaN unless every fit solve converged
    slope_N_per_m: float
    residual_N: float                # RMS of the fit
    sensitivity_N: float             # max |intercept change| dropping the first or last fit range

    @property
    def costs_N(self) -> np.ndarray:
        """Total cost (N) of each solve, NaN where it did not converge."""
        return np.array([s.cost_N for s in self.solutions])

    @property
    def statuses(self) -> list[str]:
        """The solver's status of each solve."""
        return [s.status for s in self.solutions]

    @property
    def converged(self) -> bool:
        """True when every fit range converged, so the intercept is a number."""
        return bool(np.isfinite(self.intercept_N))

    @property
    def intercept_uncertainty_N(self) -> float:
        """|residual| + |sensitivity| (N): how far the fit itself can move the zero-range cost."""
        return abs(self.residual_N) + abs(self.sensitivity_N)

    @property
    def intercept_below_zero(self) -> bool:
        """The zero-range cost is below zero beyond its uncertainty: not fit noise, the fit is
        wrong there (a transient's cost is bounded below by the hull). False when NaN."""
        return bool(-self.intercept_N > self.intercept_uncertainty_N)

    @property
    def shortest_converged_range_m(self) -> float:
        """The shortest R_f (m) that converged, NaN if none did."""
        ok = [s.final_range_m for s in self.solutions if s.converged]
        return float(min(ok)) if ok else float("nan")

    def to_json(self) -> dict:
        """JSON-safe dict: the fit (N, slope in N/km) and every solve."""
        return {"energy_m": self.energy_m, "h_start_m": self.h_start_m, "h_end_m": self.h_end_m,
                "zero_range_cost_N": finite_or_none(self.intercept_N),
                "fit_residual_N": finite_or_none(self.residual_N),
                "fit_sensitivity_N": finite_or_none(self.sensitivity_N),
                "slope_N_per_km": finite_or_none(self.slope_N_per_m * 1e3),
                "fit_ranges_m": [float(r) for r in self.fit_ranges_m], "converged": self.converged,
                "shortest_converged_range_m": finite_or_none(self.shortest_converged_range_m),
                "solves": [{"final_range_m": s.final_range_m, "cost_N": finite_or_none(s.cost_N), "status": s.status,
                            "converged": s.converged, "iterations": s.iterations,
                            "n_intervals": s.n_intervals} for s in self.solutions]}


def linear_fit(ranges_m, costs_N):
    """Least-squares cost = intercept + slope * R_f: (intercept (N), slope (N/m), rms residual (N))
    for ranges in m and costs in N."""
    r, c = np.asarray(ranges_m, float), np.asarray(costs_N, float)
    A = np.vstack([np.ones_like(r), r]).T
    coef, *_ = np.linalg.lstsq(A, c, rcond=None)
    res = c - A @ coef
    return float(coef[0]), float(coef[1]), float(np.sqrt(np.mean(res**2)))


def _swept(energy_m, h_start_m, h_end_m, by_range: dict, fit_ranges: list[float]) -> TransientSweep:
    """The sweep of every solve in `by_range` (by R_f, m) with the line through `fit_ranges`."""
    sols = [by_range[r] for r in sorted(by_range)]
    return TransientSweep(float(energy_m), float(h_start_m), float(h_end_m), np.array([s.final_range_m for s in sols]),
                          sols, tuple(fit_ranges), *_fit([by_range[r] for r in fit_ranges]))


def _fit(fit: list[CollocationSolution]) -> tuple[float, float, float, float]:
    """(intercept N, slope N/m, rms residual N, sensitivity N) of the line through the fit
    points, NaN unless all converged; the sensitivity is the largest intercept change when the
    first or the last point is left out (NaN below 4 points)."""
    nan = float("nan")
    if len(fit) < 2 or not all(s.converged for s in fit):
        return nan, nan, nan, nan
    r = np.array([s.final_range_m for s in fit])
    c = np.array([s.cost_N for s in fit])
    j0, slope, rms = linear_fit(r, c)
    if len(fit) < 4:
        return j0, slope, rms, nan
    sens = max(abs(linear_fit(r[sub], c[sub])[0] - j0) for sub in (slice(1, None), slice(None, -1)))
    return j0, slope, rms, sens


def _rescaled_guess(sol: CollocationSolution | None, h0: float, hf: float) -> CollocationSolution | None:
    """A neighbour's solution with its altitude profile mapped onto new end altitudes."""
    if sol is None or not sol.converged or abs(sol.h_end_m - sol.h_start_m) < 1.0:
        return None
    k = (hf - h0) / (sol.h_end_m - sol.h_start_m)
    g = CollocationSolution(**{k: v for k, v in sol.__dict__.items() if not k.startswith("_")})
    g.altitude_m = h0 + (sol.altitude_m - sol.h_start_m) * k
    g.gamma_rad = np.arctan(np.tan(sol.gamma_rad) * k)
    return g


class TransientSolver:
    """Constant-energy transients with one parametric collocation solver (built once per mesh)."""

    def __init__(self, model, collocation: CollocationSolver | None = None, mesh_step_m: float = MESH_STEP_M):
        """`mesh_step_m` (m): one interval per so many metres of R_f (when no `collocation` is given)."""
        self.model = model
        self.collocation = collocation or CollocationSolver(model, boundary="endpoints", objective="total",
                                                            mesh_step_m=mesh_step_m)

    def build(self, ranges_m) -> None:
        """Build the NLP of every range's mesh now (else each is built at its first solve): before
        a fork, so that the forked processes share them rather than each building its own."""
        c = self.collocation
        for rf in ranges_m:
            c.ocp(phases=(Phase(intervals_for_range(float(rf), c.mesh_step_m)),))

    def solve(self, energy_m, final_range_m, h_start_m, h_end_m, theta_N_per_s, guess=None) -> CollocationSolution:
        """One transient at E (m) over R_f (m) from h_start_m to h_end_m, theta in N/s; `guess`,
        a neighbouring solution, is rescaled onto the new end altitudes first."""
        return self.collocation.solve(energy_m, final_range_m, h_start_m, h_end_m, theta_N_per_s,
                                      guess=_rescaled_guess(guess, h_start_m, h_end_m) if guess is not None else None)

    def solve_a(self, energy_m, final_range_m, command_altitudes, theta_N_per_s, guess=None):
        """A: thrust point h_c1(E) up to the coast point h_c0(E), over R_f = final_range_m (m)."""
        return self.solve(energy_m, final_range_m, float(command_altitudes.h_c1(energy_m)),
                          float(command_altitudes.h_c0(energy_m)), theta_N_per_s, guess)

    def solve_c_direct(self, energy_m, final_range_m, command_altitudes, theta_N_per_s, guess=None):
        """C solved as its own problem: coast point h_c0(E) down to the thrust point h_c1(E)."""
        return self.solve(energy_m, final_range_m, float(command_altitudes.h_c0(energy_m)),
                          float(command_altitudes.h_c1(energy_m)), theta_N_per_s, guess)

    def sweep(self, energy_m, h_start_m, h_end_m, theta_N_per_s, fit_ranges_m=DEFAULT_FIT_RANGES_M,
              extra_ranges_m=DEFAULT_EXTRA_RANGES_M, guesses: dict | None = None) -> TransientSweep:
        """Solve every range (longest first, each warm-started from the last or from `guesses`)."""
        ranges = sorted(set(float(r) for r in (*fit_ranges_m, *extra_ranges_m)), reverse=True)
        sols, prev = [], None
        tried = set()   # (range, id(guess)) solved: the same solve again gives the same answer
        for rf in ranges:
            g = (guesses or {}).get(rf) or prev
            s = self.solve(energy_m, rf, h_start_m, h_end_m, theta_N_per_s, guess=g)
            tried.add((rf, id(g)))
            sols.append(s)
            if s.converged:
                prev = s
        sols = sols[::-1]
        by_range = {s.final_range_m: s for s in sols}
        fit_ranges = sorted(float(r) for r in fit_ranges_m)
        self._polish_outliers(by_range, fit_ranges, energy_m, h_start_m, h_end_m, theta_N_per_s, tried)
        sw = _swept(energy_m, h_start_m, h_end_m, by_range, fit_ranges)
        if sw.intercept_below_zero:
            # which fails the table (TransientTable): before that, every fit point a hair above
            # the line through the others is re-solved from the default guess and its neighbours
            # (F4N's transients have local optima 1 N apart on 2000-5000 N, enough to tilt the line)
            self._polish_outliers(by_range, fit_ranges, energy_m, h_start_m, h_end_m, theta_N_per_s, tried,
                                  floor_N=STRICT_OUTLIER_FLOOR_N, rel=0.0, rms_factor=0.0)
            sw = _swept(energy_m, h_start_m, h_end_m, by_range, fit_ranges)
        return sw

    def _polish_outliers(self, by_range, fit_ranges, energy_m, h0, hf, theta, tried: set,
                         floor_N: float = OUTLIER_FLOOR_N, rel: float = OUTLIER_REL, rms_factor: float = 3.0):
        """IPOPT finds local optima: a fit point well above the line through the others is re-solved
        from the default guess and from its neighbours' solutions; the lowest converged cost is kept."""
        if len(fit_ranges) < 4:
            return
        for _ in range(2):
            changed = False
            for i, rf in enumerate(fit_ranges):
                others = [r for r in fit_ranges if r != rf and by_range[r].converged]
                if not by_range[rf].converged or len(others) < 3:
                    continue
                j0, k, rms = linear_fit(others, [by_range[r].cost_N for r in others])
                excess = by_range[rf].cost_N - (j0 + k * rf)
                if excess <= max(floor_N, rms_factor * rms, rel * by_range[rf].cost_N):
                    continue
                cands = [None] + [by_range[fit_ranges[j]] for j in (i - 1, i + 1) if 0 <= j < len(fit_ranges)]
                for g in cands:
                    if (rf, id(g)) in tried:
                        continue
                    tried.add((rf, id(g)))
                    s = self.solve(energy_m, rf, h0, hf, theta, guess=g)
                    if s.converged and s.cost_N < by_range[rf].cost_N - 1e-9:
                        by_range[rf] = s
                        changed = True
            if not changed:
                return


@dataclass
class TransientTable:
    """Zero-range transient costs J_A(E) = J_C(E) (N) over energy, splined (PCHIP) over the
    converged sweeps, negative intercepts clipped to zero (see `notes`)."""
    theta_N_per_s: float
    sweeps: list[TransientSweep]
    _spline: object = field(default=None, repr=False)
    notes: list[str] = field(default_factory=list)

    def __post_init__(self):
        e, j = self.energies_m, self.intercepts_N
        ok = np.isfinite(j)
        self.notes = self._clip_notes(e, j, ok)
        if ok.sum() >= 2:
            # shape-preserving: an interpolating cubic through F4N's intercepts (15.3 N at
            # 10.35 km, 0.19 N at 11.8 km, 0.21 N at 13.25 km) dips to about -3 N between them,
            # and the splice then "finds" a relaxation cycle 14 % below the chattering bound.
            jc = np.maximum(j[ok], 0.0)
            self._spline = PchipInterpolator(e[ok], jc) if ok.sum() >= 3 else LinearInterpolant(e[ok], jc)
            self._span = (float(e[ok][0]), float(e[ok][-1]))
            # energies between two failed sweeps stay NaN: only spline across converged neighbours
            self._ok = ok
        else:
            self._spline, self._span, self._ok = None, (np.nan, np.nan), ok

    def _clip_notes(self, e, j, ok) -> list[str]:
        """A transient's zero-range cost is not negative (its average cost is bounded below by the
        hull), so a negative intercept is fit error and is clipped to zero: said here, with how far
        below zero it was against the fit's own uncertainty (residual + sensitivity, N)."""
        notes = []
        for s in (s for s, k in zip(self.sweeps, ok, strict=True) if k and s.intercept_N < 0):
            unc = s.intercept_uncertainty_N
            if s.intercept_below_zero:
                raise SolverError(f"transient at E {s.energy_m:.0f} m: zero-range cost {s.intercept_N:.2f} N is "
                                  f"below zero beyond the fit's uncertainty {unc:.2f} N")
            notes.append(f"transient at E {s.energy_m:.0f} m: zero-range cost {s.intercept_N:.2f} N clipped to 0 "
                         f"(within the fit's uncertainty {unc:.2f} N)")
        return notes

    @property
    def energies_m(self) -> np.ndarray:
        """Energies E of the sweeps (m)."""
        return np.array([s.energy_m for s in self.sweeps])

    @property
    def intercepts_N(self) -> np.ndarray:
        """Fitted J_A(E) of the sweeps (N), before clipping, NaN where a sweep failed."""
        return np.array([s.intercept_N for s in self.sweeps])

    def cost_N(self, energy_m):
        """J_A(E) (= J_C(E)) in N at E (m); NaN outside the converged energies or next to a failed
        sweep."""
        e = np.asarray(energy_m, float)
        if self._spline is None:
            return np.full(e.shape, np.nan) if e.shape else float("nan")
        out = np.asarray(self._spline(e), float)
        grid = self.energies_m
        i = np.clip(np.searchsorted(grid, e), 1, len(grid) - 1)
        valid = (e >= self._span[0] - 1e-6) & (e <= self._span[1] + 1e-6) & self._ok[i] & self._ok[i - 1]
        out = np.where(valid, out, np.nan)
        return out if out.shape else float(out)

    def to_json(self) -> list[dict]:
        """The sweeps as TransientSweep.to_json."""
        return [s.to_json() for s in self.sweeps]


def transient_table(model, theta_N_per_s: float, command_altitudes, energies_m,
                    fit_ranges_m=DEFAULT_FIT_RANGES_M, extra_ranges_m=DEFAULT_EXTRA_RANGES_M,
                    solver: TransientSolver | None = None, progress=None, processes: int = 1) -> TransientTable:
    """Sweeps of A at each energy of `energies_m` (m), theta in N/s, splined into a
    TransientTable. `progress(done, total)` is called as energies are done.

    Each energy's sweep starts from the default guess, not from the previous energy's solutions:
    on F4N those warm starts took twice the IPOPT iterations (3139 against 1514 over the quick
    table) and ended in local optima up to 21 N (1.2 %) above the cold ones; on F4PM both give
    the same costs to 1e-8. The sweeps are then independent of each other, and run on
    `processes` forked processes (`planner.parallel`): the same solves, the same table; the
    solver's log gets every solve, in the serial order."""
    solver = solver or TransientSolver(model)
    log = solver.collocation.log
    n0 = len(log)

    def sweep(e: float):
        k = len(log)
        sw = solver.sweep(float(e), float(command_altitudes.h_c1(e)), float(command_altitudes.h_c0(e)),
                          theta_N_per_s, fit_ranges_m, extra_ranges_m)
        return sw, log[k:]

    if processes > 1:
        solver.build((*fit_ranges_m, *extra_ranges_m))
    done = map_forked(sweep, energies_m, processes, progress)
    del log[n0:]
    for _, entries in done:
        log.extend(entries)
    return TransientTable(float(theta_N_per_s), [sw for sw, _ in done])
