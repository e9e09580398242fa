"""Averaging oscillations at frozen energy (docs/design.md §5.3; paper, "Averaging Oscillations").

At a fixed specific energy E the fast motion h, gamma (controls n, tau, range R independent) is
made periodic over a wavelength R_f:

    dh/dR = tan(gamma),  dgamma/dR = (g0 / V^2) (n / cos(gamma) - 1)
    minimise  J = (1/R_f) integral (F + theta) / (V cos gamma) dR
    subject to  integral excess / (W cos gamma) dR = 0,  h(R_f) = h(0),  gamma(R_f) = gamma(0) = 0

The transcription is `planner.ocp.collocation` (boundary "periodic", objective "average") and the
dynamics `planner.ocp.dynamics`; nothing here writes another one. This module adds what is specific
to the averaging oscillation:

- the phase mesh (`planner.ocp.switching`): thrust, coast, thrust (R = 0 in the thrust dwell, where
  gamma = 0 fixes the phase), the throttle bounded above / below the split between the hull's
  two vertices, free phase lengths, nodes graded toward the phase ends. The switches are then
  phase boundaries, not smeared over a mesh interval: on one uniform mesh H jumped there by
  4-18 % of its mean; here its spread is below 0.3 % (F4PM, E = 6 km, 5-500 km). Each solution
  is checked against the minimum principle for the throttle (`hamiltonian`); one that fails is
  re-solved on a refined structure or a finer mesh (`AveragingSolver.solve`);
- the sweep over wavelengths, from the shortest up, each solve warm-started from the previous
  solution rescaled to the new wavelength (h(s) kept on the normalised range s = R / R_f,
  tan(gamma) scaled by R_old / R_new, n - 1 by its square), the first from a smooth oscillation
  between the chattering altitudes h_c1 (thrust, low) and h_c0 (coast, high) with the hull's
  share of range at B; the mesh grows with the wavelength (`averaging_intervals`);
- the Hamiltonian of the paper's eq. (7), H = c + lambda_h tan(gamma) + lambda_gamma (g0/V^2)
  (n/cos(gamma) - 1) + mu excess/(W cos gamma), from the NLP multipliers (see `hamiltonian`), its
  mean and spread along the solution, and the free-wavelength condition H = J, with the
  consistency check H - J = R_f dJ/dR_f (the derivative taken across the sweep);
- the share of range near h_c0 and h_c1, the default energy (largest chattering gain at which the
  periodic problem is solvable), the JSON for `plan --json` and the flyable `Profile`.

Sweeping down from long wavelengths was tried (on the earlier uniform mesh) and is worse: it keeps
the long-wave dwell shape where it no longer pays and lands in poorer local minima (F4PM,
E = 6 km: 41.04 N/km at 240 km against 40.32 sweeping up).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from aircraft.fileio import finite_or_none
from aircraft.model import tables_sha256
from aircraft.units import G0_M_PER_S2
from planner.errors import InfeasibleError, SolverError
from planner.methods.hodograph import ChatteringPoint, chattering_curve, chattering_points
from planner.ocp import switching
from planner.ocp.collocation import CollocationSolution, CollocationSolver, reintegrate
from planner.ocp.dynamics import FrozenEnergyPointMass
from planner.profiles.profile import EndCondition, Prediction, Profile, Segment
from planner.tolerances import (
    AVERAGING_H_SPREAD_LIMIT_PCT,
    FREE_WAVELENGTH_TOL,
    TAU_CHECK_POINTS,
    TAU_VIOLATION_LIMIT_PCT,
)

DEFAULT_WAVELENGTHS_M = (5e3, 10e3, 20e3, 40e3, 80e3, 160e3, 320e3, 500e3)
NEAR_BAND_M = 100.0            # "near h_c0 / h_c1": within this altitude band
MESH_STEP_M = 700.0            # averaging mesh: about one interval per MESH_STEP_M ...
MIN_INTERVALS = 40             # ... but at least this many
MAX_INTERVALS = 800
MESH_ROUND = 20                # ... rounded up to a multiple of this
GUESS_TRANSITION_SHARE = 0.3   # chattering guess: climbs and dives over this share of R_f ...
GUESS_TRANSITION_MAX_M = 20e3  # ... but no longer than this
MAX_STRUCTURE_CHANGES = 3
PROFILE_STEP_M = 0.01          # a throttle switch in the flown table: a step over 1 cm
SUCCESS = ("Solve_Succeeded",)


def averaging_intervals(final_range_m: float, step_m: float = MESH_STEP_M) -> int:
    """Mesh size for a wavelength [m]: grows with it (multiple of MESH_ROUND, between MIN and MAX)."""
    n = int(math.ceil(final_range_m / step_m / MESH_ROUND) * MESH_ROUND)
    return int(min(max(n, MIN_INTERVALS), MAX_INTERVALS))


# -- results ----------------------------------------------------------------------------------
@dataclass
class HamiltonianEstimate:
    """H along one solution from the NLP multipliers, on the interval midpoints."""
    range_m: np.ndarray           # midpoints
    value_N_per_m: np.ndarray     # H at each midpoint
    lambda_h: np.ndarray          # costate of h (N/m per m), per interval
    lambda_gamma: np.ndarray      # costate of gamma (N/m per rad / (1/m)), per interval
    mu: float                     # multiplier of the energy balance (compare -> lambda_E of the hull)
    mean_N_per_m: float
    spread_pct: float             # (max - min) / |mean| * 100 over the midpoints
    std_pct: float
    # minimum principle for the throttle, at the same midpoints and costates:
    # min of H over tau above the split minus min below it: < 0 where thrust is optimal
    switching_N_per_m: np.ndarray = field(default_factory=lambda: np.array([]))
    tau_violation_pct: float = math.nan   # max of H(tau_sol) - min over tau in [0, 1] of H, % of |mean H|

    @classmethod
    def nan(cls) -> "HamiltonianEstimate":
        """The estimate of a failed solve: empty arrays and NaN numbers."""
        e = np.array([])
        return cls(e, e, e, e, math.nan, math.nan, math.nan, math.nan)


@dataclass
class WavelengthSolution:
    """One wavelength R_f [m] of the sweep: the average cost J [N/m], H, the dwell shares."""
    wavelength_m: float
    converged: bool
    status: str
    n_intervals: int
    iterations: int
    solve_time_s: float
    cost_N_per_m: float           # average cost J, NaN unless converged
    hamiltonian: HamiltonianEstimate
    share_near_h_c0: float
    share_near_h_c1: float
    altitude_min_m: float
    altitude_max_m: float
    mach_max: float
    solution: CollocationSolution | None = field(default=None, repr=False)
    dJ_dR_finite_difference: float = math.nan   # from the sweep, N/m per m
    attempts: list[str] = field(default_factory=list)     # every (mesh, switching structure) solved

    @property
    def structure(self) -> str | None:
        """The throttle phases of the solution, e.g. "thrust-coast-thrust" (None without one)."""
        return "-".join(self.solution.phase_labels) if self.solution is not None else None

    @property
    def minimum_principle_ok(self) -> bool:
        """The throttle minimises H within TAU_VIOLATION_LIMIT_PCT and H is flat within the spread limit."""
        return bool(self.converged and self.hamiltonian.tau_violation_pct <= TAU_VIOLATION_LIMIT_PCT
                    and self.hamiltonian.spread_pct <= AVERAGING_H_SPREAD_LIMIT_PCT)

    @property
    def cost_N_per_km(self) -> float:
        """Average cost J in N/km."""
        return self.cost_N_per_m * 1e3

    @property
    def hamiltonian_N_per_km(self) -> float:
        """Mean Hamiltonian H along the period in N/km (compare with J: H = J at a free wavelength)."""
        return self.hamiltonian.mean_N_per_m * 1e3

    @property
    def free_wavelength_gap(self) -> float:
        """(H - J) / J: zero where the free-wavelength condition H = J holds."""
        return (self.hamiltonian.mean_N_per_m - self.cost_N_per_m) / self.cost_N_per_m

    def to_json(self) -> dict:
        """Strict-JSON summary; every number of a failed solve is null."""
        ok = self.converged

        def f(v):  # a failed solve's numbers are not results
            return finite_or_none(v) if ok else None

        return {"wavelength_m": float(self.wavelength_m),
                "cost_N_per_km": f(self.cost_N_per_km),
                "hamiltonian_N_per_km": f(self.hamiltonian_N_per_km),
                "hamiltonian_spread_pct": f(self.hamiltonian.spread_pct),
                "tau_minimum_principle_violation_pct": f(self.hamiltonian.tau_violation_pct),
                "switch_ranges_m": [float(v) for v in self.solution.switch_ranges_m] if ok else None,
                "structure": self.structure,
                "minimum_principle_ok": self.minimum_principle_ok,
                "attempts": list(self.attempts),
                "free_wavelength_gap": f(self.free_wavelength_gap),
                "energy_multiplier_mu": f(self.hamiltonian.mu),
                "converged": bool(ok), "status": self.status,
                "share_near_h_c0": f(self.share_near_h_c0), "share_near_h_c1": f(self.share_near_h_c1),
                "altitude_min_m": f(self.altitude_min_m), "altitude_max_m": f(self.altitude_max_m),
                "n_intervals": int(self.n_intervals), "iterations": int(self.iterations),
                "solve_time_s": float(self.solve_time_s)}


@dataclass
class AveragingResult:
    """The sweep at one energy [m] and theta [N/s], with the chattering point it is judged by."""
    aircraft: str
    theta_N_per_s: float
    energy_m: float
    chattering: ChatteringPoint
    wavelengths: list[WavelengthSolution]
    energy_choice: str                      # how the energy was chosen
    notes: list[str] = field(default_factory=list)
    sweep_time_s: float = math.nan

    @property
    def chattering_cost_N_per_m(self) -> float:
        """c_ch(E) at the swept energy, N/m: the bound J approaches as R_f grows."""
        return self.chattering.cost_N_per_m

    @property
    def steady_cost_N_per_m(self) -> float:
        """c_ss(E) at the swept energy, N/m."""
        return self.chattering.steady_cost_N_per_m

    @property
    def h_c0_m(self) -> float:
        """Coast command altitude h_c0(E) of the hull (m): where long waves dwell at idle."""
        return self.chattering.coast.altitude_m

    @property
    def h_c1_m(self) -> float:
        """Thrust command altitude h_c1(E) of the hull (m): where long waves dwell at full thrust."""
        return self.chattering.thrust.altitude_m

    def converged(self) -> list[WavelengthSolution]:
        """The wavelengths whose solve converged, in sweep order."""
        return [w for w in self.wavelengths if w.converged]

    def best(self) -> WavelengthSolution | None:
        """The converged wavelength of least average cost, or None."""
        ok = self.converged()
        return min(ok, key=lambda w: w.cost_N_per_m) if ok else None

    def free_wavelength(self) -> dict:
        """Where H = J holds (|H - J| / J < FREE_WAVELENGTH_TOL), or that it does not in the sweep."""
        ok = self.converged()
        if not ok:
            return {"holds": False, "wavelength_m": None, "note": "no converged wavelength"}
        gaps = [(w.wavelength_m, w.free_wavelength_gap) for w in ok]
        j = [w.cost_N_per_m for w in ok]
        # H = J is the stationarity of J(R_f): it holds at an interior minimum of J with |H - J| small
        hits = [ok[i].wavelength_m for i in range(1, len(ok) - 1)
                if j[i] <= j[i - 1] and j[i] <= j[i + 1] and abs(gaps[i][1]) < FREE_WAVELENGTH_TOL]
        last_r, last_g = gaps[-1]
        if hits:
            return {"holds": True, "wavelength_m": float(hits[0]),
                    "note": f"J has an interior minimum at {hits[0] / 1e3:.0f} km with |H - J| / J < "
                            f"{FREE_WAVELENGTH_TOL:.1%}"}
        return {"holds": False, "wavelength_m": None,
                "note": (f"J falls with R_f over the whole sweep; (H - J)/J = {last_g:+.2%} at the longest "
                         f"({last_r / 1e3:.0f} km), toward 0 as R_f grows: H = J only at R_f -> infinity "
                         "(paper, figure 4)")}

    def to_json(self) -> dict:
        """The `averaging` section of the plan JSON (strict; costs in N/km)."""
        b = self.best()
        return {"energy_m": float(self.energy_m),
                "theta_N_per_s": float(self.theta_N_per_s),
                "aircraft": self.aircraft,
                "energy_choice": self.energy_choice,
                "wavelengths": [w.to_json() for w in self.wavelengths],
                "chattering_cost_N_per_km": finite_or_none(self.chattering_cost_N_per_m * 1e3),
                "steady_cost_N_per_km": finite_or_none(self.steady_cost_N_per_m * 1e3),
                "h_c0_m": finite_or_none(self.h_c0_m), "h_c1_m": finite_or_none(self.h_c1_m),
                "chattering_lambda_E": finite_or_none(self.chattering.lambda_E),
                "thrust_share": finite_or_none(self.chattering.thrust_share),
                "best_wavelength_m": None if b is None else float(b.wavelength_m),
                "best_cost_N_per_km": None if b is None else finite_or_none(b.cost_N_per_km),
                "gap_to_chattering_pct": None if b is None else finite_or_none(
                    (b.cost_N_per_m / self.chattering_cost_N_per_m - 1.0) * 100.0),
                "free_wavelength": self.free_wavelength(),
                "sweep_time_s": finite_or_none(self.sweep_time_s),
                "notes": list(self.notes)}


# -- guesses ----------------------------------------------------------------------------------
def _guess_solution(energy_m, theta, final_range_m, h, gam, n, tau, like: CollocationSolution | None = None
                    ) -> CollocationSolution:
    """Arrays wrapped as a CollocationSolution: what collocation's warm start takes. Without `like`
    they are on 2N+1 uniform points; with it, on `like`'s points (and phases)."""
    P = len(h)
    nan = math.nan
    extra = {} if like is None else dict(range_m=np.asarray(like.range_m) / like.final_range_m * final_range_m,
                                         interval_start=like.interval_start, phase_labels=like.phase_labels,
                                         phase_shares=like.phase_shares, phase_intervals=like.phase_intervals,
                                         n_intervals=like.n_intervals)
    base = dict(n_intervals=(P - 1) // 2, range_m=np.linspace(0.0, final_range_m, P))
    base.update(extra)
    return CollocationSolution(
        converged=False, status="guess", boundary="periodic", energy_m=float(energy_m),
        final_range_m=float(final_range_m), theta_N_per_s=float(theta), h_start_m=float(h[0]),
        h_end_m=float(h[-1]), iterations=0, solve_time_s=0.0, cost_N=nan,
        fuel_N=nan, time_s=nan, energy_balance_m=nan, abs_excess_integral_m=nan, energy_multiplier=nan,
        altitude_m=np.asarray(h, float),
        gamma_rad=np.asarray(gam, float), load_factor=np.asarray(n, float),
        thrust_fraction=np.clip(np.asarray(tau, float), 0.0, 1.0), mach=None, **base)


def chattering_guess(cp: ChatteringPoint, final_range_m: float, n_intervals: int,
                     theta_N_per_s: float = 0.0, transition_m: float | None = None) -> CollocationSolution:
    """A smooth oscillation between h_c1 (thrust, low) and h_c0 (coast, high).

    R = 0 is the middle of the thrust dwell, so gamma(0) = 0 comes naturally; the range at B is
    the hull's thrust share; quintic smoothstep transitions of `transition_m` (default
    min(0.3 R_f, 20 km)); gamma = atan(dh/dR) and n = cos(gamma) (1 + V^2/g0 dgamma/dR).
    """
    E, hA, hB = cp.energy_m, cp.coast.altitude_m, cp.thrust.altitude_m
    share = cp.thrust_share
    P = 2 * n_intervals + 1
    R = np.linspace(0.0, final_range_m, P)
    Lt = min(GUESS_TRANSITION_SHARE * final_range_m, GUESS_TRANSITION_MAX_M) if transition_m is None else transition_m
    LB = max(share * final_range_m - Lt, 0.0)
    LA = max((1.0 - share) * final_range_m - Lt, 0.0)
    scale = final_range_m / (LB + LA + 2 * Lt)
    LB, LA, Lt = LB * scale, LA * scale, Lt * scale
    t1, t3 = LB / 2, LB / 2 + Lt + LA

    def smooth(u):
        u = np.clip(u, 0.0, 1.0)
        return 10 * u**3 - 15 * u**4 + 6 * u**5

    w = smooth((R - t1) / Lt) - smooth((R - t3) / Lt)
    h = hB + (hA - hB) * w
    gam = np.arctan(np.gradient(h, R))
    gam[0] = gam[-1] = 0.0
    V2 = 2.0 * G0_M_PER_S2 * (E - h)
    n = np.cos(gam) * (1.0 + V2 / G0_M_PER_S2 * np.gradient(gam, R))
    tau = np.where(w < 0.5, cp.thrust.thrust_fraction, cp.coast.thrust_fraction)
    return _guess_solution(E, theta_N_per_s, final_range_m, h, gam, n, tau)


def cp_split(cp: ChatteringPoint) -> float:
    """The throttle split between the hull's thrust and coast vertices."""
    return switching.throttle_split(cp.thrust.thrust_fraction, cp.coast.thrust_fraction)


def rescaled_guess(sol: CollocationSolution, final_range_m: float) -> CollocationSolution:
    """A solution stretched to another wavelength: h(s) kept, tan(gamma) * k, n - 1 * k^2 (k = R_old / R_new)."""
    k = sol.final_range_m / final_range_m
    gam = np.arctan(np.tan(sol.gamma_rad) * k)
    n = 1.0 + (sol.load_factor - 1.0) * k * k
    return _guess_solution(sol.energy_m, sol.theta_N_per_s, final_range_m, sol.altitude_m, gam, n,
                           sol.thrust_fraction, like=sol)


# -- Hamiltonian from the multipliers ------------------------------------------------------------
def _pointwise(model, sol: CollocationSolution, tau=None):
    """On all points of a solution (numpy model), at its throttle or at `tau` (a number or an array
    on the points): the cost c [N/m], dh/dR = tan(gamma) [m/m], dgamma/dR [rad/m] and the energy
    rate r = dE/dR [m/m] of the frozen-energy dynamics."""
    tau = sol.thrust_fraction if tau is None else np.broadcast_to(np.asarray(tau, float), sol.altitude_m.shape)
    pm = FrozenEnergyPointMass(model, sol.energy_m, sol.altitude_m, sol.gamma_rad, sol.load_factor, tau,
                               sol.theta_N_per_s)
    return pm.cost_N_per_m, pm.altitude_rate, pm.gamma_rate_rad_per_m, pm.energy_rate_m_per_m


def hamiltonian(model, sol: CollocationSolution, split: float | None = None) -> HamiltonianEstimate:
    """H of the paper's eq. (7) along a converged periodic solution, from the NLP's multipliers.

    planner.ocp.collocation gives the costates of the total-cost problem (constant per interval to
    the order of Hermite-Simpson) and the balance multiplier mu, so H is evaluated at the interval
    midpoints (states there and the mean of the node controls). It is the Hamiltonian of the
    total-cost problem, so the free-wavelength condition reads H = J (paper).

    The same costates check the throttle against the minimum principle: at each midpoint H is
    evaluated over a grid of tau in [0, 1] (n and the states held), giving how far the solved tau
    is from minimising H, and the switching function (least H above the split minus least H
    below it), which must be < 0 on the thrust phases, > 0 on the coast and cross 0 at the
    phase boundaries if the thrust-coast-thrust structure the mesh imposes is the optimal one.
    """
    if not sol.converged or sol.lambda_h is None:
        return HamiltonianEstimate.nan()
    mid = np.asarray(sol.interval_start) + 1
    c, th, fg, r = _pointwise(model, sol)
    Hm = c[mid] + sol.lambda_h * th[mid] + sol.lambda_gamma * fg[mid] + sol.mu_balance * r[mid]
    mean = float(np.mean(Hm))
    spread = float((np.max(Hm) - np.min(Hm)) / abs(mean) * 100.0)

    # only c and mu r depend on tau (n, the states and the costates held)
    def h_tau(t):
        ct, _, _, rt = _pointwise(model, sol, t)
        return ct[mid] + sol.mu_balance * rt[mid]

    h_sol = c[mid] + sol.mu_balance * r[mid]
    grid = np.linspace(0.0, 1.0, TAU_CHECK_POINTS)
    h_grid = np.array([h_tau(t) for t in grid])
    h_min = np.min(np.vstack([h_grid, h_sol]), axis=0)
    split = 0.5 if split is None else split
    switching = np.min(h_grid[grid > split], axis=0) - np.min(h_grid[grid <= split], axis=0)
    return HamiltonianEstimate(sol.range_m[mid], Hm, sol.lambda_h, sol.lambda_gamma, float(sol.mu_balance),
                               mean, spread, float(np.std(Hm) / abs(mean) * 100.0),
                               switching_N_per_m=switching,
                               tau_violation_pct=float(np.max(h_sol - h_min) / abs(mean) * 100.0))


def share_near(sol: CollocationSolution, altitude_m: float, band_m: float = NEAR_BAND_M) -> float:
    """Share of the range with |h - altitude| <= band (h piecewise linear between the points, fine grid)."""
    s = np.linspace(0.0, sol.final_range_m, 20 * len(sol.altitude_m))
    h = np.interp(s, sol.range_m, sol.altitude_m)
    return float(np.mean(np.abs(h - altitude_m) <= band_m))


# -- the sweep --------------------------------------------------------------------------------
class AveragingSolver:
    """One collocation solver (periodic, average cost) reused over energies and wavelengths."""

    def __init__(self, model, ipopt_options: dict | None = None, mesh_step_m: float = MESH_STEP_M):
        self.model = model
        self.mesh_step_m = mesh_step_m
        self.collocation = CollocationSolver(model, boundary="periodic", objective="average",
                                             ipopt_options=ipopt_options)

    def solve(self, cp: ChatteringPoint, final_range_m: float, theta_N_per_s: float,
              guess: CollocationSolution | None, n_intervals: int | None = None) -> WavelengthSolution:
        """One wavelength on a phase mesh (`planner.ocp.switching`), warm-started from `guess`
        (rescaled) or from the chattering guess (thrust-coast-thrust).

        A converged solution is accepted when its throttle passes the minimum-principle check
        (`hamiltonian`). If it does not, the switching structure is refined from the switching
        function and solved again; if no refinement is indicated (a spurious KKT point: throttle
        spikes pinned at the split that the switching function does not support, seen on F4N's
        5-10 km waves), the mesh is doubled from the chattering guess. Every attempt is listed in
        `attempts`; the accepted one, or else the least-violating, is returned.
        """
        N0 = n_intervals or averaging_intervals(final_range_m, self.mesh_step_m)
        split = cp_split(cp)
        start = rescaled_guess(guess, final_range_m) if guess is not None else chattering_guess(
            cp, final_range_m, N0, theta_N_per_s)
        plans = [(N0, start), (2 * N0, chattering_guess(cp, final_range_m, 2 * N0, theta_N_per_s))]
        attempts, iters, t_solve, results = [], 0, 0.0, []
        for N, g in plans:
            structure = switching.from_guess(g, split)
            for _ in range(MAX_STRUCTURE_CHANGES + 1):
                h0 = float(g.altitude_m[0])
                sol = self.collocation.solve(cp.energy_m, final_range_m, h0, h0, theta_N_per_s, guess=g,
                                             phases=switching.phases(structure, N, split),
                                             phase_shares=structure.shares)
                iters += max(sol.iterations, 0)
                t_solve += sol.solve_time_s
                w = self._evaluate(cp, sol)
                attempts.append(f"N={sol.n_intervals} {structure.name}: " + (
                    f"tau violation {w.hamiltonian.tau_violation_pct:.3g} %" if w.converged else sol.status))
                results.append(w)
                if not w.converged or w.minimum_principle_ok:
                    break
                better = switching.refine(sol, w.hamiltonian.switching_N_per_m, w.hamiltonian.mean_N_per_m)
                if better is None:
                    break
                structure, g = better, sol
            if w.converged and w.minimum_principle_ok:
                break
        ok = [r for r in results if r.converged]
        w = min(ok, key=lambda r: (not r.minimum_principle_ok, r.hamiltonian.tau_violation_pct)) if ok else results[0]
        w.iterations, w.solve_time_s, w.attempts = iters, t_solve, attempts
        return w

    def _evaluate(self, cp: ChatteringPoint, sol: CollocationSolution) -> WavelengthSolution:
        ok = bool(sol.converged) and sol.status in SUCCESS
        nan = math.nan
        if ok:
            H = hamiltonian(self.model, sol, cp_split(cp))
            s0, s1 = share_near(sol, cp.coast.altitude_m), share_near(sol, cp.thrust.altitude_m)
            hmin, hmax, mmax = float(sol.altitude_m.min()), float(sol.altitude_m.max()), float(np.max(sol.mach))
        else:
            H, s0, s1, hmin, hmax, mmax = HamiltonianEstimate.nan(), nan, nan, nan, nan, nan
        return WavelengthSolution(
            wavelength_m=float(sol.final_range_m), converged=ok, status=sol.status, n_intervals=sol.n_intervals,
            iterations=sol.iterations, solve_time_s=sol.solve_time_s,
            cost_N_per_m=sol.average_cost_N_per_m if ok else nan, hamiltonian=H,
            share_near_h_c0=s0, share_near_h_c1=s1, altitude_min_m=hmin, altitude_max_m=hmax, mach_max=mmax,
            solution=sol if ok else None)

    def sweep(self, cp: ChatteringPoint, theta_N_per_s: float,
              wavelengths_m=DEFAULT_WAVELENGTHS_M, progress=None) -> list[WavelengthSolution]:
        """Shortest wavelength first, each warm-started from the last converged solution.
        `progress(done, total)` is called before the first wavelength (m) and after each (the
        call with done = 0 starts a stage's clock: its ETA then counts the first solve)."""
        out, last = [], None
        wl = sorted(float(r) for r in wavelengths_m)
        if progress is not None:
            progress(0, len(wl))
        for rf in wl:
            w = self.solve(cp, rf, theta_N_per_s, last)
            if not w.converged and last is not None:
                # a fresh start from the chattering guess before giving up on this wavelength
                w2 = self.solve(cp, rf, theta_N_per_s, None)
                w2.status = w2.status if w2.converged else f"{w.status}; from chattering guess: {w2.status}"
                w2.iterations += max(w.iterations, 0)
                w2.solve_time_s += w.solve_time_s
                w = w2
            out.append(w)
            if w.converged:
                last = w.solution
            if progress is not None:
                progress(len(out), len(wl))
        _finite_difference_slopes(out)
        return out


def _finite_difference_slopes(ws: list[WavelengthSolution]) -> None:
    """dJ/dR_f across the sweep (central in log R_f where both neighbours converged)."""
    ok = [w for w in ws if w.converged]
    if len(ok) < 2:
        return
    r = np.array([w.wavelength_m for w in ok])
    j = np.array([w.cost_N_per_m for w in ok])
    d = np.gradient(j, np.log(r)) / r
    for w, v in zip(ok, d, strict=True):
        w.dJ_dR_finite_difference = float(v)


def _envelope_notes(model, res: list[WavelengthSolution]) -> list[str]:
    notes = []
    hlo, _ = model.altitude_range_m
    _, mhi = model.mach_range
    for w in res:
        if not w.converged:
            continue
        if w.altitude_min_m <= hlo + 1.0:
            notes.append(f"{w.wavelength_m / 1e3:.0f} km: the solution reaches the bottom of the tables ({hlo:.0f} m)")
        if w.mach_max >= mhi - 1e-3:
            notes.append(f"{w.wavelength_m / 1e3:.0f} km: the solution reaches the top Mach of the tables ({mhi:.2f})")
    return notes


def default_energy_candidates(model, theta_N_per_s: float, curve=None) -> list[ChatteringPoint]:
    """Non-convex feasible energies of the chattering curve, largest gain over steady state first."""
    curve = curve if curve is not None else chattering_curve(model, theta_N_per_s)
    pts = [p for p in curve.points if p.feasible and not p.convex and np.isfinite(p.gain_fraction)]
    return sorted(pts, key=lambda p: -p.gain_fraction)


def plan_averaging(model, theta_N_per_s: float, energy_m: float | None = None, wavelengths_m=None,
                   solver: AveragingSolver | None = None, curve=None, max_energy_tries: int = 3,
                   progress=None) -> AveragingResult:
    """Averaging oscillations at one energy over a sweep of wavelengths.

    energy_m None: the energy of the chattering curve where chattering gains most over steady
    state; if the sweep there does not converge at most wavelengths, or leaves the tables, the
    next-largest-gain energies are tried (up to `max_energy_tries`) and the choice is reported.
    `progress(done, total)` is called after each wavelength solved; a further energy tried adds
    its sweep to the total (the total is what is known to be needed so far).
    """
    t0 = time.perf_counter()
    wl = tuple(DEFAULT_WAVELENGTHS_M if wavelengths_m is None else wavelengths_m)
    solver = solver or AveragingSolver(model)
    notes: list[str] = []
    if energy_m is not None:
        cp = chattering_points(model, np.array([float(energy_m)]), theta_N_per_s)[0]
        if not cp.feasible or cp.convex:
            raise InfeasibleError(f"no averaging oscillation at E = {energy_m:.0f} m: the hodograph is "
                                  f"{'convex (chattering gains nothing)' if cp.feasible else 'empty'} there")
        res = solver.sweep(cp, theta_N_per_s, wl, progress)
        notes += _envelope_notes(model, res)
        return AveragingResult(model.name, float(theta_N_per_s), float(energy_m), cp, res,
                               "given (averaging_energy_m)", notes, time.perf_counter() - t0)
    cands = default_energy_candidates(model, theta_N_per_s, curve)
    if not cands:
        raise InfeasibleError("no energy with a non-convex hodograph: chattering gains nothing, "
                              "no averaging oscillation")
    tried = []
    for k, cp in enumerate(cands[:max_energy_tries]):
        res = solver.sweep(cp, theta_N_per_s, wl, _offset_progress(progress, k))
        env = _envelope_notes(model, res)
        n_ok = sum(w.converged for w in res)
        if n_ok * 2 > len(res) and not env:
            choice = (f"largest chattering gain ({cp.gain_fraction:.1%}) at E = {cp.energy_m:.0f} m"
                      if not tried else
                      f"E = {cp.energy_m:.0f} m (gain {cp.gain_fraction:.1%}): larger-gain energies not solvable: "
                      + "; ".join(tried))
            notes += env
            return AveragingResult(model.name, float(theta_N_per_s), float(cp.energy_m), cp, res, choice,
                                   notes, time.perf_counter() - t0)
        tried.append(f"E = {cp.energy_m:.0f} m (gain {cp.gain_fraction:.1%}): {n_ok}/{len(res)} converged"
                     + (f", {'; '.join(env)}" if env else ""))
    raise SolverError("averaging: no solvable energy among the largest-gain ones: " + " | ".join(tried))


def _offset_progress(progress, k: int):
    """The k-th energy's sweep as steps after the k sweeps before it (None passes through)."""
    if progress is None:
        return None
    return lambda done, total: progress(k * total + done, (k + 1) * total)


# -- checks and profile -----------------------------------------------------------------------
def check_solution(model, w: WavelengthSolution) -> dict:
    """Re-integrate the controls with solve_ivp (rtol 1e-9): period closure and energy balance."""
    if not w.converged:
        return {"converged": False}
    sol = w.solution
    ri = reintegrate(model, sol, rtol=1e-9)
    return {"converged": True,
            "altitude_closure_m": float(ri.final_altitude_m - sol.altitude_m[0]),
            "gamma_closure_rad": float(ri.final_gamma_rad - sol.gamma_rad[0]),
            "balance_ratio": float(ri.balance_ratio),
            "reintegrated_cost_N_per_km": float(ri.cost_N / sol.final_range_m * 1e3),
            "collocation_cost_N_per_km": float(w.cost_N_per_km)}


def averaging_profile(model, result: AveragingResult, wavelength_m: float | None = None,
                      cycles: int = 3) -> Profile:
    """One "track" period (h, gamma, tau, n against range) flown `cycles` times (a cycle of an
    averaging oscillation is one period).

    wavelength_m None: the converged wavelength of least cost. The segment's prediction is the
    collocation's fuel, time and range of one period; predicted_cost_N_per_m is the average cost.
    """
    ok = result.converged()
    if not ok:
        raise InfeasibleError("averaging: no converged wavelength to make a profile from")
    if wavelength_m is None:
        w = result.best()
    else:
        w = min(ok, key=lambda x: abs(x.wavelength_m - wavelength_m))
        if abs(w.wavelength_m - wavelength_m) > 1e-6 * wavelength_m:
            raise ValueError(f"no converged solution at {wavelength_m:.0f} m; converged: "
                             + ", ".join(f"{x.wavelength_m:.0f}" for x in ok))
    sol = w.solution
    h0 = float(sol.altitude_m[0])
    m0 = float(sol.mach[0])
    # a phase boundary is one range with the controls of either side: the table steps there over
    # STEP_M (it must increase strictly)
    rng = np.asarray(sol.range_m, float).copy()
    dup = np.nonzero(np.diff(rng) <= 0.0)[0] + 1
    rng[dup] += PROFILE_STEP_M
    seg = Segment(label="period", law="track", end=EndCondition(type="range", range_m=float(sol.final_range_m)),
                  predicted=Prediction(fuel_N=float(sol.fuel_N), time_s=float(sol.time_s),
                                       range_m=float(sol.final_range_m)),
                  range_table_m=[float(v) for v in rng],
                  altitude_track_m=[float(v) for v in sol.altitude_m],
                  gamma_track_rad=[float(v) for v in sol.gamma_rad],
                  thrust_fraction_track=[float(min(max(v, 0.0), 1.0)) for v in sol.thrust_fraction],
                  load_factor_track=[float(v) for v in sol.load_factor],
                  energy_m=float(result.energy_m))
    return Profile(aircraft=model.name, method="averaging", theta_N_per_s=float(result.theta_N_per_s),
                   weight_N=float(model.weight_N), initial_altitude_m=h0, initial_mach=m0, segments=[seg],
                   cycles_default=int(cycles), predicted_cost_N_per_m=float(w.cost_N_per_m),
                   notes={"wavelength_m": float(w.wavelength_m), "energy_m": float(result.energy_m),
                          "cost_per_period_N": float(sol.cost_N),
                          "hamiltonian_N_per_km": float(w.hamiltonian_N_per_km),
                          "chattering_cost_N_per_km": float(result.chattering_cost_N_per_m * 1e3),
                          "n_intervals": int(sol.n_intervals),
                          "controls": "n and tau piecewise linear between nodes (collocation)"},
                   tables_sha256=tables_sha256(model)).validate()
