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


def pytest_collection_modifyitems(config, items):
    """The consumers of each shared session fixture run on one xdist worker, so it is computed
    once; the quick validation's are slow (it alone takes 3-5 minutes of that worker)."""
    for item in items:
        names = getattr(item, "fixturenames", ())
        for shared in (f for f in SHARED_FIXTURES if f in names):
            item.add_marker(pytest.mark.xdist_group(shared))
        if "quick_validation" in names:
            item.add_marker(pytest.mark.slow)
