"""Where one theta's plan spends its time: cProfile's top entries and IPOPT's own split.

Runs `compute_plan` once (every method, the full preset unless --quick) under cProfile and
prints the entries with the most internal time; every IPOPT solve's `stats()` is summed per NLP
(Hessian, Jacobian, gradient, function evaluations: calls and wall time), the split the issue
on planning speed asks for before and after a change.

    .venv/bin/python benchmarks/profile_plan.py [--aircraft F4PM] [--theta 0] [--quick] [--top 15]
"""
from __future__ import annotations

import argparse
import collections
import cProfile
import pstats
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import planner.ocp.collocation as collocation  # noqa: E402
from aircraft.registry import AIRCRAFT_NAMES, facts  # noqa: E402
from aircraft.tables import load_model  # noqa: E402
from planner.plan import DEFAULT_N_ENERGIES, METHODS, QUICK_N_ENERGIES, PlanRequest, compute_plan  # noqa: E402
from planner.theta import parse_theta  # noqa: E402

EVALUATIONS = ("nlp_hess_l", "nlp_jac_g", "nlp_grad_f", "nlp_g", "nlp_f")


def counting_run_ipopt(totals: dict):
    """`collocation.run_ipopt` that also adds each solve's IPOPT stats into totals[nlp name]."""
    plain = collocation.run_ipopt

    def run(solver, args):
        out = plain(solver, args)
        st, t = solver.stats(), totals[solver.name()]
        t["solves"] += 1
        t["iterations"] += max(int(st.get("iter_count", 0)), 0)
        for e in EVALUATIONS:
            t[f"{e} calls"] += int(st.get(f"n_call_{e}", 0))
            t[f"{e} s"] += float(st.get(f"t_wall_{e}", 0.0))
        return out
    return run


def main(argv: list[str] | None = None) -> int:
    """Print the plan's wall time, its stages, the profile's top entries and IPOPT's split; exit 0."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--aircraft", default="F4PM", choices=AIRCRAFT_NAMES)
    ap.add_argument("--theta", default="0")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--top", type=int, default=15)
    a = ap.parse_args(argv)
    model = load_model(a.aircraft)
    totals: dict = collections.defaultdict(collections.Counter)
    run = counting_run_ipopt(totals)
    # every module that imported run_ipopt by name calls the counting one
    mods = [m for m in list(sys.modules.values()) if getattr(m, "run_ipopt", None) is collocation.run_ipopt]
    for m in mods:
        m.run_ipopt = run
    prof = cProfile.Profile()
    t0 = time.perf_counter()
    prof.enable()
    plan = compute_plan(model, PlanRequest(theta_N_per_s=parse_theta(a.theta),
                                           energy_range_m=facts(a.aircraft).energy_range_m,
                                           n_energies=QUICK_N_ENERGIES if a.quick else DEFAULT_N_ENERGIES,
                                           methods=METHODS, quick=a.quick))
    prof.disable()
    wall = time.perf_counter() - t0
    print(f"{a.aircraft} theta {a.theta}{' (quick)' if a.quick else ''}: {wall:.1f} s; stages (s): "
          + ", ".join(f"{k} {v:.1f}" for k, v in plan.timings_s.items()))
    pstats.Stats(prof, stream=sys.stdout).sort_stats("tottime").print_stats(a.top)
    for name, t in sorted(totals.items()):
        print(f"IPOPT {name}: {t['solves']} solves, {t['iterations']} iterations")
        for e in EVALUATIONS:
            n, s = t[f"{e} calls"], t[f"{e} s"]
            print(f"  {e:11s} {n:6d} calls {s:7.2f} s" + (f"  ({1e3 * s / n:.2f} ms each)" if n else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
