"""The throttle's switching structure on a frozen-energy period: phases, and their repair.

The averaging oscillation is bang-bang in the throttle (or nearly so: the hull's two vertices),
so it is transcribed on phases with the throttle bounded above or below a split value
(`planner.ocp.collocation.Phase`), alternating thrust and coast, starting and ending on thrust
(R = 0 in the thrust dwell, where gamma = 0 fixes the phase). The number of switches is not
known in advance: two per period on F4PM, but F4N's short waves add a thrust blip at the top.
`refine` reads the switching function of a solved structure (from `planner.methods.averaging.hamiltonian`)
and returns a better one: a phase holding a run of midpoints where the other throttle would
lower H gets that run cut out as a phase of the other kind; a phase squeezed to nothing, or
wrong over its whole length, is merged away. This is the structure detection of the
arc-parametrisation method (Maurer et al.), done on the collocation's own costates.

Units: the Hamiltonian H of the frozen-energy problem is a cost per metre of range (N/m), and so
is the switching function, (least H with tau above the split) - (least H with tau below it) at
each collocation midpoint: negative where thrust minimises H. Phase lengths are shares of the
wavelength R_f (dimensionless, summing to 1).

The exact periodic cycle (`planner.methods.periodic`) has a third kind of arc, SINGULAR: a partial
throttle held over a stretch, where the switching function vanishes identically (at higher theta
F4PM's optimum is full, then partial, then idle thrust). `cycle_arcs` reads the arcs of any
solution off its throttle (full, idle, partial); `cycle_phases` gives the phases of its
transcription (thrust and coast, split at its bang-bang switches, a partial throttle free inside
them; one free phase for a cycle that never switches).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.ocp.collocation import MIN_PHASE_SHARE, CollocationSolution, Phase

THRUST, COAST, SINGULAR = "thrust", "coast", "singular"
KINDS = (THRUST, COAST, SINGULAR)
MIN_PHASE_INTERVALS = 12
PHASE_GRADING = 0.6            # nodes graded toward the phase ends (see collocation.Phase)
WRONG_SIGN_TOL = 1e-4          # of |mean H|: below it the switching function counts as zero
THRUST_SPLIT = 0.5             # tau above it: on a thrust arc (or phase); at or below it: coasting
BANG_TOL = 0.02                # a node's tau within this of 1 (0) is full (idle) thrust
MIN_SINGULAR_SHARE = 0.01      # a partial-throttle run shorter than this share of the period ...
MIN_SINGULAR_NODES = 3         # ... or with fewer nodes is a switch smeared over the mesh, no arc
SQUEEZED_SHARE = 2.0 * MIN_PHASE_SHARE   # a run this short is a phase the solver squeezed to nothing


@dataclass(frozen=True)
class Structure:
    """Kinds and shares of R_f of the phases, in order, neighbours of different kinds (ValueError
    otherwise). `wraps`: the same kind first and last, the arc that holds R = 0 split across the
    range's ends (the averaging oscillation: thrust first and last); not `wraps`: the period starts
    at a switch, so first and last differ (a periodic cycle, `planner.methods.periodic`: the switch onto
    thrust at R = 0). One phase is a range without a switch."""
    kinds: tuple[str, ...]        # THRUST, COAST or SINGULAR
    shares: tuple[float, ...]     # fraction of R_f per phase (-)
    wraps: bool = True

    def __post_init__(self):
        if len(self.kinds) != len(self.shares) or not self.kinds:
            raise ValueError(f"structure: one or more phases with a share each, got {self}")
        ends_ok = len(self.kinds) == 1 or (self.kinds[0] == self.kinds[-1]) == self.wraps
        if any(k not in KINDS for k in self.kinds) or any(
                a == b for a, b in zip(self.kinds, self.kinds[1:], strict=False)) or not ends_ok:
            raise ValueError(f"structure: neighbouring phases differ, the same kind first and last "
                             f"{'' if self.wraps else 'never '}(wraps {self.wraps}), got {self.kinds}")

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
    """One phase of `kind` (THRUST: tau in [split, 1]; COAST: tau in [0, split]; SINGULAR, the one
    phase of a cycle whose throttle never crosses the split: tau in [0, 1])."""
    bounds = {THRUST: (split, 1.0), COAST: (0.0, split), SINGULAR: (0.0, 1.0)}
    return Phase(int(n_intervals), bounds[kind], kind, grading)


def wrong_sign(kind: str, switching: np.ndarray, tol: float) -> np.ndarray:
    """Midpoints where the other throttle would lower H (switching = least H on thrust minus least
    H on coast, N/m); |switching| <= tol (N/m) counts as zero; never on a singular arc."""
    if kind == SINGULAR:
        return np.zeros(np.shape(switching), bool)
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
    return Structure(tuple(k2), tuple(float(v) for v in sh / sh.sum()), wraps=k2[0] == k2[-1])


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) of the runs of True."""
    d = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return list(zip(np.nonzero(d == 1)[0], np.nonzero(d == -1)[0], strict=True))


# -- the arcs and phases of a periodic cycle --------------------------------------------------------
def node_kinds(thrust_fraction: np.ndarray) -> np.ndarray:
    """THRUST (tau >= 1 - BANG_TOL), COAST (tau <= BANG_TOL) or SINGULAR (between) per node."""
    tau = np.asarray(thrust_fraction, float)
    return np.where(tau >= 1.0 - BANG_TOL, THRUST, np.where(tau <= BANG_TOL, COAST, SINGULAR))


def cycle_arcs(sol) -> Structure:
    """The throttle arcs of a periodic solution: runs of full (THRUST), idle (COAST) and partial
    (SINGULAR) throttle along the period from R = 0, read off its nodes. A partial run shorter
    than MIN_SINGULAR_SHARE of the period or with fewer than MIN_SINGULAR_NODES nodes is a switch
    smeared over the mesh, no arc (`_read_runs`)."""
    kinds, shares = _read_runs(sol, node_kinds(_node_values(sol)[1]), singular_is_arc=True)
    return Structure(kinds, shares, wraps=len(kinds) == 1 or kinds[0] == kinds[-1])


def cycle_phases(sol, split: float) -> tuple[Structure, float]:
    """(phases, turn) of a periodic solution's transcription: runs of throttle above `split`
    (THRUST) and below it (COAST), so that the phase boundaries lie at its bang-bang switches and
    a partial throttle is free inside a phase (a singular arc needs no phase of its own: its
    junctions are resolved by bisecting the mesh there), starting at a switch onto thrust, which
    fixes the period's phase; `turn` is the share of the period from the solution's R = 0 to that
    switch. One phase (SINGULAR, tau free, turn 0) where the throttle never crosses the split."""
    tau = _node_values(sol)[1]
    kinds, shares = _read_runs(sol, np.where(tau > split, THRUST, COAST), singular_is_arc=False)
    if len(kinds) == 1:
        return Structure((SINGULAR,), (1.0,)), 0.0
    turn = 0.0
    if kinds[0] == kinds[-1]:                 # the arc at R = 0 wraps: one arc, at the end
        turn = shares[0]
        kinds, shares = kinds[1:], shares[1:-1] + (shares[-1] + shares[0],)
    k = kinds.index(THRUST)
    turn = (turn + sum(shares[:k])) % 1.0
    return Structure(kinds[k:] + kinds[:k], shares[k:] + shares[:k], wraps=False), float(turn)


def _node_values(sol) -> tuple[np.ndarray, np.ndarray]:
    """(normalised range, tau) of the nodes of a solution in range order (a phase boundary's two
    nodes, one per side, both), or of every point of a guess without intervals."""
    r = np.asarray(sol.range_m, float) / sol.final_range_m
    starts = getattr(sol, "interval_start", None)
    idx = np.arange(len(r)) if starts is None else np.unique(np.concatenate([starts, np.asarray(starts) + 2]))
    return r[idx], np.asarray(sol.thrust_fraction, float)[idx]


def _read_runs(sol, kinds: np.ndarray, singular_is_arc: bool) -> tuple[tuple[str, ...], tuple[float, ...]]:
    """(kinds, shares) of the runs of equal `kinds` over the nodes from R = 0: a boundary half way
    between two nodes of different kinds; short runs given to their neighbours (`_without_short`)."""
    s = _node_values(sol)[0]
    cut = np.nonzero(kinds[1:] != kinds[:-1])[0] + 1
    bounds = np.concatenate([[0], cut, [len(kinds)]])
    edges = np.concatenate([[0.0], 0.5 * (s[cut - 1] + s[cut]), [1.0]])
    arcs = [[kinds[a], edges[i + 1] - edges[i], b - a]
            for i, (a, b) in enumerate(zip(bounds[:-1], bounds[1:], strict=True))]
    arcs = _without_short(arcs, singular_is_arc)
    return tuple(str(a[0]) for a in arcs), tuple(float(a[1]) for a in arcs)


def _is_short(arc, singular_is_arc: bool) -> bool:
    kind, share, nodes = arc
    return share <= SQUEEZED_SHARE or (singular_is_arc and kind == SINGULAR and (
        share < MIN_SINGULAR_SHARE or nodes < MIN_SINGULAR_NODES))


def _without_short(arcs: list[list], singular_is_arc: bool) -> list[list]:
    """Short runs (`_is_short`, shortest first) given to their neighbours, half each (all of it
    at the period's ends); neighbours of one kind then merge. One run is never dropped."""
    arcs = [list(a) for a in arcs]
    while len(arcs) > 1:
        short = [i for i, a in enumerate(arcs) if _is_short(a, singular_is_arc)]
        if not short:
            break
        i = min(short, key=lambda j: arcs[j][1])
        _, share, _ = arcs.pop(i)
        left, right = (i - 1 if i > 0 else None), (i if i < len(arcs) else None)
        for j, part in ((left, 0.5 if right is not None else 1.0), (right, 0.5 if left is not None else 1.0)):
            if j is not None:
                arcs[j][1] += part * share
        merged = [arcs[0]]
        for a in arcs[1:]:
            if a[0] == merged[-1][0]:
                merged[-1] = [a[0], merged[-1][1] + a[1], merged[-1][2] + a[2]]
            else:
                merged.append(a)
        arcs = merged
    return arcs


def longest_wrong_run(sol, switching_N_per_m: np.ndarray, mean_H_N_per_m: float) -> int:
    """The most consecutive midpoints, inside one thrust or coast phase, where the other throttle
    would lower H (`wrong_sign`, WRONG_SIGN_TOL * |mean H| counting as zero)."""
    tol = WRONG_SIGN_TOL * abs(mean_H_N_per_m)
    first = np.cumsum([0] + list(sol.phase_intervals))
    runs = [b - a for p, kind in enumerate(sol.phase_labels)
            for a, b in _runs(wrong_sign(kind, switching_N_per_m[first[p]:first[p + 1]], tol))]
    return max(runs, default=0)
