"""The airframe's load-factor response to an elevator step, measured in JSBSim, and the integral
gain it allows.

At the reference point (`aircraft.envelope.reference_point`, the best theta = 0 cruise) the
aircraft is trimmed by JSBSim, the command `fcs/elevator-cmd-norm` is stepped nose-up by
STEP_NORM with the harness's loops off, and n(t) is recorded for RECORD_S. A second-order step
with a dead time is fitted to it:

    n(t) - n0 = K d (1 - exp(-z w t') (cos(w_d t') + z / sqrt(1 - z^2) sin(w_d t'))),  t' = t - tau

(w_d = w sqrt(1 - z^2); cosh and sinh of w sqrt(z^2 - 1) t' where z > 1),

K (g per unit of command, at constant speed over those seconds), the short period's w (rad/s)
and its damping z. Where that does not describe the record (FIT_RMS_MAX_SHARE), the fit takes
the transfer function's right-half-plane zero, K w^2 (1 - T s) / (s^2 + 2 z w s + w^2): the
tail's own lift moves n at the centre of gravity against the command before the airframe turns
(the F-15's n first drops by a fifth of its rise), and the step above becomes
n - n0 = K d (step(t') - T dstep/dt'); the provenance says which of the two was fitted. The
load-factor loop is a PI on n with a pitch-rate damper; its integral part alone, ki on this
plant, closes s^3 + 2 z w s^2 + w^2 (1 - ki K T) s + ki K w^2, stable while
ki K < 2 z w / (1 + 2 z w T) (Routh; 2 z w without the zero). A dead time tau is the same zero
to first order (exp(-tau s) ~ 1 - tau s: on the 737 and F4N the two fits give tau ~ T), and the
plain fit's limit does not count it: it costs the 737 7 % of its limit, inside the margin below.
The gains keep F4PM's loop scaled by the static gain (`pitch_path.gains_from_static_gain`)
where that lies within half of this limit (6 dB of gain margin on the bare airframe, the damper's
help not counted), and take that half where it does not: the 737 at its 14.2 km cruise (w 1.44
rad/s, z 0.25, K 1.19 g) gets a fifth of the scaled ki, on which its 8.2 and 14.2 km holds fly
within 1 m at n 0.001 g RMS, where the scaled gains oscillated at 1 g RMS or stalled.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy.optimize import least_squares

from .registry import PitchGains
from .units import PSF_TO_PA

STEP_NORM = 0.02          # the nose-up step of the normalised command: a few hundredths of a g
RECORD_S = 4.0            # the short period's few cycles; the phugoid has not begun to matter
FIT_RMS_MAX_SHARE = 0.05  # a fit that misses the record by more than this share of its peak is no fit
INTEGRAL_MARGIN = 0.5     # ki K at most this share of the bare airframe's Routh limit 2 z w


@dataclass(frozen=True)
class ShortPeriod:
    """The fitted step response at one flight condition (units in the names)."""

    altitude_m: float
    mach: float
    dynamic_pressure_Pa: float
    g_per_unit: float             # K: steady n per unit of nose-up command over the record (g)
    omega_rad_s: float            # short-period natural frequency
    damping: float                # its damping ratio
    dead_time_s: float            # the FCS's and actuator's delay
    fit_rms_g: float              # the fit's residual against the record
    zero_time_s: float = 0.0      # T of the right-half-plane zero (s); 0: the plain second-order step

    def as_dict(self) -> dict:
        return asdict(self)

    @property
    def integral_gain_limit(self) -> float:
        """The ki (unit of command per g per s) whose integral loop sits at INTEGRAL_MARGIN of
        the Routh limit on this airframe."""
        two_zw = 2.0 * self.damping * self.omega_rad_s
        return INTEGRAL_MARGIN * two_zw / (self.g_per_unit * (1.0 + two_zw * self.zero_time_s))


def step_response(t_s: np.ndarray, K: float, omega: float, zeta: float, tau: float, step: float,
                  zero_s: float = 0.0) -> np.ndarray:
    """n(t) - n0 (g) of the second-order step with dead time, and with the right-half-plane zero
    of time zero_s (s) where that is not 0 (module docstring)."""
    tt = np.maximum(np.asarray(t_s, float) - tau, 0.0)
    root = math.sqrt(max(abs(1.0 - zeta * zeta), 1e-12))
    wd = omega * root
    decay = np.exp(-zeta * omega * tt)
    if zeta < 1.0:       # under-damped; over-damped (an F-4 at cruise) with the hyperbolic pair
        shape = np.cos(wd * tt) + zeta / root * np.sin(wd * tt)
        rate = omega / root * np.sin(wd * tt)
    else:
        shape = np.cosh(wd * tt) + zeta / root * np.sinh(wd * tt)
        rate = omega / root * np.sinh(wd * tt)
    return K * step * (1.0 - decay * shape - zero_s * decay * rate)


def _fit(t_s: np.ndarray, dn_g: np.ndarray, step: float, start: list[float], with_zero: bool):
    """least_squares of `step_response` to the record: ((K, omega, zeta, tau, T), rms g, success)."""
    lo, hi = [-1e3, 0.1, 0.01, 0.0], [1e3, 30.0, 5.0, 0.5]
    if with_zero:
        lo, hi = lo + [0.0], hi + [2.0]
    res = least_squares(lambda p: step_response(t_s, *p[:4], step, *p[4:]) - dn_g, start, bounds=(lo, hi))
    params = [float(x) for x in res.x] + ([] if with_zero else [0.0])
    return params, float(np.sqrt(np.mean(res.fun**2))), bool(res.success)


def fit_short_period(t_s: np.ndarray, dn_g: np.ndarray, step: float) -> tuple[float, float, float, float, float, float]:
    """(K g/unit, omega rad/s, zeta, dead time s, rms g, zero time T s) fitted to a recorded step
    response: the plain second-order step (T = 0), or, where that misses the record by more than
    FIT_RMS_MAX_SHARE of its peak, the step with the right-half-plane zero. Raises ValueError
    naming the miss where neither describes the record."""
    t_s, dn_g = np.asarray(t_s, float), np.asarray(dn_g, float)
    k0 = float(dn_g[-1] / step) if step else 1.0
    peak = float(np.max(np.abs(dn_g)))
    params, rms, ok = _fit(t_s, dn_g, step, [k0, 2.0, 0.5, 0.02], with_zero=False)
    plain_rms = rms
    if not ok or rms > FIT_RMS_MAX_SHARE * peak:
        params, rms, ok = _fit(t_s, dn_g, step, params[:4] + [0.05], with_zero=True)
    if not ok or rms > FIT_RMS_MAX_SHARE * peak:
        raise ValueError(f"the elevator step response is not a second-order step: fit rms {plain_rms:.3g} g, "
                         f"{rms:.3g} g with a right-half-plane zero, against a peak of {peak:.3g} g")
    K, w, z, tau, T = params
    return K, w, z, tau, rms, T


def measure_short_period(s, model, ref: dict) -> ShortPeriod:
    """The ShortPeriod at the reference point `ref` (altitude_m, mach) of a JSBSim session `s`
    (`aircraft.session.Session`, loops off): JSBSim's trim, a nose-up command step, the fit.
    ValueError (one line) where the trim, the response or the fit fails."""
    lf = model.level_flight(ref["altitude_m"], ref["mach"])
    s.set_ic(ref["altitude_m"], ref["mach"], alpha_rad=float(lf.alpha_rad), lever=float(lf.lever))
    try:
        s.trim()
    except RuntimeError as e:
        raise ValueError(f"{model.name}: JSBSim's trim fails at h {ref['altitude_m']:.0f} m, "
                         f"M {ref['mach']:.3f} for the elevator step: {e}") from None
    n0, qbar_psf = s["accelerations/Nz"], s["aero/qbar-psf"]
    cmd0 = s["fcs/elevator-cmd-norm"]
    step = -STEP_NORM                       # nose-up is a negative command (more lift: n rises)
    s["fcs/elevator-cmd-norm"] = cmd0 + step
    dt = s.fdm.get_delta_t()
    t, dn = [], []
    for k in range(int(round(RECORD_S / dt))):
        s.run(1)
        t.append((k + 1) * dt)
        dn.append(s["accelerations/Nz"] - n0)
    K, w, z, tau, rms, T = fit_short_period(np.array(t), np.array(dn), STEP_NORM)   # per unit nose-up
    if not K > 0:
        raise ValueError(f"{model.name}: a nose-up command step lowered n (K {K:.3g} g per unit)")
    return ShortPeriod(altitude_m=float(ref["altitude_m"]), mach=float(ref["mach"]),
                       dynamic_pressure_Pa=float(qbar_psf * PSF_TO_PA), g_per_unit=K, omega_rad_s=w,
                       damping=z, dead_time_s=tau, fit_rms_g=rms, zero_time_s=T)


def gains_within_response(scaled: PitchGains, sp: ShortPeriod) -> PitchGains:
    """`scaled` (F4PM's loop scaled by the static gain, scheduled from sp's dynamic pressure) with
    its ki capped at the response's `integral_gain_limit`."""
    return dataclasses.replace(scaled, ki_n=min(scaled.ki_n, sp.integral_gain_limit))
