"""Constant-energy transients A and C (docs/design.md §5.4, paper "Constant Energy Transient").

A at a frozen specific energy E (m): states h (m) and gamma (rad), controls load factor n and
thrust fraction tau, range R (m) the independent variable, V = sqrt(2 g0 (E - h)):

    dh/dR = tan(gamma),    dgamma/dR = (g0 / V^2) (n / cos(gamma) - 1)
    minimise  J(E; R_f) = integral over [0, R_f] of (F + theta) / (V cos(gamma)) dR    (N)
    subject to  integral of (T cos(alpha) - D) / (W cos(gamma)) dR = 0    (no net energy change)
                h(0) = h_c1(E) (thrust point),  h(R_f) = h_c0(E) (coast point),  gamma = 0 at both ends

solved by `collocation` (endpoints mode, total cost). C is A mirrored (h(R) -> h(R_f - R),
gamma -> -gamma), with the same cost; `solve_c_direct` solves it as its own problem for
verification.

Zeroth order: the total cost is linear in R_f from about 20 km on, its slope near the
chattering cost (a long transient is itself an averaging oscillation). The least-squares line
over the fit ranges R_f,i (default 20 to 60 km),

    J(E; R_f,i) ~ J_A(E) + k(E) R_f,i      (J_A in N, k in N/m),

extrapolated to R_f = 0 gives the zero-range transition cost J_A(E) = J_C(E) that the splice
(`relaxation`) adds per cycle. Every sweep reports the fit residual (RMS, N) and a sensitivity
(the largest change of the intercept when the shortest or the longest fit range is dropped, N).

The table cannot go wrong quietly (`transient_table`):

- Multi-start. A long transient has local optima tens of newtons apart (different numbers of
  climbs and dives), so every (E, R_f) of the table is solved from the default guess and then
  from the solutions of its neighbours in energy and in range, round after round, until no start
  is left; the lowest converged cost is kept and every start is recorded (`Start`). A
  neighbour's start is solved unless its solution lies in the basin of the point's kept one:
  normalised altitude profiles w(s) = (h - h_start)/(h_end - h_start) within
  SAME_BASIN_MAX_DW of each other everywhere (a start from the same shape converges to the same
  optimum; the starts that find another optimum differ by ~1 in w somewhere).
- Outliers (`fit_outliers`). A fit point is tested twice against robust scales pooled over the
  whole table (modified z-scores, median absolute deviation): its leave-one-out residual against
  its neighbouring energies' residuals at the same R_f (the smooth curvature of J in R_f
  cancels), and its cost against its neighbouring energies' costs at that R_f (two adjacent bad
  points cannot hide each other in one energy's line). A flagged point is re-solved from its
  neighbours' starts that were skipped as same-basin; one still off its line from a wider set of
  starts; one that stays on every count a bad point -- off its neighbours' pattern, off its own
  energy's line (`_off_own_line`) and above its neighbours' costs -- takes its energy out of the
  table (NaN, with a note), never a number (a point only above its neighbours may sit on a kink
  of the hull; one only off its line, on the table's curved edge).
- Negative intercepts. A transient's zero-range cost is not negative (its average cost is
  bounded below by the hull), so a negative intercept is fit error or a bad optimum. It is
  clipped to zero only where it lies within the fit's uncertainty, the fit is clean (rms within
  CLEAN_RMS_RATIO of its neighbouring energies') and each fit point's cost was reached from two
  starts; otherwise its energy is re-solved from the wider starts and, if that does not mend
  it, the table fails with a SolverError naming the energy.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import PchipInterpolator

from aircraft.fileio import finite_or_none
from aircraft.splines import LinearInterpolant
from planner.errors import SolverError
from planner.ocp.collocation import MESH_STEP_M, CollocationSolution, CollocationSolver, Phase, intervals_for_range
from planner.parallel import map_forked

DEFAULT_FIT_RANGES_M = (20e3, 30e3, 40e3, 50e3, 60e3)   # final ranges R_f the line is fitted to
DEFAULT_EXTRA_RANGES_M = ()     # e.g. (10e3,): solved and reported, not fitted (below the linear part)
DEFAULT_N_TRANSIENT_ENERGIES = 12   # energies swept across the transitions' feasible span
DEFAULT_START = "default guess"

SAME_BASIN_MAX_DW = 0.5     # normalised-altitude distance under which two solutions share a basin ...
SAME_BASIN_MIN_SPAN_M = 1000.0  # ... normalised by no less than this altitude change (m)
MAX_START_ROUNDS = 12       # neighbour rounds before the table says it did not settle
WIDE_ENERGY_REACH = 2       # the wider starts of a re-solve: energies up to this many away, every range
MAX_RESOLVE_PASSES = 4      # outlier tests and wider re-solves, in turn, before the verdict
AGREE_REL = 1e-4            # two starts reached the same optimum when their costs agree this closely
OUTLIER_Z = 3.5             # modified z-score (Iglewicz and Hoaglin) above which a fit point is an outlier
ROBUST_SCALE_FLOOR_N = 0.2  # ... the median absolute deviation taken no smaller than this (N) ...
OUTLIER_FLOOR_N = 1.0       # ... and only where it is also this far above (N) ...
OUTLIER_REL = 2e-4          # ... or this share of its cost, whichever is larger: solver noise
PATTERN_SHARE = 0.15        # ... and above this share of the curvature pattern its neighbours explain
SELF_OUTLIER_FACTOR = 3.0   # an energy is excluded only for a point this far off its own line's scatter
CLEAN_RMS_RATIO = 3.0       # a fit is clean when its rms is within this factor of its neighbours'
# IPOPT's adaptive barrier drops mu to 1e-9 within ten iterations of a transient's default guess
# and then crawls with short steps; a monotone barrier from 1e-3 takes a third fewer iterations
# over the F4PM table and ends in the same table after the starts
TRANSIENT_IPOPT_OPTIONS = {"mu_strategy": "monotone", "mu_init": 1e-3}


# -- one point of the table ---------------------------------------------------------------------
@dataclass
class Start:
    """One start of one transient solve: where its guess came from and what it reached."""

    source: str          # DEFAULT_START or the neighbour it started from, "E 12000 m, R_f 50 km"
    status: str          # IPOPT's return status, or why it was not solved ("skipped: ...")
    cost_N: float        # NaN unless converged
    iterations: int = 0

    @property
    def solved(self) -> bool:
        """Whether this start was solved (not skipped)."""
        return not self.status.startswith("skipped")

    def to_json(self) -> dict:
        """JSON-safe dict."""
        return {"source": self.source, "status": self.status, "cost_N": finite_or_none(self.cost_N),
                "iterations": int(self.iterations)}


@dataclass
class TransientPoint:
    """One (E, R_f) of the table: its kept solution (the lowest converged cost over its starts)."""

    energy_m: float
    final_range_m: float
    h_start_m: float
    h_end_m: float
    solution: CollocationSolution | None = None
    starts: list[Start] = field(default_factory=list)
    version: int = 0                                         # bumped when `solution` is replaced
    tried: set = field(default_factory=set, repr=False)      # (i, j, version) of neighbours solved from
    skipped: set = field(default_factory=set, repr=False)    # ... and recorded as in a basin already solved
    guesses: list = field(default_factory=list, repr=False)  # the neighbours' solutions solved from

    @property
    def converged(self) -> bool:
        """Whether a start converged."""
        return self.solution is not None and bool(self.solution.converged)

    def offer(self, source: str, sol: CollocationSolution) -> None:
        """Record a solved start; keep its solution if it is the first or costs less."""
        self.starts.append(Start(source, sol.status, float(sol.cost_N) if sol.converged else math.nan,
                                 int(sol.iterations)))
        kept = self.solution
        if kept is None or (sol.converged and (not kept.converged or sol.cost_N < kept.cost_N)):
            self.solution = sol
            # a new optimum is offered to the neighbours again; the same one a hair lower is not
            # (in flat stretches IPOPT ends 0.1-1 N apart on 5000 N, and every such step would
            # send the neighbours another round)
            if kept is None or not kept.converged or sol.cost_N < kept.cost_N - AGREE_REL * abs(kept.cost_N):
                self.version += 1

    def same_basin(self, sol: CollocationSolution) -> float | None:
        """The basin distance of `sol` to the kept solution or a guess already solved from, if
        one is within the same-basin bound (then a start from it would end where one did); None
        otherwise. The bound on w is widened where the transient's altitude change is under
        SAME_BASIN_MIN_SPAN_M (w divides by it)."""
        if not self.converged:
            return None
        bound = SAME_BASIN_MAX_DW * max(1.0, SAME_BASIN_MIN_SPAN_M / max(abs(self.h_end_m - self.h_start_m), 1.0))
        d = min(basin_distance(sol, other) for other in (self.solution, *self.guesses))
        return d if d <= bound else None

    def confirmed(self) -> bool:
        """The kept cost was reached from at least two solved starts (within AGREE_REL)."""
        if not self.converged:
            return False
        c = self.solution.cost_N
        return sum(1 for s in self.starts if s.solved and abs(s.cost_N - c) <= AGREE_REL * abs(c)) >= 2


def basin_distance(a: CollocationSolution, b: CollocationSolution, n: int = 201) -> float:
    """max over s of |w_a(s) - w_b(s)|, w = (h - h_start) / (h_end - h_start) against s = R / R_f."""
    s = np.linspace(0.0, 1.0, n)

    def w(sol):
        u = np.asarray(sol.range_m, float) / sol.final_range_m
        return np.interp(s, u, (np.asarray(sol.altitude_m, float) - sol.h_start_m) / (sol.h_end_m - sol.h_start_m))
    return float(np.max(np.abs(w(a) - w(b))))


# -- one energy's sweep ---------------------------------------------------------------------------
@dataclass
class TransientSweep:
    """One transient at one energy over several final ranges R_f (the kept solution of each), and
    its linear fit."""
    energy_m: float
    h_start_m: float
    h_end_m: float
    final_ranges_m: np.ndarray       # every R_f solved, increasing (fitted and extra)
    solutions: list[CollocationSolution] = field(repr=False)   # parallel to final_ranges_m
    fit_ranges_m: tuple              # the R_f (m) the line is fitted to
    intercept_N: float               # J_A(E) of the fit: NaN unless every fit solve converged
    slope_N_per_m: float
    residual_N: float                # RMS of the fit
    sensitivity_N: float             # max |intercept change| dropping the first or last fit range
    starts: list[list[Start]] = field(default_factory=list, repr=False)   # parallel to solutions
    excluded: str | None = None      # why the table does not use this energy (its intercept stays the fit's)

    @property
    def costs_N(self) -> np.ndarray:
        """Total cost (N) of each solve, NaN where it did not converge."""
        return np.array([s.cost_N for s in self.solutions])

    @property
    def statuses(self) -> list[str]:
        """The solver's status of each kept solve."""
        return [s.status for s in self.solutions]

    @property
    def converged(self) -> bool:
        """True when every fit range converged, so the intercept is a number."""
        return bool(np.isfinite(self.intercept_N))

    @property
    def usable(self) -> bool:
        """Converged and not excluded: the table splines this energy."""
        return self.converged and self.excluded is None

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
        """JSON-safe dict: the fit (N, slope in N/km) and every kept solve with its starts."""
        starts = self.starts or [[] for _ in self.solutions]
        return {"energy_m": self.energy_m, "h_start_m": self.h_start_m, "h_end_m": self.h_end_m,
                "zero_range_cost_N": finite_or_none(self.intercept_N),
                "fit_residual_N": finite_or_none(self.residual_N),
                "fit_sensitivity_N": finite_or_none(self.sensitivity_N),
                "slope_N_per_km": finite_or_none(self.slope_N_per_m * 1e3),
                "fit_ranges_m": [float(r) for r in self.fit_ranges_m], "converged": self.converged,
                "excluded": self.excluded,
                "shortest_converged_range_m": finite_or_none(self.shortest_converged_range_m),
                "solves": [{"final_range_m": s.final_range_m, "cost_N": finite_or_none(s.cost_N), "status": s.status,
                            "converged": s.converged, "iterations": s.iterations, "n_intervals": s.n_intervals,
                            "starts": [t.to_json() for t in st]}
                           for s, st in zip(self.solutions, starts, strict=True)]}


def linear_fit(ranges_m, costs_N):
    """Least-squares cost = intercept + slope * R_f: (intercept (N), slope (N/m), rms residual (N))
    for ranges in m and costs in N."""
    r, c = np.asarray(ranges_m, float), np.asarray(costs_N, float)
    A = np.vstack([np.ones_like(r), r]).T
    coef, *_ = np.linalg.lstsq(A, c, rcond=None)
    res = c - A @ coef
    return float(coef[0]), float(coef[1]), float(np.sqrt(np.mean(res**2)))


def _fit(ranges_m: np.ndarray, costs_N: np.ndarray) -> tuple[float, float, float, float]:
    """(intercept N, slope N/m, rms residual N, sensitivity N) of the line through the fit
    points, NaN unless all are finite; the sensitivity is the largest intercept change when the
    first or the last point is left out (NaN below 4 points)."""
    nan = float("nan")
    r, c = np.asarray(ranges_m, float), np.asarray(costs_N, float)
    if len(r) < 2 or not np.all(np.isfinite(c)):
        return nan, nan, nan, nan
    j0, slope, rms = linear_fit(r, c)
    if len(r) < 4:
        return j0, slope, rms, nan
    sens = max(abs(linear_fit(r[sub], c[sub])[0] - j0) for sub in (slice(1, None), slice(None, -1)))
    return j0, slope, rms, sens


# -- the robust outlier tests ----------------------------------------------------------------------
def _leave_one_out(ranges_m: np.ndarray, costs_N: np.ndarray) -> np.ndarray:
    """Each point's cost minus the line through the other points of its row (N); NaN where a
    row is incomplete or has fewer than 3 points."""
    out = np.full(costs_N.shape, np.nan)
    if costs_N.shape[1] < 3:
        return out
    for i, row in enumerate(costs_N):
        if not np.all(np.isfinite(row)):
            continue
        for j in range(len(row)):
            keep = np.arange(len(row)) != j
            j0, k, _ = linear_fit(ranges_m[keep], row[keep])
            out[i, j] = row[j] - (j0 + k * ranges_m[j])
    return out


def _from_neighbours(energies_m: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Each row's values predicted from its neighbouring rows: linear in energy between the two
    beside it inside, quadratic through the three nearest at either end (a linear extrapolation
    would take the curvature of J in E, which grows with R_f, for an outlier); NaN where they
    are missing."""
    e, v = np.asarray(energies_m, float), np.asarray(values, float)
    out = np.full(v.shape, np.nan)
    n = len(e)
    for i in range(n):
        rows = [i - 1, i + 1] if 0 < i < n - 1 else ([1, 2, 3] if i == 0 else [n - 4, n - 3, n - 2])
        if min(rows) < 0 or max(rows) >= n:
            continue
        for j in range(v.shape[1]):
            out[i, j] = _lagrange(e[rows], v[rows, j], e[i])
    return out


def _neighbours_median(values: np.ndarray, reach: int = 2) -> np.ndarray:
    """Each row's elementwise median of the rows up to `reach` away (itself left out): a pattern
    that changes slowly with E, robust to one or two bad rows beside it."""
    v = np.asarray(values, float)
    out = np.full(v.shape, np.nan)
    for i in range(len(v)):
        rows = [k for k in range(i - reach, i + reach + 1) if k != i and 0 <= k < len(v) and np.all(np.isfinite(v[k]))]
        if rows:
            out[i] = np.median(v[rows], axis=0)
    return out


def _lagrange(x: np.ndarray, y: np.ndarray, at: float) -> float:
    """The polynomial through the points (x, y), at `at`."""
    total = 0.0
    for k in range(len(x)):
        others = np.delete(x, k)
        total += y[k] * float(np.prod((at - others) / (x[k] - others)))
    return total


def _off_own_line(ranges_m: np.ndarray, costs_N: np.ndarray) -> np.ndarray:
    """Points whose leave-one-out residual exceeds SELF_OUTLIER_FACTOR times the rms scatter of
    the other points about their line (and the noise floor): off their own energy's line, not
    only unlike their neighbours' pattern (at the table's edges that pattern is extrapolated)."""
    out = np.zeros(costs_N.shape, bool)
    for i, row in enumerate(costs_N):
        if not np.all(np.isfinite(row)) or len(row) < 4:
            continue
        for j in range(len(row)):
            keep = np.arange(len(row)) != j
            j0, k, rms = linear_fit(ranges_m[keep], row[keep])
            res = row[j] - (j0 + k * ranges_m[j])
            out[i, j] = res > max(SELF_OUTLIER_FACTOR * rms, OUTLIER_FLOOR_N, OUTLIER_REL * abs(row[j]))
    return out


def _robust_z(x: np.ndarray) -> np.ndarray:
    """Modified z-scores 0.6745 (x - median) / MAD over the finite entries (NaN elsewhere); the MAD
    no smaller than ROBUST_SCALE_FLOOR_N, the scatter of IPOPT's optima of one transient (a table
    smoother than that would make every hair of noise stand out)."""
    f = x[np.isfinite(x)]
    out = np.full(x.shape, np.nan)
    if f.size < 3:
        return out
    med = np.median(f)
    mad = max(float(np.median(np.abs(f - med))), ROBUST_SCALE_FLOOR_N)
    return 0.6745 * (x - med) / mad


def fit_outliers(energies_m, fit_ranges_m, costs_N) -> tuple[np.ndarray, np.ndarray]:
    """(off the line, above the neighbours): which fit points (rows: energies (m), columns: fit
    ranges (m), costs in N) stand above the table.

    Off the line: above the line through the other points of its energy by more than the floor
    max(OUTLIER_FLOOR_N, OUTLIER_REL cost), and that leave-one-out residual a modified z-score
    above OUTLIER_Z and more than the floor, and than PATTERN_SHARE of it, above what the
    residuals of the energies up to two away explain (their median: they carry the smooth
    curvature of J in R_f, `_unexplained`). Above the neighbours:
    its cost a z-score above OUTLIER_Z and more than the floor above its neighbouring energies'
    costs at that range. Only points above count: a worse local optimum costs more. A point off
    the line is wrong in its own energy's fit; one only above its neighbours may sit on a kink of
    the hull over energy (theta = 1.6 kg/s above 13 km, where the command altitudes meet), so it
    asks for more starts but cannot fail the table."""
    e, r, c = np.asarray(energies_m, float), np.asarray(fit_ranges_m, float), np.asarray(costs_N, float)
    floor = np.maximum(OUTLIER_FLOOR_N, OUTLIER_REL * np.abs(c))
    loo = _leave_one_out(r, c)

    def above(excess):
        z = np.nan_to_num(_robust_z(excess), nan=-np.inf)
        return (z > OUTLIER_Z) & (np.nan_to_num(excess, nan=-np.inf) > floor)
    unexplained, explained = _unexplained(loo, _neighbours_median(loo))
    off_line = (above(unexplained) & (np.nan_to_num(loo, nan=-np.inf) > floor)
                & (np.nan_to_num(unexplained, nan=-np.inf) > PATTERN_SHARE * np.nan_to_num(explained)))
    return off_line, above(c - _from_neighbours(e, c))


def _unexplained(values: np.ndarray, reference: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(residual, explained): each row of `values` minus its best non-negative multiple of the
    same row of `reference` (least squares), and that multiple's largest |value| on the row: the
    curvature of J in R_f has one shape across the energies but a size that falls with E, so a
    row that is its neighbours' pattern scaled is explained by them, up to a share of its size."""
    out, size = np.full(values.shape, np.nan), np.full(values.shape, np.nan)
    for i, (v, ref) in enumerate(zip(values, reference, strict=True)):
        if np.all(np.isfinite(v)) and np.all(np.isfinite(ref)):
            a = max(0.0, float(v @ ref) / float(ref @ ref)) if float(ref @ ref) > 0.0 else 0.0
            out[i] = v - a * ref
            size[i] = float(np.max(np.abs(a * ref)))
    return out, size


# -- the solver --------------------------------------------------------------------------------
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

    def __init__(self, model, collocation: CollocationSolver | None = None, mesh_step_m: float = MESH_STEP_M,
                 ipopt_options: dict | None = None):
        """`mesh_step_m` (m): one interval per so many metres of R_f (when no `collocation` is given);
        `ipopt_options` on top of TRANSIENT_IPOPT_OPTIONS."""
        self.model = model
        self.collocation = collocation or CollocationSolver(
            model, boundary="endpoints", objective="total", mesh_step_m=mesh_step_m,
            ipopt_options={**TRANSIENT_IPOPT_OPTIONS, **(ipopt_options or {})})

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

    def best_of(self, energy_m, final_range_m, h_start_m, h_end_m, theta_N_per_s,
                guesses: dict[str, CollocationSolution]) -> TransientPoint:
        """One transient from the default guess and from each of `guesses` (by their source's
        name): the point with the lowest converged cost and every start."""
        p = TransientPoint(float(energy_m), float(final_range_m), float(h_start_m), float(h_end_m))
        p.offer(DEFAULT_START, self.solve(energy_m, final_range_m, h_start_m, h_end_m, theta_N_per_s))
        for name, g in guesses.items():
            if g is not None and g.converged:
                p.offer(name, self.solve(energy_m, final_range_m, h_start_m, h_end_m, theta_N_per_s, guess=g))
        return p

    def solve_a(self, energy_m, final_range_m, command_altitudes, theta_N_per_s, guess=None):
        """A: thrust point h_c1(E) up to the coast point h_c0(E), over R_f = final_range_m (m)."""
        return self.solve(energy_m, final_range_m, float(command_altitudes.h_c1(energy_m)),
                          float(command_altitudes.h_c0(energy_m)), theta_N_per_s, guess)

    def solve_c_direct(self, energy_m, final_range_m, command_altitudes, theta_N_per_s, guess=None):
        """C solved as its own problem: coast point h_c0(E) down to the thrust point h_c1(E)."""
        return self.solve(energy_m, final_range_m, float(command_altitudes.h_c0(energy_m)),
                          float(command_altitudes.h_c1(energy_m)), theta_N_per_s, guess)


# -- the grid of (E, R_f) and its starts ----------------------------------------------------------
@dataclass
class _Task:
    i: int
    j: int
    source: str
    guess: CollocationSolution | None


class TransientGrid:
    """Every (E, R_f) of a table, solved from its starts (module docstring: multi-start)."""

    def __init__(self, energies_m, ranges_m, h_start_m, h_end_m):
        self.energies_m = np.asarray(energies_m, float)
        self.ranges_m = np.asarray(sorted(float(r) for r in ranges_m))
        self.points = [[TransientPoint(float(e), float(r), float(h0), float(hf)) for r in self.ranges_m]
                       for e, h0, hf in zip(self.energies_m, h_start_m, h_end_m, strict=True)]
        self.rounds = 0              # neighbour rounds solved
        self.settled = True          # False when MAX_START_ROUNDS ended with starts still to solve

    def point(self, i: int, j: int) -> TransientPoint:
        """The point at energy index i, range index j."""
        return self.points[i][j]

    def _neighbours(self, i: int, j: int, wide: bool) -> list[tuple[int, int]]:
        ne, nr = len(self.energies_m), len(self.ranges_m)
        if wide:
            cells = [(k, j) for k in range(max(0, i - WIDE_ENERGY_REACH), min(ne, i + WIDE_ENERGY_REACH + 1))]
            cells += [(i, m) for m in range(nr)]
        else:
            cells = [(i - 1, j), (i + 1, j), (i, j - 1), (i, j + 1)]
        return [(k, m) for k, m in cells if 0 <= k < ne and 0 <= m < nr and (k, m) != (i, j)]

    def _source(self, k: int, m: int) -> str:
        return f"E {self.energies_m[k]:.0f} m, R_f {self.ranges_m[m] / 1e3:g} km"

    def default_tasks(self) -> list[_Task]:
        """Every point from the default guess."""
        return [_Task(i, j, DEFAULT_START, None) for i in range(len(self.energies_m))
                for j in range(len(self.ranges_m))]

    def neighbour_tasks(self, cells=None, wide: bool = False, pruned: bool = True) -> list[_Task]:
        """The neighbours' kept solutions not yet solved from at each point of `cells` (default
        all): its four neighbours in energy and range, or with `wide` the energies up to
        WIDE_ENERGY_REACH away and every range. `pruned`: one in the basin of a solution or start
        already solved there is recorded as skipped instead (a re-solve offers those again)."""
        cells = cells if cells is not None else [(i, j) for i in range(len(self.energies_m))
                                                 for j in range(len(self.ranges_m))]
        tasks = []
        for i, j in cells:
            p = self.points[i][j]
            for k, m in self._neighbours(i, j, wide):
                q = self.points[k][m]
                key = (k, m, q.version)
                if not q.converged or key in p.tried or (pruned and key in p.skipped):
                    continue
                d = p.same_basin(q.solution) if pruned else None
                if d is not None:
                    p.skipped.add(key)
                    p.starts.append(Start(self._source(k, m), f"skipped: the basin of a solution or start "
                                          f"already solved here (max |dw| {d:.2f})", math.nan))
                    continue
                p.tried.add(key)
                p.guesses.append(q.solution)
                tasks.append(_Task(i, j, self._source(k, m), q.solution))
        return tasks

    def apply(self, tasks: list[_Task], solutions: list[CollocationSolution]) -> None:
        """Offer each task's solution to its point, in task order."""
        for t, s in zip(tasks, solutions, strict=True):
            self.points[t.i][t.j].offer(t.source, s)

    def columns(self, ranges_m) -> list[int]:
        """The range indices of `ranges_m` (m)."""
        return [int(np.flatnonzero(np.isclose(self.ranges_m, r))[0]) for r in ranges_m]

    def costs_N(self, ranges_m) -> np.ndarray:
        """[energy, range] kept costs (N, NaN where no start converged) at `ranges_m` (m)."""
        return np.array([[self.points[i][j].solution.cost_N if self.points[i][j].converged else np.nan
                          for j in self.columns(ranges_m)] for i in range(len(self.energies_m))])

    def sweep(self, i: int, fit_ranges_m) -> TransientSweep:
        """Energy i's sweep: its kept solutions and the line through the fit ranges."""
        pts = self.points[i]
        fit = [float(r) for r in sorted(fit_ranges_m)]
        return TransientSweep(float(self.energies_m[i]), pts[0].h_start_m, pts[0].h_end_m, self.ranges_m.copy(),
                              [p.solution for p in pts], tuple(fit), *_fit(np.array(fit), self.costs_N(fit)[i]),
                              starts=[list(p.starts) for p in pts])


class _GridRunner:
    """Solves a grid's tasks on forked processes, keeping the solver's log in the serial order
    and counting progress over every round."""

    def __init__(self, solver: TransientSolver, grid: TransientGrid, theta_N_per_s: float, processes: int,
                 progress=None):
        self.solver, self.grid, self.theta = solver, grid, float(theta_N_per_s)
        self.processes, self.progress = processes, progress
        self.done = 0

    def run(self, tasks: list[_Task]) -> None:
        """Solve `tasks` (in parallel) and offer each solution to its point, in task order."""
        if not tasks:
            return
        g, solver, log = self.grid, self.solver, self.solver.collocation.log

        def one(t: _Task):
            k = len(log)
            p = g.point(t.i, t.j)
            s = solver.solve(p.energy_m, p.final_range_m, p.h_start_m, p.h_end_m, self.theta, guess=t.guess)
            return s, log[k:]

        base, n0 = self.done, len(log)
        shown = self.progress and (lambda d, n: self.progress(base + d, base + n))
        out = map_forked(one, tasks, self.processes, shown or None)
        self.done += len(tasks)
        del log[n0:]     # in this process the solves logged themselves: the serial order is the tasks'
        for _, entries in out:
            log.extend(entries)
        g.apply(tasks, [s for s, _ in out])

    def settle(self, cells=None, wide: bool = False, pruned: bool = True) -> None:
        """Neighbour rounds until no start is left; the first one at `cells` only, `wide` and
        `pruned` as asked (`TransientGrid.neighbour_tasks`), the rounds after it everywhere,
        ordinary."""
        first = True
        for _ in range(MAX_START_ROUNDS):
            tasks = (self.grid.neighbour_tasks(cells, wide=wide, pruned=pruned) if first
                     else self.grid.neighbour_tasks())
            first = False
            if not tasks:
                return
            self.grid.rounds += 1
            self.run(tasks)
        self.grid.settled = not self.grid.neighbour_tasks()


# -- the table ------------------------------------------------------------------------------------
@dataclass
class TransientTable:
    """Zero-range transient costs J_A(E) = J_C(E) (N) over energy, splined (PCHIP) over the usable
    sweeps; negative intercepts within the fit's uncertainty clipped to zero (`notes`; the rules:
    module docstring)."""
    theta_N_per_s: float
    sweeps: list[TransientSweep]
    _spline: object = field(default=None, repr=False)
    notes: list[str] = field(default_factory=list)
    clipped_energies_m: list[float] = field(default_factory=list)   # energies whose intercept was clipped
    grid: TransientGrid | None = field(default=None, repr=False)

    def __post_init__(self):
        e, j = self.energies_m, self.intercepts_N
        ok = np.array([s.usable for s in self.sweeps], bool)
        if ok.sum() >= 2:
            # shape-preserving: an interpolating cubic through F4N's intercepts (15.3 N at
            # 10.35 km, 0.19 N at 11.8 km, 0.21 N at 13.25 km) dips to about -3 N between them,
            # and the splice then "finds" a relaxation cycle 14 % below the chattering bound.
            jc = np.maximum(j[ok], 0.0)
            self._spline = PchipInterpolator(e[ok], jc) if ok.sum() >= 3 else LinearInterpolant(e[ok], jc)
            self._span = (float(e[ok][0]), float(e[ok][-1]))
        else:
            self._spline, self._span = None, (np.nan, np.nan)
        # energies next to an unusable sweep stay NaN: only spline across usable neighbours
        self._ok = ok

    @property
    def energies_m(self) -> np.ndarray:
        """Energies E of the sweeps (m)."""
        return np.array([s.energy_m for s in self.sweeps])

    @property
    def intercepts_N(self) -> np.ndarray:
        """Fitted J_A(E) of the sweeps (N), before clipping, NaN where a sweep failed."""
        return np.array([s.intercept_N for s in self.sweeps])

    def cost_N(self, energy_m):
        """J_A(E) (= J_C(E)) in N at E (m); NaN outside the usable energies or next to an
        unusable sweep."""
        e = np.asarray(energy_m, float)
        if self._spline is None:
            return np.full(e.shape, np.nan) if e.shape else float("nan")
        out = np.asarray(self._spline(e), float)
        valid = (e >= self._span[0] - 1e-6) & (e <= self._span[1] + 1e-6) & self._bracket(e, self._ok, all)
        out = np.where(valid, out, np.nan)
        return out if out.shape else float(out)

    def _bracket(self, e: np.ndarray, flags: np.ndarray, how) -> np.ndarray:
        """`how` (all or any) of `flags` at the two table energies around each E (m)."""
        grid = self.energies_m
        i = np.clip(np.searchsorted(grid, e), 1, len(grid) - 1)
        return (flags[i] & flags[i - 1]) if how is all else (flags[i] | flags[i - 1])

    def on_clipped(self, energy_m) -> np.ndarray:
        """Whether J_A(E) at E (m) rests on a clipped intercept: E within the spline interval
        beside a clipped energy, and J_A(E) no larger than that clipped fit's uncertainty (N),
        so that within its own error it is the zero the clipping set (a cycle resting there
        costs its transients nothing: the splice's limit of chattering)."""
        e = np.atleast_1d(np.asarray(energy_m, float))
        grid = self.energies_m
        unc = np.array([s.intercept_uncertainty_N if any(abs(s.energy_m - c) < 1e-6 for c in self.clipped_energies_m)
                        else np.nan for s in self.sweeps])
        if not np.isfinite(unc).any():
            return np.zeros(e.shape, bool)
        i = np.clip(np.searchsorted(grid, e), 1, len(grid) - 1)
        bound = np.fmax(unc[i], unc[i - 1])
        return np.isfinite(bound) & (np.asarray(self.cost_N(e), float) <= bound)

    def to_json(self) -> list[dict]:
        """The sweeps as TransientSweep.to_json."""
        return [s.to_json() for s in self.sweeps]


def _clean(sweeps: list[TransientSweep], i: int) -> bool:
    """Sweep i's fit rms is within CLEAN_RMS_RATIO of its neighbouring energies' (median), plus
    the solver-noise floor."""
    rms = [sweeps[k].residual_N for k in (i - 1, i + 1) if 0 <= k < len(sweeps) and sweeps[k].converged]
    floor = max(OUTLIER_FLOOR_N, OUTLIER_REL * float(np.nanmean(sweeps[i].costs_N)))
    return bool(rms) and sweeps[i].residual_N <= CLEAN_RMS_RATIO * float(np.median(rms)) + floor


def _settle_table(runner: _GridRunner, fit_ranges: list[float]) -> tuple[list[TransientSweep], list[str]]:
    """Outliers and negative intercepts re-solved from the wider starts, then judged (module
    docstring): the sweeps (an energy with a point that stays off its line excluded) and the
    notes; raises SolverError for a negative intercept that cannot be clipped."""
    grid = runner.grid
    cols = grid.columns(fit_ranges)
    notes: list[str] = []

    def sweeps():
        return [grid.sweep(i, fit_ranges) for i in range(len(grid.energies_m))]

    def negative(sw):
        return [i for i, s in enumerate(sw) if s.converged and s.intercept_N < 0.0 and not (
            _clean(sw, i) and all(grid.point(i, j).confirmed() for j in cols) and not s.intercept_below_zero)]

    near_done, wide_done = set(), set()   # cells re-solved from their skipped neighbours, from the wider starts
    for _ in range(MAX_RESOLVE_PASSES):
        off_line, above = fit_outliers(grid.energies_m, fit_ranges, grid.costs_N(fit_ranges))
        suspect = [(i, cols[j]) for i, j in zip(*np.nonzero(off_line), strict=True)]
        suspect += [(i, j) for i in negative(sweeps()) for j in cols]
        flagged = suspect + [(i, cols[j]) for i, j in zip(*np.nonzero(above), strict=True)]
        near = [c for c in dict.fromkeys(flagged) if c not in near_done]
        wide = [c for c in dict.fromkeys(suspect) if c in near_done and c not in wide_done]
        if not near and not wide:
            break
        near_done.update(near)
        wide_done.update(wide)
        if near:     # first their neighbours' starts that were skipped as same-basin
            runner.settle(near, pruned=False)
        if wide:     # still off the line or under a negative intercept: the wider starts
            runner.settle(wide, wide=True, pruned=False)
    sw = sweeps()
    costs = grid.costs_N(fit_ranges)
    off_line, above = fit_outliers(grid.energies_m, fit_ranges, costs)
    off_line &= above & _off_own_line(np.asarray(fit_ranges, float), costs)
    for i in sorted(set(np.nonzero(off_line)[0])):
        s = sw[i]
        where = ", ".join(f"{fit_ranges[j] / 1e3:g} km ({costs[i, j]:.1f} N)" for j in np.nonzero(off_line[i])[0])
        s.excluded = f"fit points off the line of the table after the wider starts: R_f {where}"
        notes.append(f"transient at E {s.energy_m:.0f} m excluded: {s.excluded}")
    for i in negative(sw):
        s = sw[i]
        why = ("below zero beyond the fit's uncertainty" if s.intercept_below_zero else
               "the fit is not clean (rms against its neighbours')" if not _clean(sw, i) else
               "its points' costs were not each reached from two starts")
        raise SolverError(f"transient at E {s.energy_m:.0f} m: zero-range cost {s.intercept_N:.2f} N < 0 and {why} "
                          f"(rms {s.residual_N:.2f} N, uncertainty {s.intercept_uncertainty_N:.2f} N): not clipped")
    return sw, notes


def transient_table(model, theta_N_per_s: float, command_altitudes, energies_m,
                    fit_ranges_m=DEFAULT_FIT_RANGES_M, extra_ranges_m=DEFAULT_EXTRA_RANGES_M,
                    solver: TransientSolver | None = None, progress=None, processes: int = 1) -> TransientTable:
    """The transient A at each energy of `energies_m` (m) over every fit and extra range (m),
    theta in N/s, multi-started, tested and splined into a TransientTable (module docstring).
    `progress(done, total)` is called as solves are done (the total grows with each round of
    starts). Every round's solves are independent and run on `processes` forked processes
    (`planner.parallel`): the same solves, the same table; the solver's log gets every solve, in
    the serial order."""
    solver = solver or TransientSolver(model)
    ranges = sorted(set(float(r) for r in (*fit_ranges_m, *extra_ranges_m)))
    fit = sorted(float(r) for r in fit_ranges_m)
    e = np.asarray(energies_m, float)
    grid = TransientGrid(e, ranges, [float(command_altitudes.h_c1(x)) for x in e],
                         [float(command_altitudes.h_c0(x)) for x in e])
    if processes > 1:
        solver.build(ranges)
    runner = _GridRunner(solver, grid, theta_N_per_s, processes, progress)
    runner.run(grid.default_tasks())
    runner.settle()
    sweeps, notes = _settle_table(runner, fit)
    if not grid.settled:
        notes.append(f"transient starts did not settle in {MAX_START_ROUNDS} rounds: some neighbours' "
                     "solutions were not offered to their points")
    clipped = []
    for s in sweeps:
        if s.usable and s.intercept_N < 0.0:
            clipped.append(s.energy_m)
            notes.append(f"transient at E {s.energy_m:.0f} m: zero-range cost {s.intercept_N:.2f} N clipped to 0 "
                         f"(within the fit's uncertainty {s.intercept_uncertainty_N:.2f} N; clean fit, "
                         "every point reached from two starts)")
    return TransientTable(float(theta_N_per_s), sweeps, notes=notes, clipped_energies_m=clipped, grid=grid)
