"""Averaging oscillations at frozen energy (DESIGN 5.3; paper, "Averaging Oscillations").

At a fixed specific energy E the fast motion h, gamma (controls n, tau, range R independent) is
made periodic over a wavelength R_f:

    dh/dR = tan(gamma),  dgamma/dR = (g0 / V^2) (n / cos(gamma) - 1)
    minimise  J = (1/R_f) integral (F + theta) / (V cos gamma) dR
    subject to  integral excess / (W cos gamma) dR = 0,  h(R_f) = h(0),  gamma(R_f) = gamma(0) = 0

The transcription is `planner.collocation` (boundary "periodic", objective "average"); nothing here
writes another one. This module adds what is specific to the averaging oscillation:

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

Sweeping down from long wavelengths was tried and is worse: it keeps the long-wave dwell shape
where it no longer pays and lands in poorer local minima (F4PM, E = 6 km: 41.04 N/km at 240 km
against 40.32 sweeping up).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from aircraft.units import G0_M_PER_S2

from . import collocation as col
from .collocation import CollocationSolution, CollocationSolver, reintegrate
from .hodograph import ChatteringPoint, chattering_curve, chattering_points
from .profile import EndCondition, Prediction, Profile, Segment
from .steady_state import _jsonable

DEFAULT_WAVELENGTHS_M = (5e3, 10e3, 20e3, 40e3, 80e3, 160e3, 320e3, 500e3)
NEAR_BAND_M = 100.0            # "near h_c0 / h_c1": within this altitude band
MESH_STEP_M = 700.0            # averaging mesh: about one interval per MESH_STEP_M ...
MIN_INTERVALS = 40             # ... but at least this many
MAX_INTERVALS = 800
HAMILTONIAN_SPREAD_LIMIT_PCT = 1.0
FREE_WAVELENGTH_TOL = 0.005    # |H - J| / J under which H = J is said to hold
# the objective of collocation's "average" mode is J / R_f * 1e3 / 10 (J total, N): N/km / 10
_AVERAGE_OBJECTIVE_FACTOR = 1e3 / 10.0
SUCCESS = ("Solve_Succeeded",)


def averaging_intervals(final_range_m: float, step_m: float = MESH_STEP_M) -> int:
    """Mesh size for a wavelength: grows with it (multiple of 20, between MIN and MAX)."""
    n = int(math.ceil(final_range_m / step_m / 20.0) * 20)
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

    @classmethod
    def nan(cls) -> "HamiltonianEstimate":
        e = np.array([])
        return cls(e, e, e, e, math.nan, math.nan, math.nan, math.nan)


@dataclass
class WavelengthSolution:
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

    @property
    def cost_N_per_km(self) -> float:
        return self.cost_N_per_m * 1e3

    @property
    def hamiltonian_N_per_km(self) -> float:
        return self.hamiltonian.mean_N_per_m * 1e3

    @property
    def free_wavelength_gap(self) -> float:
        """(H - J) / J: zero where the free-wavelength condition H = J holds."""
        return (self.hamiltonian.mean_N_per_m - self.cost_N_per_m) / self.cost_N_per_m

    def to_json(self) -> dict:
        ok = self.converged
        f = (lambda v: _jsonable(v) if ok else None)  # noqa: E731
        return {"wavelength_m": float(self.wavelength_m),
                "cost_N_per_km": f(self.cost_N_per_km),
                "hamiltonian_N_per_km": f(self.hamiltonian_N_per_km),
                "hamiltonian_spread_pct": f(self.hamiltonian.spread_pct),
                "free_wavelength_gap": f(self.free_wavelength_gap),
                "energy_multiplier_mu": f(self.hamiltonian.mu),
                "converged": bool(ok), "status": self.status,
                "share_near_h_c0": f(self.share_near_h_c0), "share_near_h_c1": f(self.share_near_h_c1),
                "altitude_min_m": f(self.altitude_min_m), "altitude_max_m": f(self.altitude_max_m),
                "n_intervals": int(self.n_intervals), "iterations": int(self.iterations),
                "solve_time_s": float(self.solve_time_s)}


@dataclass
class AveragingResult:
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
        return self.chattering.cost_N_per_m

    @property
    def steady_cost_N_per_m(self) -> float:
        return self.chattering.steady_cost_N_per_m

    @property
    def h_c0_m(self) -> float:
        return self.chattering.coast.altitude_m

    @property
    def h_c1_m(self) -> float:
        return self.chattering.thrust.altitude_m

    def converged(self) -> list[WavelengthSolution]:
        return [w for w in self.wavelengths if w.converged]

    def best(self) -> WavelengthSolution | None:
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
                    "note": f"J has an interior minimum at {hits[0] / 1e3:.0f} km with |H - J| / J < {FREE_WAVELENGTH_TOL:.1%}"}
        return {"holds": False, "wavelength_m": None,
                "note": (f"J falls with R_f over the whole sweep; (H - J)/J = {last_g:+.2%} at the longest "
                         f"({last_r / 1e3:.0f} km), toward 0 as R_f grows: H = J only at R_f -> infinity "
                         "(paper, figure 4)")}

    def to_json(self) -> dict:
        b = self.best()
        return {"energy_m": float(self.energy_m),
                "theta_N_per_s": float(self.theta_N_per_s),
                "aircraft": self.aircraft,
                "energy_choice": self.energy_choice,
                "wavelengths": [w.to_json() for w in self.wavelengths],
                "chattering_cost_N_per_km": _jsonable(self.chattering_cost_N_per_m * 1e3),
                "steady_cost_N_per_km": _jsonable(self.steady_cost_N_per_m * 1e3),
                "h_c0_m": _jsonable(self.h_c0_m), "h_c1_m": _jsonable(self.h_c1_m),
                "chattering_lambda_E": _jsonable(self.chattering.lambda_E),
                "thrust_share": _jsonable(self.chattering.thrust_share),
                "best_wavelength_m": None if b is None else float(b.wavelength_m),
                "best_cost_N_per_km": None if b is None else _jsonable(b.cost_N_per_km),
                "gap_to_chattering_pct": None if b is None else _jsonable(
                    (b.cost_N_per_m / self.chattering_cost_N_per_m - 1.0) * 100.0),
                "free_wavelength": self.free_wavelength(),
                "sweep_time_s": _jsonable(self.sweep_time_s),
                "notes": list(self.notes)}


# -- guesses ----------------------------------------------------------------------------------
def _guess_solution(energy_m, theta, final_range_m, h, gam, n, tau) -> CollocationSolution:
    """Arrays on 2N+1 points wrapped as a CollocationSolution: what collocation's warm start takes."""
    P = len(h)
    nan = math.nan
    return CollocationSolution(
        converged=False, status="guess", boundary="periodic", energy_m=float(energy_m),
        final_range_m=float(final_range_m), theta_N_per_s=float(theta), h_start_m=float(h[0]),
        h_end_m=float(h[-1]), n_intervals=(P - 1) // 2, iterations=0, solve_time_s=0.0, cost_N=nan,
        fuel_N=nan, time_s=nan, energy_balance_m=nan, abs_excess_integral_m=nan, energy_multiplier=nan,
        range_m=np.linspace(0.0, final_range_m, P), altitude_m=np.asarray(h, float),
        gamma_rad=np.asarray(gam, float), load_factor=np.asarray(n, float),
        thrust_fraction=np.clip(np.asarray(tau, float), 0.0, 1.0), mach=None)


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
    Lt = min(0.3 * final_range_m, 20e3) if transition_m is None else transition_m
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


def rescaled_guess(sol: CollocationSolution, final_range_m: float) -> CollocationSolution:
    """A solution stretched to another wavelength: h(s) kept, tan(gamma) * k, n - 1 * k^2 (k = R_old / R_new)."""
    k = sol.final_range_m / final_range_m
    gam = np.arctan(np.tan(sol.gamma_rad) * k)
    n = 1.0 + (sol.load_factor - 1.0) * k * k
    return _guess_solution(sol.energy_m, sol.theta_N_per_s, final_range_m, sol.altitude_m, gam, n,
                           sol.thrust_fraction)


# -- Hamiltonian from the multipliers ------------------------------------------------------------
def _pointwise(model, sol: CollocationSolution):
    """c, tan(gamma), dgamma/dR, r = excess / (W cos gamma) on all 2N+1 points (numpy model)."""
    E, h, g = sol.energy_m, sol.altitude_m, sol.gamma_rad
    V = np.sqrt(2.0 * G0_M_PER_S2 * (E - h))
    M = V / np.asarray(model.sound_speed_m_s(h), float)
    tau, n = sol.thrust_fraction, sol.load_factor
    _, _, excess, _ = model.forces(h, M, tau, n)
    ff = np.asarray(model.fuel_flow_N_per_s(h, M, tau), float)
    cg = np.cos(g)
    c = (ff + sol.theta_N_per_s) / (V * cg)
    fg = G0_M_PER_S2 / V**2 * (n / cg - 1.0)
    r = np.asarray(excess, float) / (model.weight_N * cg)
    return c, np.tan(g), fg, r


class _RecordingNlpsol:
    """Stands in for one FrozenEnergyOCP's `solver` and keeps the last call's full result.

    planner.collocation returns only the balance multiplier (`energy_multiplier`); the costates
    need every defect multiplier, so the averaging solver wraps the nlpsol of the OCPs it owns
    (call and stats pass through unchanged) and reads lam_g here.
    """

    def __init__(self, inner):
        self.inner = inner
        self.last = None

    def __call__(self, *args, **kwargs):
        self.last = None
        res = self.inner(*args, **kwargs)
        self.last = {k: np.asarray(res[k]).ravel().copy() for k in ("x", "lam_g", "lam_x")}
        return res

    def stats(self):
        return self.inner.stats()


def hamiltonian(model, sol: CollocationSolution, lam_g: np.ndarray | None = None) -> HamiltonianEstimate:
    """H of the paper's eq. (7) along a converged periodic solution, from IPOPT's multipliers.

    The NLP Lagrangian is f + nu^T g with f = (100 / R_f) * I (I the total cost in N, collocation's
    "average" objective), the Simpson defect of a state x scaled by 1/s_x (s_h = 1000 m, s_gamma =
    1) and the balance by 1/1000. A Simpson defect approximates -integral (x' - f) over its
    interval with the opposite sign, so against the continuous Lagrangian of the total cost,
    I + integral lambda (f - x') dR + mu integral r dR:

        lambda_x (interval k) = -(R_f / 100) nu_k / s_x,     mu = (R_f / 100) nu_balance / 1000.

    The costates are constant per interval to this order, so H is evaluated at the interval
    midpoints (states and the mean of the node controls there). It is the Hamiltonian of the
    total-cost problem, so the free-wavelength condition reads H = J (paper).
    """
    if lam_g is None:
        lam = getattr(sol, "_lam", None)
        lam_g = None if lam is None else lam[1]
    if not sol.converged or lam_g is None:
        return HamiltonianEstimate.nan()
    N = sol.n_intervals
    # collocation's constraint layout: [h Simpson N, h midpoint N, gamma Simpson N, gamma midpoint N,
    # balance, boundary, path]; the balance index is what it records, which pins the layout
    i_bal = 4 * N
    if not np.isclose(lam_g[i_bal], sol.energy_multiplier, rtol=0, atol=1e-14 + 1e-12 * abs(sol.energy_multiplier)):
        raise RuntimeError("planner.collocation's constraint layout changed: defects are not the first 4N rows")
    k = sol.final_range_m / _AVERAGE_OBJECTIVE_FACTOR
    lam_h = -k * lam_g[0:N] / col._H_SCALE
    lam_gam = -k * lam_g[2 * N:3 * N]
    mu = k * lam_g[i_bal] / col._BAL_SCALE
    c, th, fg, r = _pointwise(model, sol)
    mid = slice(1, 2 * N, 2)
    Hm = c[mid] + lam_h * th[mid] + lam_gam * fg[mid] + mu * r[mid]
    mean = float(np.mean(Hm))
    spread = float((np.max(Hm) - np.min(Hm)) / abs(mean) * 100.0)
    return HamiltonianEstimate(sol.range_m[mid], Hm, lam_h, lam_gam, float(mu), mean, spread,
                               float(np.std(Hm) / abs(mean) * 100.0))


def share_near(sol: CollocationSolution, altitude_m: float, band_m: float = NEAR_BAND_M) -> float:
    """Share of the range with |h - altitude| <= band (h piecewise linear between the points, fine grid)."""
    s = np.linspace(0.0, 1.0, 20 * len(sol.altitude_m))
    h = np.interp(s, np.linspace(0.0, 1.0, len(sol.altitude_m)), sol.altitude_m)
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
        N = n_intervals or averaging_intervals(final_range_m, self.mesh_step_m)
        g = rescaled_guess(guess, final_range_m) if guess is not None else chattering_guess(
            cp, final_range_m, N, theta_N_per_s)
        h0 = float(g.altitude_m[0])
        ocp = self.collocation.ocp(N)
        if not isinstance(ocp.solver, _RecordingNlpsol):
            ocp.solver = _RecordingNlpsol(ocp.solver)
        sol = self.collocation.solve(cp.energy_m, final_range_m, h0, h0, theta_N_per_s, guess=g, n_intervals=N)
        last = ocp.solver.last
        lam_g = None
        if last is not None and sol.x_raw is not None and np.array_equal(last["x"], sol.x_raw):
            lam_g = last["lam_g"]
        return self._evaluate(cp, sol, lam_g)

    def _evaluate(self, cp: ChatteringPoint, sol: CollocationSolution, lam_g=None) -> WavelengthSolution:
        ok = bool(sol.converged) and sol.status in SUCCESS
        nan = math.nan
        if ok:
            H = hamiltonian(self.model, sol, lam_g)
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
              wavelengths_m=DEFAULT_WAVELENGTHS_M) -> list[WavelengthSolution]:
        """Shortest wavelength first, each warm-started from the last converged solution."""
        out, last = [], None
        for rf in sorted(float(r) for r in wavelengths_m):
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
    for w, v in zip(ok, d):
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
                   solver: AveragingSolver | None = None, curve=None, max_energy_tries: int = 3) -> AveragingResult:
    """Averaging oscillations at one energy over a sweep of wavelengths.

    energy_m None: the energy of the chattering curve where chattering gains most over steady
    state; if the sweep there does not converge at most wavelengths, or leaves the tables, the
    next-largest-gain energies are tried (up to `max_energy_tries`) and the choice is reported.
    """
    t0 = time.perf_counter()
    wl = tuple(DEFAULT_WAVELENGTHS_M if wavelengths_m is None else wavelengths_m)
    solver = solver or AveragingSolver(model)
    notes: list[str] = []
    if energy_m is not None:
        cp = chattering_points(model, np.array([float(energy_m)]), theta_N_per_s)[0]
        if not cp.feasible or cp.convex:
            raise ValueError(f"no averaging oscillation at E = {energy_m:.0f} m: the hodograph is "
                             f"{'convex (chattering gains nothing)' if cp.feasible else 'empty'} there")
        res = solver.sweep(cp, theta_N_per_s, wl)
        notes += _envelope_notes(model, res)
        return AveragingResult(model.name, float(theta_N_per_s), float(energy_m), cp, res,
                               "given (averaging_energy_m)", notes, time.perf_counter() - t0)
    cands = default_energy_candidates(model, theta_N_per_s, curve)
    if not cands:
        raise ValueError("no energy with a non-convex hodograph: chattering gains nothing, no averaging oscillation")
    tried = []
    for cp in cands[:max_energy_tries]:
        res = solver.sweep(cp, theta_N_per_s, wl)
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
    raise RuntimeError("averaging: no solvable energy among the largest-gain ones: " + " | ".join(tried))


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
                      periods: int = 3) -> Profile:
    """One "track" period (h, gamma, tau, n against range) flown `periods` times.

    wavelength_m None: the converged wavelength of least cost. The segment's prediction is the
    collocation's fuel, time and range of one period; predicted_cost_N_per_m is the average cost.
    """
    ok = result.converged()
    if not ok:
        raise ValueError("averaging: no converged wavelength to make a profile from")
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
    seg = Segment(label="period", law="track", end=EndCondition(type="range", range_m=float(sol.final_range_m)),
                  predicted=Prediction(fuel_N=float(sol.fuel_N), time_s=float(sol.time_s),
                                       range_m=float(sol.final_range_m)),
                  range_table_m=[float(v) for v in sol.range_m],
                  altitude_track_m=[float(v) for v in sol.altitude_m],
                  gamma_track_rad=[float(v) for v in sol.gamma_rad],
                  thrust_fraction_track=[float(min(max(v, 0.0), 1.0)) for v in sol.thrust_fraction],
                  load_factor_track=[float(v) for v in sol.load_factor],
                  energy_m=float(result.energy_m))
    return Profile(aircraft=model.name, method="averaging", theta_N_per_s=float(result.theta_N_per_s),
                   weight_N=float(model.weight_N), initial_altitude_m=h0, initial_mach=m0, segments=[seg],
                   cycles_default=int(periods), predicted_cost_N_per_m=float(w.cost_N_per_m),
                   notes={"wavelength_m": float(w.wavelength_m), "energy_m": float(result.energy_m),
                          "cost_per_period_N": float(sol.cost_N),
                          "hamiltonian_N_per_km": float(w.hamiltonian_N_per_km),
                          "chattering_cost_N_per_km": float(result.chattering_cost_N_per_m * 1e3),
                          "n_intervals": int(sol.n_intervals),
                          "controls": "n and tau piecewise linear between nodes (collocation)"}).validate()
