"""The aircraft the harness can fly: `cruise-dash aircraft list` names each (registered, a user's
folder, JSBSim's own), its engines, whether it is identified, and its measured envelope."""
from __future__ import annotations

import argparse
import json

from aircraft.inventory import aircraft_inventory

ACTIONS = ("list",)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of `cruise-dash aircraft`."""
    p.add_argument("action", choices=ACTIONS,
                   help="list: every aircraft known (registered, user folders given before, JSBSim's own) with its "
                        "engines, whether the harness models them, whether it is identified and its envelope")
    p.add_argument("--all", action="store_true",
                   help="also list the aircraft the harness refuses (piston, turboprop, rocket, gliders)")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")


def _km(v) -> str:
    return "-" if v is None else f"{v / 1e3:.1f}"


def run(args) -> int:
    """Print the inventory as a table (or JSON)."""
    rows = [r for r in aircraft_inventory() if args.all or r["supported"]]
    if args.json:
        print(json.dumps({"aircraft": rows}, indent=1))
        return 0
    print(f"{'aircraft':12} {'source':10} {'engines':30} {'identified':10} {'ceiling km':>10} {'Mach':>9} "
          f"{'energies km':>11} {'pitch':8}")
    for r in rows:
        env = r.get("envelope") or {}
        mach = "-" if not env.get("mach_range") else "{:.2f}-{:.2f}".format(*env["mach_range"])
        energies = "-" if not r.get("energy_range_m") else "{:.1f}-{:.1f}".format(*(e / 1e3 for e in
                                                                                   r["energy_range_m"]))
        engines = r["engines"] if r["supported"] else f"refused: {r['refusal']}"
        print(f"{r['name']:12} {r['source']:10} {engines[:30]:30} {r['identified']:10} "
              f"{_km(env.get('ceiling_m')):>10} {mach:>9} {energies:>11} {r.get('pitch_path') or '-':8}")
    return 0
