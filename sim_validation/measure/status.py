"""The status of a measured flight: `ok` only when its number measures the plan (docs/design.md §7).

A report row (or `simulate`'s report) is `ok` only where the flight
- flew inside the envelope (else `failed`, with the runner's failure kind and reason);
- closed its measured cycles (else `open-cycles`);
- tracked its plan: the largest |h - h_cmd| over the measured cycles stays within the bound of
  each guidance law flown (else `off-plan`, with the error found);
- flew its plan's cycle: its energy span and its energies at the planned switches within
  `planner.tolerances.switch_energy_tolerance_m` of the plan's (`planner.profiles.cycle_energies`; else
  `off-plan`, whatever its altitude error: a small altitude error on another cycle is no
  measurement of the plan);
- flew its load factor: the RMS of n - n_cmd over the measured cycles within
  `MAX_LOAD_FACTOR_ERROR_RMS_G` (else `pitch-loop`: a load-factor loop that oscillates about
  its command, or misses it, pays induced drag the plan does not, and can do it with the
  altitude held to metres: the 737's 8 km steady hold on F4PM-scaled gains, n -0.56 to 2.57 g,
  +31 %);
- has an energy correction (else `no-energy-cost`: the hull has no k at the planned mean energy);
- is not dominated by the engine's fuel-flow lag: |lag share| <= `MAX_LAG_SHARE_PP` (else
  `engine-lag`: the gap is then mostly the fuel-flow lag of JSBSim's engine, named by its file).
The first rule broken names the status; the reason lists every rule broken.

The bounds and their reasons are in `planner.tolerances`.
"""
from __future__ import annotations

import math

from planner.tolerances import MAX_ALTITUDE_ERROR_M, MAX_LAG_SHARE_PP, MAX_LOAD_FACTOR_ERROR_RMS_G

OK = "ok"
FAILED = "failed"
OPEN_CYCLES = "open-cycles"
OFF_PLAN = "off-plan"
PITCH_LOOP = "pitch-loop"
NO_ENERGY_COST = "no-energy-cost"
ENGINE_LAG = "engine-lag"
STATUSES = (OK, FAILED, OPEN_CYCLES, OFF_PLAN, PITCH_LOOP, NO_ENERGY_COST, ENGINE_LAG)



def _finite(v) -> bool:
    return v is not None and isinstance(v, (int, float)) and math.isfinite(v)


def _cycle_difference(row: dict) -> str:
    """Which planned quantity the flown cycle misses most: its energy span or a switch energy."""
    spans = [v for v in (row.get("energy_span_flown_m") or []) if _finite(v)]
    planned = row.get("energy_span_planned_m")
    worst_switch = max(((k, v) for k, v in (row.get("switch_energy_errors_m") or {}).items() if _finite(v)),
                       key=lambda kv: kv[1], default=None)
    span_err = max((abs(v - planned) for v in spans), default=-1.0) if _finite(planned) else -1.0
    if worst_switch is None or span_err >= worst_switch[1]:
        far = max(spans, key=lambda v: abs(v - planned)) if spans else math.nan
        return f"energy span {far:.0f} m flown, {planned:.0f} m planned"
    return f"energy at {worst_switch[0]} off by {worst_switch[1]:.0f} m"


def _engine(row: dict) -> str:
    """The engine of the row's aircraft as its files name it ("F4N's J79-GE-11A x2")."""
    name = row.get("aircraft")
    if not name:
        return "the aircraft's engine"
    from aircraft.catalog import engine_label  # only here: the engine files name the engine

    return f"{name}'s {engine_label(name)}"


def flight_status(row: dict) -> tuple[str, str | None]:
    """(status, reason or None) of a measured flight from its report row.

    Reads `status` and `failure_reason` (the runner's: "ok" / "failed"), `cycles`,
    `cycles_completed` and the measurement's `cost_sim_N_per_km`, `altitude_err_max_by_law_m`,
    `energy_cost_N_per_m` and `lag_share_pp`. A row without a measurement is `failed`."""
    if row.get("status") == FAILED:
        return FAILED, row.get("failure_reason")
    if row.get("cost_sim_N_per_km") is None:
        return FAILED, row.get("failure_reason") or "no measured cycle completed"
    # a measured row carries these; one that lacks them cannot be judged, so it is not `ok`
    missing = [k for k in ("cycles", "cycles_completed", "altitude_err_max_by_law_m") if row.get(k) is None]
    if missing or not row["altitude_err_max_by_law_m"]:
        return FAILED, f"measurement incomplete: no {', '.join(missing) or 'altitude error per law'}"
    broken: list[tuple[str, str]] = []
    done, asked = row["cycles_completed"], row["cycles"]
    if done < asked:
        broken.append((OPEN_CYCLES, f"{done} of {asked} measured cycles completed"))
    for law, err in sorted(row["altitude_err_max_by_law_m"].items()):
        bound = MAX_ALTITUDE_ERROR_M.get(law)
        if bound is None:
            broken.append((OFF_PLAN, f"guidance law {law!r} has no altitude-error bound"))
        elif not _finite(err):
            broken.append((OFF_PLAN, f"{law} altitude error not measured (non-finite)"))
        elif err > bound:
            broken.append((OFF_PLAN, f"{law} altitude error {err:.0f} m > {bound:.0f} m"))
    err, tol = row.get("cycle_energy_error_m"), row.get("cycle_energy_tolerance_m")
    if not (_finite(err) and _finite(tol)):
        broken.append((OFF_PLAN, "flown cycle energies not compared with the plan's"))
    elif err > tol:
        broken.append((OFF_PLAN, f"flown cycle differs from the planned one by {err:.0f} m of energy > {tol:.0f} m "
                                 f"({_cycle_difference(row)})"))
    n_err = row.get("load_factor_err_rms_g")
    if not _finite(n_err):
        broken.append((PITCH_LOOP, "load-factor error not measured"))
    elif n_err > MAX_LOAD_FACTOR_ERROR_RMS_G:
        broken.append((PITCH_LOOP, f"load factor {n_err:.2f} g RMS about its command (> "
                                   f"{MAX_LOAD_FACTOR_ERROR_RMS_G:g} g): the pitch loop oscillates or lags, and its "
                                   "induced drag is in the number"))
    if not _finite(row.get("energy_cost_N_per_m")):
        broken.append((NO_ENERGY_COST, "no energy cost k at the planned mean energy: cost not corrected"))
    lag = row.get("lag_share_pp")
    if not _finite(lag):
        broken.append((ENGINE_LAG, "no unlagged fuel measured"))
    elif abs(lag) > MAX_LAG_SHARE_PP:
        broken.append((ENGINE_LAG, f"engine fuel-flow lag moves the cost {lag:+.1f} pp "
                                   f"(> {MAX_LAG_SHARE_PP:.0f} pp): the lag of {_engine(row)} in JSBSim, "
                                   "not the plan"))
    if not broken:
        return OK, None
    order = {s: i for i, s in enumerate(STATUSES)}
    first = min(broken, key=lambda b: order[b[0]])[0]
    off = [r for st, r in broken if st == OFF_PLAN]
    rest = [r for st, r in broken if st != OFF_PLAN]
    return first, "; ".join((["left its plan: " + ", ".join(off)] if off else []) + rest)
