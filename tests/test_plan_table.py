"""`cruise-dash plan`'s printed table: what it says of a relaxation optimum that is not a cycle."""
from sim_validation.cli.plan_table import oscillation_lines

REASONS = ["dE 200 m rests on its lower bound 200 m",
           "J 29.6152 N/km is within 0.1 % of the chattering cost 29.7741 N/km at E1"]


def _doc(degenerate: bool) -> dict:
    best = {"E1_m": 14018.2, "dE_m": 200.0, "cost_N_per_km": 29.615, "cost_kg_per_km": 3.0199,
            "degenerate": degenerate, "degenerate_reasons": REASONS if degenerate else []}
    return {"relaxation": {"feasible": True, "best": best, "finite_transient": {}, "solve_statuses": {}}}


def test_a_degenerate_relaxation_optimum_is_said_to_be_one_where_its_cost_is_printed():
    lines = oscillation_lines(_doc(True))
    at = next(k for k, line in enumerate(lines) if line.startswith("relaxation best:"))
    assert lines[at + 1] == "  degenerate, not a relaxation cycle (not flown): " + "; ".join(REASONS)
    assert not any("degenerate" in line for line in oscillation_lines(_doc(False)))
