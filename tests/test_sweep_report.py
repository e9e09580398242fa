"""A sweep's report.md reads as a report: its summary a table (no raw JSON dump), and no address
of a dashboard that ended with the sweep's cluster."""
from sim_validation.report.sweep_report import build_sweep_report, sweep_markdown
from sim_validation.runs.executor import Pool
from sim_validation.runs.sweep_mc import mc_summary


def _flight(method, sample, cost, gap):
    return {"task_id": f"F4PM/quick/theta0N_per_s/{method}/jsbsim/mc-seed1-sample{sample:05d}", "kind": "flight",
            "status": "ok", "aircraft": "F4PM", "method": method, "sim": "jsbsim", "theta_N_per_s": 0.0,
            "sample": sample, "weight_factor": 1.0, "isa_offset_K": 0.0, "tailwind_m_s": 0.0,
            "cost_pred_N_per_km": 40.0, "cost_sim_N_per_km": cost, "cost_sim_corrected_N_per_km": cost, "gap_pct": gap}


def test_monte_carlo_report_summarises_in_a_table_without_the_dashboard():
    rows = [_flight("steady", k, 42.0 + k, 0.1 * k) for k in range(3)] + \
           [_flight("relaxation", k, 41.0 + 1.5 * k, 2.0 + k) for k in range(3)]
    summary = mc_summary(rows, ("steady", "relaxation"), ("jsbsim",))
    pool = Pool()
    pool.engine, pool.workers, pool.dashboard_link = "dask", 2, "http://127.0.0.1:8787/status"
    rep = build_sweep_report("monte-carlo", {"seed": 1}, rows, summary, [], 12.0, pool.describe(dashboard=False))
    md = sweep_markdown(rep)
    assert "dashboard" not in md and "8787" not in md and "dask: 2 workers" in md
    section = md.split("## Summary")[1].split("## Figures")[0]
    assert "{" not in section and "```" not in section
    (row,) = [ln for ln in section.splitlines() if ln.startswith("| relaxation | jsbsim |")]
    # medians over the three samples: cost 42.5, gap +3.00, saving 1 - 42.5/43 = +1.16 %; it
    # survives in samples 0 and 1 (41 < 42, 42.5 < 43) but not 2 (44 > 44 is false)
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[2] == "3" and cells[3] == "ok 3"
    assert cells[4].startswith("42.500 (") and cells[5].startswith("+3.00 (")
    assert cells[6].startswith(f"{100 * (1 - 42.5 / 43):+.2f} (") and cells[7] == "67 % of 3"


def test_theta_report_with_the_periodic_crossover():
    """A theta sweep of the periodic method: its crossover's summary entry has a bracket and no
    costs, and the summary table shows it (bracketed, or without a bracket: theta None)."""
    from sim_validation.runs.sweep_theta import theta_summary

    def crossover(low, high):
        mid = None if low is None else 0.5 * (low + high)
        return {"task_id": "F4PM/quick/theta0N_per_s/periodic-crossover-x", "kind": "plan", "sim": "plan",
                "method": "periodic-crossover", "status": "bracketed" if low is not None else "no crossover",
                "theta_N_per_s": mid, "cost_pred_N_per_km": None,
                "crossover": {"estimate_N_per_s": mid, "low_N_per_s": low, "high_N_per_s": high,
                              "width_N_per_s": None if low is None else high - low}}

    plans = [{"task_id": f"F4PM/quick/theta0N_per_s/plan/{m}", "kind": "plan", "sim": "plan", "method": m,
              "status": "planned", "theta_N_per_s": 0.0, "cost_pred_N_per_km": c}
             for m, c in (("steady", 40.2), ("periodic", 39.97))]
    for x, shown in ((crossover(15.86, 15.92), "| 15.89 | periodic-crossover | bracketed: between 15.860 and "
                                               "15.920 N/s"),
                     (crossover(None, None), "| - | periodic-crossover | no crossover: between - and - N/s")):
        rows = plans + [x]
        md = sweep_markdown(build_sweep_report("theta", {}, rows, theta_summary(rows, ("steady", "periodic")), [],
                                               1.0, "serial: 1 worker"))
        section = md.split("## Summary")[1]
        assert shown in section and "| 0.00 | periodic | planned | 39.970 | +0.57 |" in section
