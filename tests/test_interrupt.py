"""Ctrl-C in the middle of a validation or a sweep leaves nothing half-written under a final name."""
import json
import os
import signal
import subprocess
import time

import pytest
from conftest import ROOT, TERMINAL_CLI
from rerun.chunk import RrdReader


@pytest.mark.slow
def test_interrupted_validate_leaves_no_partial_outputs(tmp_path):
    out = tmp_path / "run"
    cmd = [*TERMINAL_CLI, "validate", "--quick", "--theta", "0", "--methods", "periodic", "--out", str(out)]
    p = subprocess.Popen(cmd,
                         cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)
    # wait until the first flights have written recordings, then interrupt mid-run
    t0 = time.time()
    while time.time() - t0 < 120 and p.poll() is None:
        rec = out / "recordings"
        if rec.is_dir() and any(rec.glob("*.rrd")):
            break
        time.sleep(0.2)
    assert p.poll() is None, "validate finished before it could be interrupted"
    os.killpg(p.pid, signal.SIGINT)   # what Ctrl-C sends to the terminal's process group
    _, err = p.communicate(timeout=120)
    assert p.returncode != 0
    assert f"interrupted: {out} is incomplete" in err
    marker = (out / "INCOMPLETE").read_text().splitlines()   # the folder says it is unfinished
    assert len(marker) == 1 and marker[0].startswith("incomplete validate run, started ")
    assert not (out / "report.json").exists() and not (out / "report.md").exists()
    assert not (out / "plan.rrd").exists()
    assert [f for f in out.rglob("*") if ".tmp" in f.name] == []
    for rrd in out.rglob("*.rrd"):       # what is there is complete and readable
        assert "/altitude/flown" in RrdReader(str(rrd)).store().summary()


MC_100K = ["sweep", "monte-carlo", "--samples", "100000", "--seed", "1", "--methods", "steady", "--sim", "pointmass",
           "--quick", "--workers", "2"]


def _lines(path) -> list[str]:
    return path.read_text().splitlines() if path.exists() else []


@pytest.mark.slow
@pytest.mark.parametrize("phase", ["cluster-start", "plan", "flights"])
def test_sweep_ctrl_c_in_every_phase_within_seconds_memory_bounded(phase, tmp_path):
    """`sweep monte-carlo --samples 100000` ignored Ctrl-C and grew to 11.9 GB: Ctrl-C (to the
    process group, as a terminal sends it) while the cluster starts, while the plan runs and while
    the flights stream (tasks are submitted all along) ends it with 130 within seconds, says what
    --resume continues, leaves no process and a valid results.jsonl; the driver stays small."""
    import threading

    import psutil

    out = tmp_path / "mc"
    p = subprocess.Popen([*TERMINAL_CLI, *MC_100K, "--out", str(out)], cwd=ROOT, stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True, start_new_session=True)
    err: list[str] = []
    reader = threading.Thread(target=lambda: err.extend(p.stderr), daemon=True)
    reader.start()
    driver = psutil.Process(p.pid)
    results = out / "results.jsonl"
    ready = {"cluster-start": lambda: bool(driver.children()),
             "plan": lambda: any("task(s) known so far" in ln for ln in err),
             "flights": lambda: len(_lines(results)) >= 4}[phase]
    peak, t0 = 0, time.monotonic()
    while not ready():
        assert p.poll() is None, f"the sweep ended before the {phase} phase: {''.join(err)[-2000:]}"
        assert time.monotonic() - t0 < 600, f"the {phase} phase never came"
        peak = max(peak, driver.memory_info().rss)
        time.sleep(0.05)
    if phase == "plan":
        time.sleep(2.0)      # inside the plan (a quick steady plan takes longer than this)
    procs = driver.children(recursive=True)
    t_int = time.monotonic()
    os.killpg(p.pid, signal.SIGINT)
    p.wait(timeout=60)
    stopped_s = time.monotonic() - t_int
    reader.join(timeout=5)
    assert p.returncode == 130, "".join(err)[-2000:]
    assert stopped_s < 10.0, f"Ctrl-C took {stopped_s:.1f} s"
    assert err[-1].strip() == f"interrupted: {results} holds every finished task; --resume continues"
    assert psutil.wait_procs(procs, timeout=5)[1] == [], "a process of the sweep outlived it"
    rows = [json.loads(ln) for ln in _lines(results)]      # every line whole
    assert len({r["task_id"] for r in rows}) == len(rows)
    assert not (out / ".cruise-dash.lock").exists()
    assert peak < 1.5e9, f"driver RSS {peak / 1e6:.0f} MB"
