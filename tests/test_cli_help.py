"""The command line as a new user meets it: a version, a whole sentence describing every command,
help for every option, one name for parallelism, --out saying whether it takes a file or a folder,
the plan cache saying what it holds."""
import argparse
import importlib.metadata as md

import pytest

from sim_validation.cli import build_parser, main


def _parsers(p: argparse.ArgumentParser, path=()):
    """(command path, parser) of every command and sub-command."""
    for a in p._actions:
        if isinstance(a, argparse._SubParsersAction):
            for name, sub in a.choices.items():
                yield (*path, name), sub
                yield from _parsers(sub, (*path, name))


COMMANDS = dict(_parsers(build_parser()))


def test_version_names_the_package_and_its_numerical_libraries(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    out = capsys.readouterr().out.strip()
    assert out.splitlines() == [out] and out.startswith(f"cruise-dash {md.version('cruise-dash')} (")
    assert f"jsbsim {md.version('jsbsim')}" in out and f"casadi {md.version('casadi')}" in out


@pytest.mark.parametrize("path", list(COMMANDS), ids=" ".join)
def test_every_command_is_described_in_whole_sentences_and_every_option_helped(path):
    p = COMMANDS[path]
    assert p.description and p.description.rstrip().endswith((".", ")")), (path, p.description)
    missing = [a.option_strings or a.dest for a in p._actions
               if not isinstance(a, argparse._SubParsersAction) and a.dest != "help" and not a.help]
    assert missing == [], (path, missing)


def test_the_top_level_help_line_of_each_command_is_its_whole_first_sentence():
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    for action in sub._choices_actions:
        assert action.help.endswith("."), action.help   # plan's was cut after "the"


def test_one_name_for_parallelism():
    for path, p in COMMANDS.items():
        options = {s for a in p._actions for s in a.option_strings}
        assert "--processes" not in options, path
    assert {"--workers"} <= {s for a in COMMANDS[("plan",)]._actions for s in a.option_strings}
    assert {"--workers"} <= {s for a in COMMANDS[("validate",)]._actions for s in a.option_strings}


@pytest.mark.parametrize("path, kind", [(("plan",), "FILE"), (("simulate",), "FILE"), (("validate",), "DIR"),
                                        (("sweep", "theta"), "DIR"), (("sweep", "monte-carlo"), "DIR")])
def test_out_says_whether_it_is_a_file_or_a_folder(path, kind):
    (out,) = [a for a in COMMANDS[path]._actions if "--out" in a.option_strings]
    assert out.metavar == kind and ("file" if kind == "FILE" else "folder") in out.help


def test_cache_info_lists_what_each_entry_holds(tmp_path, monkeypatch, capsys):
    from aircraft.tables import load_model
    from sim_validation.runs import plan_cache as pc

    monkeypatch.setenv(pc.CACHE_ENV, str(tmp_path / "store"))
    key = pc.PlanKey(theta_N_per_s=15.69064, energy_range_m=(9e3, 13e3), n_energies=3, methods=(), quick=True,
                     steady_range_m=30e3)
    pc.plan_cache().plan_and_flights(load_model("F4PM"), key)
    assert main(["cache", "info"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith(f"plan cache {tmp_path / 'store'}: 2 entries")
    rows = {ln.split()[0]: ln for ln in lines[2:]}
    assert set(rows) == {"plan", "flights"}
    for row in rows.values():
        assert "F4PM" in row and "15.69 N/s (1.60 kg/s)" in row and " quick " in row and " none " in row
        assert "3 on 9-13 km" in row and "current" in row and " s " in row    # stored seconds ago
    assert "steady flight 30 km" in rows["flights"]


def test_validate_status_shows_each_running_plans_stage(tmp_path):
    """What `validate` shows while it plans: each plan's stage, written by the plan job through
    its stage file, and the flights known so far (a plan's flights are known once it is planned)."""
    from types import SimpleNamespace

    from sim_validation.runs.pipeline import PlanJob, run_status
    from sim_validation.runs.progress import StageFile, read_stages

    jobs = [PlanJob("F4PM", th, (6e3, 17e3), str(tmp_path), True) for th in (0.0, 15.69064, 30.0)]
    StageFile(str(tmp_path / "F4PM_theta0.00N_per_s.json")).counter("relaxation transients")(5, 12)
    StageFile(str(tmp_path / "F4PM_theta15.69N_per_s.json")).stage("steady state and chattering")
    done = [SimpleNamespace(aircraft="F4PM", theta_N_per_s=30.0)]
    line = run_status(jobs, done, 3, 12, read_stages(tmp_path))
    assert line == ("plans 1/3 [F4PM θ 0 N/s: relaxation transients 5/12; F4PM θ 15.69 N/s: steady state and "
                    "chattering], flights 3/12 (and those of 2 plans)")
    assert run_status(jobs[:1], [SimpleNamespace(aircraft="F4PM", theta_N_per_s=0.0)], 12, 12, {}) == \
        "plans 1/1, flights 12/12"


def test_a_bar_before_its_first_step_shows_no_eta():
    import io

    from sim_validation.runs.progress import Progress

    stream = io.StringIO()
    Progress("plan F4PM", stream=stream).update(0, 12, "relaxation transients")
    line = stream.getvalue()
    assert "0/12" in line and "ETA    - " in line and "nan" not in line
