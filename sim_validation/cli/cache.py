"""The plan cache: `cruise-dash cache info` says what it holds (each stored plan's aircraft,
theta, preset, methods and age), `cruise-dash cache clear` empties it."""
from __future__ import annotations

import argparse
import time

from aircraft.units import G0_M_PER_S2
from sim_validation.runs.plan_cache import CacheEntry, plan_cache

ACTIONS = ("clear", "info")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of `cruise-dash cache`."""
    p.add_argument("action", choices=ACTIONS,
                   help="info: every stored plan, its flights and figures (aircraft, theta, preset, methods, age, "
                        "size); clear: remove them all")


def run(args) -> int:
    """Clear the store or list what it holds; the store's folder is named either way."""
    cache = plan_cache()
    if not cache.enabled:
        print("plan cache is off (CRUISE_DASH_CACHE=off): nothing to do")
        return 0
    if args.action == "clear":
        n, size = cache.clear()
        print(f"plan cache {cache.folder.resolve()}: removed {n} files, {size / 1e6:.1f} MB")
        return 0
    n, size = cache.size()
    entries = cache.entries()
    other = size - sum(e.bytes for e in entries)
    print(f"plan cache {cache.folder.resolve()}: {len(entries)} entries, {n} files, {size / 1e6:.1f} MB"
          + (f" ({other / 1e6:.1f} MB of it not listed: joblib's bookkeeping and entries of an older cache layout, "
             "which `cache clear` removes)" if other > 1e5 else ""))
    if entries:
        print(f"{'kind':8} {'aircraft':8} {'theta':>22} {'preset':6} {'methods':30} {'energies':>17} "
              f"{'age':>8} {'size':>8}  planner")
        now = time.time()
        for e in entries:
            print(entry_line(e, now))
    return 0


def entry_line(e: CacheEntry, now_s: float) -> str:
    """One stored computation as a table row (theta in N/s and kg/s, energies in km)."""
    k = e.key
    theta = f"{k.theta_N_per_s:.2f} N/s ({k.theta_N_per_s / G0_M_PER_S2:.2f} kg/s)"
    energies = f"{k.n_energies} on {k.energy_range_m[0] / 1e3:g}-{k.energy_range_m[1] / 1e3:g} km"
    extra = [f"{name} {getattr(k, name) / 1e3:g} km" for name in ("E1_m", "dE_m", "averaging_energy_m", "wavelength_m")
             if getattr(k, name) is not None]
    if e.kind == "flights" and k.steady_range_m is not None:
        extra.append(f"steady flight {k.steady_range_m / 1e3:g} km")
    return (f"{e.kind:8} {e.aircraft:8} {theta:>22} {'quick' if k.quick else 'full':6} "
            f"{','.join(k.methods) or 'none':30} {energies:>17} {_age(now_s - e.stored_s):>8} "
            f"{e.bytes / 1e6:6.1f}MB  {'current' if e.current else 'stale (another planner version)'}"
            + (f"; {', '.join(extra)}" if extra else ""))


def _age(s: float) -> str:
    """An age in s as the largest whole unit: 40 s, 12 min, 5 h, 3 d."""
    for unit, size in (("d", 86400), ("h", 3600), ("min", 60)):
        if s >= size:
            return f"{s // size:.0f} {unit}"
    return f"{max(s, 0):.0f} s"
