import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from aircraft.tables import TABLES_DIR  # noqa: E402


def stored_aircraft() -> list[str]:
    return [n for n in ("F4PM", "F4N") if (TABLES_DIR / f"{n}.npz").is_file()]


@pytest.fixture(scope="session", params=stored_aircraft())
def model(request):
    from aircraft.tables import load_model

    return load_model(request.param)
