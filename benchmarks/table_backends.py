"""The tables' two symbolic paths side by side: compiled C (`aircraft.bspline_c`) and casadi.bspline.

Per aircraft, the transient NLP (`planner.ocp.collocation.FrozenEnergyOCP`, one phase) at 40 and 120
intervals: the median wall time of its exact Hessian of the Lagrangian and of its constraint
Jacobian, each at a new point every call (near the default guess: the library keeps the chunks
it evaluated, so a call at the same point again would cost nothing), and of everything IPOPT
evaluates at one iterate (f, g, their gradient and Jacobian, the Hessian, at one new point);
then two IPOPT solves (R_f = 20 and 60 km, h0 -> hf) with their iterations and costs, on each
path. The ratios plain / compiled are the figures.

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
from planner.ocp.collocation import CollocationSolver, FrozenEnergyOCP  # noqa: E402

SOLVES = ((20e3,), (60e3,))


def timed(calls, x0: np.ndarray, repeats: int) -> float:
    """Median wall time (s) of calling each of `calls` (functions of x) at one point, a new
    point near x0 each repeat."""
    for c in calls:
        c(x0)
    runs = []
    for k in range(repeats):
        x = x0 * (1.0 + 1e-9 * (k + 1))
        t0 = time.perf_counter()
        for c in calls:
            c(x)
        runs.append(time.perf_counter() - t0)
    return statistics.median(runs)


def nlp_timings(ocp: FrozenEnergyOCP, x0: np.ndarray, p: np.ndarray, repeats: int) -> dict[str, float]:
    """Median wall times (s) of the NLP's Hessian, its Jacobian and one iterate's evaluations."""
    get = ocp.solver.get_function
    hess, jac, f, g, grad = (get(k) for k in ("nlp_hess_l", "nlp_jac_g", "nlp_f", "nlp_g", "nlp_grad_f"))
    lam = np.random.default_rng(0).random(hess.size1_in(3))

    def h_of(x):
        return hess(x, p, 1.0, lam)

    def j_of(x):
        return jac(x, p)

    def rest(x):
        return f(x, p), g(x, p), grad(x, p)

    return {"Hessian": timed([h_of], x0, repeats), "Jacobian": timed([j_of], x0, repeats),
            "one iterate": timed([rest, j_of, h_of], x0, repeats)}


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
        for label, t in nlp_timings(ocp, x0, p, repeats).items():
            out[f"{label}, N={N}"] = t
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
