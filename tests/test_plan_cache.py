"""The plan cache (sim_validation.runs.plan_cache): an unchanged input hits, every changed part of the
key misses, `cruise-dash cache clear` empties the store, `--no-cache` neither reads nor writes.

Cheap: one plan of the stored F4PM model (steady state and chattering at 5 energies, no
oscillation method, 5-6 s) is computed into a store shared by the module (on one xdist worker);
the misses are looked up without computing (`check_call_in_cache`), and one plan more is
computed uncached.
"""
import dataclasses
import shutil

import numpy as np
import pytest

import planner.plan as plan_mod
from aircraft.tables import load_model
from sim_validation.cli import main
from sim_validation.runs import plan_cache as pc

pytestmark = pytest.mark.xdist_group("plan_cache")   # the module's store is filled once

KEY = pc.PlanKey(theta_N_per_s=0.0, energy_range_m=(9e3, 13e3), n_energies=5, methods=(), quick=True,
                 steady_range_m=30e3)


@pytest.fixture(scope="module")
def f4pm():
    return load_model("F4PM")


@pytest.fixture(scope="module")
def filled(tmp_path_factory, f4pm):
    """A store holding the plan and flights of KEY, and what was computed into it."""
    folder = tmp_path_factory.mktemp("plan_cache")
    cache = pc.PlanCache(folder=folder)
    computed = cache.plan_and_flights(f4pm, KEY)
    assert (cache.misses, cache.hits) == (2, 0)        # the plan, then its flights
    return folder, computed


@pytest.fixture
def counted(monkeypatch):
    """The plans actually computed from here on (compute_plan calls)."""
    calls = []
    real = plan_mod.compute_plan
    monkeypatch.setattr(plan_mod, "compute_plan", lambda *a, **k: calls.append(1) or real(*a, **k))
    return calls


def _in_cache(folder, model, key, version=None) -> bool:
    return pc.PlanCache(folder=folder).holds(model, key, version)


def test_unchanged_input_hits_with_the_computed_plan_and_flights(filled, f4pm, counted):
    folder, (plan, flights, not_flown) = filled
    cache = pc.PlanCache(folder=folder)      # another object on the folder: another process
    plan2, flights2, not_flown2 = cache.plan_and_flights(f4pm, KEY)
    assert (cache.hits, cache.misses, len(counted)) == (2, 0, 0)
    assert plan2.to_json() == plan.to_json()
    assert [f.profile.to_dict() for f in flights2] == [f.profile.to_dict() for f in flights]
    assert not_flown2 == not_flown
    assert plan2.relaxation_solver is None     # solvers are never stored
    steady = flights2[0].profile
    assert steady.method == "steady" and np.isfinite(steady.predicted_cost_N_per_m)


def test_the_planning_processes_are_not_part_of_the_key(filled, f4pm):
    # how many processes computed a plan does not change it (planner.parallel), so a plan computed
    # on one process is found by a call on two
    key = dataclasses.asdict(dataclasses.replace(KEY, steady_range_m=None))
    assert pc.PlanCache(folder=filled[0])._func("plan").check_call_in_cache(
        f4pm, f4pm.name, key, pc.model_sha256(f4pm), pc.planner_version(), processes=2)


def test_plan_and_validate_share_one_key(filled, f4pm, counted):
    # validate's look-up stored the plan under the plan's own key: `plan` (no steady range) hits,
    # and another steady range flown re-makes only the flights, from the stored plan
    cache = pc.PlanCache(folder=filled[0])
    plan = cache.plan(f4pm, dataclasses.replace(KEY, steady_range_m=None))
    assert (cache.hits, cache.misses, len(counted)) == (1, 0, 0)
    assert plan.to_json() == filled[1][0].to_json()
    longer = dataclasses.replace(KEY, steady_range_m=45e3)
    assert not cache.holds(f4pm, longer) and cache.holds(f4pm, dataclasses.replace(longer, steady_range_m=None))


@pytest.mark.parametrize("change", [{"theta_N_per_s": 15.69064}, {"n_energies": 6}, {"energy_range_m": (9e3, 13.5e3)},
                                    {"methods": ("averaging",)}, {"quick": False}, {"steady_range_m": 60e3},
                                    {"E1_m": 10e3, "dE_m": 1e3}, {"averaging_energy_m": 11e3},
                                    {"wavelength_m": 40e3}])
def test_a_changed_input_misses(filled, f4pm, change):
    assert _in_cache(filled[0], f4pm, KEY)
    assert not _in_cache(filled[0], f4pm, dataclasses.replace(KEY, **change))


def test_a_changed_model_or_planner_misses(filled, f4pm):
    cd = f4pm.tables["cd"]
    coeffs = cd.coeffs.copy()
    coeffs.flat[coeffs.size // 2] *= 1 + 1e-9     # one drag coefficient moved by 1e-9
    moved = dataclasses.replace(f4pm, tables={**f4pm.tables, "cd": dataclasses.replace(cd, coeffs=coeffs)})
    reidentified = dataclasses.replace(f4pm, provenance={**f4pm.provenance, "identified": "at another time"})
    for other in (moved, reidentified):
        assert pc.model_sha256(other) != pc.model_sha256(f4pm)
        assert not _in_cache(filled[0], other, KEY)
    assert not _in_cache(filled[0], f4pm, KEY, version="a planner edited since")


def test_the_version_reads_the_planner_and_the_aircraft_code_it_imports_only():
    rel = {p.relative_to(pc.ROOT).as_posix() for p in pc.planner_sources()}
    assert {"planner/plan.py", "planner/ocp/collocation.py", "aircraft/model.py", "aircraft/splines.py",
            "aircraft/units.py"} <= rel
    # identification, JSBSim sessions and the simulators are not the planner: a changed
    # controller re-flies a cached plan
    assert not any(r.startswith("sim_validation/") for r in rel)
    assert "aircraft/session.py" not in rel and "aircraft/identification.py" not in rel


def test_cache_clear_empties_the_store(filled, f4pm, tmp_path, monkeypatch, capsys):
    store = tmp_path / "store"
    shutil.copytree(filled[0], store)
    monkeypatch.setenv(pc.CACHE_ENV, str(store))
    assert pc.plan_cache().size()[0] > 0 and _in_cache(store, f4pm, KEY)
    assert main(["cache", "clear"]) == 0
    assert "removed" in capsys.readouterr().out
    assert pc.plan_cache().size() == (0, 0) and not _in_cache(store, f4pm, KEY)


def test_no_cache_neither_reads_nor_writes(filled, f4pm, tmp_path, monkeypatch, counted):
    store = tmp_path / "store"
    shutil.copytree(filled[0], store)
    monkeypatch.setenv(pc.CACHE_ENV, str(store))
    before = pc.plan_cache().size()
    off = pc.plan_cache(no_cache=True)
    plan = off.plan(f4pm, KEY)                 # in the store, computed all the same
    assert not off.enabled and (off.hits, off.misses, len(counted)) == (0, 1, 1)
    assert plan.to_json()["steady_state"] == filled[1][0].to_json()["steady_state"]
    assert pc.plan_cache().size() == before


def _drawn_figures(plan, model):
    """A `draw` for PlanCache.figures that draws the plan's own figures and counts its calls."""
    from planner.plots.plan_figures import plan_figures

    calls = []

    def draw(folder):
        calls.append(folder)
        return plan_figures(plan, model, folder)
    return draw, calls


@pytest.mark.slow
def test_a_plans_figures_are_drawn_once_and_then_read_byte_for_byte(filled, f4pm, tmp_path):
    plan = filled[1][0]
    draw, calls = _drawn_figures(plan, f4pm)
    first = pc.PlanCache(folder=filled[0]).figures(f4pm, KEY, draw)
    again = pc.PlanCache(folder=filled[0])          # another process's look-up
    second = again.figures(f4pm, KEY, draw)
    assert len(calls) == 1 and (again.hits, again.misses) == (1, 0)
    assert [name for name, _ in first] == ["hodograph.png", "cost_vs_energy.png", "command_altitudes.png"]
    assert second == first
    # what the store gives is what drawing gives: matplotlib's PNG of the same plan, to the byte
    fresh = [(p.name, p.read_bytes()) for p in _drawn_figures(plan, f4pm)[0](tmp_path)]
    assert fresh == first
    other = pc.PlanCache(folder=filled[0])
    other.figures(f4pm, dataclasses.replace(KEY, theta_N_per_s=15.69064), draw)   # another plan's: drawn
    assert len(calls) == 2 and (other.hits, other.misses) == (0, 1)
    off = pc.PlanCache(enabled=False)
    assert off.figures(f4pm, KEY, draw) == first and len(calls) == 3
