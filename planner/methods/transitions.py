"""Energy transitions B (coast) and D (thrust) of the relaxation oscillation.

(docs/design.md §5.4, paper "Energy Transition".) Level flight (gamma = 0, n = 1) at the command altitude
h_c(E) with the fixed thrust fraction of that command point; specific energy E (m) is the
independent variable. With excess = T cos(alpha) - D (N; DESIGN writes T - D), weight W (N),
V = sqrt(2 g0 (E - h_c(E))) (m/s), fuel weight flow F and time weight theta (N/s), the energy
rate per metre of range is r = dE/dR = excess / W (m/m) and

    dR/dE = W / excess                      (m of range per m of energy)
    dt/dE = W / (excess V)                  (s/m)
    dfuel/dE = F / V * W / excess           (N/m)
    dJ/dE = (F + theta) / V * W / excess    (N/m; J = fuel + theta t, the total cost in N)

The integrals over an energy interval are taken with |excess|, so range, fuel, time and cost are
positive for both directions. The zeroth-order relaxation cycle spends all its range here:
R_B + R_D is the denominator of the splice (`relaxation`).

D follows the thrusting point h_c1(E), tau_c1 (energy rising, excess > 0); B follows the coasting
point h_c0(E), tau_c0 (energy falling, excess < 0). Each is tabulated once as cumulative range,
fuel, time and cost over the energy range (integrals of the shape-preserving PCHIP interpolant
of the integrand per metre of energy, always positive), so any interval follows by subtraction
and is exactly additive. An energy where a transition cannot happen -- the thrust point cannot
gain energy (excess / W <= R_MIN at tau_c1), the coast point cannot lose it, the point leaves the
envelope, or the hodograph is convex there (A = B) -- makes every interval touching it
infeasible: `interval` then says why and gives NaN, never a number.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import PchipInterpolator

from aircraft.fileio import finite_or_none, strict_json
from planner.errors import InfeasibleError
from planner.methods.level_eval import envelope_mask

R_MIN = 1e-4                 # |dE/dR| (m/m) below this is no transition (range per metre of energy > 10 km)
DEFAULT_N_ENERGIES = 1101    # 10 m steps over the default 6-17 km


@dataclass
class TransitionInterval:
    """One transition between two energies: its range, fuel, time and total cost (NaN if infeasible)."""
    kind: str                # "B" (from energy_high_m down to energy_low_m) or "D" (up)
    energy_low_m: float
    energy_high_m: float
    feasible: bool
    range_m: float
    fuel_N: float            # fuel burnt, as weight
    time_s: float
    cost_N: float            # fuel_N + theta * time_s
    reason: str = ""         # why it is infeasible ("" when feasible)

    def to_json(self) -> dict:
        """JSON-safe dict (non-finite values as null)."""
        return {"kind": self.kind, "energy_low_m": self.energy_low_m, "energy_high_m": self.energy_high_m,
                "feasible": self.feasible, "range_m": finite_or_none(self.range_m),
                "fuel_N": finite_or_none(self.fuel_N),
                "time_s": finite_or_none(self.time_s), "cost_N": finite_or_none(self.cost_N), "reason": self.reason}


@dataclass
class TransitionTable:
    """One transition (B or D) tabulated over energy."""
    kind: str                        # "B" (coast, energy falling) or "D" (thrust, energy rising)
    theta_N_per_s: float
    energy_m: np.ndarray             # table energies E (m), increasing
    altitude_m: np.ndarray           # the command altitude h_c(E) (m)
    thrust_fraction: np.ndarray      # the command tau_c(E), clipped to [0, 1]
    mach: np.ndarray
    speed_m_s: np.ndarray
    energy_rate_m_per_m: np.ndarray          # dE/dR = excess / W (m/m, signed), NaN outside the envelope
    fuel_flow_N_per_s: np.ndarray
    feasible: np.ndarray             # bool per table energy
    reasons: list[str]               # why each infeasible energy is ("" where feasible)
    cumulative: dict = field(default_factory=dict, repr=False)   # name -> PchipInterpolator antiderivative
    weight_N: float = 1.0

    @property
    def direction(self) -> int:
        """Sign of dE along the transition: -1 for B (coast), +1 for D (thrust)."""
        return -1 if self.kind == "B" else 1

    def integrand(self, name: str) -> np.ndarray:
        """d(name)/|dE| at the table energies, per metre of energy: "range" (m/m), "fuel" (N/m),
        "time" (s/m), "cost" (N/m); NaN where infeasible."""
        w = 1.0 / np.abs(self.energy_rate_m_per_m)            # dR/dE = W / |excess|
        v = {"range": w, "time": w / self.speed_m_s, "fuel": w * self.fuel_flow_N_per_s / self.speed_m_s,
             "cost": w * (self.fuel_flow_N_per_s + self.theta_N_per_s) / self.speed_m_s}[name]
        return np.where(self.feasible, v, np.nan)

    def cumulative_at(self, name: str, energy_m):
        """Integral of integrand `name` from the first table energy to E (m): range in m, fuel and
        cost in N, time in s. NaN-free, since infeasible energies carry their nearest feasible
        neighbour's integrand; check feasibility separately (`interval` does)."""
        return self.cumulative[name](np.asarray(energy_m, float))

    def _feasible_between(self, e_lo, e_hi):
        e = self.energy_m
        lo = np.clip(np.searchsorted(e, e_lo, side="right") - 1, 0, len(e) - 1)
        hi = np.clip(np.searchsorted(e, e_hi, side="left"), 0, len(e) - 1)
        bad = np.concatenate([[0], np.cumsum(~self.feasible)])
        inside = (e_lo >= e[0] - 1e-9) & (e_hi <= e[-1] + 1e-9) & (e_hi >= e_lo)
        return inside & (bad[hi + 1] - bad[lo] == 0), lo, hi

    def interval_arrays(self, e_lo, e_hi) -> dict:
        """Vectorised intervals between energies e_lo <= e_hi (m), broadcast: dict of range_m,
        fuel_N, time_s, cost_N arrays (NaN where infeasible) and the boolean `feasible`."""
        e_lo, e_hi = np.broadcast_arrays(np.asarray(e_lo, float), np.asarray(e_hi, float))
        ok, _, _ = self._feasible_between(e_lo, e_hi)
        out = {}
        for name, key in (("range", "range_m"), ("fuel", "fuel_N"), ("time", "time_s"), ("cost", "cost_N")):
            a = np.clip(e_lo, self.energy_m[0], self.energy_m[-1])
            b = np.clip(e_hi, self.energy_m[0], self.energy_m[-1])
            out[key] = np.where(ok, self.cumulative_at(name, b) - self.cumulative_at(name, a), np.nan)
        out["feasible"] = ok
        return out

    def interval(self, e_lo: float, e_hi: float) -> TransitionInterval:
        """The transition between two energies (from e_hi down to e_lo for B, up for D)."""
        e_lo, e_hi = float(e_lo), float(e_hi)
        ok, lo, hi = self._feasible_between(np.array(e_lo), np.array(e_hi))
        if not bool(ok):
            if e_hi < e_lo:
                reason = "energy interval is empty (E_high < E_low)"
            elif e_lo < self.energy_m[0] - 1e-9 or e_hi > self.energy_m[-1] + 1e-9:
                reason = (f"energies {e_lo:.1f}..{e_hi:.1f} m outside the transition table "
                          f"{self.energy_m[0]:.1f}..{self.energy_m[-1]:.1f} m")
            else:
                j = lo + int(np.flatnonzero(~self.feasible[lo:hi + 1])[0])
                reason = f"infeasible at E = {self.energy_m[j]:.1f} m: {self.reasons[j]}"
            nan = float("nan")
            return TransitionInterval(self.kind, e_lo, e_hi, False, nan, nan, nan, nan, reason)
        d = self.interval_arrays(e_lo, e_hi)
        return TransitionInterval(self.kind, e_lo, e_hi, True, float(d["range_m"]), float(d["fuel_N"]),
                                  float(d["time_s"]), float(d["cost_N"]))

    def to_json(self) -> dict:
        """JSON-safe dict of the table with cumulative range (m) and cost (N)."""
        return {"kind": self.kind, "energy_m": strict_json(self.energy_m), "altitude_m": strict_json(self.altitude_m),
                "thrust_fraction": strict_json(self.thrust_fraction),
                "energy_rate_m_per_m": strict_json(self.energy_rate_m_per_m),
                "cumulative_range_m": strict_json(self.cumulative_at("range", self.energy_m)),
                "cumulative_cost_N": strict_json(self.cumulative_at("cost", self.energy_m)),
                "feasible": [bool(v) for v in self.feasible],
                "infeasible_reasons": sorted({r for r in self.reasons if r})}


def transition_table(model, theta_N_per_s: float, kind: str, energy_m, altitude_m, thrust_fraction,
                     convex=None) -> TransitionTable:
    """Tabulate transition `kind` ("B" or "D") at theta (N/s) on the energies `energy_m` (m,
    increasing) along the command altitudes `altitude_m` (m) at the thrust fractions
    `thrust_fraction`. `convex` (bool per energy, optional) marks energies where the hodograph
    is convex, which no transition may cross."""
    if kind not in ("B", "D"):
        raise ValueError(f"transition kind {kind!r} unknown; allowed: B (coast), D (thrust)")
    e = np.asarray(energy_m, float)
    h = np.asarray(altitude_m, float)
    tau = np.clip(np.asarray(thrust_fraction, float), 0.0, 1.0)
    n = len(e)
    ok, mach, v = envelope_mask(model, e, h)
    r = np.full(n, np.nan)
    ff = np.full(n, np.nan)
    if np.any(ok):
        _, _, excess, _ = model.forces(h[ok], mach[ok], tau[ok], 1.0)
        r[ok] = np.asarray(excess) / model.weight_N
        ff[ok] = np.asarray(model.fuel_flow_N_per_s(h[ok], mach[ok], tau[ok]))
    sign = 1.0 if kind == "D" else -1.0
    reasons = [""] * n
    feas = ok.copy()
    for i in range(n):
        if not ok[i]:
            reasons[i] = "command point outside the flight envelope"
        elif convex is not None and convex[i]:
            feas[i] = False
            reasons[i] = "convex hodograph (A = B): no relaxation"
        elif not sign * r[i] > R_MIN:
            feas[i] = False
            reasons[i] = ("thrust point cannot gain energy (excess <= 0 at tau_c1)" if kind == "D"
                          else "coast point cannot lose energy (excess >= 0 at tau_c0)")
    tab = TransitionTable(kind, float(theta_N_per_s), e, h, tau, mach, v, r, ff, feas, reasons,
                          weight_N=model.weight_N)
    for name in ("range", "fuel", "time", "cost"):
        y = tab.integrand(name)
        if np.any(feas):
            # infeasible points carry the nearest feasible value: intervals there are refused anyway
            idx = np.flatnonzero(feas)
            y = np.interp(e, e[idx], y[idx])
        else:
            y = np.zeros(n)
        tab.cumulative[name] = PchipInterpolator(e, y).antiderivative()
    return tab


@dataclass
class Transitions:
    """Both energy transitions of the relaxation oscillation on one energy grid."""
    coast: TransitionTable     # B
    thrust: TransitionTable    # D

    @property
    def energy_range_m(self) -> tuple[float, float]:
        """(first, last) table energy (m)."""
        return float(self.coast.energy_m[0]), float(self.coast.energy_m[-1])

    def chattering_cost_N_per_m(self, energy_m=None) -> np.ndarray:
        """Cost (N/m of range) of time-sharing the two command points at E: the hull value the
        transitions imply, (dJ_B/dE + dJ_D/dE) / (dR_B/dE + dR_D/dE). At the table energies if
        `energy_m` (m) is None, else linearly interpolated to it."""
        b, d = self.coast, self.thrust
        if energy_m is None:
            ib, idd = b.integrand("range"), d.integrand("range")
            cb, cd = b.integrand("cost"), d.integrand("cost")
        else:
            def at(t, k):
                return np.interp(energy_m, t.energy_m, t.integrand(k))

            ib, idd, cb, cd = at(b, "range"), at(d, "range"), at(b, "cost"), at(d, "cost")
        return (cb + cd) / (ib + idd)

    def to_json(self) -> dict:
        """{"B": ..., "D": ...}, each as TransitionTable.to_json."""
        return {"B": self.coast.to_json(), "D": self.thrust.to_json()}


def energy_transitions(model, theta_N_per_s: float, command_altitudes, energy_range_m=None,
                       n_energies: int = DEFAULT_N_ENERGIES) -> Transitions:
    """Both transitions at theta (N/s) on `n_energies` evenly spaced energies inside the command
    altitudes' energy range, narrowed to `energy_range_m` (m) if given. An energy counts as
    convex (no transition) where either raw command point around it is convex."""
    lo, hi = command_altitudes.energy_range_m
    if energy_range_m is not None:
        lo, hi = max(lo, float(energy_range_m[0])), min(hi, float(energy_range_m[1]))
    if not hi > lo:
        raise InfeasibleError(f"energy range {lo:.1f}..{hi:.1f} m is empty inside the command altitude tables")
    e = np.linspace(lo, hi, n_energies)
    convex = None
    if hasattr(command_altitudes, "convex") and len(command_altitudes.energy_m):
        raw_e = np.asarray(command_altitudes.energy_m, float)
        cv = np.asarray(command_altitudes.convex, bool)
        convex = cv[np.clip(np.searchsorted(raw_e, e), 0, len(raw_e) - 1)] | \
            cv[np.clip(np.searchsorted(raw_e, e) - 1, 0, len(raw_e) - 1)]
    b = transition_table(model, theta_N_per_s, "B", e, command_altitudes.h_c0(e), command_altitudes.tau_c0(e), convex)
    d = transition_table(model, theta_N_per_s, "D", e, command_altitudes.h_c1(e), command_altitudes.tau_c1(e), convex)
    return Transitions(b, d)


__all__ = ["R_MIN", "TransitionInterval", "TransitionTable", "Transitions", "energy_transitions",
           "transition_table"]
