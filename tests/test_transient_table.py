"""The transient table's multi-start, outlier and clipping rules, on stand-in solvers whose local
optima are known by construction (planner.methods.transients; the real NLPs: tests/test_relaxation.py)."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from planner.errors import SolverError
from planner.methods.transients import DEFAULT_START, fit_outliers, transient_table

ENERGIES_M = np.linspace(6000.0, 17000.0, 12)
RANGES_M = np.array([20e3, 30e3, 40e3, 50e3, 60e3])


def smooth_table(e=ENERGIES_M, r=RANGES_M) -> np.ndarray:
    """A transient cost table (N) shaped like F4PM's: intercept falling with E, slope rising, and a
    curvature in R_f that fades with E (the points below the linear part at low energies)."""
    E, R = np.meshgrid(np.asarray(e) / 1e3, np.asarray(r) / 1e3, indexing="ij")
    return (120.0 - 7.0 * (E - 6.0)) + (38.8 + 0.012 * (E - 6.0) ** 3) * R + 15.0 * np.exp(-(E - 6.0) / 2.0) * (
        (R - 40.0) / 20.0) ** 2


def test_a_smooth_table_has_no_outliers():
    off_line, above = fit_outliers(ENERGIES_M, RANGES_M, smooth_table())
    assert not off_line.any() and not above.any()


@pytest.mark.parametrize("cells", [((7, 3), (7, 4)),        # two adjacent ranges of one energy
                                   ((7, 4), (8, 4))])       # two adjacent energies at one range
def test_two_adjacent_bad_points_are_flagged(cells):
    c = smooth_table()
    for i, j in cells:
        c[i, j] += 30.0      # another local optimum, 1-2 % above: HEAD's 13 km points were 56 N above
    off_line, above = fit_outliers(ENERGIES_M, RANGES_M, c)
    flagged = off_line | above
    assert all(flagged[i, j] for i, j in cells), np.argwhere(flagged)
    # a bad point tilts its energy's line, so more of that row may be re-solved; nothing far off
    rows = {i for i, _ in cells}
    assert all(min(abs(i - r) for r in rows) <= 1 for i, _ in np.argwhere(flagged)), np.argwhere(flagged)


def test_two_adjacent_bad_points_at_the_edge_start_the_repair():
    # at the table's edge one bad energy hides the other from a single test: the one flagged is
    # re-solved, and the table tests again (the table-level test below mends both)
    c = smooth_table()
    c[0, 4] += 30.0
    c[1, 4] += 30.0
    off_line, above = fit_outliers(ENERGIES_M, RANGES_M, c)
    assert (off_line | above)[1, 4]


def test_a_point_below_the_table_is_no_outlier():
    c = smooth_table()
    c[5, 2] -= 30.0          # a better optimum than its neighbours found: not an error of the fit
    off_line, above = fit_outliers(ENERGIES_M, RANGES_M, c)
    assert not off_line[5, 2] and not above[5, 2]


# -- the grid of starts on a stand-in solver ---------------------------------------------------
def _profile(basin: str, n: int = 41):
    s = np.linspace(0.0, 1.0, n)
    w = 10 * s**3 - 15 * s**4 + 6 * s**5
    return w if basin == "good" else w + 0.9 * np.sin(np.pi * s)   # a climb over the top: another basin


class _TwoBasins:
    """Transients with two local optima: "good" costs `table[E, R]`, "bad" 30 N more. The default
    guess lands in "bad" at `bad_cells` (E index, R index); a start from a neighbour's solution
    converges to that neighbour's basin."""

    def __init__(self, table, bad_cells, offset_N=30.0):
        self.table, self.bad, self.offset = table, set(bad_cells), offset_N
        self.collocation = SimpleNamespace(log=[], mesh_step_m=500.0)
        self.calls = 0

    def build(self, ranges):
        pass

    def solve(self, energy_m, final_range_m, h_start_m, h_end_m, theta_N_per_s, guess=None):
        self.calls += 1
        i = int(np.argmin(np.abs(ENERGIES_M - energy_m)))
        j = int(np.argmin(np.abs(RANGES_M - final_range_m)))
        basin = ("bad" if (i, j) in self.bad else "good") if guess is None else guess.basin
        cost = self.table[i, j] + (self.offset if basin == "bad" else 0.0)
        s = np.linspace(0.0, final_range_m, 41)
        sol = SimpleNamespace(converged=True, status="Solve_Succeeded", cost_N=cost, iterations=7, basin=basin,
                              final_range_m=final_range_m, h_start_m=h_start_m, h_end_m=h_end_m, range_m=s,
                              altitude_m=h_start_m + (h_end_m - h_start_m) * _profile(basin))
        self.collocation.log.append({"cost_N": cost})
        return sol


def _command(h_c1=lambda e: 0.5 * e - 1000.0, h_c0=lambda e: 0.5 * e):
    return SimpleNamespace(h_c1=h_c1, h_c0=h_c0)


@pytest.mark.parametrize("bad", [[(7, 3), (7, 4), (8, 3), (8, 4)],   # HEAD's case: 13, 14 km at 50, 60 km
                                 [(0, 4), (1, 4)]])                   # two energies at the low edge
def test_the_table_keeps_the_lowest_of_its_starts_and_records_them(bad):
    table = smooth_table()
    solver = _TwoBasins(table, bad)
    tt = transient_table(None, 0.0, _command(), ENERGIES_M, fit_ranges_m=tuple(RANGES_M), solver=solver)
    got = np.array([s.costs_N for s in tt.sweeps])
    np.testing.assert_allclose(got, table, atol=1e-9)      # every point in the good basin
    for i, j in bad:
        starts = tt.sweeps[i].starts[j]
        assert starts[0].source == DEFAULT_START and starts[0].cost_N == pytest.approx(table[i, j] + 30.0)
        assert any(t.solved and t.cost_N == pytest.approx(table[i, j]) for t in starts[1:])
    # a neighbour in the kept solution's basin is recorded, not solved again
    assert any(not t.solved for sw in tt.sweeps for st in sw.starts for t in st)
    assert solver.calls < 2 * table.size
    assert len(solver.collocation.log) == solver.calls
    assert not tt.notes and all(s.usable for s in tt.sweeps)


def test_a_point_every_start_leaves_off_the_line_excludes_its_energy():
    table = smooth_table()
    table[7, 4] += 40.0          # the "good" basin itself is off the line: no start can mend it
    tt = transient_table(None, 0.0, _command(), ENERGIES_M, fit_ranges_m=tuple(RANGES_M), solver=_TwoBasins(table, []))
    assert not tt.sweeps[7].usable and tt.sweeps[7].excluded
    assert any("E 13000 m excluded" in n for n in tt.notes)
    assert math.isnan(tt.cost_N(13000.0)) and math.isnan(tt.cost_N(12500.0)) and np.isfinite(tt.cost_N(11500.0))


def _negative_at(i: int, intercept_N: float) -> np.ndarray:
    """smooth_table with energy i's row replaced by the line intercept + 39 N/km R_f."""
    t = smooth_table()
    t[i] = intercept_N + 0.039 * RANGES_M
    return t


def test_a_clean_confirmed_negative_intercept_is_clipped():
    t = _negative_at(10, -0.3)
    t[10] += np.array([0.3, -0.2, -0.2, 0.0, 0.1])   # intercept -0.22 N, rms 0.19 N, uncertainty 0.84 N
    # every point is reached by two starts: its neighbours' starts land in the same (good) basin
    tt = transient_table(None, 0.0, _command(), ENERGIES_M, fit_ranges_m=tuple(RANGES_M), solver=_TwoBasins(t, []))
    s = tt.sweeps[10]
    assert s.intercept_N == pytest.approx(-0.22, abs=1e-6) and s.usable
    assert tt.clipped_energies_m == [s.energy_m] and tt.cost_N(s.energy_m) == pytest.approx(0.0, abs=1e-12)
    # near the clipped energy J_A is the clipped zero within its fit's uncertainty; a neighbour's
    # positive intercept further on is not
    assert tt.on_clipped(np.array([s.energy_m - 10.0]))[0] and not tt.on_clipped(np.array([12000.0]))[0]
    assert not tt.on_clipped(np.array([tt.energies_m[9] + 10.0]))[0]
    assert any("clipped to 0" in n for n in tt.notes)


def test_a_negative_intercept_beyond_its_uncertainty_fails_the_table():
    with pytest.raises(SolverError, match="E 16000 m: zero-range cost -25.00 N < 0"):
        transient_table(None, 0.0, _command(), ENERGIES_M, fit_ranges_m=tuple(RANGES_M),
                        solver=_TwoBasins(_negative_at(10, -25.0), []))
