"""The status of a measured flight: `ok` only when its number measures the plan (DESIGN 6).

A report row (or `simulate`'s report) is `ok` only where the flight
- flew inside the envelope (else `failed`, with the runner's failure kind and reason);
- closed its measured cycles (else `open-cycles`);
- tracked its plan: the largest |h - h_cmd| over the measured cycles stays within the bound of
  each guidance law flown (else `off-plan`, with the error found);
- has an energy correction (else `no-energy-cost`: the hull has no k at the flown energy);
- is not dominated by the engine's fuel-flow lag: |lag share| <= `MAX_LAG_SHARE_PP` (else
  `engine-lag`: the gap is then mostly JSBSim's J79 fuel-flow lag, not the plan).
The first rule broken names the status; the reason lists every rule broken.

Altitude-error bounds (m), per guidance law, from the flights of `validate` (quick and full,
both aircraft) that track their plan, with margin:
- hold: a steady hold settles within a metre (<= 0.5 m seen); 20 m still means "holding";
- track: the averaging tracks follow their h(R) within 8 m (<= 7.6 m seen) and the relaxation
  tracks A/C within ~110 m; 150 m;
- command: a command segment flies the command-altitude table against the flown energy; the
  aircraft trails the table by its path-loop lag after each switch (relaxation: up to ~80 m on
  the cycles that fly as planned), and 250 m is the bound. A relaxation cycle whose optimum puts
  the thrust line hundreds of metres below where the aircraft can follow (700+ m errors) is not
  the planned cycle: off-plan.
"""
from __future__ import annotations

import math

OK = "ok"
FAILED = "failed"
OPEN_CYCLES = "open-cycles"
OFF_PLAN = "off-plan"
NO_ENERGY_COST = "no-energy-cost"
ENGINE_LAG = "engine-lag"
STATUSES = (OK, FAILED, OPEN_CYCLES, OFF_PLAN, NO_ENERGY_COST, ENGINE_LAG)

HOLD_MAX_ALTITUDE_ERROR_M = 20.0
TRACK_MAX_ALTITUDE_ERROR_M = 150.0
COMMAND_MAX_ALTITUDE_ERROR_M = 250.0
MAX_ALTITUDE_ERROR_M = {"hold": HOLD_MAX_ALTITUDE_ERROR_M, "track": TRACK_MAX_ALTITUDE_ERROR_M,
                        "command": COMMAND_MAX_ALTITUDE_ERROR_M}
MAX_LAG_SHARE_PP = 2.0    # |headline - unlagged| / predicted beyond which the lag dominates


def _finite(v) -> bool:
    return v is not None and isinstance(v, (int, float)) and math.isfinite(v)


def flight_status(row: dict) -> tuple[str, str | None]:
    """(status, reason or None) of a measured flight from its report row.

    Reads `status` and `failure_reason` (the runner's: "ok" / "failed"), `cycles`,
    `cycles_completed` and the measurement's `cost_sim_N_per_km`, `altitude_err_max_by_law_m`,
    `energy_cost_N_per_m` and `lag_share_pp`. A row without a measurement is `failed`."""
    if row.get("status") == FAILED:
        return FAILED, row.get("failure_reason")
    if row.get("cost_sim_N_per_km") is None:
        return FAILED, row.get("failure_reason") or "no measured cycle completed"
    broken: list[tuple[str, str]] = []
    done, asked = row.get("cycles_completed"), row.get("cycles")
    if done is not None and asked is not None and done < asked:
        broken.append((OPEN_CYCLES, f"{done} of {asked} measured cycles completed"))
    for law, err in sorted((row.get("altitude_err_max_by_law_m") or {}).items()):
        bound = MAX_ALTITUDE_ERROR_M.get(law)
        if bound is None:
            broken.append((OFF_PLAN, f"guidance law {law!r} has no altitude-error bound"))
        elif not _finite(err) or err > bound:
            broken.append((OFF_PLAN, f"left its plan: {law} altitude error {err:.0f} m > {bound:.0f} m"))
    if not _finite(row.get("energy_cost_N_per_m")):
        broken.append((NO_ENERGY_COST, "no energy cost k at the flown mean energy: cost not corrected"))
    lag = row.get("lag_share_pp")
    if not _finite(lag):
        broken.append((ENGINE_LAG, "no unlagged fuel measured"))
    elif abs(lag) > MAX_LAG_SHARE_PP:
        broken.append((ENGINE_LAG, f"engine fuel-flow lag moves the cost {lag:+.1f} pp "
                                   f"(> {MAX_LAG_SHARE_PP:.0f} pp): JSBSim's J79 lag, not the plan"))
    if not broken:
        return OK, None
    order = {s: i for i, s in enumerate(STATUSES)}
    first = min(broken, key=lambda b: order[b[0]])[0]
    return first, "; ".join(r for _, r in broken)
