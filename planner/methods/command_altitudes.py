"""Command altitudes of the relaxation oscillation (docs/design.md §5.2, §5.4, paper "Command Altitudes").

At each specific energy E (m) the lower convex hull of the level-flight hodograph (r, c), with
r = dE/dR (m/m) and c = (F + theta) / V (N/m), touches the hodograph at two points on either
side of r = 0 (`hodograph`):

    h_c0(E) = h_A(E), tau_c0(E) = tau_A(E)    coasting point A, r < 0 (energy decreasing, tau_c0 ~ 0)
    h_c1(E) = h_B(E), tau_c1(E) = tau_B(E)    thrusting point B, r > 0 (energy increasing, tau_c1 ~ 1)

The relaxation oscillation flies its energy transitions along them: B (coast) falls from E2 to
E1 along h_c0(E) at tau_c0, D (thrust) climbs from E1 to E2 along h_c1(E) at tau_c1, and the
constant-energy transients A and C join h_c1 and h_c0 at E2 and E1 (`transitions`,
`transients`, `relaxation`). Mind the letters, both the paper's: the hull points A and B are not
the cycle's segments A and B; the coast segment B flies along the hull point A.

The raw points are the polished hull points of `hodograph.chattering_points`; the smooth
functions are scipy smoothing splines through them (generalised cross-validation picks the
smoothing), evaluated only inside the energy span of the feasible raw points (never
extrapolated). Where the hodograph is convex (A = B, no chattering gain) the raw points sit on
the steady-state altitude and are flagged `convex`.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import make_smoothing_spline

from aircraft.splines import LinearInterpolant
from planner.errors import InfeasibleError
from planner.methods.hodograph import ChatteringCurve, chattering_curve
from planner.methods.steady_state import DEFAULT_ENERGY_RANGE_M, DEFAULT_N_ENERGIES


def _spline(x, y):
    """Smoothing spline (GCV) or, with too few points, linear interpolation."""
    if len(x) >= 5 and np.ptp(y) > 0:
        return make_smoothing_spline(x, y)
    return LinearInterpolant(np.asarray(x, float), np.asarray(y, float))


@dataclass
class CommandAltitudes:
    """The raw command points at one theta and their smoothing splines h_c0, h_c1, tau_c0, tau_c1.

    The arrays are parallel, one entry per feasible chattering point, by increasing energy."""
    theta_N_per_s: float              # time weight theta (N/s)
    energy_m: np.ndarray              # raw energies E (m) (feasible chattering points only)
    altitude_c0_m: np.ndarray         # A: coast
    altitude_c1_m: np.ndarray         # B: thrust
    thrust_fraction_c0: np.ndarray    # tau at A (-)
    thrust_fraction_c1: np.ndarray    # tau at B (-)
    mach_c0: np.ndarray
    mach_c1: np.ndarray
    convex: np.ndarray                # A = B at these energies
    lambda_E: np.ndarray              # energy costate, -(hull slope) at r = 0 (N/m)
    _splines: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        e = self.energy_m
        if len(e) == 0:
            return
        self._splines = {
            "h_c0": _spline(e, self.altitude_c0_m), "h_c1": _spline(e, self.altitude_c1_m),
            "tau_c0": _spline(e, self.thrust_fraction_c0), "tau_c1": _spline(e, self.thrust_fraction_c1),
        }

    @property
    def energy_range_m(self) -> tuple[float, float]:
        """(first, last) raw energy (m): where the splines may be evaluated."""
        return float(self.energy_m[0]), float(self.energy_m[-1])

    def _eval(self, key, energy_m, clip=None):
        if not self._splines:
            raise InfeasibleError("no command altitudes: chattering is infeasible at every energy")
        e = np.asarray(energy_m, float)
        lo, hi = self.energy_range_m
        if np.any((e < lo - 1e-6) | (e > hi + 1e-6)):
            raise ValueError(f"energy {np.min(e):.6g}..{np.max(e):.6g} m outside the command "
                             f"altitude tables, valid range {lo:.6g} to {hi:.6g} m")
        y = np.asarray(self._splines[key](e), float)
        if clip is not None:
            y = np.clip(y, *clip)
        return y if y.shape else float(y)

    def h_c0(self, energy_m):
        """Coasting command altitude (m) at energy E (m)."""
        return self._eval("h_c0", energy_m)

    def h_c1(self, energy_m):
        """Thrusting command altitude (m) at energy E (m)."""
        return self._eval("h_c1", energy_m)

    def tau_c0(self, energy_m):
        """Thrust fraction while coasting along h_c0 (0..1)."""
        return self._eval("tau_c0", energy_m, clip=(0.0, 1.0))

    def tau_c1(self, energy_m):
        """Thrust fraction while thrusting along h_c1 (0..1)."""
        return self._eval("tau_c1", energy_m, clip=(0.0, 1.0))

    def raw_points(self) -> list[dict]:
        """The raw points as JSON-ready dicts (m, -, N/m, as the fields)."""
        return [dict(energy_m=float(e), altitude_c0_m=float(a), altitude_c1_m=float(b),
                     thrust_fraction_c0=float(ta), thrust_fraction_c1=float(tb), mach_c0=float(ma),
                     mach_c1=float(mb), convex=bool(cv), lambda_E=float(lm))
                for e, a, b, ta, tb, ma, mb, cv, lm in zip(
                    self.energy_m, self.altitude_c0_m, self.altitude_c1_m, self.thrust_fraction_c0,
                    self.thrust_fraction_c1, self.mach_c0, self.mach_c1, self.convex, self.lambda_E, strict=True)]

    def max_spline_error_m(self) -> float:
        """Largest |spline - raw| in altitude (how much the smoothing moved the points)."""
        if len(self.energy_m) == 0:
            return float("nan")
        return float(max(np.max(np.abs(self.h_c0(self.energy_m) - self.altitude_c0_m)),
                         np.max(np.abs(self.h_c1(self.energy_m) - self.altitude_c1_m))))


def command_altitudes_from_curve(curve: ChatteringCurve) -> CommandAltitudes:
    """Command altitudes from the feasible points of an already computed chattering curve."""
    pts = [p for p in curve.points if p.feasible and p.coast is not None]
    a = lambda f: np.array([f(p) for p in pts], float)  # noqa: E731
    return CommandAltitudes(
        curve.theta_N_per_s, a(lambda p: p.energy_m), a(lambda p: p.coast.altitude_m),
        a(lambda p: p.thrust.altitude_m), a(lambda p: p.coast.thrust_fraction),
        a(lambda p: p.thrust.thrust_fraction), a(lambda p: p.coast.mach), a(lambda p: p.thrust.mach),
        np.array([p.convex for p in pts], bool), a(lambda p: p.lambda_E))


def command_altitudes(model, theta_N_per_s: float, energy_range_m=DEFAULT_ENERGY_RANGE_M,
                      n_energies: int = DEFAULT_N_ENERGIES) -> CommandAltitudes:
    """Command altitudes at theta (N/s) from a chattering curve on `n_energies` energies over
    `energy_range_m` (m)."""
    return command_altitudes_from_curve(chattering_curve(model, theta_N_per_s, energy_range_m=energy_range_m,
                                                         n_energies=n_energies))
