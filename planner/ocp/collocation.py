"""Frozen-energy fast dynamics by Hermite-Simpson collocation (docs/design.md §5.3, §5.4): the ONE transcription.

At a fixed specific energy E, with range R as the independent variable:

    states   h, gamma          controls  n (load factor), tau (thrust fraction)
    dh/dR     = tan(gamma)
    dgamma/dR = (g0 / V^2) (n / cos(gamma) - 1),       V = sqrt(2 g0 (E - h))
    cost      = integral of (F + theta) / (V cos gamma) dR          (total, N; or / R_f: average, N/m)
    balance   = integral of excess / (W cos gamma) dR = Delta E     (isoperimetric, Delta E = 0 here)

The dynamics and integrands are `planner.ocp.dynamics.FrozenEnergyPointMass` (the one point-mass
ODE), evaluated on the CasADi symbols here and, through one CasADi function, in `reintegrate`.

Boundary conditions: "endpoints" (h(0) = h0, h(R_f) = hf, gamma = 0 at both ends: the
constant-energy transients A and C) or "periodic" (h(R_f) = h(0), gamma(0) = gamma(R_f) = 0: the
averaging oscillation).

Transcription: separated Hermite-Simpson in the normalised range s = R / R_f, with states at the
nodes and the interval midpoints and controls at the nodes, piecewise linear (the midpoint
control is the mean of its nodes: free midpoint controls ring on the bang-bang and singular arcs
of this problem and IPOPT then needs hundreds of iterations) -- that is what `reintegrate`
assumes. Integrals (cost, fuel, time, energy balance) are Simpson's rule on the same points.

The range may be split into PHASES (`Phase`): each has its own uniform mesh, its own bounds on
tau, and a free share of R_f (a decision variable); the states are linked across phase
boundaries and the controls may jump there. A bang-bang throttle then switches exactly where a
phase ends instead of being smeared over the mesh interval that holds the switch (on one uniform
mesh the Hamiltonian of the averaging oscillation jumps by 4-18 % at the switches; see
`planner.methods.averaging`). One phase (the default) is the plain uniform mesh, which is exactly
mirror-symmetric: the reversed, gamma-negated solution of A solves C with the same cost (paper,
"Constant Energy Transient").

Solutions carry the costates of the total-cost problem (from the defect multipliers) and the
multiplier of the energy balance, so the Hamiltonian can be evaluated outside (`costates`).

One `FrozenEnergyOCP` is built per (model, boundary mode, objective, phases) and then called many
times with parameters (E, R_f, h0, hf, theta, Delta E) and warm starts; `CollocationSolver` keeps
a cache of them and picks the number of intervals from R_f (`intervals_for_range`: the mesh grows
with the range). Every IPOPT return status is kept; a failed solve yields `converged=False` and
NaN cost, never a number.
"""
from __future__ import annotations

import signal
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from aircraft.fileio import finite_or_none
from planner.errors import SolverError
from planner.ocp.dynamics import FrozenEnergyPointMass

BOUNDARY_MODES = ("endpoints", "periodic")
OBJECTIVES = ("total", "average")

# mesh: at least MIN_INTERVALS, about one interval per MESH_STEP_M, rounded up to MESH_ROUND
MESH_STEP_M = 500.0
MIN_INTERVALS = 40
MAX_INTERVALS = 600
MESH_ROUND = 20
MIN_PHASE_SHARE = 0.002       # a phase keeps at least this share of R_f
MIN_KINETIC_HEIGHT_M = 150.0  # h stays this far below E: V >= sqrt(2 g0 150 m) = 54 m/s, never 0

GAMMA_MAX_RAD = 0.7
LOAD_FACTOR_RANGE = (-0.5, 3.0)
H_SCALE = 1000.0          # h is a decision variable in km
_COST_SCALE = 1000.0       # objective in kN (total) -- IPOPT sees O(1) numbers
_BAL_SCALE = 1000.0        # energy balance in km
AVERAGE_SCALE = 1e3 / 10.0  # "average" objective: J / R_f * 1e3 / 10, N/km / 10

IPOPT_OPTIONS = {
    "tol": 1e-8,
    "acceptable_tol": 1e-6,
    "acceptable_iter": 10,
    # a cap, not a tuning: no solve of either F-4's plans and flown profiles (full and quick
    # presets, both theta) takes more than 262; the F-16's steady periodic start, on its polar's
    # corner at alpha 5 deg, converges past 800
    "max_iter": 3000,
    "print_level": 0,
    "sb": "yes",
    "mu_strategy": "adaptive",
    "bound_relax_factor": 0.0,     # tau = 1 + 1e-8 is outside the fuel table (zero there)
}
SUCCESS_STATUSES = ("Solve_Succeeded",)


def intervals_for_range(final_range_m: float, step_m: float = MESH_STEP_M) -> int:
    """Uniform mesh size for a final range [m]: one interval per `step_m` [m], rounded up, bounded."""
    n = int(np.ceil(final_range_m / step_m / MESH_ROUND) * MESH_ROUND)
    return int(min(max(n, MIN_INTERVALS), MAX_INTERVALS))


@dataclass(frozen=True)
class Phase:
    """A stretch of the range with its own mesh and throttle bounds (its length is free).

    grading a in [0, 1): the nodes sit at s(u) = u - a sin(2 pi u) / (2 pi) of the phase for
    uniform u, so the intervals at both ends are (1 - a) times the mean and those in the middle
    (1 + a) times: where a switch ends a phase the costates have a kink and the states a jump in
    curvature, and the local error grows with the interval there. a = 0 is the uniform mesh.

    nodes: the N + 1 node positions on the phase's normalised range (0 first, 1 last, increasing)
    instead of the graded ones: a mesh refined locally (`planner.methods.periodic` bisects the intervals
    where the minimum-principle check fails).
    """
    n_intervals: int
    tau_range: tuple[float, float] = (0.0, 1.0)
    label: str = ""
    grading: float = 0.0
    nodes: tuple[float, ...] | None = None

    def node_positions(self) -> np.ndarray:
        """The N + 1 nodes of this phase on its own normalised range [0, 1]."""
        if self.nodes is not None:
            return np.asarray(self.nodes, float)
        u = np.linspace(0.0, 1.0, self.n_intervals + 1)
        s = u - self.grading * np.sin(2.0 * np.pi * u) / (2.0 * np.pi)
        s[0], s[-1] = 0.0, 1.0
        return s

    def local_points(self) -> np.ndarray:
        """Nodes and midpoints (2 N + 1) of this phase on its own normalised range [0, 1]."""
        s = self.node_positions()
        pts = np.empty(2 * self.n_intervals + 1)
        pts[0::2] = s
        pts[1::2] = 0.5 * (s[:-1] + s[1:])
        return pts

    def interval_weights(self) -> np.ndarray:
        """Each interval's share of the phase (sums to 1)."""
        return np.diff(self.local_points()[0::2])


@dataclass
class CollocationSolution:
    """One solve. Arrays are on the collocation points: per phase its 2 N_p + 1 nodes and midpoints
    interleaved, phases one after the other (a phase boundary appears twice, at one range, with the
    controls of either side). `interval_start` indexes each interval's first point."""
    converged: bool
    status: str
    boundary: str
    energy_m: float
    final_range_m: float
    theta_N_per_s: float
    h_start_m: float
    h_end_m: float
    n_intervals: int
    iterations: int
    solve_time_s: float
    cost_N: float                   # total cost (fuel + theta time), NaN if not converged
    fuel_N: float
    time_s: float
    energy_balance_m: float         # integral of excess / (W cos gamma) dR (should be Delta E)
    abs_excess_integral_m: float    # integral of |excess| / W dR (scale of the balance)
    energy_multiplier: float        # IPOPT multiplier of the (scaled) balance constraint
    range_m: np.ndarray = field(repr=False, default=None)
    altitude_m: np.ndarray = field(repr=False, default=None)
    gamma_rad: np.ndarray = field(repr=False, default=None)
    load_factor: np.ndarray = field(repr=False, default=None)
    thrust_fraction: np.ndarray = field(repr=False, default=None)
    mach: np.ndarray = field(repr=False, default=None)
    x_raw: np.ndarray = field(repr=False, default=None)
    interval_start: np.ndarray = field(repr=False, default=None)
    phase_labels: tuple = ()
    phase_shares: np.ndarray = field(repr=False, default=None)     # of R_f, per phase
    phase_intervals: tuple = ()
    # costates of the TOTAL-cost problem, constant per interval to the order of the scheme:
    lambda_h: np.ndarray = field(repr=False, default=None)         # N per m of altitude
    lambda_gamma: np.ndarray = field(repr=False, default=None)     # N per rad
    mu_balance: float = float("nan")                               # N per m of energy balance

    def __post_init__(self):
        if self.interval_start is None and self.altitude_m is not None:
            self.interval_start = np.arange(0, 2 * self.n_intervals, 2)

    @property
    def average_cost_N_per_m(self) -> float:
        """Total cost over the final range [N/m]; NaN unless converged."""
        return self.cost_N / self.final_range_m if self.converged else float("nan")

    @property
    def switch_ranges_m(self) -> np.ndarray:
        """Ranges of the inner phase boundaries (where the controls may jump)."""
        if self.phase_shares is None or len(self.phase_shares) < 2:
            return np.array([])
        return np.cumsum(self.phase_shares)[:-1] * self.final_range_m

    def summary(self) -> dict:
        """The scalars of the solve, JSON-ready (non-finite numbers as None)."""
        d = {"converged": bool(self.converged), "status": self.status, "boundary": self.boundary,
             "energy_m": float(self.energy_m), "final_range_m": float(self.final_range_m),
             "h_start_m": float(self.h_start_m), "h_end_m": float(self.h_end_m),
             "n_intervals": int(self.n_intervals), "iterations": int(self.iterations),
             "solve_time_s": float(self.solve_time_s), "cost_N": finite_or_none(self.cost_N),
             "fuel_N": finite_or_none(self.fuel_N), "time_s": finite_or_none(self.time_s),
             "energy_balance_m": finite_or_none(self.energy_balance_m),
             "abs_excess_integral_m": finite_or_none(self.abs_excess_integral_m)}
        if self.phase_shares is not None and len(self.phase_shares) > 1:
            phases = zip(self.phase_labels, self.phase_intervals, self.phase_shares, strict=True)
            d["phases"] = [{"label": lab, "n_intervals": int(n), "share": finite_or_none(s)} for lab, n, s in phases]
        return d

    def mirrored(self) -> "CollocationSolution":
        """The paper's mirror: h(R) -> h(R_f - R), gamma -> -gamma(R_f - R), controls reversed."""
        if self.phase_shares is not None and len(self.phase_shares) > 1:
            raise ValueError("mirrored(): single-phase solutions only")
        if self.range_m is None:
            return CollocationSolution(**{**self.__dict__, "h_start_m": self.h_end_m, "h_end_m": self.h_start_m})
        d = {k: v for k, v in self.__dict__.items() if not k.startswith("_")}
        d.update(h_start_m=self.h_end_m, h_end_m=self.h_start_m,
                 altitude_m=self.altitude_m[::-1].copy(), gamma_rad=-self.gamma_rad[::-1],
                 load_factor=self.load_factor[::-1].copy(), thrust_fraction=self.thrust_fraction[::-1].copy(),
                 mach=self.mach[::-1].copy(), x_raw=None, lambda_h=None, lambda_gamma=None)
        return CollocationSolution(**d)



# -- Ctrl-C inside IPOPT ------------------------------------------------------------------------
# IPOPT runs in C++: Python's default SIGINT handler only marks the signal, and CasADi swallows the
# KeyboardInterrupt raised inside its callbacks, so without more a Ctrl-C would wait for the whole
# plan to end. During a solve a handler only sets a flag; IPOPT's intermediate callback (once per
# iteration, a few ms to 0.1 s) returns 1 on the flag, IPOPT stops with User_Requested_Stop, and
# `solve` raises KeyboardInterrupt after the solver returns: never a "failed solve" number.
USER_STOP_STATUS = "User_Requested_Stop"


class _StopFlag:
    """Set by SIGINT while an IPOPT solve runs; read by the iteration callback."""
    requested = False


class _IterationCheck(ca.Callback):
    """IPOPT iteration callback: returns 1 (stop the solve) once Ctrl-C has been pressed. It reads
    none of the iterate: every input is declared empty, so that CasADi copies nothing into Python
    at each iteration (the iterate's vectors cost a fifth of a transient solve's time)."""

    def __init__(self):
        ca.Callback.__init__(self)
        self.construct("interrupt_check", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "stop"

    def get_sparsity_in(self, i):
        return ca.Sparsity(0, 0)

    def eval(self, arg):
        return [1 if _StopFlag.requested else 0]


@contextmanager
def _sigint_sets_flag():
    """SIGINT only sets `_StopFlag` during the block (the main thread only: elsewhere signals are
    not delivered to Python); the previous handler is put back after it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _StopFlag.requested = False
    previous = signal.signal(signal.SIGINT, lambda signum, frame: setattr(_StopFlag, "requested", True))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def checked_phases(phases: tuple[Phase, ...] | None, n_intervals: int | None) -> tuple[Phase, ...]:
    """The phases of a mesh (one uniform phase of `n_intervals` if None), each checked."""
    if phases is None:
        if n_intervals is None:
            raise ValueError("give n_intervals or phases")
        phases = (Phase(int(n_intervals)),)
    phases = tuple(phases)
    for ph in phases:
        lo, hi = ph.tau_range
        if ph.n_intervals < 1 or not 0.0 <= lo < hi <= 1.0 or not 0.0 <= ph.grading < 1.0:
            raise ValueError(f"phase {ph}: needs n_intervals >= 1, 0 <= tau_min < tau_max <= 1 "
                             "and 0 <= grading < 1")
        if ph.nodes is not None:
            u = np.asarray(ph.nodes, float)
            if len(u) != ph.n_intervals + 1 or u[0] != 0.0 or u[-1] != 1.0 or np.any(np.diff(u) <= 0.0):
                raise ValueError(f"phase {ph.label or ph}: nodes must be n_intervals + 1 increasing positions "
                                 "from 0 to 1")
    return phases


def run_ipopt(solver, args: dict):
    """One IPOPT call under the Ctrl-C flag: (result or None, status, success, iterations, wall s).

    A Ctrl-C during the solve raises KeyboardInterrupt after IPOPT has returned. IPOPT's own
    failures, evaluation errors included (a NaN at the start point is Invalid_Number_Detected),
    come back as its return status; a RuntimeError from CasADi is a malformed call (shapes,
    options), a programming error, and propagates."""
    t0 = time.perf_counter()
    try:
        with _sigint_sets_flag():
            res = solver(**args)
    except RuntimeError as e:
        if _StopFlag.requested:      # however CasADi reports the stop, it is the user's Ctrl-C
            _StopFlag.requested = False
            raise KeyboardInterrupt("interrupted inside an IPOPT solve") from e
        raise
    stats = solver.stats()
    status = str(stats.get("return_status", "unknown"))
    ok = bool(stats.get("success", False)) and status in SUCCESS_STATUSES
    iters = int(stats.get("iter_count", -1))
    if _StopFlag.requested or status == USER_STOP_STATUS:
        _StopFlag.requested = False
        raise KeyboardInterrupt("interrupted inside an IPOPT solve")
    return res, status, ok, iters, time.perf_counter() - t0


class PhaseMeshNLP:
    """What every Hermite-Simpson NLP of the planner shares: the phase mesh and its layout, the
    defects of any state list, the phase links, the model envelope and the IPOPT set-up.

    Layout of x: [state_1 (P), ..., state_m (P), n (K), tau (K), z (N, if > 1 phase), extra];
    P = sum(2 N_p + 1) points, K = sum(N_p + 1) nodes, z the share of R_f of each interval's
    phase. A subclass sets `n_states` and builds its graph in `_build` from these pieces.
    """
    n_states = 2

    def _layout(self, x, Rf, z, midpoint_controls=None):
        """Per phase: node controls -> its points (n, tau), interval lengths dR [m], and the
        point indices of each interval (`interval_start`, `phase_points`, `phase_nodes`).

        `midpoint_controls` (n, tau: one variable per interval each): the midpoint controls are
        these variables, which the caller constrains to the mean of their nodes, instead of that
        mean as an expression. The same NLP; but each point's dynamics then read that point's
        variables only, so the Hessian of the Lagrangian colours with fewer directions."""
        P, K = self.P, self.K
        o = self.n_states * P
        un, ut = x[o:o + K], x[o + K:o + 2 * K]
        n_parts, t_parts, dR_parts, k_idx = [], [], [], []
        po = ko = 0
        self.phase_points, self.phase_nodes = [], []
        for ph in self.phases:
            Ni = ph.n_intervals
            j0 = len(k_idx)
            if midpoint_controls is None:
                n_parts.append(_linear_interp(un[ko:ko + Ni + 1]))
                t_parts.append(_linear_interp(ut[ko:ko + Ni + 1]))
            else:
                n_parts.append(_interleave(un[ko:ko + Ni + 1], midpoint_controls[0][j0:j0 + Ni]))
                t_parts.append(_interleave(ut[ko:ko + Ni + 1], midpoint_controls[1][j0:j0 + Ni]))
            wts = ca.DM(ph.interval_weights())
            dR_parts.append(Rf * z[j0:j0 + Ni] * wts if z is not None else Rf * wts)
            k_idx.extend(range(po, po + 2 * Ni, 2))
            self.phase_points.append(slice(po, po + 2 * Ni + 1))
            self.phase_nodes.append(slice(ko, ko + Ni + 1))
            po += 2 * Ni + 1
            ko += Ni + 1
        self.interval_start = np.array(k_idx, int)
        self.first_interval = np.cumsum([0] + [ph.n_intervals for ph in self.phases[:-1]])
        return ca.vertcat(*n_parts), ca.vertcat(*t_parts), ca.vertcat(*dR_parts)

    def _interval_nodes(self) -> tuple[list[int], list[int]]:
        """The node indices (into the K nodes) at the left and right end of every interval."""
        left = [k for sl in self.phase_nodes for k in range(sl.start, sl.stop - 1)]
        return left, [k + 1 for k in left]

    def _midpoint_rows(self, eq, node_n, node_tau, mid_n, mid_tau) -> None:
        """The midpoint control variables are the means of their nodes (linear rows)."""
        left, right = self._interval_nodes()
        eq(ca.vertcat(mid_n - 0.5 * (node_n[left] + node_n[right]), mid_tau - 0.5 * (node_tau[left] + node_tau[right])))

    def _midpoints_of(self, un: np.ndarray, ut: np.ndarray) -> list[np.ndarray]:
        """[n, tau] at the interval midpoints for node controls un, ut: their nodes' means (the
        midpoint rows hold at a guess)."""
        left, right = self._interval_nodes()
        return [0.5 * (un[left] + un[right]), 0.5 * (ut[left] + ut[right])]

    def _midpoint_bounds(self) -> tuple[list, list]:
        """(lo, hi) of the midpoint controls n, tau: none. Their rows hold them to their nodes'
        mean, which the node bounds keep in range (the tables clamp tau between iterates); bounds
        on them would make IPOPT push every bang-bang midpoint off its limit at a warm start
        (F4N's averaging waves then took 100-300 iterations instead of 10)."""
        free = np.full(self.N, np.inf)
        return [-free, -free], [free, free]

    def _defects(self, eq, dR, rows) -> None:
        """Separated Hermite-Simpson defects of each (state, its rate over range, scale) in `rows`:
        the Simpson rows, then the midpoint rows, state by state (the multipliers' order)."""
        k = list(self.interval_start)
        mid = [i + 1 for i in k]
        k1 = [i + 2 for i in k]
        for state, f, scale in rows:
            eq((state[k1] - state[k] - dR / 6.0 * (f[k] + 4.0 * f[mid] + f[k1])) / scale)
            eq((state[mid] - 0.5 * (state[k] + state[k1]) - dR / 8.0 * (f[k] - f[k1])) / scale)

    def _simpson(self, dR):
        """f on the points -> its Simpson integral over the range (the same points as the defects)."""
        k = list(self.interval_start)
        mid = [i + 1 for i in k]
        k1 = [i + 2 for i in k]
        return lambda f: ca.sum1(dR / 6.0 * (f[k] + 4.0 * f[mid] + f[k1]))

    def _phase_links(self, eq, states, z) -> None:
        """States continuous across phase boundaries; z equal within a phase; shares sum to 1."""
        ends = [sl.stop - 1 for sl in self.phase_points[:-1]]
        starts = [sl.start for sl in self.phase_points[1:]]
        eq(ca.vertcat(*(s[ends] - s[starts] for s in states)))
        first = list(self.first_interval)
        chain = [i for i in range(self.N - 1) if i + 1 not in first]
        eq(z[chain] - z[[i + 1 for i in chain]])
        eq(ca.sum1(z[first]) - 1.0)

    def _envelope(self, pm, g, lbg, ubg) -> None:
        """Path constraints: Mach inside the tables, the lift coefficient inside the polar and
        below CL_max (the dynamics read the tables clamped; these make the clamps inactive)."""
        model, P = self.model, self.P
        mlo, mhi = model.plan_mach_range
        cllo, clhi = model.cl_range
        g.append(pm.mach)
        lbg.extend([mlo] * P)
        ubg.extend([mhi] * P)
        cl = pm.nominal_lift_coefficient
        clmax = ca.reshape(model.cl_max(pm.query_mach.T), P, 1)     # as a row: see PointMass._rows
        g.append(cl - ca.fmin(clmax, clhi))
        lbg.extend([-np.inf] * P)
        ubg.extend([0.0] * P)
        g.append(cl)
        lbg.extend([cllo] * P)
        ubg.extend([np.inf] * P)

    def _make_solver(self, name: str, x, p, f_obj, g: list, extra_opts: dict) -> None:
        """The IPOPT solver of the NLP, with the Ctrl-C iteration check."""
        nlp = {"x": x, "p": p, "f": f_obj, "g": ca.vertcat(*g)}
        # the build calls back into Python (the iteration check's sparsities), where CasADi would
        # swallow a KeyboardInterrupt: a Ctrl-C during the build sets the flag and is raised after it
        with _sigint_sets_flag():
            self._stop_check = _IterationCheck()
            opts = {"ipopt": {**IPOPT_OPTIONS, **extra_opts}, "print_time": False, "error_on_fail": False,
                    "iteration_callback": self._stop_check}
            self.solver = ca.nlpsol(name, "ipopt", nlp, opts)
        if _StopFlag.requested:
            _StopFlag.requested = False
            raise KeyboardInterrupt("interrupted while building an NLP")

    def control_bounds(self):
        """(lo, hi) of the node controls: n in LOAD_FACTOR_RANGE, tau per phase."""
        K = self.K
        tlo, thi = np.zeros(K), np.ones(K)
        for ph, sl in zip(self.phases, self.phase_nodes, strict=True):
            tlo[sl], thi[sl] = ph.tau_range
        return ([np.full(K, LOAD_FACTOR_RANGE[0]), tlo], [np.full(K, LOAD_FACTOR_RANGE[1]), thi])

    def point_shares(self, shares) -> np.ndarray:
        """Normalised range s = R / R_f of every point, for given phase shares."""
        edges = np.concatenate([[0.0], np.cumsum(shares)])
        edges /= edges[-1]
        return np.concatenate([edges[i] + (edges[i + 1] - edges[i]) * ph.local_points()
                               for i, ph in enumerate(self.phases)])

    def _z(self, shares) -> np.ndarray:
        return np.repeat(np.asarray(shares, float), [ph.n_intervals for ph in self.phases])


    def _guess_columns(self, sol) -> tuple:
        """The state columns of x (scaled, on the points) and the controls n, tau of `sol`."""
        return (sol.altitude_m / H_SCALE, sol.gamma_rad, sol.load_factor, sol.thrust_fraction)

    def _guess_tail(self, sol) -> list:
        """Entries of x after the controls and shares (none here)."""
        return []

    def guess_from(self, sol, shares=None) -> np.ndarray:
        """x for this mesh from any solution or guess (its arrays on the normalised range).

        Phase shares: `shares` if given, else the source's if it has as many phases, else equal.
        A source with the same number of phases is sampled phase by phase (its switches land on
        this mesh's phase boundaries); any other is sampled on the whole range.
        """
        Np = len(self.phases)
        src_sh = None if sol.phase_shares is None else np.asarray(sol.phase_shares, float)
        same = src_sh is not None and len(src_sh) == Np
        if shares is None:
            shares = src_sh if same else np.full(Np, 1.0 / Np)
        shares = np.asarray(shares, float) / np.sum(shares)
        s_src = np.asarray(sol.range_m, float) / sol.final_range_m
        cols = self._guess_columns(sol)
        ns = len(cols) - 2                      # state columns (on the points), then n and tau (nodes)
        if same and Np > 1:
            src_pts = _phase_slices(sol.phase_intervals)
            e_src = np.concatenate([[0.0], np.cumsum(src_sh)])
            parts = [[] for _ in cols]
            for i, ph in enumerate(self.phases):
                sl = src_pts[i]
                u_src = (s_src[sl] - e_src[i]) / max(e_src[i + 1] - e_src[i], 1e-12)
                u_pts = ph.local_points()
                u_nodes = u_pts[::2]
                for j, c in enumerate(cols):
                    parts[j].append(np.interp(u_pts if j < ns else u_nodes, u_src, c[sl]))
            out = [np.concatenate(c) for c in parts]
        else:
            s = self.point_shares(shares)
            nodes = np.concatenate([s[sl][::2] for sl in self.phase_points])
            out = [np.interp(s if j < ns else nodes, s_src, c) for j, c in enumerate(cols)]
        x = out + ([self._z(shares)] if Np > 1 else []) + self._guess_tail(sol)
        return np.concatenate(x)


class FrozenEnergyOCP(PhaseMeshNLP):
    """The parametric NLP for one mesh (one or more phases), built once (MX: the model's B-splines need MX)."""

    def __init__(self, model, n_intervals: int | None = None, boundary: str = "endpoints",
                 objective: str = "total", ipopt_options: dict | None = None,
                 phases: tuple[Phase, ...] | None = None):
        if boundary not in BOUNDARY_MODES:
            raise ValueError(f"boundary {boundary!r} unknown; allowed: {', '.join(BOUNDARY_MODES)}")
        if objective not in OBJECTIVES:
            raise ValueError(f"objective {objective!r} unknown; allowed: {', '.join(OBJECTIVES)}")
        phases = checked_phases(phases, n_intervals)
        self.model, self.boundary, self.objective, self.phases = model, boundary, objective, phases
        self.N = sum(ph.n_intervals for ph in phases)
        t0 = time.perf_counter()
        self._build(ipopt_options or {})
        self.build_time_s = time.perf_counter() - t0

    # layout of x: [h_km (P), gamma (P), n (K), tau (K), z (N, if > 1 phase), n_mid (N), tau_mid (N),
    # s (P, where the engines have an idle fuel floor: `_floor_epigraph`)];
    # P = sum(2 N_p + 1) points, K = sum(N_p + 1) nodes, z the share of R_f of each interval's
    # phase, n_mid and tau_mid the midpoint controls, held to the mean of their nodes by linear
    # rows: the same NLP as the mean written in, but each point's dynamics then read that
    # point's variables only and the Hessian colours with 4 directions instead of 8 (-30 % per
    # Hessian, -35 % per Jacobian at N = 80; `PhaseMeshNLP._layout`). Constraints:
    # [h Simpson (N), h midpoint (N), gamma Simpson (N), gamma midpoint (N), balance, boundary,
    # phase links, z equal within each phase, shares sum to 1, path, midpoint controls, and
    # s >= rising fuel - floor where there is a floor].
    # z is one variable per interval, chained, rather than one per phase: a phase share that
    # entered every defect of its phase would be a dense Jacobian column beside the dense balance
    # row, and CasADi's colouring then needs a sweep per variable (2 s per Jacobian at N = 464).
    def _build(self, extra_opts):
        model, phases = self.model, self.phases
        Np = len(phases)
        self.P = P = sum(2 * ph.n_intervals + 1 for ph in phases)
        self.K = K = sum(ph.n_intervals + 1 for ph in phases)
        N = self.N
        nz = N if Np > 1 else 0
        floor = model.fuel_floor_N_per_s
        self.n_plain = 2 * P + 2 * K + nz + 2 * N
        self.n_slack = P if floor is not None else 0
        x = ca.MX.sym("x", self.n_plain + self.n_slack)
        p = ca.MX.sym("p", 6)          # E, R_f, h0, hf, theta, Delta E
        E, Rf, h0, hf, theta, dE = (p[i] for i in range(6))
        hk, gam = x[:P], x[P:2 * P]
        z = x[2 * P + 2 * K:2 * P + 2 * K + nz] if Np > 1 else None
        o = 2 * P + 2 * K + nz
        mid_n, mid_tau = x[o:o + N], x[o + N:o + 2 * N]
        n, tau, dR = self._layout(x, Rf, z, (mid_n, mid_tau))
        pm = FrozenEnergyPointMass(model.without_fuel_floor, E, hk * H_SCALE, gam, n, tau, theta,
                                   clamp_to_tables=True)
        simpson = self._simpson(dR)
        g, lbg, ubg = [], [], []
        eq = equality_appender(g, lbg, ubg)
        self._defects(eq, dR, ((pm.altitude_m, pm.altitude_rate, H_SCALE), (gam, pm.gamma_rate_rad_per_m, 1.0)))
        eq((simpson(pm.energy_rate_m_per_m) - dE) / _BAL_SCALE)
        self._i_bal = sum(e.numel() for e in g) - 1
        h = pm.altitude_m
        if self.boundary == "endpoints":
            eq(ca.vertcat((h[0] - h0) / H_SCALE, (h[-1] - hf) / H_SCALE, gam[0], gam[-1]))
        else:
            eq(ca.vertcat((h[-1] - h[0]) / H_SCALE, gam[0], gam[-1]))
        if Np > 1:
            self._phase_links(eq, (hk, gam), z)
        self._envelope(pm, g, lbg, ubg)
        self._midpoint_rows(eq, x[2 * P:2 * P + K], x[2 * P + K:2 * P + 2 * K], mid_n, mid_tau)
        cost_per_m, fuel_per_m = pm.cost_N_per_m, pm.fuel_N_per_m
        if floor is not None:
            cost_per_m, fuel_per_m = self._floor_epigraph(pm, x, p, floor, g, lbg, ubg)

        J = simpson(cost_per_m)
        self._objective_scale = (lambda Rf_: 1.0 / _COST_SCALE) if self.objective == "total" else (
            lambda Rf_: AVERAGE_SCALE / Rf_)
        f_obj = J / _COST_SCALE if self.objective == "total" else J / Rf * AVERAGE_SCALE
        self._make_solver("frozen_energy", x, p, f_obj, g, extra_opts)
        self.lbg, self.ubg = np.array(lbg), np.array(ubg)
        self._outputs = ca.Function("outputs", [x, p], [
            J, simpson(fuel_per_m), simpson(pm.time_s_per_m), simpson(pm.energy_rate_m_per_m),
            simpson(pm.abs_excess_per_weight(smooth=True)), pm.mach, n, tau])

    def _floor_epigraph(self, pm, x, p, floor: float, g: list, lbg: list, ubg: list):
        """The idle fuel floor as an epigraph (docs/design.md §4): the fuel flow is floor + s, one
        slack s >= 0 per point (its bounds) with s >= rising - floor (these rows, scaled by the
        floor). The cost rises with the fuel flow, so at the optimum s = max(rising - floor, 0):
        the exact max(rising, floor), where the model's smooth maximum is a corner of curvature
        1 / width that the averaging NLPs crawl through. (cost, fuel) per metre [N/m]; `pm` reads
        the rising part alone (`AircraftModel.without_fuel_floor`)."""
        s = x[self.n_plain:]
        excess = pm.fuel_flow_N_per_s - floor
        g.append((s - excess) / floor)
        lbg.extend([0.0] * self.P)
        ubg.extend([np.inf] * self.P)
        self._floor_excess = ca.Function("floor_excess", [x, p], [excess])
        fuel_per_m = (floor + s) * pm.time_s_per_m
        return fuel_per_m + pm.theta_N_per_s * pm.time_s_per_m, fuel_per_m

    def _with_slack(self, x0: np.ndarray, p: np.ndarray) -> np.ndarray:
        """x0 without the floor's slacks -> with them, each max(rising - floor, 0) at x0."""
        padded = np.concatenate([x0, np.zeros(self.n_slack)])
        return np.concatenate([x0, np.maximum(np.asarray(self._floor_excess(padded, p)).ravel(), 0.0)])

    def bounds(self, energy_m: float):
        """(lbx, ubx) at energy E [m]: h in the tables and MIN_KINETIC_HEIGHT_M below E (in km
        inside x), |gamma| <= GAMMA_MAX_RAD, n in LOAD_FACTOR_RANGE, tau per phase, shares."""
        m, P = self.model, self.P
        hlo, hhi = m.altitude_range_m
        hhi = min(hhi, energy_m - MIN_KINETIC_HEIGHT_M)
        clo, chi = self.control_bounds()
        lo = [np.full(P, hlo / H_SCALE), np.full(P, -GAMMA_MAX_RAD)] + clo
        hi = [np.full(P, hhi / H_SCALE), np.full(P, GAMMA_MAX_RAD)] + chi
        if len(self.phases) > 1:
            lo.append(np.full(self.N, MIN_PHASE_SHARE))
            hi.append(np.ones(self.N))
        mlo, mhi = self._midpoint_bounds()
        slack = ([np.zeros(self.n_slack)], [np.full(self.n_slack, np.inf)])
        return np.concatenate(lo + mlo + slack[0]), np.concatenate(hi + mhi + slack[1])

    def _with_midpoints(self, x: np.ndarray) -> np.ndarray:
        """x without the midpoint controls -> x with them (their nodes' means)."""
        P, K = self.P, self.K
        return np.concatenate([x, *self._midpoints_of(x[2 * P:2 * P + K], x[2 * P + K:2 * P + 2 * K])])

    def guess_from(self, sol, shares=None) -> np.ndarray:
        """x for this mesh from any solution or guess (`PhaseMeshNLP.guess_from`), the midpoint
        controls the means of their nodes."""
        return self._with_midpoints(super().guess_from(sol, shares))

    def initial_guess(self, h0: float, hf: float, final_range_m: float, tau0=1.0, tauf=0.0) -> np.ndarray:
        """Smooth (quintic smoothstep) altitude change, its gamma and n, tau switching at mid-range
        (several phases: equal shares, tau in the middle of each phase's range)."""
        shares = np.full(len(self.phases), 1.0 / len(self.phases))
        s = self.point_shares(shares)
        w = 10 * s**3 - 15 * s**4 + 6 * s**5
        dw = (30 * s**2 - 60 * s**3 + 30 * s**4) / final_range_m
        h = h0 + (hf - h0) * w
        gam = np.arctan((hf - h0) * dw)
        if self.boundary == "periodic":
            gam = 0.0 * gam
        if len(self.phases) == 1:
            sk = np.linspace(0.0, 1.0, self.K)
            tau = np.where(sk < 0.5, tau0, tauf).astype(float)
            return self._with_midpoints(np.concatenate([h / H_SCALE, gam, np.ones(self.K), tau]))
        tau = np.concatenate([np.full(ph.n_intervals + 1, 0.5 * sum(ph.tau_range)) for ph in self.phases])
        return self._with_midpoints(np.concatenate([h / H_SCALE, gam, np.ones(self.K), tau, self._z(shares)]))

    def solve(self, energy_m, final_range_m, h0_m, hf_m, theta_N_per_s, x0=None, energy_change_m=0.0,
              lam_x0=None, lam_g0=None) -> CollocationSolution:
        """One IPOPT solve at E [m], R_f [m], end altitudes [m], theta [N/s] and energy change
        [m], from x0 (default: `initial_guess`); every status is kept, a failure gives NaN cost."""
        p = np.array([energy_m, final_range_m, h0_m, hf_m, theta_N_per_s, energy_change_m], float)
        lbx, ubx = self.bounds(energy_m)
        if x0 is None:
            x0 = self.initial_guess(h0_m, hf_m, final_range_m)
        x0 = np.asarray(x0, float)
        if self.n_slack and x0.size == self.n_plain:
            x0 = self._with_slack(x0, p)
        x0 = np.clip(x0, lbx, ubx)
        args = dict(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=self.lbg, ubg=self.ubg)
        if lam_x0 is not None and lam_g0 is not None:
            args.update(lam_x0=lam_x0, lam_g0=lam_g0)
        res, status, ok, iters, dt = run_ipopt(self.solver, args)
        nan = float("nan")
        Np = len(self.phases)
        base = dict(boundary=self.boundary, energy_m=float(energy_m), final_range_m=float(final_range_m),
                    theta_N_per_s=float(theta_N_per_s), h_start_m=float(h0_m), h_end_m=float(hf_m),
                    n_intervals=self.N, iterations=iters, solve_time_s=dt, status=status,
                    phase_labels=tuple(ph.label for ph in self.phases),
                    phase_intervals=tuple(ph.n_intervals for ph in self.phases))
        if res is None:
            return CollocationSolution(converged=False, cost_N=nan, fuel_N=nan, time_s=nan,
                                       energy_balance_m=nan, abs_excess_integral_m=nan,
                                       energy_multiplier=nan, **base)
        xs = np.asarray(res["x"]).ravel()
        J, fuel, tim, bal, absx, M, n_all, tau_all = (np.asarray(v).ravel() for v in self._outputs(xs, p))
        P, N = self.P, self.N
        lam_g = np.asarray(res["lam_g"]).ravel()
        shares = xs[2 * P + 2 * self.K:2 * P + 2 * self.K + N][self.first_interval] if Np > 1 else np.ones(1)
        # costates of the total-cost problem: the Lagrangian is s_f * cost + nu^T g, and a Simpson
        # defect (divided by the state scale s_x) is -integral (f - x') over its interval, so
        # lambda_x = -nu / (s_f s_x) and the balance multiplier mu = nu_bal / (s_f s_bal)
        sf = self._objective_scale(final_range_m)
        sol = CollocationSolution(
            converged=ok, cost_N=float(J[0]) if ok else nan, fuel_N=float(fuel[0]) if ok else nan,
            time_s=float(tim[0]) if ok else nan, energy_balance_m=float(bal[0]),
            abs_excess_integral_m=float(absx[0]), energy_multiplier=float(lam_g[self._i_bal]),
            range_m=self.point_shares(shares) * final_range_m, altitude_m=xs[:P] * H_SCALE,
            gamma_rad=xs[P:2 * P], load_factor=n_all, thrust_fraction=tau_all, mach=M, x_raw=xs,
            interval_start=self.interval_start.copy(), phase_shares=np.asarray(shares, float).copy(),
            lambda_h=-lam_g[0:N] / (sf * H_SCALE), lambda_gamma=-lam_g[2 * N:3 * N] / sf,
            mu_balance=float(lam_g[self._i_bal] / (sf * _BAL_SCALE)), **base)
        if self.boundary == "periodic":
            sol.h_start_m = sol.h_end_m = float(sol.altitude_m[0])
        return sol


def equality_appender(g: list, lbg: list, ubg: list):
    """eq(expr): append expr to the constraints g with both bounds 0."""
    def eq(expr):
        g.append(expr)
        lbg.extend([0.0] * expr.numel())
        ubg.extend([0.0] * expr.numel())
    return eq


def _phase_slices(phase_intervals) -> list[slice]:
    out, po = [], 0
    for n in phase_intervals:
        out.append(slice(po, po + 2 * n + 1))
        po += 2 * n + 1
    return out


def _linear_interp(u):
    """Node values (N+1) -> nodes and midpoints interleaved (2N+1), midpoint = mean of its nodes."""
    mid = 0.5 * (u[:-1] + u[1:])
    pairs = ca.reshape(ca.horzcat(u[:-1], mid).T, -1, 1)
    return ca.vertcat(pairs, u[-1])


def _interleave(nodes, mids):
    """Node values (N+1) and midpoint values (N) -> nodes and midpoints interleaved (2N+1)."""
    pairs = ca.reshape(ca.horzcat(nodes[:-1], mids).T, -1, 1)
    return ca.vertcat(pairs, nodes[-1])


class CollocationSolver:
    """Cache of parametric NLPs by mesh (phases); the mesh grows with the final range."""

    def __init__(self, model, boundary: str = "endpoints", objective: str = "total",
                 mesh_step_m: float = MESH_STEP_M, ipopt_options: dict | None = None):
        self.model, self.boundary, self.objective = model, boundary, objective
        self.mesh_step_m = mesh_step_m
        self.ipopt_options = ipopt_options or {}
        self._ocps: dict[tuple, FrozenEnergyOCP] = {}
        self.log: list[dict] = []        # every solve's summary, in order

    def ocp(self, n_intervals: int | None = None, phases: tuple[Phase, ...] | None = None) -> FrozenEnergyOCP:
        """The cached NLP for a mesh (built on first use)."""
        phases = tuple(phases) if phases is not None else (Phase(int(n_intervals)),)
        if phases not in self._ocps:
            self._ocps[phases] = FrozenEnergyOCP(self.model, boundary=self.boundary, objective=self.objective,
                                                 ipopt_options=self.ipopt_options, phases=phases)
        return self._ocps[phases]

    @property
    def build_time_s(self) -> float:
        """Wall time spent building NLPs so far [s]."""
        return sum(o.build_time_s for o in self._ocps.values())

    def solve(self, energy_m, final_range_m, h0_m, hf_m, theta_N_per_s, guess: CollocationSolution | None = None,
              n_intervals: int | None = None, energy_change_m: float = 0.0,
              phases: tuple[Phase, ...] | None = None, phase_shares=None) -> CollocationSolution:
        """One solve; `phases` (with `phase_shares` for the guess) for a multi-phase mesh, else
        `n_intervals` (default from the range) uniform intervals."""
        if phases is None:
            phases = (Phase(n_intervals or intervals_for_range(final_range_m, self.mesh_step_m)),)
        ocp = self.ocp(phases=phases)
        x0 = None
        if guess is not None and guess.altitude_m is not None and np.all(np.isfinite(guess.altitude_m)):
            x0 = ocp.guess_from(guess, phase_shares)
        sol = ocp.solve(energy_m, final_range_m, h0_m, hf_m, theta_N_per_s, x0=x0,
                        energy_change_m=energy_change_m)
        if not sol.converged and x0 is not None:
            # one retry from the default guess: a bad warm start must not decide feasibility
            retry = ocp.solve(energy_m, final_range_m, h0_m, hf_m, theta_N_per_s, x0=None,
                              energy_change_m=energy_change_m)
            retry.status = retry.status if retry.converged else f"{sol.status}; retry: {retry.status}"
            retry.iterations += max(sol.iterations, 0)
            retry.solve_time_s += sol.solve_time_s
            sol = retry
        self.log.append(sol.summary())
        return sol


# -- independent check ----------------------------------------------------------------------------
@dataclass
class Reintegration:
    """A collocation solution's controls flown through the frozen-energy ODE by solve_ivp.

    End state and its errors against the collocation [m, rad]; the integrals of the energy
    balance and of |excess| / W [m], and the total cost [N].
    """
    final_altitude_m: float
    final_gamma_rad: float
    altitude_error_m: float
    gamma_error_rad: float
    energy_balance_m: float
    abs_excess_integral_m: float
    cost_N: float

    @property
    def balance_ratio(self) -> float:
        """|energy balance| / integral of |excess| / W: how nearly the period balances energy."""
        return abs(self.energy_balance_m) / self.abs_excess_integral_m


def _frozen_energy_rhs(model, energy_m: float, theta_N_per_s: float) -> ca.Function:
    """(h, gamma, n, tau) -> (dh/dR, dgamma/dR, dE/dR, |excess|/W, cost per metre), the dynamics'
    frozen-energy form as one CasADi function: the same expressions as the numpy model (the
    tables are the same B-splines), ~30 times cheaper per call inside an ODE solver."""
    h, gam, n, tau = (ca.MX.sym(x) for x in ("h", "gamma", "n", "tau"))
    pm = FrozenEnergyPointMass(model, energy_m, h, gam, n, tau, theta_N_per_s)
    out = ca.vertcat(pm.altitude_rate, pm.gamma_rate_rad_per_m, pm.energy_rate_m_per_m,
                     pm.abs_excess_per_weight(), pm.cost_N_per_m)
    return ca.Function("frozen_energy_rhs", [h, gam, n, tau], [out])


def integrate_controls(rhs_of, y0: np.ndarray, sol, rtol: float, atol: float) -> np.ndarray:
    """The end state of y' = rhs_of(y, n, tau) (a CasADi DM or array) over a solution's range,
    with n and tau linear per interval as the transcription assumes, interval by interval with
    DOP853 (the controls have kinks at the nodes and may jump at phase boundaries)."""
    from scipy.integrate import solve_ivp

    y = np.asarray(y0, float)
    for i, k in enumerate(sol.interval_start):
        dR = float(sol.range_m[k + 2] - sol.range_m[k])
        if dR <= 0.0:
            continue
        nn = sol.load_factor[k:k + 3:2]
        tt = sol.thrust_fraction[k:k + 3:2]

        def rhs(r, z, nn=nn, tt=tt, dR=dR):
            t = r / dR
            return np.asarray(rhs_of(z, nn[0] + (nn[1] - nn[0]) * t, tt[0] + (tt[1] - tt[0]) * t)).ravel()

        out = solve_ivp(rhs, (0.0, dR), y, method="DOP853", rtol=rtol, atol=atol)
        if not out.success:
            raise SolverError(f"re-integration failed in interval {i}: {out.message}")
        y = out.y[:, -1]
    return y


def reintegrate(model, sol: CollocationSolution, rtol: float = 1e-9, atol: float = 1e-9) -> Reintegration:
    """Simulate the frozen-energy ODE (`planner.ocp.dynamics`) under the solution's controls.

    The controls are linear per interval, as the transcription assumes; the integration runs
    interval by interval with DOP853 (the controls have kinks at the nodes and may jump at phase
    boundaries), from the solved initial state, through `_frozen_energy_rhs` (the same tables as
    the numpy model, as one CasADi function) and the exact |excess|.
    The state carries h, gamma and the running integrals of the balance, |excess| / W and cost.
    """
    rhs_of = _frozen_energy_rhs(model, sol.energy_m, sol.theta_N_per_s)
    y0 = np.array([sol.altitude_m[0], sol.gamma_rad[0], 0.0, 0.0, 0.0])
    y = integrate_controls(lambda z, n, tau: rhs_of(z[0], z[1], n, tau), y0, sol, rtol, atol)
    return Reintegration(float(y[0]), float(y[1]), float(y[0] - sol.altitude_m[-1]), float(y[1] - sol.gamma_rad[-1]),
                         float(y[2]), float(y[3]), float(y[4]))
