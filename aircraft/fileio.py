"""The one place files are written and JSON is made strict.

It sits in `aircraft`, the bottom of the dependency chain (CLI -> sim_validation -> planner ->
aircraft), so that every layer writes through it. Every output is written under a temporary name
in its own folder and renamed when complete: a reader never sees half a file, and an interrupted
run leaves nothing behind.
"""
from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

FILE_MODE = 0o644  # mkstemp makes 0600; outputs are shared data


@contextmanager
def atomic_path(path: str | Path, suffix: str = ".tmp") -> Iterator[Path]:
    """A temporary path beside `path`; renamed onto `path` if the block ends normally,
    deleted if it raises (Ctrl-C included). The block writes the temporary file itself."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, FILE_MODE)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_atomic(path: str | Path, data: str | bytes) -> Path:
    """Write text or bytes to `path` atomically."""
    with atomic_path(path) as tmp:
        if isinstance(data, bytes):
            tmp.write_bytes(data)
        else:
            tmp.write_text(data)
    return Path(path)


def write_with(path: str | Path, writer: Callable[[Path], None], suffix: str = ".tmp") -> Path:
    """Atomic write through a library's own writer (`writer(tmp_path)`, e.g. savefig, savez)."""
    with atomic_path(path, suffix) as tmp:
        writer(tmp)
    return Path(path)


def strict_json(value):
    """JSON-ready copy: non-finite floats become null, numpy scalars and arrays plain Python,
    tuples lists. Anything else JSON cannot hold raises TypeError (no silent str())."""
    if isinstance(value, dict):
        return {str(k): strict_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [strict_json(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else None
    if value is None or isinstance(value, str):
        return value
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON-serialisable: {type(value).__name__}")


def finite_or_none(value, scale: float = 1.0) -> float | None:
    """float(value) * scale, or None where value is None or not finite (NaN means 'no value')."""
    if value is None:
        return None
    v = float(value)
    return v * scale if math.isfinite(v) else None


def json_text(doc, indent: int | None = 1) -> str:
    """Strict JSON text of `doc` (NaN never written), newline-terminated."""
    return json.dumps(strict_json(doc), indent=indent, allow_nan=False) + "\n"


def write_json_atomic(path: str | Path, doc) -> Path:
    """Strict JSON written atomically."""
    return write_atomic(path, json_text(doc))
