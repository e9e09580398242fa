"""Ctrl-C in the middle of a validation leaves nothing half-written under a final name."""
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
