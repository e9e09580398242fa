"""Plans with the oscillation methods (on the quick validation's plans), the flyable profiles made
from them, the plan command's bad arguments (in process), and the command line's structure:
its entry point, no import cycle from the planner into the CLI, no swallowed import errors."""
import json
import subprocess
import sys
import tomllib

import pytest
from conftest import ROOT, stored_aircraft

from aircraft.registry import DEFAULT_AIRCRAFT
from planner.flyable import MAX_FLOWN_EXCURSION_M
from planner.paper import PAPER_PAIRS_M
from planner.profiles.profile import Profile


def _plan(quick_validation, aircraft: str, theta_N_per_s: float) -> dict:
    plans = [p for p in quick_validation["report"]["plans"]
             if p["aircraft"] == aircraft and abs(p["theta_N_per_s"] - theta_N_per_s) < 1e-9]
    assert len(plans) == 1
    return plans[0]


def _profiles(quick_validation) -> list[Profile]:
    return [Profile.load(f) for f in sorted((quick_validation["out"] / "profiles").glob("*.json"))]


def test_plan_json_has_relaxation_and_averaging_sections(quick_validation):
    p = _plan(quick_validation, DEFAULT_AIRCRAFT, 0.0)
    rx, av = p["relaxation"], p["averaging"]
    assert set(rx["best"]) >= {"E1_m", "dE_m", "cost_N_per_km"}
    assert set(rx["finite_transient"]) >= {"final_range_m", "cost_N_per_km"}
    assert rx["transients"] and all({"energy_m", "zero_range_cost_N", "fit_residual_N", "converged"} <= set(t)
                                    for t in rx["transients"])
    assert all(t["converged"] for t in rx["transients"])
    # the paper's ordering at theta = 0: chattering < relaxation < steady state
    assert p["chattering_best"]["cost_N_per_km"] < rx["best"]["cost_N_per_km"] \
        < p["steady_state_best"]["cost_N_per_km"]
    assert av["energy_m"] > 0 and av["wavelengths"]
    for w in av["wavelengths"]:
        assert {"wavelength_m", "cost_N_per_km", "hamiltonian_N_per_km", "converged"} <= set(w)
        assert w["cost_N_per_km"] >= av["chattering_cost_N_per_km"] - 1e-9


def test_paper_pair_profile(quick_validation):
    """The paper's theta = 0 cycle, flown from the plan's tables, as the four-segment profile."""
    e1, de = PAPER_PAIRS_M[0]
    pair = [q for q in _profiles(quick_validation) if q.method == "relaxation" and q.aircraft == DEFAULT_AIRCRAFT
            and q.theta_N_per_s == 0.0 and q.notes.get("E1_m") == pytest.approx(e1)]
    # flown twice: on the paper's command altitudes, and as its realisable cycle (one track segment)
    profs = [q for q in pair if q.notes.get("relaxation_law") != "realisable"]
    assert len(profs) == 1 and len(pair) == 2
    prof = profs[0]
    assert [s.label for s in prof.segments] == ["D", "A", "B", "C"]
    assert prof.notes["E1_m"] == pytest.approx(11840.0) and prof.notes["dE_m"] == pytest.approx(3155.0)
    # the finite-transient prediction is the cycle's fuel + theta time over its range, segment by segment
    assert prof.predicted_finite_cost_N_per_m == pytest.approx(prof.cycle_cost_N_per_m(), rel=1e-9)


def test_averaging_profile_is_flown_within_the_excursion_limit(quick_validation):
    for prof in (q for q in _profiles(quick_validation) if q.method == "averaging"):
        p = _plan(quick_validation, prof.aircraft, prof.theta_N_per_s)
        converged = [w["wavelength_m"] for w in p["averaging"]["wavelengths"] if w["converged"]]
        assert prof.notes["wavelength_m"] in converged
        assert prof.segments[0].end.range_m == pytest.approx(prof.notes["wavelength_m"])
        # the longest converged wavelength under the limit, or the shortest if none is
        assert prof.notes["energy_excursion_m"] <= MAX_FLOWN_EXCURSION_M or prof.notes["wavelength_m"] == min(converged)
        assert Profile.from_json(prof.to_json()) == prof


def _main(argv, capsys):
    from sim_validation.cli import main

    code = main(argv)
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.slow
@pytest.mark.skipif(not stored_aircraft(), reason="no stored tables")
def test_steady_profile_file(tmp_path, capsys):
    out = tmp_path / "steady.json"
    code, stdout, stderr = _main(["plan", "--aircraft", stored_aircraft()[0], "--theta", "0", "--n-energies", "23",
                                  "--methods", "none",
                                  "--profile", "steady", "--steady-range-km", "40", "--out", str(out), "--json"],
                                 capsys)
    assert code == 0, stderr
    summary = json.loads(stdout)
    prof = Profile.load(out)
    assert summary["method"] == prof.method == "steady" and summary["segments"] == ["steady"]
    assert prof.segments[0].end.range_m == pytest.approx(40e3)
    assert summary["predicted_cost_N_per_km"] == pytest.approx(prof.predicted_cost_N_per_m * 1e3)


@pytest.mark.parametrize("args", [
    ["--theta", "0", "--E1-km", "11"],                        # without --dE-km
    ["--theta", "0", "--E1-km", "11", "--dE-km", "-1"],
    ["--theta", "0", "--E1-km", "16", "--dE-km", "3"],        # leaves the energy range
    ["--theta", "0", "--methods", "magic"],
    ["--theta", "0", "--profile", "relaxation"],              # no --out
    ["--theta", "0", "--methods", "none", "--profile", "averaging", "--out", "x.json"],
    ["--theta", "0", "--wavelength-km", "0"],
])
def test_bad_method_arguments_exit_2(args, tmp_path, capsys, monkeypatch):
    if not stored_aircraft():
        pytest.skip("no stored tables")
    monkeypatch.chdir(tmp_path)
    code, stdout, stderr = _main(["plan", *args], capsys)
    assert code == 2 and len(stderr.strip().splitlines()) == 1 and stdout == ""
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
@pytest.mark.skipif(not stored_aircraft(), reason="no stored tables")
def test_console_entry_point_end_to_end(tmp_path):
    """The console script of pyproject.toml, run as a process: one JSON object on stdout."""
    spec = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]["cruise-dash"]
    module, func = spec.split(":")
    p = subprocess.run([sys.executable, "-c", f"import sys; from {module} import {func}; sys.exit({func}())",
                        "plan", "--aircraft", stored_aircraft()[0], "--theta", "0", "--n-energies", "12",
                        "--methods", "none", "--json"],
                       cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["aircraft"] == stored_aircraft()[0]


def test_planner_imports_no_command_line():
    """The planner is a library: importing the plan loads nothing of sim_validation (the CLI)."""
    p = subprocess.run([sys.executable, "-c", "import sys, planner.plan, planner.flyable; "
                        "print(sorted(m for m in sys.modules if m.split('.')[0] == 'sim_validation'))"],
                       cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "[]"


def test_a_missing_command_module_is_not_swallowed(monkeypatch):
    """A renamed or broken command module fails the command line, it does not vanish from it."""
    from sim_validation.cli import main

    monkeypatch.setitem(sys.modules, "sim_validation.cli.plan", None)   # import of it fails
    for argv in (["plan", "--theta", "0"], ["--help"]):   # the command's own parser, and every command's
        with pytest.raises(ModuleNotFoundError, match="sim_validation.cli.plan"):
            main(argv)


@pytest.mark.slow
@pytest.mark.skipif(not stored_aircraft(), reason="no stored tables")
def test_only_named_planning_errors_become_outcomes(monkeypatch):
    """A planning outcome (InfeasibleError) is recorded in the plan's JSON; a programming error
    (here a TypeError) propagates instead of becoming a skipped method."""
    import planner.plan as plan_mod
    from aircraft.tables import load_model
    from planner import stages
    from planner.errors import InfeasibleError

    model = load_model(stored_aircraft()[0])

    def infeasible(*a, **k):
        raise InfeasibleError("no energy interval where both transitions are possible")

    monkeypatch.setattr(stages, "plan_relaxation", infeasible)
    plan = plan_mod.compute_plan(model, plan_mod.PlanRequest(theta_N_per_s=0.0, n_energies=12, methods=("relaxation",)))
    assert plan.failures["relaxation"].error == "InfeasibleError"
    assert plan.to_json()["relaxation"] == {"feasible": False,
                                            "error": "no energy interval where both transitions are possible"}

    def bug(*a, **k):
        raise TypeError("a programming error")

    monkeypatch.setattr(stages, "plan_relaxation", bug)
    with pytest.raises(TypeError):
        plan_mod.compute_plan(model, plan_mod.PlanRequest(theta_N_per_s=0.0, n_energies=12, methods=("relaxation",)))
