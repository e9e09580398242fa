"""A plan's cycles as the figures and recordings show them: the thrust and coast arcs of a
periodic solution, the zeroth-order relaxation cycle in (Mach, altitude), and the reference costs a
cycle is judged by. Computed here once, drawn by `planner.plots` and recorded by
`sim_validation.report.recording`.

Thrust arcs are where tau > `planner.ocp.switching.THRUST_SPLIT`; energies and altitudes in m, costs in N/m.
"""
from __future__ import annotations

import numpy as np

from aircraft.units import G0_M_PER_S2
from planner.ocp.switching import THRUST_SPLIT


def speed_at(energy_m, altitude_m):
    """True airspeed (m/s) at specific energy E and altitude h (m): sqrt(2 g0 (E - h)), 0 where h >= E."""
    return np.sqrt(2 * G0_M_PER_S2 * np.maximum(np.asarray(energy_m) - altitude_m, 0.0))


def mach_at(model, energy_m, altitude_m):
    """Mach at specific energy E and altitude h (m) in the model's atmosphere (0 where h >= E)."""
    return speed_at(energy_m, altitude_m) / np.asarray(model.sound_speed_m_s(altitude_m), float)


def mask_runs(mask) -> list[tuple[int, int, bool]]:
    """The index runs [(i0, i1, value)] of consecutive equal values of a boolean array."""
    mask = np.asarray(mask, bool)
    cut = np.flatnonzero(np.diff(mask.astype(int)) != 0) + 1
    edges = np.concatenate([[0], cut, [len(mask)]]) if len(mask) else np.zeros(1, int)
    return [(int(a), int(b), bool(mask[a])) for a, b in zip(edges[:-1], edges[1:], strict=True)]


def thrust_arcs(sol):
    """(thrust mask, runs): the points on thrust arcs (tau > THRUST_SPLIT) and the index runs
    [(i0, i1, thrust?)] of consecutive points on one arc (a phase boundary's two points split
    the runs)."""
    thrust = np.asarray(sol.thrust_fraction) > THRUST_SPLIT
    return thrust, mask_runs(thrust)


def relaxation_cycle_points(plan, model) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """The zeroth-order relaxation cycle of the plan as (segment label, Mach, altitude m) per
    segment (the paper's figure 14); empty where the plan has no feasible cycle."""
    rel = plan.relaxation
    if rel is None or not rel.feasible or rel.profile is None:
        return []
    out = []
    for seg in rel.profile.segments:
        if seg.law == "command":
            E, h = np.array(seg.energy_table_m, float), np.array(seg.altitude_table_m, float)
        else:
            E, h = np.full(len(seg.range_table_m), float(seg.energy_m)), np.array(seg.altitude_track_m, float)
        out.append((seg.label, np.asarray(mach_at(model, E, h), float), h))
    return out


def reference_costs_N_per_m(plan) -> dict[str, float]:
    """The costs J(P) is judged by (N/m), where the plan has them: steady state, chattering at its
    energy, the global relaxed bound, the zeroth-order relaxation cycle."""
    per, ch, gb, rel = plan.periodic, plan.chattering.best, plan.global_bound, plan.relaxation
    c = {"steady state": per.steady_cost_N_per_m if per is not None else np.nan,
         "chattering (at its energy)": ch.cost_N_per_m if ch is not None else np.nan,
         "global relaxed bound": gb.cost_N_per_m if gb is not None else np.nan,
         "relaxation, zeroth order": rel.cost_N_per_m if rel is not None and rel.feasible else np.nan}
    return {k: float(v) for k, v in c.items() if np.isfinite(v)}
