"""The rows of a sweep as its report reads them: the method names a sweep adds, the perturbations
of a Monte Carlo sample, the `ok` flights and the crossover row (one place for each).

Imports nothing of the harness: the sweeps (`sim_validation.runs`) write these rows, the
report (`sweep_figures`, the summaries) reads them.
"""
from __future__ import annotations

PERIODIC = "periodic"
CROSSOVER = "periodic-crossover"
PERTURBATIONS = (("weight_factor", "weight / nominal"), ("isa_offset_K", "ISA offset (K)"),
                 ("tailwind_m_s", "tailwind (m/s, - head)"))


def ok_flights(rows: list[dict]) -> list[dict]:
    """The flight rows whose status is `ok` and that have a corrected flown cost."""
    return [r for r in rows if r.get("kind") == "flight" and r["status"] == "ok"
            and r.get("cost_sim_corrected_N_per_km") is not None]


def crossover_row(rows: list[dict]) -> dict | None:
    """The periodic crossover's plan row, None where the sweep has none."""
    return next((r for r in rows if r.get("method") == CROSSOVER), None)
