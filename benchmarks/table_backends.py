"""The tables' two symbolic paths side by side: compiled C (`aircraft.bspline_c`) and casadi.bspline.

Per aircraft, the transient NLP (`planner.collocation.FrozenEnergyOCP`, one phase) at 40 and 120
intervals: the median wall time of its exact Hessian of the Lagrangian and of its constraint
Jacobian at the default guess, and of three IPOPT solves (E, R_f = 20 and 60 km, h0 -> hf) with
their iterations and costs, on each path; the ratios plain / compiled are the figures.

    .venv/bin/python benchmarks/table_backends.py [--aircraft all|F4PM|F4N] [--repeats 20]
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from aircraft import bspline_c  # noqa: E402
from aircraft.registry import AIRCRAFT_NAMES, facts  # noqa: E402
from aircraft.tables import load_model  # noqa: E402
from planner.collocation import CollocationSolver, FrozenEnergyOCP  # noqa: E402

SOLVES = ((20e3,), (60e3,))


def timed(f, args, repeats: int) -> float:
    """Median wall time (s) of f(*args)."""
    f(*args)
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f(*args)
        runs.append(time.perf_counter() - t0)
    return statistics.median(runs)


def measure(name: str, path: str, repeats: int) -> dict:
    """{label: seconds} and the solves' (iterations, cost) on one path."""
    os.environ[bspline_c.BACKEND_ENV] = "auto" if path == "compiled" else "casadi"
    bspline_c.reset()
    model = load_model(name)
    model.prepare_symbolic()
    if bspline_c.available() is not (path == "compiled"):
        raise RuntimeError(f"asked for the {path} path, have: {bspline_c.backend()}")
    lo, hi = facts(name).energy_range_m
    E = lo + 0.6 * (hi - lo)
    h0, hf = E - 5000.0, E - 3000.0
    out = {}
    for N in (40, 120):
        ocp = FrozenEnergyOCP(model, N)
        x0 = ocp.initial_guess(h0, hf, N * 500.0)
        p = np.array([E, N * 500.0, h0, hf, 0.0, 0.0])
        hess = ocp.solver.get_function("nlp_hess_l")
        lam = np.random.default_rng(0).random(hess.size1_in(3))
        out[f"Hessian, N={N}"] = timed(hess, (x0, p, 1.0, lam), repeats)
        out[f"Jacobian, N={N}"] = timed(ocp.solver.get_function("nlp_jac_g"), (x0, p), repeats)
    solver = CollocationSolver(model)
    solves = []
    t0 = time.perf_counter()
    for (rf,) in SOLVES:
        s = solver.solve(E, rf, h0, hf, 0.0)
        solves.append((rf, s.iterations, s.cost_N, s.status))
    out["solves (incl. NLP builds)"] = time.perf_counter() - t0
    return {"times": out, "solves": solves, "backend": bspline_c.backend()}


def main(argv: list[str] | None = None) -> int:
    """Print each aircraft's times on both paths and their ratios; exit 0."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--aircraft", default="all", choices=["all", *AIRCRAFT_NAMES])
    ap.add_argument("--repeats", type=int, default=20)
    a = ap.parse_args(argv)
    for name in (AIRCRAFT_NAMES if a.aircraft == "all" else [a.aircraft]):
        res = {path: measure(name, path, a.repeats) for path in ("compiled", "casadi")}
        print(f"{name}: compiled = {res['compiled']['backend']}")
        for label, t_c in res["compiled"]["times"].items():
            t_p = res["casadi"]["times"][label]
            print(f"  {label:28s} casadi.bspline {1e3 * t_p:9.2f} ms   compiled {1e3 * t_c:9.2f} ms   "
                  f"ratio {t_p / t_c:5.2f}")
        for (rf, it_c, j_c, st_c), (_, it_p, j_p, st_p) in zip(res["compiled"]["solves"], res["casadi"]["solves"],
                                                               strict=True):
            print(f"  solve R_f {rf / 1e3:.0f} km: iterations {it_p} / {it_c}, cost {j_p:.9f} / {j_c:.9f} N "
                  f"({st_p} / {st_c})")
    bspline_c.reset()
    return 0


if __name__ == "__main__":
    sys.exit(main())
