"""The plan cache: `cruise-dash cache clear` empties it, `cruise-dash cache info` says what it holds."""
from __future__ import annotations

import argparse

from sim_validation.plan_cache import plan_cache

ACTIONS = ("clear", "info")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of `cruise-dash cache`."""
    p.add_argument("action", choices=ACTIONS, help="clear: remove every cached plan; info: files and size")


def run(args) -> int:
    """Clear the store or print its size; the store's folder is named either way."""
    cache = plan_cache()
    if not cache.enabled:
        print("plan cache is off (CRUISE_DASH_CACHE=off): nothing to do")
        return 0
    if args.action == "clear":
        n, size = cache.clear()
        print(f"plan cache {cache.folder}: removed {n} files, {size / 1e6:.1f} MB")
    else:
        n, size = cache.size()
        print(f"plan cache {cache.folder}: {n} files, {size / 1e6:.1f} MB")
    return 0
