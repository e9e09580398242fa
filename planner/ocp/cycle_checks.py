"""The checks a solved cycle of the periodic problem passes before it is called a cycle: its
controls flown again through the ODE, and the tolerances of that and of mesh doubling.

Shared by the exact periodic optimum (`planner.methods.periodic`) and the realisable relaxation cycle
(`planner.methods.realisable`), which solve the same transcription (`planner.ocp.periodic_ocp`).
"""
from __future__ import annotations

import numpy as np

from aircraft.units import G0_M_PER_S2
from planner.errors import SolverError
from planner.ocp.collocation import integrate_controls
from planner.ocp.dynamics import PointMass
from planner.ocp.periodic_ocp import CycleSolution
from planner.tolerances import REINTEGRATION_TOL


def point_mass_rhs(model, theta_N_per_s: float):
    """(h, V, gamma, n, tau) -> (dh, dV, dgamma, cost, fuel, time per metre) as one CasADi
    function: `planner.ocp.dynamics.PointMass`, the NLP's ODE, for the re-integration."""
    import casadi as ca

    h, v, gam, n, tau = (ca.MX.sym(s) for s in ("h", "V", "gamma", "n", "tau"))
    pm = PointMass(model, h, v, gam, n, tau, theta_N_per_s)
    out = ca.vertcat(*pm.derivatives(), pm.cost_N_per_m, pm.fuel_N_per_m, pm.time_s_per_m)
    return ca.Function("point_mass_rhs", [h, v, gam, n, tau], [out])


def reintegration_check(model, sol: CycleSolution, rtol: float = 1e-9, atol: float = 1e-9) -> dict:
    """The solved controls flown through the ODE by DOP853 from the solved initial state: the
    closure of h [m], V [m/s], gamma [rad] after one period and the cost against the NLP's. An
    integration that fails is a failed check with its reason."""
    f = point_mass_rhs(model, sol.theta_N_per_s)
    y0 = np.array([sol.altitude_m[0], sol.speed_m_s[0], sol.gamma_rad[0], 0.0, 0.0, 0.0])
    try:
        y = integrate_controls(lambda z, n, tau: f(z[0], z[1], z[2], n, tau), y0, sol, rtol, atol)
    except SolverError as e:
        return {"ok": False, "method": "scipy solve_ivp DOP853, rtol 1e-9", "error": str(e),
                "limit_rel": REINTEGRATION_TOL}
    j_ri = y[3] / sol.period_m
    rel = (j_ri - sol.cost_N_per_m) / sol.cost_N_per_m
    e0 = sol.altitude_m[0] + sol.speed_m_s[0] ** 2 / (2 * G0_M_PER_S2)
    e1 = y[0] + y[1] ** 2 / (2 * G0_M_PER_S2)
    return {"ok": bool(abs(rel) <= REINTEGRATION_TOL), "method": "scipy solve_ivp DOP853, rtol 1e-9",
            "altitude_closure_m": float(y[0] - sol.altitude_m[0]), "speed_closure_m_s": float(y[1] - sol.speed_m_s[0]),
            "gamma_closure_rad": float(y[2] - sol.gamma_rad[0]), "energy_closure_m": float(e1 - e0),
            "reintegrated_cost_N_per_km": float(j_ri * 1e3), "nlp_cost_N_per_km": float(sol.cost_N_per_m * 1e3),
            "cost_rel_diff": float(rel), "limit_rel": REINTEGRATION_TOL}
