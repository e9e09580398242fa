"""Sweeps on Dask: a real LocalCluster of 2 workers against serial execution, a worker killed
mid-sweep, --resume, a hand-started `dask scheduler` / `dask worker`; the flight conditions
against JSBSim itself. Cheap on purpose: steady state only (the cheapest plan: no oscillation
solves), quick plans, the point mass, three samples; one xdist group so the plan is made once."""
import json
import os
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import psutil
import pytest
from conftest import ROOT
from distributed import Client

from aircraft.check import trim_and_measure
from aircraft.tables import load_model
from aircraft.units import FT_TO_M, LBF_TO_N
from sim_validation.cli import main
from sim_validation.flight.conditions import FlightConditions, conditioned_model, conditioned_session
from sim_validation.runs.executor import DaskPool, SerialPool
from sim_validation.runs.sweep import ResultsLog, run_tasks
from sim_validation.runs.sweep_mc import MonteCarlo, mc_tasks, sample_conditions

pytestmark = pytest.mark.xdist_group("sweep")

MC_ARGS = ["sweep", "monte-carlo", "--samples", "3", "--seed", "11", "--methods", "steady", "--sim", "pointmass",
           "--quick"]
# wall-clock and path fields: everything else in a flight row must be identical however it was run
NOT_COMPARED = {"steps_per_s", "rrd", "plan_wall_s"}


def rows_of(out: Path) -> dict[str, dict]:
    return {r["task_id"]: r for r in map(json.loads, (out / "results.jsonl").read_text().splitlines())}


def physics(row: dict) -> dict:
    return {k: v for k, v in row.items() if k not in NOT_COMPARED}


@pytest.fixture(scope="module")
def mc_run(tmp_path_factory):
    """The Monte Carlo through the CLI on a LocalCluster of 2 workers."""
    out = tmp_path_factory.mktemp("sweep") / "mc"
    assert main(MC_ARGS + ["--workers", "2", "--out", str(out)]) == 0
    return out


def serial_copy(src: Path, dst: Path) -> MonteCarlo:
    """A folder holding only `src`'s plan rows (its saved profiles are reused) and its inputs
    record, and the sweep."""
    dst.mkdir()
    log = ResultsLog(dst)
    for r in rows_of(src).values():
        if r["kind"] == "plan":
            log.append(r)
    shutil.copy(src / "sweep.json", dst / "sweep.json")
    return MonteCarlo(range(3), 11, 0.0, "F4PM", ("steady",), ("pointmass",), True, str(dst))


@pytest.mark.slow
def test_cluster_results_identical_to_serial(mc_run, tmp_path):
    rows = rows_of(mc_run)
    flights = {k: r for k, r in rows.items() if r["kind"] == "flight"}
    assert len(flights) == 3 and all(r["status"] == "ok" for r in flights.values())
    for r in flights.values():   # every sample's seed and perturbation is in its row, drawn by numpy
        c = np.random.default_rng(np.random.SeedSequence(11).spawn(3)[r["sample"]]).uniform(-1, 1, 3)
        assert (r["weight_factor"], r["isa_offset_K"], r["tailwind_m_s"]) == (1 + 0.1 * c[0], 15 * c[1], 20 * c[2])
        assert r["seed"] == 11 and r["perturbation"]["tailwind_m_s"] == r["tailwind_m_s"]
        assert r["cost_sim_N_per_km"] > 0 and r["gap_pct"] is not None
    mc = serial_copy(mc_run, tmp_path / "serial")
    log = ResultsLog(tmp_path / "serial").load()
    tasks = mc_tasks(mc, log)
    res = run_tasks(SerialPool(), tasks, log)
    assert (res.ran, res.skipped) == (3, 1)   # the plan is reused, only the flights run
    serial = rows_of(tmp_path / "serial")
    for k, r in flights.items():
        assert physics(serial[k]) == physics(r)
    rep = json.loads((mc_run / "report.json").read_text())
    assert rep["summary"]["steady/pointmass"]["ok"] == 3
    assert (mc_run / "figures" / "mc_gap_vs_perturbation.png").stat().st_size > 0


@pytest.mark.slow
def test_resume_redoes_nothing_finished(mc_run, tmp_path, capsys):
    out = tmp_path / "again"
    shutil.copytree(mc_run, out)
    before = (out / "results.jsonl").read_bytes()
    assert main(MC_ARGS + ["--workers", "1", "--out", str(out), "--resume"]) == 0
    assert "0 task(s) run" in capsys.readouterr().err
    assert (out / "results.jsonl").read_bytes() == before
    # a line torn by a kill mid-write is dropped and only its task runs again
    lines = before.decode().splitlines(keepends=True)
    torn = json.loads(lines[-1])["task_id"]
    (out / "results.jsonl").write_text("".join(lines[:-1]) + lines[-1][: len(lines[-1]) // 2])
    assert main(MC_ARGS + ["--workers", "1", "--out", str(out), "--resume"]) == 0
    assert "1 task(s) run" in capsys.readouterr().err
    again = rows_of(out)
    assert len(again) == len(lines) and physics(again[torn]) == physics(rows_of(mc_run)[torn])
    assert main(MC_ARGS + ["--workers", "1", "--out", str(out)]) == 2   # not without --resume


@pytest.mark.slow
def test_killed_worker_loses_no_result(mc_run, tmp_path):
    mc = serial_copy(mc_run, tmp_path / "killed")
    log = ResultsLog(tmp_path / "killed").load()
    tasks = mc_tasks(mc, log)
    killed = []

    def kill_a_busy_worker(done, total, note):
        if killed:
            return
        busy = [a for a, tasks in pool._client.processing().items() if tasks]
        if busy:
            pid = pids[busy[0]]
            psutil.Process(pid).kill()
            killed.append(pid)

    with DaskPool(workers=2) as pool:
        pids = pool._client.run(os.getpid)
        run_tasks(pool, tasks, log, kill_a_busy_worker)
    assert killed, "no worker was busy to be killed"
    assert not psutil.pid_exists(killed[0]) or psutil.Process(killed[0]).status() == psutil.STATUS_ZOMBIE
    lines = (tmp_path / "killed" / "results.jsonl").read_text().splitlines()
    ids = [json.loads(line)["task_id"] for line in lines]
    assert len(ids) == len(set(ids)) == 4   # the plan row and three flights, each written once
    for k, r in rows_of(mc_run).items():
        assert physics(rows_of(tmp_path / "killed")[k]) == physics(r)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_sweep_through_hand_started_scheduler_and_worker(mc_run, tmp_path, capsys):
    port = free_port()
    dask = str(Path(sys.executable).parent / "dask")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    addr = f"tcp://127.0.0.1:{port}"
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                              env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        procs.append(subprocess.Popen([dask, "worker", addr, "--nthreads", "1", "--nworkers", "1", "--no-dashboard"],
                                      env=env, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        with Client(addr, timeout=20) as c:   # both up before the sweep connects
            c.wait_for_workers(1, timeout=20)
        mc = serial_copy(mc_run, tmp_path / "remote")
        assert main(MC_ARGS + ["--scheduler", addr, "--out", mc.out_dir, "--resume"]) == 0
        err = capsys.readouterr().err
        assert f"dask at {addr}: 1 worker;" in err and "3 task(s) run" in err and "dashboard" not in err
        for k, r in rows_of(mc_run).items():
            assert physics(rows_of(Path(mc.out_dir))[k]) == physics(r)
    finally:
        for p in reversed(procs):
            p.terminate()
            p.wait(10)


@pytest.mark.parametrize("argv, says", [
    (["sweep", "theta", "--theta", "5:1:3"], "need A < B"),
    (["sweep", "theta", "--theta", "0:10:x"], "N in A:B:N must be an integer"),
    (["sweep", "theta", "--theta", "0,-1"], "--theta"),
    (["sweep", "theta", "--theta", "0", "--methods", "steady,warp"], "--methods"),
    (["sweep", "theta", "--theta", "0", "--aircraft", "B-0"], "--aircraft B-0: unknown aircraft 'B-0'"),
    (["sweep", "theta", "--theta", "0:20:1"], "N in A:B:N must be an integer from 2 to 1000 (one theta: give it "
     "alone"),
    (["sweep", "theta", "--theta", "0", "--workers", "0"], "--workers must be >= 1"),
    (["sweep", "theta", "--theta", "0", "--workers", "2", "--scheduler", "tcp://h:1"], "not allowed with"),
    (["sweep", "theta", "--theta", "0", "--scheduler", "nowhere"], "--scheduler 'nowhere'"),
    (["sweep", "theta", "--theta", "0", "--sim", "wind-tunnel"], "--sim 'wind-tunnel': unknown simulator; allowed: "
     "both, jsbsim, pointmass (in any case)"),
    (["sweep", "monte-carlo", "--samples", "0", "--seed", "1"], "--samples 0"),
    (["sweep", "monte-carlo", "--samples", "4", "--seed", "-2"], "--seed"),
    (["sweep", "monte-carlo", "--samples", "4", "--seed", "1", "--sample", "4"], "--sample 4"),
])
def test_bad_arguments_one_line_exit_2(argv, says, capsys, tmp_path):
    assert main(argv + ["--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and says in err[0], err
    assert not (tmp_path / "o" / "results.jsonl").exists()


def test_monte_carlo_draws_depend_on_seed_and_sample_only():
    c = sample_conditions(5, 2)
    ref = np.random.default_rng(np.random.SeedSequence(5).spawn(10)[2]).uniform(-1, 1, 3)
    assert (c.weight_factor, c.isa_offset_K, c.tailwind_m_s) == (1 + 0.1 * ref[0], 15 * ref[1], 20 * ref[2])
    assert sample_conditions(5, 3) != c and sample_conditions(6, 2) != c


@pytest.mark.parametrize("name", ["F4PM", "F4N"])
def test_conditioned_model_against_jsbsim_trims(name):
    """The point mass's model under weight +10 %, ISA +15 K and a 20 m/s headwind against a JSBSim
    trim under the same conditions: the fuel flow and drag within 0.3 %, where the nominal model
    is 5-12 % off; JSBSim's weight, airspeed and ground speed as asked."""
    model = load_model(name)
    cond = FlightConditions(1.1, 15.0, -20.0)
    cm = conditioned_model(model, cond)
    sess = conditioned_session(name, model.weight_N, cond)
    for h, mach in ((9000.0, 0.85), (12000.0, 0.9)):
        lf = cm.level_flight(h, mach)
        j = trim_and_measure(sess, h, mach, float(lf.lever))
        # read after settling: the tanks have burnt up to one step of fuel since their refill
        assert sess["inertia/weight-lbs"] * LBF_TO_N == pytest.approx(1.1 * model.weight_N, rel=2e-5)
        assert j["speed_m_s"] == pytest.approx(float(lf.speed_m_s), rel=1e-6)
        assert sess["velocities/vg-fps"] * FT_TO_M - j["speed_m_s"] == pytest.approx(-20.0, abs=1e-6)
        assert float(lf.fuel_flow_N_per_s) == pytest.approx(j["fuel_flow_N_per_s"], rel=3e-3)
        assert float(lf.drag_N) == pytest.approx(j["drag_N"], rel=3e-3)
        nominal = model.level_flight(h, mach)
        assert abs(float(nominal.fuel_flow_N_per_s) / j["fuel_flow_N_per_s"] - 1) > 0.03


@pytest.mark.slow
def test_pointmass_tailwind_shortens_the_cost_per_ground_km(mc_run):
    """A steady hold at airspeed V in a tailwind w covers (V + w) per second of the same fuel: the
    cost per km of ground range is V / (V + w) of the still-air one, per km of air range the same."""
    from planner.flight_brief import profile_energy_costs
    from planner.profiles.profile import Profile
    from sim_validation.flight.pointmass_runner import fly_pointmass
    from sim_validation.measure.measurement import measure

    row = next(r for r in rows_of(mc_run).values() if r["kind"] == "plan")
    prof = Profile.load(row["profile"])
    model = load_model("F4PM")
    costs = {}
    for w in (0.0, 15.0):
        res = fly_pointmass(prof, model=model, conditions=FlightConditions(tailwind_m_s=w))
        costs[w] = (measure(res, profile_energy_costs(model, 0.0, [prof])[0]), res)
    m0, m1 = costs[0.0][0], costs[15.0][0]
    v = row["speed_pred_m_s"]
    assert m1.cost_sim_N_per_km == pytest.approx(m0.cost_sim_N_per_km * v / (v + 15.0), rel=2e-3)
    air_range = m1.range_m - 15.0 * m1.time_s
    assert 1e3 * m1.fuel_N / air_range == pytest.approx(m0.cost_sim_N_per_km, rel=2e-3)


def test_results_log_cuts_only_a_torn_last_line(tmp_path):
    """A kill can tear the last line only: it is cut off; a bad line before a good one is a corrupt
    file, refused, and the file is left as it was (no finished row silently dropped)."""
    good = [json.dumps({"task_id": f"t{i}", "status": "ok"}) + "\n" for i in range(3)]
    path = tmp_path / "results.jsonl"
    path.write_text("".join(good) + '{"task_id": "t3", "sta')
    log = ResultsLog(tmp_path).load()
    assert [r["task_id"] for r in log.rows()] == ["t0", "t1", "t2"] and "t2" in log.ids and "t3" not in log.ids
    assert path.read_text() == "".join(good)
    corrupt = good[0] + "not json\n" + good[1]
    path.write_text(corrupt)
    with pytest.raises(ValueError, match="line 2 is not a result row"):
        ResultsLog(tmp_path).load()
    assert path.read_text() == corrupt


def test_a_sweep_flies_relaxation_as_its_realisable_cycle():
    """A sweep flies the relaxation optimum as the point mass can fly it (its command-altitude
    flight leaves its plan); without a realisable cycle it says why, and flies no other profile
    in its place under the method's name."""
    from types import SimpleNamespace

    from sim_validation.runs.sweep import swept_optimum

    def pp(label):
        return SimpleNamespace(method="relaxation", label=label)

    both = SimpleNamespace(profiles=[pp("optimum"), pp("optimum, realisable"), pp("paper (11.84, 3.155) km")],
                           skipped=[])
    assert swept_optimum(both, "relaxation")[0].label == "optimum, realisable"
    refused = SimpleNamespace(profiles=[pp("optimum")], skipped=[
        {"method": "relaxation", "label": "optimum, realisable", "reason": "its re-integration does not close"}])
    assert swept_optimum(refused, "relaxation") == (None, "its re-integration does not close")
    assert swept_optimum(SimpleNamespace(profiles=[pp("optimum")], skipped=[]), "relaxation") == (
        None, "no flyable profile labelled 'optimum, realisable'")
    steady = SimpleNamespace(profiles=[SimpleNamespace(method="steady", label="best energy")], skipped=[])
    assert swept_optimum(steady, "steady")[0].label == "best energy"


SOAK_ARGS = ["sweep", "monte-carlo", "--samples", "10", "--seed", "35", "--methods", "steady", "--sim", "pointmass",
             "--quick", "--workers", "2"]


def _worker_pids(driver: psutil.Process) -> list[int]:
    """The LocalCluster's worker processes (children of the driver, not multiprocessing's tracker)."""
    out = []
    for c in driver.children():
        try:
            if "resource_tracker" not in " ".join(c.cmdline()):
                out.append(c.pid)
        except psutil.NoSuchProcess:
            pass
    return out


def _soak_run(out: Path, actions: list[tuple[str, int]], rng, resume: bool) -> int:
    """One sweep process; each action ("kill" a random worker or "interrupt" the driver, as a
    terminal's Ctrl-C) when results.jsonl has grown by the given number of rows since the last.
    The exit code."""
    import signal
    import time

    from conftest import TERMINAL_CLI

    def lines() -> int:
        return len((out / "results.jsonl").read_text().splitlines()) if (out / "results.jsonl").exists() else 0
    p = subprocess.Popen([*TERMINAL_CLI, *SOAK_ARGS, "--out", str(out), *(["--resume"] if resume else [])], cwd=ROOT,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    driver = psutil.Process(p.pid)
    mark = lines()
    for what, rows in actions:
        while lines() < mark + rows:
            assert p.poll() is None, f"the sweep ended before its {what} action"
            time.sleep(0.05)
        time.sleep(rng.uniform(0.0, 1.0))
        mark = lines()
        if what == "kill":
            pids = _worker_pids(driver)
            assert pids, "no worker to kill"
            psutil.Process(rng.choice(pids)).kill()
        else:
            os.killpg(p.pid, signal.SIGINT)
    return p.wait(timeout=900)


@pytest.mark.slow
def test_soak_killed_workers_and_interrupted_driver_lose_and_double_nothing(tmp_path):
    """A worker killed at random three times, the driver interrupted (Ctrl-C) and resumed twice:
    the rows that come out are those of one serial run, each exactly once."""
    import random

    rng = random.Random(35)
    out = tmp_path / "soak"
    assert _soak_run(out, [("kill", 2), ("interrupt", 2)], rng, resume=False) == 130
    assert _soak_run(out, [("kill", 1), ("kill", 2), ("interrupt", 1)], rng, resume=True) == 130
    assert _soak_run(out, [], rng, resume=True) == 0
    ids = [json.loads(line)["task_id"] for line in (out / "results.jsonl").read_text().splitlines()]
    assert len(ids) == len(set(ids)) == 11        # the plan and 10 flights, each once
    # the reference: the same flights, serially in this process, from the same saved plan
    ref = tmp_path / "serial"
    ref.mkdir()
    log = ResultsLog(ref)
    for r in rows_of(out).values():
        if r["kind"] == "plan":
            log.append(r)
    mc = MonteCarlo(range(10), 35, 0.0, "F4PM", ("steady",), ("pointmass",), True, str(ref))
    run_tasks(SerialPool(), mc_tasks(mc, log.load()), log)
    soak, serial = rows_of(out), rows_of(ref)
    assert soak.keys() == serial.keys()
    for k in serial:
        assert physics(soak[k]) == physics(serial[k]), k
        if soak[k]["kind"] == "flight":
            assert Path(soak[k]["rrd"]).is_file()


class _Reads(dict):
    """A row that records which of its fields are read."""

    seen: set = set()

    def __getitem__(self, k):
        _Reads.seen.add(k)
        return super().__getitem__(k)

    def get(self, k, default=None):
        _Reads.seen.add(k)
        return super().get(k, default)


@pytest.mark.slow
def test_the_report_reads_only_report_fields(mc_run, tmp_path):
    """The report hands the summaries and figures only REPORT_FIELDS of each row: every field they
    read of real rows is among them (a summary that began to read another would see it missing)."""
    from sim_validation.report.sweep_figures import cost_figure, distribution_figure, scatter_figure, trade_figure
    from sim_validation.runs.sweep import REPORT_FIELDS
    from sim_validation.runs.sweep_mc import mc_summary
    from sim_validation.runs.sweep_theta import theta_summary

    rows = [_Reads(r) for r in rows_of(mc_run).values()]
    _Reads.seen = set()
    mc_summary(rows, ("steady",), ("pointmass",))
    theta_summary(rows, ("steady",))
    distribution_figure(tmp_path / "a.png", rows, ("steady",), ("pointmass",), "F4PM")
    scatter_figure(tmp_path / "b.png", rows, ("steady",), "F4PM")
    trade_figure(tmp_path / "c.png", rows, ("steady",), "F4PM")
    cost_figure(tmp_path / "d.png", rows, ("steady",), "F4PM")
    assert _Reads.seen and _Reads.seen <= set(REPORT_FIELDS), _Reads.seen - set(REPORT_FIELDS)
    rep = json.loads((mc_run / "report.json").read_text())   # streamed, yet one JSON document
    assert [r["task_id"] for r in rep["rows"]] == sorted(rows_of(mc_run))


def test_theta_sweep_plans_the_periodic_family_once_first_and_resumes_it(tmp_path, monkeypatch):
    """sweep theta with periodic: the family is one task, run first (the longest task starts at
    once in the bounded window), the other methods one plan per theta; a resume re-plans
    nothing: the family's rows and the crossover's are found like a plan's (planner stubbed)."""
    import sim_validation.runs.sweep as sweep
    import sim_validation.runs.sweep_theta as st

    calls = []

    def plan(job):
        calls.append(("plan", job.theta_N_per_s, job.methods))
        return [{"task_id": job.row_id(m), "kind": "plan", "method": m, "status": "not-flown",
                 "theta_N_per_s": job.theta_N_per_s} for m in job.methods]

    def family(job):
        calls.append(("family", job.thetas_N_per_s))
        return [{"task_id": job.row_id(th), "kind": "plan", "method": st.PERIODIC, "status": "not-flown",
                 "theta_N_per_s": th} for th in job.thetas_N_per_s] + [
            {"task_id": job.crossover_id, "kind": "plan", "method": st.CROSSOVER, "status": "no crossover"}]

    monkeypatch.setattr(sweep, "plan_task", plan)
    monkeypatch.setattr(st, "periodic_family_task", family)
    spec = st.ThetaSweep((0.0, 5.0), "F4PM", ("steady", "periodic"), ("pointmass",), True, str(tmp_path))
    log = ResultsLog(tmp_path)
    assert run_tasks(SerialPool(), st.theta_tasks(spec, log), log).ran == 3
    assert calls == [("family", (0.0, 5.0)), ("plan", 0.0, ("steady",)), ("plan", 5.0, ("steady",))]
    assert len(rows_of(tmp_path)) == 5          # steady and periodic at each theta, the crossover
    calls.clear()
    stream = st.theta_tasks(spec, ResultsLog(tmp_path).load())
    assert list(stream) == [] and stream.skipped == 3 and calls == []


def test_a_hot_day_scales_the_burn_not_the_idle_floor():
    """FGTurbine's temperature factor multiplies thrust x TSFC, and its idle floor (IdleFF) is a
    constant: under ISA +15 K a model with a floor (F4N's tables, given a floor at its
    mid-throttle fuel flow) burns the floor where the scaled burn is below it, the scaled burn above."""
    import dataclasses

    base = load_model("F4N")
    h, mach = 9000.0, 0.85
    floor = float(base.fuel_flow_N_per_s(h, mach, 0.5))
    hot = FlightConditions(isa_offset_K=15.0)
    plain = conditioned_model(base, hot)
    floored = conditioned_model(dataclasses.replace(base, fuel_floor_N_per_s=floor), hot)
    low, high = float(plain.fuel_flow_N_per_s(h, mach, 0.1)), float(plain.fuel_flow_N_per_s(h, mach, 0.95))
    assert low < 0.8 * floor and high > 1.2 * floor
    assert float(floored.fuel_flow_N_per_s(h, mach, 0.1)) == pytest.approx(floor, rel=1e-6)
    assert float(floored.fuel_flow_N_per_s(h, mach, 0.95)) == pytest.approx(high, rel=1e-6)
