"""The periodic point-mass NLP (docs/design.md §5.5) on the one Hermite-Simpson transcription.

States h [m], V [m/s], gamma [rad] over range R, controls n and tau, the ODE of
`planner.ocp.dynamics.PointMass` (apparent gravity in the path equation, as the flights):

    minimise  J = (1 / P) integral_0^P (F + theta) / (V cos gamma) dR          [N/m]
    subject to  h, V, gamma periodic over P,  gamma(0) = 0 or a switch at R = 0 (fixes the phase),
                n in LOAD_FACTOR_RANGE, |gamma| <= GAMMA_MAX_RAD, tau in [0, 1] (per phase),
                the model's envelope (altitude, Mach, CL; `PhaseMeshNLP._envelope`),
                E = h + V^2 / (2 g0) inside the plan's energy range.

The mesh, its phases (free shares of P, controls jumping at phase boundaries), the defects, the
envelope and the IPOPT call are `planner.ocp.collocation.PhaseMeshNLP`'s; this module only lists the
states and their scales and adds the period as a decision variable (fixed by equal bounds for a
point of the period sweep, free for the free-period optimum), so one NLP per mesh serves both.
Scaling inside x: h in km, V in 100 m/s, P in 100 km; objective J in N/km / 10 (as averaging).

Costates of the total-cost problem from the defect multipliers (lambda_x = -nu / (s_f s_x), see
`FrozenEnergyOCP.solve`), constant per interval to the order of the scheme.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from aircraft.fileio import finite_or_none
from aircraft.units import G0_M_PER_S2
from planner.ocp.collocation import (
    AVERAGE_SCALE,
    GAMMA_MAX_RAD,
    H_SCALE,
    MIN_PHASE_SHARE,
    Phase,
    PhaseMeshNLP,
    checked_phases,
    equality_appender,
    run_ipopt,
)
from planner.ocp.dynamics import PointMass, specific_energy_m

V_SCALE = 100.0          # V is a decision variable in 100 m/s
PERIOD_SCALE = 1e5       # the period in 100 km
SPEED_RANGE_M_S = (50.0, 900.0)   # loose box on V; Mach is bounded by the envelope rows
PERIOD_RANGE_M = (5e3, 800e3)     # where a free period may go
# what fixes the period's phase: "gamma", gamma(0) = 0 (a periodic h has a level point); "switch",
# the first phase boundary at R = 0 (a multi-phase mesh starting at a switch: no state is fixed,
# so the solver cannot hold a level-off where the phase condition falls)
PHASE_CONDITIONS = ("gamma", "switch")



def cycle_intervals(period_m: float, step_m: float, min_intervals: int, max_intervals: int) -> int:
    """Mesh size for a cycle of period `period_m` (m): one interval per `step_m` (m), a multiple of
    4, within [min_intervals, max_intervals]."""
    n = int(math.ceil(period_m / step_m / 4.0) * 4)
    return int(min(max(n, min_intervals), max_intervals))

@dataclass
class CycleSolution:
    """One solve of the periodic NLP. Arrays on the collocation points (phases one after the
    other, a phase boundary twice at one range), costates per interval (N per unit of state)."""
    converged: bool
    status: str
    theta_N_per_s: float
    period_m: float
    n_intervals: int
    iterations: int
    solve_time_s: float
    cost_N: float                 # fuel + theta time over one period (N); NaN unless converged
    fuel_N: float
    time_s: float
    period_free: bool
    range_m: np.ndarray = field(repr=False, default=None)
    altitude_m: np.ndarray = field(repr=False, default=None)
    speed_m_s: np.ndarray = field(repr=False, default=None)
    gamma_rad: np.ndarray = field(repr=False, default=None)
    load_factor: np.ndarray = field(repr=False, default=None)
    thrust_fraction: np.ndarray = field(repr=False, default=None)
    mach: np.ndarray = field(repr=False, default=None)
    interval_start: np.ndarray = field(repr=False, default=None)
    phase_labels: tuple = ()
    phase_shares: np.ndarray = field(repr=False, default=None)
    phase_intervals: tuple = ()
    lambda_h: np.ndarray = field(repr=False, default=None)       # N per m
    lambda_V: np.ndarray = field(repr=False, default=None)       # N per (m/s)
    lambda_gamma: np.ndarray = field(repr=False, default=None)   # N per rad
    mesh: tuple = field(repr=False, default=())                  # the phases solved on (collocation.Phase)

    @property
    def final_range_m(self) -> float:
        """The period P [m] (the name `planner.ocp.switching` reads)."""
        return self.period_m

    @property
    def cost_N_per_m(self) -> float:
        """Average cost J over the period [N/m]; NaN unless converged."""
        return self.cost_N / self.period_m if self.converged else float("nan")

    @property
    def energy_m(self) -> np.ndarray:
        """E = h + V^2 / (2 g0) on the points [m]."""
        return specific_energy_m(self.altitude_m, self.speed_m_s)

    @property
    def structure(self) -> str:
        """The throttle phases, e.g. "thrust-coast-thrust" or "singular" ("single" for one
        unlabelled phase)."""
        return "-".join(self.phase_labels) if any(self.phase_labels) else "single"

    def summary(self) -> dict:
        """The scalars of the solve, JSON-ready."""
        f = finite_or_none
        d = {"converged": bool(self.converged), "status": self.status, "period_m": f(self.period_m),
             "period_free": bool(self.period_free), "n_intervals": int(self.n_intervals),
             "iterations": int(self.iterations), "solve_time_s": float(self.solve_time_s),
             "cost_N_per_km": f(self.cost_N_per_m, 1e3), "structure": self.structure}
        if self.converged:
            e = self.energy_m
            d.update(energy_span_m=float(np.ptp(e)), altitude_span_m=float(np.ptp(self.altitude_m)),
                     mach_range=[float(np.min(self.mach)), float(np.max(self.mach))])
        return d


def guess_solution(theta_N_per_s: float, period_m: float, range_m, altitude_m, speed_m_s, gamma_rad,
                   load_factor, thrust_fraction) -> CycleSolution:
    """A start (not a solve) as a CycleSolution on its own points: what `guess_from` samples."""
    nan = float("nan")
    return CycleSolution(False, "guess", float(theta_N_per_s), float(period_m), len(range_m) // 2, 0, 0.0,
                         nan, nan, nan, False, range_m=np.asarray(range_m, float),
                         altitude_m=np.asarray(altitude_m, float), speed_m_s=np.asarray(speed_m_s, float),
                         gamma_rad=np.asarray(gamma_rad, float), load_factor=np.asarray(load_factor, float),
                         thrust_fraction=np.asarray(thrust_fraction, float))


class PeriodicOCP(PhaseMeshNLP):
    """The periodic NLP for one mesh (phases), built once, solved for any theta, period and
    energy range. Layout: [h_km, V_hm, gamma (P each), n, tau (K each), z (N if > 1 phase),
    n, tau at the midpoints (N each), P_100km]. The midpoint controls are variables held to the
    mean of their nodes by linear equalities (the last rows of g): the transcription's controls,
    linear between nodes, but every point's dynamics then read only that point's variables, and
    the exact Hessian of the Lagrangian costs 6 forward directions instead of 10 (it is most of
    a solve's time: the tables' second derivatives)."""
    n_states = 3

    def __init__(self, model, phases: tuple[Phase, ...] | None = None, n_intervals: int | None = None,
                 ipopt_options: dict | None = None, phase_condition: str = "gamma"):
        import time

        if phase_condition not in PHASE_CONDITIONS:
            raise ValueError(f"phase condition {phase_condition!r} unknown; allowed: {', '.join(PHASE_CONDITIONS)}")
        self.model, self.phases = model, checked_phases(phases, n_intervals)
        if phase_condition == "switch" and len(self.phases) < 2:
            raise ValueError("phase condition 'switch' needs two or more phases (a switch at R = 0)")
        self.phase_condition = phase_condition
        self.N = sum(ph.n_intervals for ph in self.phases)
        t0 = time.perf_counter()
        self._build(ipopt_options or {})
        self.build_time_s = time.perf_counter() - t0

    def _build(self, extra_opts):
        model, Np = self.model, len(self.phases)
        self.P = P = sum(2 * ph.n_intervals + 1 for ph in self.phases)
        self.K = K = sum(ph.n_intervals + 1 for ph in self.phases)
        N = self.N
        nz = N if Np > 1 else 0
        x = ca.MX.sym("x", 3 * P + 2 * K + nz + 2 * N + 1)
        theta = ca.MX.sym("theta")
        hk, vk, gam = x[:P], x[P:2 * P], x[2 * P:3 * P]
        z = x[3 * P + 2 * K:3 * P + 2 * K + nz] if Np > 1 else None
        o = 3 * P + 2 * K + nz
        mid_n, mid_tau = x[o:o + N], x[o + N:o + 2 * N]
        Rf = x[-1] * PERIOD_SCALE
        n, tau, dR = self._layout(x, Rf, z, (mid_n, mid_tau))
        pm = PointMass(model, hk * H_SCALE, vk * V_SCALE, gam, n, tau, theta, clamp_to_tables=True)
        simpson = self._simpson(dR)
        g, lbg, ubg = [], [], []
        eq = equality_appender(g, lbg, ubg)
        self._defects(eq, dR, ((pm.altitude_m, pm.altitude_rate, H_SCALE),
                               (pm.speed_m_s, pm.speed_rate_per_s, V_SCALE),
                               (gam, pm.gamma_rate_rad_per_m, 1.0)))
        eq(ca.vertcat(hk[-1] - hk[0], vk[-1] - vk[0], gam[-1] - gam[0]))
        if self.phase_condition == "gamma":
            eq(gam[0])
        if Np > 1:
            self._phase_links(eq, (hk, vk, gam), z)
        self._envelope(pm, g, lbg, ubg)
        self._i_energy = sum(e.numel() for e in g)
        g.append(specific_energy_m(pm.altitude_m, pm.speed_m_s) / H_SCALE)    # E in km, bounds at solve
        lbg.extend([0.0] * P)
        ubg.extend([0.0] * P)
        self._midpoint_rows(eq, x[3 * P:3 * P + K], x[3 * P + K:3 * P + 2 * K], mid_n, mid_tau)
        J = simpson(pm.cost_N_per_m)
        self._make_solver("periodic_point_mass", x, theta, J / Rf * AVERAGE_SCALE, g, extra_opts)
        self.lbg, self.ubg = np.array(lbg), np.array(ubg)
        self._outputs = ca.Function("outputs", [x, theta], [J, simpson(pm.fuel_N_per_m), simpson(pm.time_s_per_m),
                                                            pm.mach, n, tau])

    def bounds(self, period_m: float, period_free: bool):
        """(lbx, ubx): h in the tables, V in SPEED_RANGE_M_S, |gamma| <= GAMMA_MAX_RAD, the
        node controls (the midpoints free: `_midpoint_bounds`), shares >= MIN_PHASE_SHARE, the period fixed or in
        PERIOD_RANGE_M."""
        P = self.P
        hlo, hhi = self.model.altitude_range_m
        clo, chi = self.control_bounds()
        lo = [np.full(P, hlo / H_SCALE), np.full(P, SPEED_RANGE_M_S[0] / V_SCALE), np.full(P, -GAMMA_MAX_RAD)] + clo
        hi = [np.full(P, hhi / H_SCALE), np.full(P, SPEED_RANGE_M_S[1] / V_SCALE), np.full(P, GAMMA_MAX_RAD)] + chi
        if len(self.phases) > 1:
            lo.append(np.full(self.N, MIN_PHASE_SHARE))
            hi.append(np.ones(self.N))
        mlo, mhi = self._midpoint_bounds()
        lo += mlo
        hi += mhi
        p_lo, p_hi = PERIOD_RANGE_M if period_free else (period_m, period_m)
        lo.append(np.array([p_lo / PERIOD_SCALE]))
        hi.append(np.array([p_hi / PERIOD_SCALE]))
        return np.concatenate(lo), np.concatenate(hi)

    def _guess_columns(self, sol) -> tuple:
        return (sol.altitude_m / H_SCALE, sol.speed_m_s / V_SCALE, sol.gamma_rad, sol.load_factor,
                sol.thrust_fraction)

    def _guess_tail(self, sol) -> list:
        return [np.array([sol.period_m / PERIOD_SCALE])]

    def guess_from(self, sol, shares=None) -> np.ndarray:
        """x for this mesh from any solution or guess (`PhaseMeshNLP.guess_from`), the midpoint
        controls the mean of their nodes (the lifting rows hold at the guess)."""
        x = super().guess_from(sol, shares)
        P, K = self.P, self.K
        mids = self._midpoints_of(x[3 * P:3 * P + K], x[3 * P + K:3 * P + 2 * K])
        return np.concatenate([x[:-1]] + mids + [x[-1:]])

    def solve(self, guess: CycleSolution, period_m: float, theta_N_per_s: float, energy_range_m,
              period_free: bool = False, shares=None, *, energy_bounds_m=None) -> CycleSolution:
        """One IPOPT solve from `guess` (sampled onto this mesh), period fixed at `period_m` [m]
        or free from there; energies inside `energy_range_m` [m], or point by point inside
        `energy_bounds_m` = (lower, upper) [m], arrays over the P collocation points (equal bounds
        pin a point's energy). Every status kept."""
        lbx, ubx = self.bounds(period_m, period_free)
        x0 = self.guess_from(guess, shares)
        x0[-1] = period_m / PERIOD_SCALE
        x0 = np.clip(x0, lbx, ubx)
        lbg, ubg = self.lbg.copy(), self.ubg.copy()
        lo, hi = energy_bounds_m if energy_bounds_m is not None else energy_range_m
        lbg[self._i_energy:self._i_energy + self.P] = np.broadcast_to(np.asarray(lo, float), (self.P,)) / H_SCALE
        ubg[self._i_energy:self._i_energy + self.P] = np.broadcast_to(np.asarray(hi, float), (self.P,)) / H_SCALE
        res, status, ok, iters, dt = run_ipopt(self.solver, dict(x0=x0, p=float(theta_N_per_s), lbx=lbx, ubx=ubx,
                                                                 lbg=lbg, ubg=ubg))
        nan = float("nan")
        base = dict(status=status, theta_N_per_s=float(theta_N_per_s), n_intervals=self.N, iterations=iters,
                    solve_time_s=dt, period_free=bool(period_free),
                    phase_labels=tuple(ph.label for ph in self.phases),
                    phase_intervals=tuple(ph.n_intervals for ph in self.phases), mesh=self.phases)
        if res is None:
            return CycleSolution(converged=False, period_m=float(period_m), cost_N=nan, fuel_N=nan, time_s=nan, **base)
        return self._solution(np.asarray(res["x"]).ravel(), np.asarray(res["lam_g"]).ravel(), ok,
                              float(theta_N_per_s), base)

    def _solution(self, xs, lam_g, ok: bool, theta: float, base: dict) -> CycleSolution:
        P, K, N = self.P, self.K, self.N
        J, fuel, tim, M, n_all, tau_all = (np.asarray(v).ravel() for v in self._outputs(xs, theta))
        Rf = float(xs[-1] * PERIOD_SCALE)
        shares = xs[3 * P + 2 * K:][self.first_interval] if len(self.phases) > 1 else np.ones(1)
        sf = AVERAGE_SCALE / Rf
        nan = float("nan")
        return CycleSolution(
            converged=ok, period_m=Rf, cost_N=float(J[0]) if ok else nan, fuel_N=float(fuel[0]) if ok else nan,
            time_s=float(tim[0]) if ok else nan, range_m=self.point_shares(shares) * Rf,
            altitude_m=xs[:P] * H_SCALE, speed_m_s=xs[P:2 * P] * V_SCALE, gamma_rad=xs[2 * P:3 * P],
            load_factor=n_all, thrust_fraction=tau_all, mach=M, interval_start=self.interval_start.copy(),
            phase_shares=np.asarray(shares, float).copy(),
            lambda_h=-lam_g[0:N] / (sf * H_SCALE), lambda_V=-lam_g[2 * N:3 * N] / (sf * V_SCALE),
            lambda_gamma=-lam_g[4 * N:5 * N] / sf, **base)


def consistent_guess(theta_N_per_s: float, period_m: float, altitude_m, energy_m, thrust_fraction,
                     model) -> CycleSolution:
    """A start from h(s) and E(s) on a uniform periodic grid s in [0, 1] (last point = first):
    V from E, gamma = atan(dh/dR), n from the path equation n = cos(gamma) (1 + V^2 / g dgamma/dR),
    derivatives periodic (central differences with wrap-around)."""
    h = np.asarray(altitude_m, float)
    e = np.asarray(energy_m, float)
    m = len(h) - 1
    R = np.linspace(0.0, period_m, m + 1)
    dR = period_m / m

    def ddr(y):
        yc = y[:-1]
        d = (np.roll(yc, -1) - np.roll(yc, 1)) / (2.0 * dR)
        return np.append(d, d[0])
    V = np.sqrt(2.0 * G0_M_PER_S2 * np.maximum(e - h, 100.0))
    gam = np.arctan(ddr(h))
    g_app = G0_M_PER_S2 * np.asarray(model.apparent_weight_N(h, V), float) / model.weight_N
    n = np.cos(gam) * (1.0 + V**2 / g_app * ddr(gam))
    return guess_solution(theta_N_per_s, period_m, R, h, V, gam, n, np.asarray(thrust_fraction, float))
