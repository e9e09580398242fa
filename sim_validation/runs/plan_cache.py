"""The plan cache: a plan (and the profiles `validate` flies) computed once per input, on disk.

Planning is the long part of `validate` and `plan`; flying is short. A plan depends only on

- the identified model it is planned on: `model_sha256`, the content hash of every smooth table
  (knots and coefficients), the weight, wing area, lever map and the identification provenance
  (whose hash, `planner.profile_check.tables_sha256`, every profile carries);
- the planner's inputs: theta (N/s), energy range (m), energies sampled, methods, the quick
  preset, and the options of one evaluated cycle or wavelength;
- the planner's version: `planner_version`, the sha256 of the planner package's source and of
  the aircraft modules it imports (found by reading their imports), with the versions of the
  numerical libraries (CasADi, numpy, scipy) and of Python.

Those are the plan's key, and nothing else, so `plan` and `validate` share it: one plan, one key.
The profiles `validate` flies from a plan are stored beside it under the plan's key and the
steady range flown. sim_validation's code is in neither key, so a changed controller or runner
re-flies a cached plan without re-planning. The store is joblib's `Memory` under logs/.cache of
the working folder (`cache_folder`; the environment variable `CRUISE_DASH_CACHE` names another
folder, or `off`: the test suite sets it off, so that its Ctrl-C and regression runs really
plan); `PlanCache.entries` says what it holds (`cruise-dash cache info`). A cached plan has no
`relaxation_solver` (CasADi solvers are rebuilt where needed, never stored).
`cruise-dash cache clear` empties the store; `validate --no-cache` and `plan --no-cache` bypass
it (neither read nor written).

`validate`'s figures of a plan are stored beside it (`PlanCache.figures`, PNG bytes keyed by the
plan's key and matplotlib's version): drawn from the plan alone, they are the same on every
re-run, and drawing them was most of a cached plan's time (F4PM theta 0: about 14 of 16 s).
"""
from __future__ import annotations

import ast
import dataclasses
import hashlib
import json
import os
import pickle
import platform
import shutil
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from aircraft import bspline_c

ROOT = Path(__file__).resolve().parents[2]
CACHE_SUBDIR = Path("logs") / ".cache"    # under the working folder, as every default output
PLANNER_DIR = ROOT / "planner"
AIRCRAFT_DIR = ROOT / "aircraft"
LIBRARIES = ("casadi", "numpy", "scipy")
FIGURE_LIBRARIES = ("matplotlib",)   # beside the planner's: what draws a plan's figures
CACHE_ENV = "CRUISE_DASH_CACHE"   # a folder for the store, or "off"
# the store is cut back to this size (least recently used entries first) after each new plan:
# a full plan is about 2 MB, and every edit of the planner keys new entries
CACHE_BYTES_LIMIT = "1G"


# -- the key ------------------------------------------------------------------------------------
def model_sha256(model) -> str:
    """sha256 (hex) of what the planner reads of an identified model: every smooth table's name,
    box, knots and coefficients, the weight (N), wing area (m^2), the lever map and the
    identification provenance (canonical JSON)."""
    h = hashlib.sha256()
    head = {"name": model.name, "weight_N": float(model.weight_N), "wing_area_m2": float(model.wing_area_m2),
            "provenance": model.provenance}
    h.update(json.dumps(head, sort_keys=True, separators=(",", ":")).encode())
    for arr in (model.lever_grid, model.tau_of_lever_grid):
        h.update(np.ascontiguousarray(arr, float).tobytes())
    for name in sorted(model.tables):
        t = model.tables[name]
        h.update(json.dumps([name, t.name, list(t.lows), list(t.highs)]).encode())
        for k in t.knots:
            h.update(np.ascontiguousarray(k, float).tobytes())
        h.update(np.ascontiguousarray(t.coeffs, float).tobytes())
        h.update(str(t.coeffs.shape).encode())
    return h.hexdigest()


def _aircraft_imports(path: Path) -> set[str]:
    """Names of the aircraft modules a source file imports (absolute, or relative inside aircraft/)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found |= {a.name.split(".")[1] for a in node.names if a.name.startswith("aircraft.")}
        elif isinstance(node, ast.ImportFrom):
            mod = node.module or ""
            if node.level == 0 and mod == "aircraft":
                found |= {a.name for a in node.names}
            elif node.level == 0 and mod.startswith("aircraft."):
                found.add(mod.split(".")[1])
            elif node.level == 1 and path.parent == AIRCRAFT_DIR:
                found |= {mod.split(".")[0]} if mod else {a.name for a in node.names}
    return found


def planner_sources() -> list[Path]:
    """The planner package's source files and the aircraft modules they import, transitively."""
    files = set(PLANNER_DIR.rglob("*.py"))
    todo = list(files)
    while todo:
        for name in _aircraft_imports(todo.pop()):
            p = AIRCRAFT_DIR / f"{name}.py"
            if p.is_file() and p not in files:
                files.add(p)
                todo.append(p)
    return sorted(files)


@lru_cache(maxsize=1)
def planner_version() -> str:
    """sha256 (hex) of `planner_sources()` (paths and bytes), of the compiled tables' C source and
    which path the tables take (`aircraft.bspline_c`: the same polynomials to rounding, but a
    rounding-level change can send IPOPT to another local optimum of F4N's transients), and of
    the numerical libraries' and Python's versions: the honest version of what computes a plan."""
    h = hashlib.sha256()
    for p in planner_sources():
        h.update(str(p.relative_to(ROOT)).encode() + b"\0" + p.read_bytes() + b"\0")
    h.update(bspline_c.SOURCE.read_bytes() + (b"compiled" if bspline_c.available() else b"casadi.bspline"))
    h.update(json.dumps(library_versions(LIBRARIES) | {"python": platform.python_version()},
                        sort_keys=True).encode())
    return h.hexdigest()


def library_versions(names) -> dict[str, str]:
    """The installed versions of the packages `names`."""
    import importlib.metadata as md

    return {lib: md.version(lib) for lib in names}


@dataclass(frozen=True)
class PlanKey:
    """What a plan depends on besides the model: SI units (N/s, m), as `compute_plan` takes them."""

    theta_N_per_s: float
    energy_range_m: tuple[float, float]
    n_energies: int
    methods: tuple[str, ...]
    quick: bool
    E1_m: float | None = None
    dE_m: float | None = None
    averaging_energy_m: float | None = None
    wavelength_m: float | None = None
    steady_range_m: float | None = None    # validate: the steady profile's range flown (None: the plan only)

    def request(self):
        """The `planner.plan.PlanRequest` of this key (all of it but the steady range)."""
        from planner.plan import PlanRequest

        d = dataclasses.asdict(self)
        d.pop("steady_range_m")
        return PlanRequest(**d)


# -- the store ----------------------------------------------------------------------------------
# The stored computations, each keyed by joblib by every argument but those it ignores (the model,
# whose hash is in the key, the plan of the flights, whose key is, and the callbacks and
# `processes`, which change how a plan is computed, not what). The model's own hash and the
# planner version are arguments so that they are part of the key; they are checked, not trusted.
# Each returns one pickle: joblib would store the plan's objects with its own pickler, which it
# reads back with Python's pure-Python unpickler, tens of times slower for a full plan than
# unpickling these bytes.
def _checked(model, model_hash: str, version: str) -> None:
    if model_sha256(model) != model_hash or planner_version() != version:
        raise RuntimeError("plan cache: the model or the planner changed between keying and computing")


def _compute(model, key: dict, model_hash: str, version: str, progress=None, averaging_progress=None,
             processes: int = 1, stage=None):
    """The plan of `key` (a PlanKey without its steady range), its solvers dropped."""
    from planner.plan import PlanProgress, compute_plan

    _checked(model, model_hash, version)
    plan = compute_plan(model, PlanKey(**key).request(), processes=processes,
                        progress=PlanProgress(transients=progress, averaging=averaging_progress, stage=stage))
    plan.relaxation_solver = None   # CasADi solvers are rebuilt where needed, never stored
    return plan


def _stored_plan(model, aircraft: str, key: dict, model_hash: str, version: str, progress=None,
                 averaging_progress=None, processes: int = 1, stage=None) -> bytes:
    """The plan of `key`, pickled (`aircraft` is in the key for `PlanCache.entries`)."""
    return pickle.dumps(_compute(model, key, model_hash, version, progress, averaging_progress, processes, stage),
                        protocol=pickle.HIGHEST_PROTOCOL)


def _stored_flights(model, plan, aircraft: str, key: dict, model_hash: str, version: str) -> bytes:
    """The flyable profiles and the not flown of `plan` (the plan of `key` without its steady
    range) for the steady range `key["steady_range_m"]`, pickled."""
    from planner.flyable import flyable_profiles

    _checked(model, model_hash, version)
    out = flyable_profiles(model, plan, key["steady_range_m"])
    plan.relaxation_solver = None
    return pickle.dumps(out, protocol=pickle.HIGHEST_PROTOCOL)


def _figures(aircraft: str, key: dict, model_hash: str, version: str, libraries: dict,
             draw: Callable[[Path], list[Path]]):
    """The cached figures of the plan of `key`: `draw(folder)` draws them into an empty folder;
    [(path relative to it, PNG bytes)] in its order."""
    with tempfile.TemporaryDirectory(prefix="cruise-dash-figures-") as tmp:
        return [(str(p.relative_to(tmp)), p.read_bytes()) for p in draw(Path(tmp))]


# what each stored function holds, for `cache info`, and the arguments joblib does not key by
STORED = {"plan": (_stored_plan, ["model", "progress", "averaging_progress", "processes", "stage"]),
          "flights": (_stored_flights, ["model", "plan"]),
          "figures": (_figures, ["draw"])}


@dataclass(frozen=True)
class CacheEntry:
    """One stored computation: what (plan, flights, figures), of which aircraft and key (SI
    units, as PlanKey), when it was stored (s since the epoch), its size (bytes), and whether
    the installed planner and model are the ones it was computed with."""

    kind: str
    aircraft: str
    key: PlanKey
    stored_s: float
    bytes: int
    current: bool


@dataclass
class PlanCache:
    """joblib's Memory under `folder` (default `cache_folder()`); `enabled=False` computes every
    time and neither reads nor writes the store. `hits` and `misses` count this object's look-ups."""

    folder: Path = field(default_factory=lambda: cache_folder())
    enabled: bool = True
    hits: int = 0
    misses: int = 0

    def _memory(self):
        from joblib import Memory

        return Memory(location=str(self.folder), verbose=0)

    def _func(self, kind: str):
        fn, ignore = STORED[kind]
        return self._memory().cache(fn, ignore=ignore)

    def _get(self, kind: str, args: tuple, callbacks: dict, loads=pickle.loads):
        """The stored result of `kind` for `args` (computed and stored on a miss), counted."""
        fn = STORED[kind][0]
        if not self.enabled:
            self.misses += 1
            return loads(fn(*args, **callbacks))
        f = self._func(kind)
        hit = f.check_call_in_cache(*args, **callbacks)
        self.hits, self.misses = self.hits + hit, self.misses + (not hit)
        out = f(*args, **callbacks)
        if not hit:
            self._memory().reduce_size(bytes_limit=CACHE_BYTES_LIMIT)
        return loads(out)

    @staticmethod
    def _plan_key(key: PlanKey) -> dict:
        return dataclasses.asdict(dataclasses.replace(key, steady_range_m=None))

    def plan(self, model, key: PlanKey, progress=None, averaging_progress=None, processes: int = 1, stage=None):
        """The `Plan` of `model` for `key` (its `steady_range_m` is not part of a plan: `plan` and
        `validate` share the key); the callbacks and `processes` are `compute_plan`'s, used only
        when it computes."""
        return self._get("plan", (model, model.name, self._plan_key(key), model_sha256(model), planner_version()),
                         {"progress": progress, "averaging_progress": averaging_progress, "processes": processes,
                          "stage": stage})

    def plan_and_flights(self, model, key: PlanKey, progress=None, averaging_progress=None, stage=None):
        """(plan, flyable profiles, not flown) as `planner.flyable.flyable_profiles` gives them
        for the steady range `key.steady_range_m` (m): the plan under the plan's own key, the
        flights under the key with the steady range."""
        if key.steady_range_m is None:
            raise ValueError("plan_and_flights needs key.steady_range_m (m)")
        plan = self.plan(model, key, progress, averaging_progress, stage=stage)
        if stage:
            stage("flyable profiles")
        flights, not_flown = self._get("flights", (model, plan, model.name, dataclasses.asdict(key),
                                                   model_sha256(model), planner_version()), {})
        return plan, flights, not_flown

    def holds(self, model, key: PlanKey, version: str | None = None) -> bool:
        """Whether the plan of `key` (and, with `key.steady_range_m`, its flights) is stored for
        `model` and the planner `version` (default the installed one)."""
        version = version or planner_version()
        h = model_sha256(model)
        ok = self._func("plan").check_call_in_cache(model, model.name, self._plan_key(key), h, version)
        if ok and key.steady_range_m is not None:
            ok = self._func("flights").check_call_in_cache(model, None, model.name, dataclasses.asdict(key), h, version)
        return ok

    def figures(self, model, key: PlanKey, draw: Callable[[Path], list[Path]]) -> list[tuple[str, bytes]]:
        """The figures of the plan of (`model`, `key`) as [(relative path, PNG bytes)]: `draw(folder)`
        (which must draw that plan's) where they are not stored yet, or the cache is off."""
        args = (model.name, self._plan_key(key), model_sha256(model), planner_version(),
                library_versions(FIGURE_LIBRARIES))
        return self._get("figures", args, {"draw": draw}, loads=lambda x: x)

    def entries(self) -> list[CacheEntry]:
        """Every stored computation, read from joblib's records (metadata.json beside each), newest first."""
        current = planner_version()
        out = []
        for kind, (fn, _) in STORED.items():
            folder = self.folder / "joblib" / Path(*fn.__module__.split(".")) / fn.__name__
            for meta in folder.glob("*/metadata.json"):
                try:
                    rec = json.loads(meta.read_text())
                    a = {k: ast.literal_eval(v) for k, v in rec["input_args"].items()}
                    key = PlanKey(**a["key"])
                except (OSError, ValueError, KeyError, TypeError, SyntaxError):
                    continue   # an entry joblib is writing, or of an older layout: not listed
                size = sum(p.stat().st_size for p in meta.parent.iterdir() if p.is_file())
                out.append(CacheEntry(kind, a.get("aircraft", "?"), key, float(rec.get("time", 0.0)), size,
                                      a.get("version") == current))
        return sorted(out, key=lambda e: -e.stored_s)

    def clear(self) -> tuple[int, int]:
        """Empty the store: (files removed, bytes freed)."""
        n, size = self.size()
        if self.folder.is_dir():
            shutil.rmtree(self.folder)
        return n, size

    def size(self) -> tuple[int, int]:
        """(files, bytes) in the store now."""
        if not self.folder.is_dir():
            return 0, 0
        files = [p for p in self.folder.rglob("*") if p.is_file()]
        return len(files), sum(p.stat().st_size for p in files)


def cache_folder() -> Path:
    """The store's folder: `CRUISE_DASH_CACHE`, or logs/.cache under the working folder (where
    every command writes what it is not told where to write: README, "Where things go")."""
    where = os.environ.get(CACHE_ENV, "")
    return Path(where) if where and where != "off" else Path.cwd() / CACHE_SUBDIR


def plan_cache(no_cache: bool = False) -> PlanCache:
    """The cache the commands use (`cache_folder()`); off with `no_cache` (`--no-cache`) or
    `CRUISE_DASH_CACHE=off`."""
    if no_cache or os.environ.get(CACHE_ENV, "") == "off":
        return PlanCache(enabled=False)
    return PlanCache(folder=cache_folder())
