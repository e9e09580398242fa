"""The throttle's switching structure on a frozen-energy period: phases, and their repair.

The averaging oscillation is bang-bang in the throttle (or nearly so: the hull's two vertices),
so it is transcribed on phases with the throttle bounded above or below a split value
(`planner.collocation.Phase`), alternating thrust and coast, starting and ending on thrust
(R = 0 in the thrust dwell, where gamma = 0 fixes the phase). The number of switches is not
known in advance: two per period on F4PM, but F4N's short waves add a thrust blip at the top.
`refine` reads the switching function of a solved structure (from `planner.averaging.hamiltonian`)
and returns a better one: a phase holding a run of midpoints where the other throttle would
lower H gets that run cut out as a phase of the other kind; a phase squeezed to nothing, or
wrong over its whole length, is merged away. This is the structure detection of the
arc-parametrisation method (Maurer et al.), done on the collocation's own costates.

Units: the Hamiltonian H of the frozen-energy problem is a cost per metre of range (N/m), and so
is the switching function, (least H with tau above the split) - (least H with tau below it) at
each collocation midpoint: negative where thrust minimises H. Phase lengths are shares of the
wavelength R_f (dimensionless, summing to 1).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .collocation import MIN_PHASE_SHARE, CollocationSolution, Phase

THRUST, COAST = "thrust", "coast"
MIN_PHASE_INTERVALS = 12
PHASE_GRADING = 0.6            # nodes graded toward the phase ends (see collocation.Phase)
WRONG_SIGN_TOL = 1e-4          # of |mean H|: below it the switching function counts as zero


@dataclass(frozen=True)
class Structure:
    """Kinds and shares of R_f of the phases, in order: an odd number, alternating, the same kind
    first and last (ValueError otherwise). The averaging oscillation starts on thrust; a periodic
    cycle (`planner.periodic`) starts on whichever arc holds its gamma = 0 point."""
    kinds: tuple[str, ...]        # THRUST or COAST
    shares: tuple[float, ...]     # fraction of R_f per phase (-)

    def __post_init__(self):
        if len(self.kinds) != len(self.shares) or len(self.kinds) % 2 == 0:
            raise ValueError(f"structure: an odd number of phases with a share each, got {self}")
        if any(k not in (THRUST, COAST) for k in self.kinds) or any(
                a == b for a, b in zip(self.kinds, self.kinds[1:], strict=False)):
            raise ValueError(f"structure: phases alternate, the same kind first and last, got {self.kinds}")

    @property
    def name(self) -> str:
        """The kinds joined by '-', e.g. "thrust-coast-thrust"."""
        return "-".join(self.kinds)


def throttle_split(thrust_tau: float, coast_tau: float) -> float:
    """The throttle value between the hull's coast and thrust vertices: phase boundaries are where
    tau crosses it."""
    return 0.5 * (thrust_tau + coast_tau)


def from_guess(sol: CollocationSolution, split: float, coast_first: bool = False) -> Structure:
    """The structure of a guess or solution: its own phases if it has several, else where its tau
    crosses `split` (it must start and end above it; below it too if `coast_first`)."""
    if sol.phase_shares is not None and len(sol.phase_shares) >= 3 and len(sol.phase_labels) == len(
            sol.phase_shares):
        return Structure(tuple(sol.phase_labels), tuple(float(v) for v in sol.phase_shares))
    s = np.asarray(sol.range_m, float) / sol.final_range_m
    above = np.asarray(sol.thrust_fraction, float) > split
    flips = np.nonzero(above[1:] != above[:-1])[0]
    starts_ok = above[0] or (coast_first and not above[0])
    if not starts_ok or above[-1] != above[0] or len(flips) < 2:
        raise ValueError(f"guess: tau must start and end {'on one side of' if coast_first else 'above'} "
                         f"the split and cross it (crossings: {len(flips)})")
    edges = np.concatenate([[0.0], 0.5 * (s[flips] + s[flips + 1]), [1.0]])
    first, second = (THRUST, COAST) if above[0] else (COAST, THRUST)
    kinds = tuple(first if i % 2 == 0 else second for i in range(len(edges) - 1))
    return Structure(kinds, tuple(float(v) for v in np.diff(edges)))


def phases(structure: Structure, n_intervals: int, split: float, grading: float = PHASE_GRADING,
           share_power: float = 1.0) -> tuple[Phase, ...]:
    """About `n_intervals` in all, spread in proportion to the shares (to the shares to the power
    `share_power`: below 1 the short phases get more than their share), at least
    MIN_PHASE_INTERVALS each, multiples of 4 so that nearby shares reuse a built NLP, each graded
    toward its ends, where the switches are."""
    sh = np.asarray(structure.shares, float) ** share_power
    sh = sh / np.sum(sh)
    n = [max(MIN_PHASE_INTERVALS, int(4 * round(n_intervals * s / 4))) for s in sh]
    return tuple(phase(k, ni, split, grading) for ni, k in zip(n, structure.kinds, strict=True))


def phase(kind: str, n_intervals: int, split: float, grading: float = PHASE_GRADING) -> Phase:
    """One phase of `kind` (THRUST: tau in [split, 1]; COAST: tau in [0, split])."""
    bounds = {THRUST: (split, 1.0), COAST: (0.0, split)}
    return Phase(int(n_intervals), bounds[kind], kind, grading)


def wrong_sign(kind: str, switching: np.ndarray, tol: float) -> np.ndarray:
    """Midpoints where the other throttle would lower H (switching = least H on thrust minus least
    H on coast, N/m); |switching| <= tol (N/m) counts as zero."""
    return switching > tol if kind == THRUST else switching < -tol


def refine(sol: CollocationSolution, switching_N_per_m: np.ndarray, mean_H_N_per_m: float) -> Structure | None:
    """A better structure from a solution's switching function, or None if it has no run of
    wrong-signed midpoints away from a phase boundary and no phase to merge away.

    `switching_N_per_m` has one value per collocation interval (its midpoint), in the solution's
    phase order; `mean_H_N_per_m` scales the zero tolerance (WRONG_SIGN_TOL * |mean H|)."""
    s_nodes_l = np.asarray(sol.range_m)[np.asarray(sol.interval_start)] / sol.final_range_m
    s_nodes_r = np.asarray(sol.range_m)[np.asarray(sol.interval_start) + 2] / sol.final_range_m
    tol = WRONG_SIGN_TOL * abs(mean_H_N_per_m)
    kinds, shares = list(sol.phase_labels), [float(v) for v in sol.phase_shares]
    edges = np.concatenate([[0.0], np.cumsum(shares)])
    first = np.cumsum([0] + list(sol.phase_intervals))
    new_kinds, new_edges, changed = [], [0.0], False
    for p, kind in enumerate(kinds):
        iv = slice(first[p], first[p + 1])
        bad = wrong_sign(kind, switching_N_per_m[iv], tol)
        other = COAST if kind == THRUST else THRUST
        squeezed = shares[p] <= 2.0 * MIN_PHASE_SHARE
        if 0 < p < len(kinds) - 1 and (squeezed or bad.all()) and new_kinds:
            # merge away: the neighbours (same kind) join over this phase (of two such phases in a
            # row only the first: the second is already inside the merged one)
            new_kinds.pop()
            new_edges.pop()
            changed = True
            continue
        runs = _runs(bad)
        inner = [(a, b) for a, b in runs if a > 0 and b < len(bad)]   # runs at an end: a misplaced switch
        for a, b in inner:
            new_kinds += [kind, other]
            new_edges += [s_nodes_l[iv][a], s_nodes_r[iv][b - 1]]
            changed = True
        new_kinds.append(kind)
        new_edges.append(edges[p + 1])
    if not changed:
        return None
    if len(new_kinds) < 3:
        return None            # thrust-coast-thrust is the least structure of an oscillation
    # a merge drops a phase and the next one's entry: rebuild kinds as alternation, merging repeats
    k2, e2 = [], [0.0]
    for k, e in zip(new_kinds, new_edges[1:], strict=True):
        if k2 and k2[-1] == k:
            e2[-1] = e
        else:
            k2.append(k)
            e2.append(e)
    sh = np.maximum(np.diff(e2), MIN_PHASE_SHARE)
    return Structure(tuple(k2), tuple(float(v) for v in sh / sh.sum()))


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) of the runs of True."""
    d = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return list(zip(np.nonzero(d == 1)[0], np.nonzero(d == -1)[0], strict=True))
