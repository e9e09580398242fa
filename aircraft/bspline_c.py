"""The tables' B-splines compiled for CasADi where a C compiler is present (`bspline_c.c`).

The NLPs spend most of their time in the tables' derivatives: `casadi.bspline` differentiates a
B-spline into other B-splines, evaluated point by point through CasADi's virtual machine (the
exact Hessian of F4PM's 120-interval transient NLP: about 10 ms, two thirds of it in the tables).
The C functions here evaluate the basis functions and their first and second derivatives once
per point and contract them with the coefficients in one call for a chunk of points, and keep
the chunks evaluated lately in a set-associative cache per thread (IPOPT asks at the same
iterate for the constraints, their Jacobian and the Hessian): the same piecewise polynomial
(values agree to rounding, derivatives to ~1e-12 relative); that Hessian about 2.7 ms,
everything one iterate evaluates 14.4 -> 4.2 ms, a transient solve 2 times faster
(`benchmarks/table_backends.py`).

A table group (`aircraft.splines.TableGroup`) is registered once per process (its knots and
coefficients copied into the library) and called as `evaluate` on a d x n MX matrix of
points (`table_id`, then `evaluate`), in chunks of 1 to 256 points (`_Library.chunk`; the last
padded with its last point).

Where the library cannot be had (no compiler, the compiler fails, or CRUISE_DASH_SPLINES=casadi),
`available()` is False, `backend()` says why, and the tables take the plain `casadi.bspline`
path: the same polynomials, slower (rounding differs, and that can send IPOPT to another of
F4N's nearby transient optima). The plan records `backend()` (planner.plan). The library is
built once per source, compiler and machine into CACHE_DIR (CRUISE_DASH_BUILD_DIR overrides).
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

import casadi as ca
import numpy as np

SOURCE = Path(__file__).with_name("bspline_c.c")
BACKEND_ENV = "CRUISE_DASH_SPLINES"           # "casadi": the plain path; anything else: compiled if possible
BUILD_DIR_ENV = "CRUISE_DASH_BUILD_DIR"
CACHE_DIR = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "cruise-dash"
CFLAGS = ("-O2", "-fPIC", "-shared")
COMPILE_TIMEOUT_S = 120.0
PREFERRED_CHUNK = 32


class _Library:
    """The loaded library: its ctypes handle (to register tables) and its CasADi externals."""

    def __init__(self, path: Path):
        self.path = str(path)
        self.lib = ctypes.CDLL(self.path)
        self.lib.cdbs_register.restype = ctypes.c_int
        self.lib.cdbs_register.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.POINTER(ctypes.c_longlong),
                                           *(ctypes.c_void_p,) * 4]
        self.sizes = tuple(int(self.lib.cdbs_size(i)) for i in range(int(self.lib.cdbs_n_sizes())))
        self.max_outputs = int(self.lib.cdbs_max_outputs())
        self.ids: dict[str, int] = {}
        self.externals: dict[tuple[int, int, int], ca.Function] = {}

    def register(self, key: str, knots, coeffs: np.ndarray, m: int) -> int | None:
        """The library's id of the table `key` (`content_key`; knots per dimension, coefficients
        in casadi.bspline's layout, `m` outputs), registered on first sight; None if the library
        refuses it."""
        if key in self.ids:
            return self.ids[key]
        d = len(knots)
        ks = [np.ascontiguousarray(k, float) for k in knots]
        c = np.ascontiguousarray(coeffs, float)
        nk = (ctypes.c_longlong * 3)(*[len(k) for k in ks], *[0] * (3 - d))
        ptrs = [k.ctypes.data for k in ks] + [None] * (3 - d)
        i = self.lib.cdbs_register(d, m, nk, *ptrs, c.ctypes.data)
        if i < 0:
            return None
        self.ids[key] = i
        return i

    def chunk(self, n: int) -> int:
        """The chunk size for n points: one chunk where a size fits n with at most 1/8 of padding,
        else chunks of PREFERRED_CHUNK (or the largest size below n). The derivatives' sparse
        matrices grow with the square of a chunk (the Jacobian of the Jacobian has (m n)(d n)
        rows), each chunk costs a call: on F4PM's transient NLPs these were the fastest."""
        fits = [s for s in self.sizes if n <= s <= n + n // 8]
        if fits:
            return fits[0]
        return min(PREFERRED_CHUNK, max(s for s in self.sizes if s <= max(n, 1)))

    def external(self, size: int, d: int, m: int) -> ca.Function:
        """The external function of d inputs and m outputs over `size` points (loaded on first use)."""
        if (size, d, m) not in self.externals:
            self.externals[(size, d, m)] = ca.external(f"cdbs_n{size}d{d}m{m}", self.path)
        return self.externals[(size, d, m)]


def content_key(knots, coeffs: np.ndarray) -> str:
    """A table's identity for the library: the hash of its knots and coefficients."""
    h = hashlib.sha256()
    for k in knots:
        h.update(np.ascontiguousarray(k, float).tobytes())
        h.update(b"|")
    h.update(np.ascontiguousarray(coeffs, float).tobytes())
    return h.hexdigest()


_lock = threading.Lock()
_state: dict = {}      # "library": _Library or None, "reason": why not


def _compiler() -> str | None:
    return os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")


def _library_name(cc: str) -> str:
    src = SOURCE.read_bytes()
    tag = hashlib.sha256(src + " ".join((cc, *CFLAGS, platform.machine(), platform.system())).encode())
    return f"libcdbs-{tag.hexdigest()[:16]}.so"


def _build_dirs() -> list[Path]:
    """Where the library may be built: CRUISE_DASH_BUILD_DIR alone if set, else CACHE_DIR and,
    where that cannot be written, a folder of this user's in the temporary directory."""
    if os.environ.get(BUILD_DIR_ENV):
        return [Path(os.environ[BUILD_DIR_ENV])]
    return [CACHE_DIR, Path(tempfile.gettempdir()) / f"cruise-dash-{os.getuid()}"]


def _build(cc: str, target: Path) -> None:
    """Compile the library to `target` unless it is there. Published by a hard link, never by a
    rename over it: a process that has loaded the file keeps the one it loaded."""
    if target.exists():
        return
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    os.close(fd)
    try:
        r = subprocess.run([cc, *CFLAGS, "-o", tmp, str(SOURCE)], capture_output=True, text=True,
                           timeout=COMPILE_TIMEOUT_S)
        if r.returncode != 0:
            first = (r.stderr.strip().splitlines() or [f"exit code {r.returncode}"])[0]
            raise OSError(f"{cc} failed: {first}")
        try:
            os.link(tmp, target)
        except FileExistsError:
            pass            # another process built the same library first
    finally:
        os.unlink(tmp)


def library() -> _Library | None:
    """The compiled library of this process (built and loaded on first call), or None (see
    `backend`)."""
    with _lock:
        if "library" not in _state:
            _state["library"], _state["reason"] = _load()
            if _state["library"] is None and not _state["reason"].startswith(BACKEND_ENV):
                # not asked for: say so, since the plain path can move F4N's optima
                print(f"cruise-dash: the tables take the plain casadi.bspline path: {_state['reason']}",
                      file=sys.stderr)
        return _state["library"]


def _load() -> tuple[_Library | None, str]:
    if os.environ.get(BACKEND_ENV, "").strip().lower() == "casadi":
        return None, f"{BACKEND_ENV}=casadi"
    cc = _compiler()
    if cc is None:
        return None, "no C compiler (cc, gcc or $CC) found"
    failures = []
    for folder in _build_dirs():
        try:
            path = folder / _library_name(cc)
            _build(cc, path)
            return _Library(path), ""
        except (OSError, subprocess.SubprocessError) as e:
            failures.append(str(e))
    return None, f"the compiled tables could not be built: {'; '.join(failures)}"


def available() -> bool:
    """True if the tables' symbolic calls go through the compiled library."""
    return library() is not None


def backend() -> str:
    """How the NLPs evaluate the tables, in one line (recorded in each plan)."""
    lib = library()
    if lib is not None:
        return f"compiled C ({Path(lib.path).name})"
    return f"casadi.bspline ({_state['reason']})"


def reset() -> None:
    """Forget the loaded state, so that the next call decides again (tests: both backends)."""
    with _lock:
        _state.clear()


def table_id(key: str, knots, coeffs: np.ndarray, m: int) -> int | None:
    """The library's id of a table (`content_key`, knots per dimension, coefficients in
    casadi.bspline's layout, m outputs), registered on first sight; None where the library is
    not available or refuses the table (the caller takes the plain path)."""
    lib = library()
    if lib is None or m > lib.max_outputs:
        return None
    with _lock:
        return lib.register(key, knots, coeffs, m)


def evaluate(tid: int, d: int, m: int, X: ca.MX) -> ca.MX:
    """The m outputs (m x n) of table `tid` (`table_id`, d inputs) at the points X (d x n MX)."""
    lib = library()
    n = X.shape[1]
    k = lib.chunk(n)
    with _lock:
        f = lib.external(k, d, m)
    chunks = -(-n // k)
    pad = chunks * k - n
    Xp = ca.horzcat(X, ca.repmat(X[:, -1], 1, pad)) if pad else X
    Y = f.map(chunks)(Xp, float(tid))
    return Y[:, :n] if pad else Y
