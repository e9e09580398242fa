import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

# The plan cache is off for the suite (subprocesses inherit it): its Ctrl-C, fault and regression
# runs must really plan. tests/test_plan_cache.py tests the cache on folders of its own.
os.environ["CRUISE_DASH_CACHE"] = "off"

from aircraft.registry import AIRCRAFT_NAMES  # noqa: E402
from aircraft.tables import TABLES_DIR  # noqa: E402

# `python -m sim_validation.cli` as a terminal starts it: with Python's Ctrl-C handler. A command
# started with SIGINT ignored (a background job of a non-interactive shell, e.g. `(make test &)`)
# inherits the ignore, and Python then installs no handler: the Ctrl-C tests would see nothing.
TERMINAL_CLI = [sys.executable, "-c", "import runpy, signal; signal.signal(signal.SIGINT, signal.default_int_handler); "
                "runpy.run_module('sim_validation.cli', run_name='__main__')"]


def stored_aircraft() -> list[str]:
    """The registry's aircraft whose identified tables are stored."""
    return [n for n in AIRCRAFT_NAMES if (TABLES_DIR / f"{n}.npz").is_file()]


@pytest.fixture(scope="session", params=stored_aircraft())
def model(request):
    from aircraft.tables import load_model

    return load_model(request.param)


@pytest.fixture(scope="session")
def quick_validation(tmp_path_factory):
    """One quick validation of both aircraft, shared by the recording and regression tests."""
    from sim_validation.cli import main

    out = tmp_path_factory.mktemp("validate") / "run"
    # no figures: no test reads them, and they cost ~20 s of this shared fixture
    rc = main(["validate", "--quick", "--aircraft", "all", "--no-figures", "--out", str(out)])
    import json

    rep = json.loads((out / "report.json").read_text())
    return {"rc": rc, "out": out, "report": rep}


@pytest.fixture(scope="session")
def main_job(tmp_path_factory):
    """The main job once: `cruise-dash validate` as `make validate` runs it (F4PM, theta 0 and
    1.6 kg/s, every method, both simulators, the full preset), without figures."""
    from sim_validation.cli import main

    out = tmp_path_factory.mktemp("main_job") / "run"
    rc = main(["validate", "--no-figures", "--out", str(out)])
    import json

    rep = json.loads((out / "report.json").read_text())
    return {"rc": rc, "out": out, "report": rep}


# session fixtures computed once per xdist worker: their consumers share one worker
SHARED_FIXTURES = ("quick_validation", "main_job", "steady_doc")


# The fast tier (`make test`, CI, 3 minutes on 2 cores) is the main job against its baselines
# (about 240 CPU-s of it) plus the tests that take under ~2 s here. These take longer, and each
# is checked in the fast tier some other way; they are `slow` (`make test-all`): the nodeid's tail
# (a whole test, or one case of it) and where the fast tier checks what it checks.
MAIN_JOB = "the main job (every F4PM plan and flight at both theta, against baselines)"
FAST_TIER_ELSEWHERE = {
    "test_flights.py::test_steady_state_gap_and_pointmass_agreement[F4PM]": MAIN_JOB,
    "test_flights.py::test_steady_state_gap_and_pointmass_agreement[F4N]": "F4N: the quick validation (test-all)",
    "test_flights.py::test_altitude_step_settles[F4N]": "F4PM's case",
    "test_flights.py::test_pointmass_conserves_energy_when_thrust_equals_drag[F4N]": "F4PM's case",
    "test_flights.py::test_profile_json_round_trip[F4N]": "F4PM's case",
    "test_flights.py::test_cli_corrupt_profile_exits_2_one_line": "test_faults.py, in process",
    "test_planner_jsbsim.py::test_steady_state_cost_matches_jsbsim_trims[F4N]": "F4PM's case",
    "test_planner_core.py::test_curves_computed_in_two_processes_are_those_of_one[0.0]":
        "test_parallel.py (map_forked's order and results); the split of the curves in test-all",
    "test_planner_core.py::test_curves_computed_in_two_processes_are_those_of_one[15.69064]": "theta 0's case",
    "test_planner_core.py::test_command_altitudes_stored_models[F4N]": "F4PM's case",
    "test_planner_core.py::test_chattering_never_above_steady_state[SYN-GENERIC-generic_aircraft-15.69064]":
        "theta 0's case",
    "test_planner_core.py::test_hull_is_exact_against_a_finer_grid[F4N-None]": "the synthetic and F4PM cases",
    "test_bspline_c.py::test_compiled_tables_match_casadi_bspline[F4N-1]": "F4PM's case",
    "test_bspline_c.py::test_compiled_tables_match_casadi_bspline[F4N-5]": "F4PM's case",
    "test_bspline_c.py::test_compiled_tables_match_casadi_bspline[F4N-33]": "F4PM's case",
    "test_bspline_c.py::test_compiled_tables_match_casadi_bspline[F4N-241]": "F4PM's case",
    "test_bspline_c.py::test_compiled_tables_match_casadi_bspline[F4N-300]": "F4PM's case",
    "test_bspline_c.py::test_compiled_tables_kept_chunks_never_answer_for_other_points[F4N]": "F4PM's case",
    "test_bspline_c.py::test_plan_records_how_its_tables_were_evaluated":
        "test_regression.py (the main job's plans record their table evaluation)",
    "test_periodic.py::test_nonconvex_aircraft_a_cycle_wins_above_the_chord":
        "J* of the main job at both theta (its cycles pinned against baselines)",
    "test_relaxation.py::test_failed_solve_is_reported_not_a_number": "test_transient_table.py",
    "test_relaxation.py::test_relaxation_not_below_chattering": MAIN_JOB,
    "test_relaxation.py::test_transients_on_two_processes_are_the_serial_ones": "test_parallel.py",
    "test_parallel.py::test_map_forked_leaves_a_computing_beside_child_its_process":
        "test_parallel.py's other map_forked and beside tests",
}


# Tests that take 1-10 s here and have no stand-in in the fast tier, left to `make test-all` for
# the 3-minute budget alone (the main job is ~70 % of the tier's CPU, and this shared machine's
# speed varies by ~15 % from hour to hour): run `make test-all` before changing what they cover.
FAST_TIER_BUDGET = (
    "test_plan_cache.py",     # the plan cache (the suite itself runs with it off)
    "test_relaxation.py::test_transition_tables_are_additive",
    "test_relaxation.py::test_transient_converges_and_reintegrates",
    "test_relaxation.py::test_mirror_c_equals_a",
    "test_relaxation.py::test_profile_round_trip_and_json",
    "test_averaging.py::test_one_wave_converges_reintegrates_and_lies_between_the_bounds",
    "test_planner_core.py::test_command_altitudes_stored_models[F4PM]",
    "test_measurement.py::test_f4pm_flight_headline_equals_unlagged",
    "test_cli_help.py::test_cache_info_lists_what_each_entry_holds",
    "test_flight_figures.py::test_a_flights_figure_is_the_same_after_another_flight_as_on_its_own",
    "test_parallel.py::test_map_forked_beside_a_running_child_solves_every_item",
    "test_planner_core.py::test_chattering_never_above_steady_state[SYN-GENERIC-generic_aircraft-0.0]",
    "test_planner_core.py::test_command_altitudes",
    "test_planner_core.py::test_energies_beyond_the_tables_do_not_crash",
    "test_bspline_c.py::test_transient_nlp_solves_alike_on_both_paths",
    "test_flights.py::test_altitude_step_settles[F4PM]",
    "test_flights.py::test_profile_json_round_trip[F4PM]",
    "test_plan_methods.py::test_planner_imports_no_command_line",
    "test_envelope.py::test_pointmass_runner_does_not_import_jsbsim",
    "test_flight_figures.py::test_each_thread_draws_on_a_figure_of_its_own",
    "test_periodic.py::test_drag_rise_aircraft_cycle_has_a_singular_arc_that_an_independent_solve_confirms",
    "test_recordings.py::test_plan_recording_opens_on_the_whole_energy_range",
    "test_recordings.py::test_plan_hodographs_coloured_by_energy_with_their_tangency_points",
    "test_flights.py::test_pointmass_conserves_energy_when_thrust_equals_drag[F4PM]",
    "test_dynamics.py::test_full_ode_conserves_energy_without_excess",
)


# The order xdist hands out its units in (the Makefile runs it with --no-loadscope-reorder): the
# main job first, since it is the fast tier's critical path (about 150 s of its 2 cores) and every
# other test should run beside it, not before it; the quick validation next (make test-all's).
# xdist gives each worker two units at the start and a worker runs its second after its first, so
# the next two units are modules of a fraction of a second: the one that waits behind the main job
# costs nothing.
FIRST_UNITS = ("main_job", "quick_validation", "test_cycle_energies.py", "test_f4pm_model.py")


def _first_units(item) -> int:
    """The item's place among FIRST_UNITS (len(FIRST_UNITS) for every other), for a stable sort."""
    names = getattr(item, "fixturenames", ())
    module = item.nodeid.split("::")[0].split("/")[-1]
    return next((k for k, u in enumerate(FIRST_UNITS) if u in names or u == module), len(FIRST_UNITS))


def pytest_collection_modifyitems(config, items):
    """The consumers of each shared session fixture run on one xdist worker, so it is computed
    once; the quick validation's are slow (it alone takes 3-5 minutes of that worker), and so
    are the cases of FAST_TIER_ELSEWHERE and FAST_TIER_BUDGET."""
    elsewhere = set(FAST_TIER_ELSEWHERE) | set(FAST_TIER_BUDGET)
    seen = set()
    for item in items:
        tail = item.nodeid.split("/")[-1]
        for name in (tail, tail.split("::")[0]):   # a test or case, or a whole module
            if name in elsewhere:
                item.add_marker(pytest.mark.slow)
                seen.add(name)
        names = getattr(item, "fixturenames", ())
        for shared in (f for f in SHARED_FIXTURES if f in names):
            item.add_marker(pytest.mark.xdist_group(shared))
        if "quick_validation" in names:
            item.add_marker(pytest.mark.slow)

    items.sort(key=_first_units)
    # a renamed test or case would silently leave the fast tier: its entry must name a test
    missing = elsewhere - seen
    if missing and len(items) > 400:   # the whole suite was collected
        raise pytest.UsageError(f"FAST_TIER_ELSEWHERE names no collected test: {sorted(missing)}")
