"""Monte Carlo robustness: the nominal plans flown under random weight, ISA offset and wind (docs/design.md §12).

Each method is planned once at nominal conditions (theta given, the identified model's weight,
JSBSim's standard atmosphere, still air) and its flyable optimum flown under per-sample
perturbations, each uniform over its range: weight x (1 +- 10 %), ISA offset +-15 K, a steady
head- or tailwind of up to 20 m/s along the flight heading (`sim_validation.flight.conditions`).

Sample k's draws come from `numpy.random.SeedSequence(seed).spawn(n)[k]`, which is
`SeedSequence(seed, spawn_key=(k,))`: they depend on (seed, k) only, so `--sample K` re-flies
sample K alone, bit for bit, whatever the number of samples. Costs are per km of ground range
(the `cost_sim_air_N_per_km` column gives air range); the gap is the flight's corrected cost
against the NOMINAL prediction, so it measures how far the plan's number survives the day.
"""
from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from sim_validation.flight.conditions import FlightConditions
from sim_validation.report.sweep_rows import ok_flights

from .sweep import ResultsLog, SweepPlanJob, TaskStream, flights_per_profile, plan_then_fly
from .sweep_theta import plan_prefix

WEIGHT_SPREAD = 0.10        # weight factor 1 +- this
ISA_OFFSET_SPREAD_K = 15.0
WIND_SPREAD_M_S = 20.0


def sample_conditions(seed: int, k: int) -> FlightConditions:
    """Sample k's perturbation from its own seed sequence (module docstring)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(k,)))
    w, t, v = rng.uniform(-1.0, 1.0, 3)
    return FlightConditions(weight_factor=float(1.0 + WEIGHT_SPREAD * w), isa_offset_K=float(ISA_OFFSET_SPREAD_K * t),
                            tailwind_m_s=float(WIND_SPREAD_M_S * v))


@dataclass(frozen=True)
class MonteCarlo:
    """samples to fly (indices: a range or a tuple), seed, theta (N/s), aircraft, methods,
    simulators, quick, output."""

    samples: Sequence[int]
    seed: int
    theta_N_per_s: float
    aircraft: str
    methods: tuple[str, ...]
    sims: tuple[str, ...]
    quick: bool
    out_dir: str


class Variants:
    """(task id suffix, conditions, row fields) of every sample, drawn as they are iterated (a
    100,000-sample sweep never holds 100,000 of them)."""

    def __init__(self, mc: MonteCarlo) -> None:
        self.mc = mc

    def __len__(self) -> int:
        return len(self.mc.samples)

    def __iter__(self) -> Iterator[tuple[str, FlightConditions, dict]]:
        seed = self.mc.seed
        for k in self.mc.samples:
            c = sample_conditions(seed, k)
            yield (f"/mc-seed{seed}-sample{k:05d}", c,
                   {"seed": seed, "sample": k, "sample_seed": {"entropy": seed, "spawn_key": [k]},
                    "perturbation": c.to_json(), **c.to_json()})


def mc_tasks(mc: MonteCarlo, log: ResultsLog) -> TaskStream:
    """The plan (once) and every sample's flights that `log` has not finished."""
    job = SweepPlanJob(plan_prefix(mc.aircraft, mc.quick, mc.theta_N_per_s), mc.aircraft, mc.theta_N_per_s,
                       mc.methods, mc.quick, mc.out_dir)
    return plan_then_fly(job, lambda rows: flights_per_profile(rows, mc.sims, mc.out_dir, Variants(mc), log), log)


def mc_summary(rows: list[dict], methods: tuple[str, ...], sims: tuple[str, ...]) -> dict:
    """Per method and simulator: flights by status, the flown corrected cost and gap (median, 5th
    and 95th percentiles over `ok` flights), and the share of samples where the method's flown
    saving over the steady flight of the same sample and simulator survives (> 0)."""
    flights = [r for r in rows if r.get("kind") == "flight"]
    ok = ok_flights(rows)
    out = {}
    for sim in sims:
        steady = {r["sample"]: r["cost_sim_corrected_N_per_km"] for r in ok if r["method"] == "steady"
                  and r["sim"] == sim}
        for m in methods:
            mine = [r for r in ok if r["method"] == m and r["sim"] == sim]
            if not any(r["method"] == m and r["sim"] == sim for r in flights):
                continue
            statuses: dict[str, int] = {}
            for r in flights:
                if r["method"] == m and r["sim"] == sim:
                    statuses[r["status"]] = statuses.get(r["status"], 0) + 1
            cost = np.array([r["cost_sim_corrected_N_per_km"] for r in mine])
            gap = np.array([r["gap_pct"] for r in mine if r.get("gap_pct") is not None])
            pairs = [(r["cost_sim_corrected_N_per_km"], steady[r["sample"]]) for r in mine if r["sample"] in steady]
            entry = {"flights": sum(statuses.values()), "statuses": statuses, "ok": len(mine),
                     "cost_N_per_km": _percentiles(cost), "gap_pct": _percentiles(gap)}
            if m != "steady":
                entry["paired_with_steady"] = len(pairs)
                entry["saving_survives_share"] = (sum(c < s for c, s in pairs) / len(pairs)) if pairs else None
                entry["saving_pct"] = _percentiles(np.array([100 * (1 - c / s) for c, s in pairs]))
            out[f"{m}/{sim}"] = entry
    return out


def _percentiles(x: np.ndarray) -> dict | None:
    if not x.size:
        return None
    p5, p50, p95 = np.percentile(x, [5, 50, 95])
    return {"median": float(p50), "p5": float(p5), "p95": float(p95), "n": int(x.size)}


