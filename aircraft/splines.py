"""Shape-preserving smooth tables, evaluated identically on numpy arrays and CasADi symbols.

A raw table (measured by JSBSim or published) is first read as its piecewise-multilinear
interpolant. The smooth model is the cubic tensor-product B-spline whose coefficients are that
interpolant sampled at the Greville abscissae of a fine knot vector (the raw breakpoints, cut finer) (Schoenberg's
variation-diminishing spline). Such a spline never leaves the convex hull of nearby data: a
monotone table stays monotone, a convex one convex, and nothing overshoots between breakpoints
(an interpolating cubic through coarse tables invents low-drag holes the optimiser dives into,
notes/numerics.md). It reproduces linear data exactly; near a kink it rounds the corner over
about two knot spacings, so the spacing sets the worst error against the raw table.

numpy side: scipy's B-spline evaluator (its C routine called directly, `_DirectEvaluator`).
CasADi side: `casadi.bspline` with the same knots and coefficients, wrapped in a Function and
mapped over vector arguments. Both evaluate the same piecewise polynomial, so they agree to
rounding.
"""
from __future__ import annotations

import math
import sys
from collections import OrderedDict
from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np
from scipy.interpolate import BSpline, NdBSpline, RegularGridInterpolator

try:    # the C routines behind BSpline.__call__ and NdBSpline.__call__ (scipy >= 1.15)
    from scipy.interpolate import _dierckx
except ImportError:
    _dierckx = None

from . import bspline_c

DEGREE = 3
# relative slack of the out-of-table check: a query off by rounding is inside, and is clipped
RANGE_TOLERANCE = 1e-9
# arrays up to this size are range-checked through Python floats (numpy's reductions cost ~5 us
# a call, more than the comparisons themselves)
SMALL_ARRAY = 16


class OutsideTableError(ValueError):
    """A query outside a table's box (its variable, value and range named); `variable` is the
    name of the input that left it."""

    def __init__(self, message: str, variable: str = ""):
        super().__init__(message)
        self.variable = variable


def _knots(grid: np.ndarray, spacing: float) -> np.ndarray:
    """The raw breakpoints, each interval cut into pieces no longer than `spacing`.

    Keeping the raw breakpoints as knots lets a dense raw grid (e.g. the bottom of the
    thrust-fraction range, where the idle fuel floor bends the curve) keep its resolution.
    """
    pieces = [grid[:1]]
    for a, b in zip(grid[:-1], grid[1:], strict=True):
        n = max(int(np.ceil((b - a) / spacing - 1e-9)), 1)
        pieces.append(np.linspace(a, b, n + 1)[1:])
    inner = np.concatenate(pieces)
    return np.concatenate([[grid[0]] * DEGREE, inner, [grid[-1]] * DEGREE])


def _greville(knots: np.ndarray) -> np.ndarray:
    n_basis = len(knots) - DEGREE - 1
    g = np.array([knots[i + 1:i + 1 + DEGREE].mean() for i in range(n_basis)])
    # the mean of the repeated end knots can round past them (3 x 0.93 / 3 > 0.93): keep it inside
    return np.clip(g, knots[0], knots[-1])


def is_symbolic(*args) -> bool:
    """True if any argument is a CasADi expression or matrix (the symbolic evaluation path)."""
    return any(isinstance(a, (ca.SX, ca.MX, ca.DM)) for a in args)


@dataclass(frozen=True)
class LinearInterpolant:
    """numpy.interp through (x, y) as a module-level callable: unlike a lambda it pickles, so the
    plans that hold one can be cached."""

    x: np.ndarray
    y: np.ndarray

    def __call__(self, e):
        """The interpolant at `e` (clamped to the end values outside x), in y's units."""
        return np.interp(e, self.x, self.y)


class _DirectEvaluator:
    """scipy's B-spline evaluation called directly: the C routine behind BSpline.__call__ and
    NdBSpline.__call__, with the arguments those wrappers derive from the spline on every call
    derived once. The same routine on the same numbers gives the same values, bit for bit; the
    planner's numpy side makes tens of thousands of table calls a plan, many of a few points,
    where the wrappers' preparation cost more than the evaluation. `of` checks it against the
    public call first. Plain data (it pickles with its table)."""

    def __init__(self, spline: BSpline | NdBSpline):
        self._nd = isinstance(spline, NdBSpline)
        if self._nd:
            c1 = spline._c.reshape(spline._c.shape[:spline._t.shape[0]] + (-1,))
            strides = np.asarray([s // c1.dtype.itemsize for s in c1.strides], dtype=np.int64)
            self._args = (spline._t, spline._len_t, spline._k, np.zeros(spline._t.shape[0], dtype=np.int64), False,
                          c1.ravel(), c1.shape[-1], strides, spline._indices_k1d)
        else:
            self._args = (spline._t, spline._c.reshape(spline._c.shape[0], -1), spline.k)

    def __call__(self, xi: np.ndarray) -> np.ndarray:
        """Values (n,) at the points xi (n, d), C-contiguous float64."""
        if self._nd:
            return _dierckx.evaluate_ndbspline(xi, *self._args)[:, 0]
        t, c, k = self._args
        return _dierckx.evaluate_spline(t, c, k, xi[:, 0], 0, False)[:, 0]

    @classmethod
    def of(cls, spline: BSpline | NdBSpline, name: str, probe: np.ndarray) -> _DirectEvaluator | None:
        """The direct evaluator of `spline` if it gives the public call's values bit for bit at
        `probe` (n, d); else None, said once on stderr (another scipy: the public call stays, slower)."""
        try:
            direct = cls(spline)
            got = direct(probe)
        except (AttributeError, TypeError, ValueError) as e:    # scipy's private signature moved
            got, why = None, f"{type(e).__name__}: {e}"
        else:
            why = "values differ from the public call"
        want = spline(probe) if probe.shape[1] > 1 else spline(probe[:, 0])
        if got is not None and np.array_equal(got, want):
            return direct
        if not _DirectEvaluator._warned:
            _DirectEvaluator._warned = True
            print(f"aircraft.splines: scipy's B-spline routine is not called directly ({name}: {why}); "
                  "tables are evaluated through scipy's public splines (the same values, slower)", file=sys.stderr)
        return None

    _warned = False


@dataclass(frozen=True)
class SmoothTable:
    """A smooth function of `len(names)` variables over a box.

    `names` and `units` label the inputs so that out-of-range errors say what is wrong.
    """

    name: str
    names: tuple[str, ...]
    units: tuple[str, ...]
    lows: tuple[float, ...]
    highs: tuple[float, ...]
    knots: tuple[np.ndarray, ...]
    coeffs: np.ndarray  # shape (n_basis_0, n_basis_1, ...)

    @classmethod
    def from_grid(cls, name: str, names, units, grids, values, spacings) -> "SmoothTable":
        """Fit to a raw table on a rectilinear grid; `spacings` are the fine knot spacings."""
        grids = [np.asarray(g, float) for g in grids]
        values = np.asarray(values, float)
        if values.shape != tuple(len(g) for g in grids):
            raise ValueError(f"{name}: table shape {values.shape} does not match grids")
        if not np.all(np.isfinite(values)):
            raise ValueError(f"{name}: table holds non-finite values")
        knots = tuple(_knots(g, s) for g, s in zip(grids, spacings, strict=True))
        if len(grids) == 1:
            coeffs = np.interp(_greville(knots[0]), grids[0], values)
        else:
            lin = RegularGridInterpolator(grids, values, method="linear")
            mesh = np.meshgrid(*[_greville(k) for k in knots], indexing="ij")
            pts = np.stack([m.ravel() for m in mesh], axis=-1)
            coeffs = lin(pts).reshape(mesh[0].shape)
        return cls(name, tuple(names), tuple(units), tuple(float(g[0]) for g in grids),
                   tuple(float(g[-1]) for g in grids), knots, coeffs)

    # -- evaluation -------------------------------------------------------------------------
    @cached_property
    def _np(self):
        if len(self.knots) == 1:
            return BSpline(self.knots[0], self.coeffs, DEGREE, extrapolate=False)
        return NdBSpline(self.knots, self.coeffs, DEGREE, extrapolate=False)

    @cached_property
    def _evaluate(self):
        """points (n, d) -> values (n,): scipy's routine called directly where it is the one
        `_DirectEvaluator` knows, else through the public spline."""
        direct = _DirectEvaluator.of(self._np, self.name, self._probe_points())
        return direct if direct is not None else self._public

    def _public(self, xi: np.ndarray) -> np.ndarray:
        """points (n, d) -> values (n,) through scipy's public spline."""
        return self._np(xi[:, 0]) if len(self.knots) == 1 else self._np(xi)

    def _probe_points(self) -> np.ndarray:
        """Points (n, d) across the box, its corners included: where the direct evaluation is
        checked against the public one."""
        grids = [np.linspace(lo, hi, 7) for lo, hi in zip(self.lows, self.highs, strict=True)]
        mesh = np.meshgrid(*grids, indexing="ij")
        return np.ascontiguousarray(np.stack([m.ravel() for m in mesh], axis=-1))

    @cached_property
    def function(self) -> ca.Function:
        """The CasADi B-spline of one point (a column of the inputs)."""
        return _bspline_function(self.name, self.knots, [self.coeffs])

    def check(self, *args) -> None:
        """Raise ValueError naming the variable, its value and the valid range."""
        for a, n, u, lo, hi in zip(args, self.names, self.units, self.lows, self.highs, strict=True):
            a = np.asarray(a, float)
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{self.name}: {n} is not finite")
            bad = (a < lo - RANGE_TOLERANCE * max(1.0, abs(lo))) | (a > hi + RANGE_TOLERANCE * max(1.0, abs(hi)))
            if np.any(bad):
                self._outside(n, u, lo, hi, a[bad].flat[0])

    def _outside(self, name: str, unit: str, lo: float, hi: float, value: float):
        raise OutsideTableError(f"{self.name}: {name} = {value:.6g} {unit} is outside the table, "
                                f"valid range {lo:.6g} to {hi:.6g} {unit}", variable=name)

    def _scalar(self, args) -> float:
        """One point given as Python floats: the same check, clip and evaluation as the array
        path (so the same number), with plain comparisons instead of numpy's per-call overhead,
        which dominates a one-point call (the flight loops make these)."""
        xs = []
        for a, n, u, lo, hi in zip(args, self.names, self.units, self.lows, self.highs, strict=True):
            if not math.isfinite(a):
                raise ValueError(f"{self.name}: {n} is not finite")
            if a < lo - RANGE_TOLERANCE * max(1.0, abs(lo)) or a > hi + RANGE_TOLERANCE * max(1.0, abs(hi)):
                self._outside(n, u, lo, hi, a)
            xs.append(lo if a < lo else (hi if a > hi else float(a)))
        return float(self._evaluate(np.array([xs]))[0])

    @staticmethod
    def _inside(x: np.ndarray, lo: float, hi: float) -> np.ndarray | None:
        """x clipped to [lo, hi] if it lies within the box's tolerance (rounding-level excursions
        are clipped so that the closed right end evaluates), else None (also for NaN). One min and
        max instead of `check`'s masks: the planner calls these on small arrays thousands of times."""
        if x.size == 0:
            return x
        if x.size <= SMALL_ARRAY:
            v = x.tolist()
            mn, mx, total = min(v), max(v), sum(v)
            if total != total:      # a NaN (Python's min and max may step over one)
                return None
        else:
            mn, mx = float(x.min()), float(x.max())   # Python floats: numpy scalar comparisons cost ~1 us each
        if not (mn >= lo - RANGE_TOLERANCE * max(1.0, abs(lo)) and mx <= hi + RANGE_TOLERANCE * max(1.0, abs(hi))):
            return None
        return np.clip(x, lo, hi) if (mn < lo or mx > hi) else x

    def __call__(self, *args):
        """Evaluate at numpy arrays (broadcast; checked against the box) or CasADi MX (mapped)."""
        if len(args) != len(self.knots):
            raise TypeError(f"{self.name} takes {len(self.knots)} arguments")
        if all(isinstance(a, (float, int)) and not isinstance(a, bool) for a in args):
            return self._scalar(args)
        if is_symbolic(*args):
            return self._call_casadi(*args)
        b = [np.asarray(a, float) for a in args]
        if any(x.shape != b[0].shape for x in b[1:]):
            b = np.broadcast_arrays(*b)
        shape = b[0].shape
        cols = [self._inside(x.ravel(), lo, hi) for x, lo, hi in zip(b, self.lows, self.highs, strict=True)]
        if any(c is None for c in cols):
            self.check(*args)     # raises, naming the variable and the range
        xi = np.empty((cols[0].size, len(cols)))
        for j, c in enumerate(cols):
            xi[:, j] = c
        y = self._evaluate(xi).reshape(shape)
        return y if shape else float(y)

    def _call_casadi(self, *args):
        y = call_mapped(self.function, args, self.name)
        n, target = _points(args)
        return y if n == 1 else ca.reshape(y, *target)


def _casadi_layout(coeffs: list[np.ndarray]) -> np.ndarray:
    """The coefficient arrays of k outputs as one vector in casadi.bspline's layout: the output
    index runs fastest, then the basis indices in Fortran order (`bspline_c` reads the same)."""
    return np.stack([a.ravel(order="F") for a in coeffs], axis=0).ravel(order="F")


def _bspline_function(name: str, knots, coeffs: list[np.ndarray]) -> ca.Function:
    """One CasADi B-spline Function of a point (a column of the inputs) with one output per
    coefficient array (all on `knots`): outputs share the basis, so k tables cost about one."""
    d = len(knots)
    x = ca.MX.sym("x", d)
    y = ca.bspline(x, ca.DM(_casadi_layout(coeffs)), [list(k) for k in knots], [DEGREE] * d, len(coeffs), {})
    return ca.Function(name, [x], [y])


def _points(args) -> tuple[int, tuple[int, int]]:
    """(n, the shape of an argument with n elements): the points a symbolic call maps over."""
    shapes = [a.shape if hasattr(a, "shape") else (1, 1) for a in args]
    n = max(int(np.prod(s)) for s in shapes)
    return n, next(s for s in shapes if int(np.prod(s)) == n)


def _no_sx(args, name: str) -> None:
    if any(isinstance(a, ca.SX) for a in args):
        # casadi's BSpline node has no SX evaluation; the planner's problems are MX (Opti).
        raise TypeError(f"{name}: symbolic evaluation needs casadi.MX, not SX")


def _point_rows(args, n: int):
    """The arguments broadcast to n points: a (d, n) matrix, a column per point."""
    rows = []
    for a in args:
        if int(np.prod(a.shape if hasattr(a, "shape") else (1, 1))) == 1:
            rows.append(ca.repmat(a, 1, n) if hasattr(a, "shape") else ca.DM.ones(1, n) * a)
        else:
            rows.append(ca.reshape(a, 1, n))
    return ca.vertcat(*rows)


def call_mapped(function: ca.Function, args, name: str):
    """`function` (inputs: one column, outputs: m rows) at MX arguments broadcast to n points,
    mapped: an (m, n) block (a column at one point)."""
    _no_sx(args, name)
    n, _ = _points(args)
    if n == 1:
        return function(ca.vertcat(*args))
    return function.map(n)(_point_rows(args, n))


def _node_key(a):
    """A key equal for arguments that hold the same values in the same order: an MX vector seen
    through reshapes and transposes (which keep a vector's order) is keyed by its base node, a
    number by its value; anything else is None (not memoised)."""
    if isinstance(a, (int, float)) and not isinstance(a, bool):
        return ("number", float(a))
    if not isinstance(a, ca.MX) or not a.is_vector():
        return None
    base = a
    while base.op() in (ca.OP_RESHAPE, ca.OP_TRANSPOSE) and base.dep(0).is_vector():
        base = base.dep(0)
    return ("mx", hash(base), a.numel())


MEMO_SIZE = 64   # symbolic calls remembered per group: an NLP build repeats only its own


@dataclass(frozen=True)
class TableGroup:
    """Tables on the same knots, evaluated symbolically as ONE multi-output B-spline, once per
    argument.

    The model's methods each read the atmosphere and the polar again (the dynamic pressure, the
    apparent weight and the forces all read a(h)), and CasADi evaluates and differentiates every
    copy of a call. So a member's symbolic call is its row of the group's call, and a call at
    the arguments of a recent one (the same MX nodes) reuses it: the NLP evaluates each shared
    basis once per argument, not once per table and use (`ca.cse` finds the same, but costs
    seconds per NLP build). The polynomial is each table's own: values agree to rounding."""

    tables: tuple[SmoothTable, ...]

    @cached_property
    def function(self) -> ca.Function:
        """The group's B-spline: one output row per member, in `tables` order (a table alone:
        its own)."""
        if len(self.tables) == 1:
            return self.tables[0].function
        return _bspline_function(self.name, self.tables[0].knots, [t.coeffs for t in self.tables])

    @cached_property
    def _memo(self) -> OrderedDict:
        return OrderedDict()

    @property
    def name(self) -> str:
        """The members' names joined (the CasADi function's name)."""
        return "_".join(t.name for t in self.tables)

    @cached_property
    def coefficients(self) -> np.ndarray:
        """The members' coefficients as one vector in casadi.bspline's layout."""
        return _casadi_layout([t.coeffs for t in self.tables])

    @cached_property
    def _content_key(self) -> str:
        return bspline_c.content_key(self.tables[0].knots, self.coefficients)

    def compiled_id(self) -> int | None:
        """The group's id in the compiled library (registered on first call), or None where it
        takes the plain path."""
        return bspline_c.table_id(self._content_key, self.tables[0].knots, self.coefficients, len(self.tables))

    def _symbolic(self, args):
        """The group at MX arguments: through the compiled library (`aircraft.bspline_c`) where it
        is available, else casadi.bspline mapped over the points."""
        tid = self.compiled_id()
        if tid is None:
            return call_mapped(self.function, args, self.name)
        _no_sx(args, self.name)
        n, _ = _points(args)
        return bspline_c.evaluate(tid, len(self.tables[0].knots), len(self.tables), _point_rows(args, n))

    def _evaluated(self, args):
        keys = tuple(_node_key(a) for a in args)
        if any(k is None for k in keys):
            return self._symbolic(args)
        hit = self._memo.get(keys)
        if hit is not None:
            self._memo.move_to_end(keys)
            return hit[0]
        y = self._symbolic(args)
        self._memo[keys] = (y, args)   # the arguments stay alive: the keys hold their node addresses
        if len(self._memo) > MEMO_SIZE:
            self._memo.popitem(last=False)
        return y

    def call(self, table: SmoothTable, *args):
        """Member `table` at MX arguments, shaped as SmoothTable's symbolic call."""
        k = next(i for i, t in enumerate(self.tables) if t is table)
        y = self._evaluated(args)
        n, target = _points(args)
        return y[k] if n == 1 else ca.reshape(y[k, :], *target)

    def __getstate__(self):
        return {"tables": self.tables}   # the CasADi function, memo and layout are rebuilt, not stored


def table_groups(tables: dict[str, SmoothTable]) -> dict[str, TableGroup]:
    """Each table's group (by the dict's keys): the tables with the same input box and knots."""
    groups: list[list[str]] = []
    for key, t in tables.items():
        for g in groups:
            h = tables[g[0]]
            if (h.lows, h.highs) == (t.lows, t.highs) and len(h.knots) == len(t.knots) and all(
                    np.array_equal(a, b) for a, b in zip(h.knots, t.knots, strict=True)):
                g.append(key)
                break
        else:
            groups.append([key])
    out: dict[str, TableGroup] = {}
    for g in groups:
        grp = TableGroup(tuple(tables[k] for k in g))
        out.update(dict.fromkeys(g, grp))
    return out
