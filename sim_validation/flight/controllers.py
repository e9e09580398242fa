"""Controllers: guidance commands -> load factor, thrust fraction, elevator and lever (docs/design.md §6).

Structure (both simulators share the first two loops, so the point-mass and the JSBSim flights
differ only in what sits below the load-factor command):

    altitude loop   hdot_c = V sin(gamma_ff) + K_h (h_c - h)             (clipped, gamma_c = asin(hdot_c / V))
    gamma loop      n_c = cos(gamma) + (V / g0) gamma_rate_ff + clip((V / g0) K_gamma (gamma_c - gamma), +-dn_max)
                    (a planned n replaces the curvature term), then n_c <= n_available, the
                    load factor at 85 % of min(CL_max, CL table top) at the current q
    autothrottle    tau = PI on (M_c - M), gains from the model's thrust authority b = T_mil / (m a)
    --- point mass: n_c and tau are its controls, at its step (0.1 s) ---
    --- JSBSim: these loops run in Python at the runner's wake (5 Hz), below them ---
    lever           lever = model.lever(tau) (dry: tau in [0, 1] -> lever in [0, lever_grid[-1]])   (Python)
    n-command slew, load-factor loop through the elevator (PI on n_c - n with pitch-rate damping,
    gain schedule q_ref / qbar, anti-windup) and wings leveller: JSBSim's own `<system>` at
    40 Hz (every 3rd 120 Hz step), generated from the registry's `PitchGains` (`sim_validation.flight.loop_system`).

n is measured against the model's apparent weight (`AircraftModel.apparent_weight_N`), as the
model's `forces` and `level_flight` use it, so n = 1 is level flight in both simulators.

All classes are scalar pure Python: they run inside the simulators' loops.
"""
from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass

import numpy as np

from aircraft.units import G0_M_PER_S2

# hdot_c / V beyond this is a near-vertical command: asin is replaced by the saturated angle
_SIN_GAMMA_SATURATION = 0.99
_GAMMA_SATURATED_RAD = 1.4
_MIN_AUTHORITY_PER_S = 1e-6   # keeps the autothrottle gains finite for an engine without span


@dataclass
class PathGains:
    """Altitude and flight-path loops (shared by both simulators); units as suffixed, n in g."""

    # The relaxation cycles need steep climbs: following h_c1(E) at full thrust is a ~35 deg
    # zoom on F4PM (dE/dt ~160 m/s, dh_c1/dE ~1.1), so the climb-rate and path-angle limits are
    # wide; the gamma loop is kept slow (0.65 rad/s) and its correction small (1 g) so that, with
    # the JSBSim runner's slew limit on n_c, large manoeuvres do not excite the pitch loop.
    k_h_per_s: float = 0.12          # altitude error -> climb rate (time constant ~8 s)
    k_gamma_per_s: float = 0.65      # flight-path error -> d(gamma)/dt
    hdot_max_m_s: float = 250.0      # climb-rate command limit
    gamma_max_rad: float = 0.8       # flight-path command limit (~46 deg)
    dn_max: float = 1.0              # limit of the gamma loop's correction (g)
    n_min: float = -0.5              # load-factor command limits (g)
    n_max: float = 4.0               # further limited by the lift available (`n_available`)


class PathController:
    """h_c, gamma_ff (and a planned n or d gamma/dt) -> load-factor command n_c (g).

    `gamma_cmd_rad` holds the last flight-path command (rad), for the records.
    """

    def __init__(self, gains: PathGains | None = None) -> None:
        self.g = gains or PathGains()
        self.gamma_cmd_rad = 0.0

    def load_factor(self, h_cmd: float, gamma_ff: float, gamma_rate_ff: float, n_ff: float,
                    h: float, gamma: float, v: float, n_available: float = 3.0,
                    gain_scale: float = 1.0) -> float:
        """The load-factor command (g) from the altitude command and altitude (m), the feed-forward
        path angle and path angle (rad), its rate (rad/s), a planned load factor (g, NaN if none),
        the airspeed (m/s) and the load factor the lift allows (g).

        `gain_scale` (<= 1) slows the altitude and gamma loops together (JSBSim at low qbar).
        """
        g = self.g
        hdot = v * math.sin(gamma_ff) + gain_scale * g.k_h_per_s * (h_cmd - h)
        if hdot > g.hdot_max_m_s:
            hdot = g.hdot_max_m_s
        elif hdot < -g.hdot_max_m_s:
            hdot = -g.hdot_max_m_s
        s = hdot / v
        gm = g.gamma_max_rad
        gc = (math.asin(s) if -_SIN_GAMMA_SATURATION < s < _SIN_GAMMA_SATURATION
              else math.copysign(_GAMMA_SATURATED_RAD, s))
        gc = gm if gc > gm else (-gm if gc < -gm else gc)
        self.gamma_cmd_rad = gc
        cos_g = math.cos(gamma)
        curv = (n_ff - math.cos(gamma_ff)) if n_ff == n_ff else v / G0_M_PER_S2 * gamma_rate_ff
        dn = v / G0_M_PER_S2 * gain_scale * g.k_gamma_per_s * (gc - gamma)
        dn = g.dn_max if dn > g.dn_max else (-g.dn_max if dn < -g.dn_max else dn)
        n = cos_g + curv + dn
        top = g.n_max if g.n_max < n_available else n_available
        return top if n > top else (g.n_min if n < g.n_min else n)


class AutoThrottle:
    """PI on Mach -> thrust fraction, with anti-windup; tuned from the thrust authority.

    dM/dt ~ b tau with b = T_mil / (m a) [1/s]; the closed loop s^2 + b Kp s + b Ki has natural
    frequency `omega_rad_s` (rad/s) and damping `zeta` (-). `authority_per_s` is b (1/s), `tau0`
    the thrust fraction to start from (-).
    """

    def __init__(self, authority_per_s: float, tau0: float, omega_rad_s: float = 0.12,
                 zeta: float = 1.0) -> None:
        b = max(authority_per_s, _MIN_AUTHORITY_PER_S)
        self.kp = 2.0 * zeta * omega_rad_s / b
        self.ki = omega_rad_s**2 / b
        self.integral = min(max(tau0, 0.0), 1.0)

    def reset(self, tau0: float) -> None:
        """Restart the integrator at thrust fraction `tau0` (-), clipped to [0, 1]."""
        self.integral = min(max(tau0, 0.0), 1.0)

    def update(self, mach_cmd: float, mach: float, dt: float) -> float:
        """The thrust fraction in [0, 1] after a step of `dt` (s) with Mach error mach_cmd - mach."""
        e = mach_cmd - mach
        tau = self.integral + self.kp * e
        if 0.0 < tau < 1.0 or (tau >= 1.0 and e < 0) or (tau <= 0.0 and e > 0):
            self.integral += self.ki * e * dt
            self.integral = min(max(self.integral, 0.0), 1.0)
        return 1.0 if tau > 1.0 else (0.0 if tau < 0.0 else tau)


def autothrottle_authority(model, altitude_m: float, mach: float) -> float:
    """b = (T_mil - T_idle) / (m a) (1/s): dMach/dt per unit thrust fraction, at altitude (m), Mach."""
    a = float(model.sound_speed_m_s(altitude_m))
    span = float(model.thrust_mil_N(altitude_m, mach) - model.thrust_idle_N(altitude_m, mach))
    mass = model.weight_N / G0_M_PER_S2
    return span / (mass * a)


class LeverMap:
    """tau -> JSBSim lever with the model's own map (linear in sqrt(tau)), scalar pure Python.

    Both thrust fraction and lever are dimensionless; `max_lever` is the top of the dry range.
    """

    def __init__(self, model) -> None:
        self.xs = [float(x) for x in np.sqrt(model.tau_of_lever_grid)]
        self.ys = [float(y) for y in model.lever_grid]
        self.max_lever = self.ys[-1]

    def __call__(self, tau: float) -> float:
        """The lever (-) that gives thrust fraction `tau` (-)."""
        x = math.sqrt(tau) if tau > 0.0 else 0.0
        xs, ys = self.xs, self.ys
        if x <= xs[0]:
            return ys[0]
        if x >= xs[-1]:
            return ys[-1]
        i = bisect_right(xs, x)
        return ys[i - 1] + (ys[i] - ys[i - 1]) * (x - xs[i - 1]) / (xs[i] - xs[i - 1])

    def inverse(self, lever: float) -> float:
        """The thrust fraction JSBSim's steady engine gives at `lever` (for trim start-up)."""
        xs, ys = self.ys, self.xs
        if lever <= xs[0]:
            return ys[0] ** 2
        if lever >= xs[-1]:
            return ys[-1] ** 2
        i = bisect_right(xs, lever)
        y = ys[i - 1] + (ys[i] - ys[i - 1]) * (lever - xs[i - 1]) / (xs[i] - xs[i - 1])
        return y * y
