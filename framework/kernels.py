"""Compiled kernels of the optimisers' loops and of the map look-ups (numba).

The DDP recursion over intervals (thesis eq. 5.5) and the minimisation of the
Hamiltonian over the split candidates (eq. 5.16) are loops whose numpy
form materialises large temporary arrays or calls numpy thousands of times
per solve.  Each kernel
here performs exactly the floating-point operations of the numpy expression
it replaces, in the same order and on the same operands (no fast-math, no
fused multiply-add, float64 where numpy used float64), so its results are
bit-identical; the docstrings name the expression.

Arg-min follows numpy: the first minimum, or the first NaN if there is one.

The kernels are compiled on first use and cached on disk next to this module
(``__pycache__``) or, where that is not writable, in numba's user-wide cache
(``NUMBA_CACHE_DIR`` sets another folder); without any writable cache folder
they are compiled in every process.  numba itself is imported only when the
first kernel is called (:func:`_jit`), so commands that solve nothing
(``list``, ``validate``, ``--help``) do not pay its import.
"""

from __future__ import annotations

import functools
import math
import sys

import numpy as np

_INF = np.inf


def _njit(func):
    """``numba.njit`` with an on-disk cache where one can be written (the same machine code either way);
    a function marked by :func:`_jit_inline` is inlined into its callers (numba's ``inline="always"``)."""
    import numba

    inline = "always" if getattr(func, "_emsbench_inline", False) else "never"
    extra = {"_nrt": False} if getattr(func, "_emsbench_noalloc", False) else {}
    try:
        return numba.njit(cache=True, nogil=True, inline=inline, **extra)(func)
    except RuntimeError:  # no writable cache location: compile in each process
        return numba.njit(cache=False, nogil=True, inline=inline, **extra)(func)


class _Kernel:
    """A kernel whose numba dispatcher is made when the first kernel is called.

    Kernels call each other by their module-global names, and numba resolves
    those names to dispatchers when it compiles, so on the first call every
    waiting kernel gets its dispatcher at once and each defining module's
    globals are rebound from the placeholders to the dispatchers, and so are
    the names of the package's modules that imported a kernel (:func:`_load_all`).
    Other modules that imported a kernel by name keep this placeholder, which
    forwards the call.
    """

    def __init__(self, func) -> None:
        self.py_func = func
        self.dispatcher = None
        functools.update_wrapper(self, func)

    def __call__(self, *args):
        if self.dispatcher is None:
            _load_all()
        return self.dispatcher(*args)

    def __repr__(self) -> str:
        state = "not loaded" if self.dispatcher is None else "loaded"
        return f"<kernel {self.__module__}.{self.__qualname__} ({state})>"


_WAITING: list[_Kernel] = []
_LOADED = False


def _rebind(namespace: dict) -> None:
    for name, value in list(namespace.items()):
        if isinstance(value, _Kernel) and value.dispatcher is not None:
            namespace[name] = value.dispatcher


def _load_all() -> None:
    """Import numba, give every waiting kernel its dispatcher and rebind the defining modules' names."""
    global _LOADED
    for k in _WAITING:
        k.dispatcher = _njit(k.py_func)
    # the defining modules, and the package's modules that imported a kernel by name (a call from Python
    # then goes to the dispatcher without the placeholder's forwarding)
    spaces = {id(k.py_func.__globals__): k.py_func.__globals__ for k in _WAITING}
    for name, module in list(sys.modules.items()):
        if name.partition(".")[0] == "emsbench" and module is not None:
            spaces[id(vars(module))] = vars(module)
    for namespace in spaces.values():
        _rebind(namespace)
    _WAITING.clear()
    _LOADED = True


def _jit_inline(func):
    """:func:`_jit`, and inlined into the kernels that call it: for the small physics rules that inner
    loops call once per candidate (a call of a compiled function is not inlined otherwise, and its
    calling convention costs more than the rule)."""
    func._emsbench_inline = True
    return _jit(func)


def _jit_noalloc(func):
    """:func:`_jit` without numba's reference counting (``_nrt=False``): for a loop that allocates nothing and
    calls an inlined look-up with array arguments in every step (:mod:`emsbench.lookup`), where numba would
    otherwise count a reference to each of those arrays at every call (an atomic operation each, several
    times the look-up's cost).  Such a function must not create an array."""
    func._emsbench_noalloc = True
    return _jit(func)


def _jit(func):
    """Declare ``func`` a kernel: compiled with numba on first use (``numba.njit``, cached, no GIL)."""
    if _LOADED:  # a module defining kernels imported after the first call
        _rebind(func.__globals__)
        return _njit(func)
    kernel = _Kernel(func)
    _WAITING.append(kernel)
    return kernel


@_jit
def argmin_first(x):
    """``int(np.argmin(x))`` of a 1-D array."""
    best = 0
    best_v = x[0]
    if math.isnan(best_v):
        return 0
    for k in range(1, x.size):
        t = x[k]
        if math.isnan(t):
            return k
        if t < best_v:
            best = k
            best_v = t
    return best


@_jit
def ddp_solve(h_w, dt_s, fuel_j, batt_j, lam, initial_mode):
    """Backward recursion of the mode DDP (eq. 5.5) and its read-out; ``fuel_j``, ``batt_j`` (N, M, M).

    Same as, with ``stage = h_w * dt_s`` and ``cost = batt_j * lam + fuel_j``::

        v = stage[n - 1]
        for i in range(n - 2, -1, -1):
            tot = cost[i + 1] + v
            a = tot.argmin(axis=1)
            v = stage[i] + tot[rows, a]

    then ``first = cost[0][initial_mode] + value[0]``, ``modes[0] = first.argmin()`` and
    ``modes[i + 1] = nxt[i, modes[i]]``.  Returns (modes (N,), cost-to-go (N, M), first (M,)).
    """
    n, m = h_w.shape
    nxt = np.empty((n, m), dtype=np.int64)
    value = np.empty((n, m))
    v = np.empty(m)
    for b in range(m):
        v[b] = h_w[n - 1, b] * dt_s
        value[n - 1, b] = v[b]
        nxt[n - 1, b] = -1
    v_new = np.empty(m)
    for i in range(n - 2, -1, -1):
        for a in range(m):
            best = 0
            best_v = batt_j[i + 1, a, 0] * lam + fuel_j[i + 1, a, 0] + v[0]
            if not math.isnan(best_v):
                for b in range(1, m):
                    t = batt_j[i + 1, a, b] * lam + fuel_j[i + 1, a, b] + v[b]
                    if math.isnan(t):  # NaN: numpy's arg-min stops at the first one
                        best = b
                        best_v = t
                        break
                    if t < best_v:
                        best = b
                        best_v = t
            nxt[i, a] = best
            v_new[a] = h_w[i, a] * dt_s + best_v
        for a in range(m):
            v[a] = v_new[a]
            value[i, a] = v[a]
    first = np.empty(m)
    for b in range(m):
        first[b] = batt_j[0, initial_mode, b] * lam + fuel_j[0, initial_mode, b] + value[0, b]
    modes = np.empty(n, dtype=np.int64)
    modes[0] = argmin_first(first)
    for i in range(n - 1):
        modes[i + 1] = nxt[i, modes[i]]
    return modes, value, first


@_jit
def hamiltonian_min(p_fuel_w, p_ech_w, admissible, use_admissible, lam):
    """Minimised Hamiltonian over the candidates (eq. 5.16), ties to the lowest index.

    Same as ``h = p_ech_w * lam; h += p_fuel_w; h[~admissible] = inf`` (the
    last only with ``use_admissible``), then ``best = h.argmin(axis=2)`` and
    ``h_w = h[best]``; arrays (N, M, K).  Returns (h_w (N, M), best (N, M)).
    """
    n, m, k = p_fuel_w.shape
    h_w = np.empty((n, m))
    best = np.empty((n, m), dtype=np.int64)
    for i in range(n):
        for j in range(m):
            b = 0
            bv = np.inf
            for c in range(k):
                t = p_ech_w[i, j, c] * lam + p_fuel_w[i, j, c]
                if use_admissible and not admissible[i, j, c]:
                    t = np.inf
                if math.isnan(t):
                    b = c
                    bv = t
                    break
                if c == 0 or t < bv:
                    b = c
                    bv = t
            h_w[i, j] = bv
            best[i, j] = b
    return h_w, best


@_jit
def shift_sequence(gears, standing, last):
    """``Problem.shift_sequence``'s walk over the intervals' gears (N,) from the last engaged gear ``last``.

    A stop (``standing``) right after an interval outside a gear resets the
    last engaged gear; an interval in gear counts a shift from the last
    engaged gear and the gears stepped down.  Returns (downshift gears,
    gear shift), (N,) each.
    """
    n = gears.size
    down = np.zeros(n, dtype=np.int64)
    shift = np.zeros(n, dtype=np.bool_)
    prev_gear = last
    for k in range(n):
        g = gears[k]
        if prev_gear == 0 and standing[k]:
            last = 0
        if g > 0:
            if last > 0:
                down[k] = max(last - g, 0)
                shift[k] = last != g
            last = g
        prev_gear = g
    return down, shift


@_jit
def compress_admissible(p_fuel_w, p_ech_w, admissible):
    """The admissible candidates of (N, M, K) arrays, cell by cell in C order (``split.AdmissibleCandidates``).

    Same as ``p_fuel_w[admissible]``, ``p_ech_w[admissible]``,
    ``np.nonzero(admissible)[2]`` and the cells' offsets ``concatenate(([0],
    cumsum(admissible.reshape(-1, K).sum(axis=1))))``, in two passes (count,
    then copy) instead of four full-array operations.  Returns (fuel, ech,
    candidate index, offsets (N M + 1,)).
    """
    n, m, k = admissible.shape
    start = np.empty(n * m + 1, dtype=np.int64)
    start[0] = 0
    total = 0
    for i in range(n):
        for j in range(m):
            for c in range(k):
                if admissible[i, j, c]:
                    total += 1
            start[i * m + j + 1] = total
    fuel = np.empty(total)
    ech = np.empty(total)
    k_idx = np.empty(total, dtype=np.int64)
    at = 0
    for i in range(n):
        for j in range(m):
            for c in range(k):
                if admissible[i, j, c]:
                    fuel[at] = p_fuel_w[i, j, c]
                    ech[at] = p_ech_w[i, j, c]
                    k_idx[at] = c
                    at += 1
    return fuel, ech, k_idx, start


@_jit
def grid_cell(pos, n_points):
    """The grid cell ``j`` and the fraction ``f`` of a query at grid position ``pos = (x - s0) / h`` in
    :func:`value_interp`: ``pos`` 0 where not >= 0, ``j = min(int(pos), n - 2)``,
    ``f = pos - j``."""
    if not pos >= 0.0:
        pos = 0.0
    j = int(pos)
    if j > n_points - 2:  # noqa: PLR1730 (value_interp's order)
        j = n_points - 2
    return j, pos - j


@_jit
def cell_value(lo, hi, f, j, xq, boundary, axis):
    """The rest of :func:`value_interp` from the cell's values ``lo``, ``hi`` and the column's
    ``boundary`` = (``bc``, ``vbc``) on the grid ``axis`` = (``s0``, ``h``): ``(hi - lo) f + lo``, and where that
    is not below +inf the boundary rule (from the grid point, from the boundary point, or +inf).  Scalar
    arguments only: a call costs nothing."""
    bc, vbc = boundary
    s0, h = axis
    o = hi - lo
    o *= f
    o += lo
    if o < _INF:
        return o
    s_lo = s0 + j * h
    d = s_lo + h - bc
    if d < 1e-300:  # noqa: PLR1730 (np.maximum keeps a NaN; max() would not)
        d = 1e-300
    g = (xq - bc) / d
    from_b = vbc + g * (hi - vbc) if g > 0.0 else vbc
    if math.isfinite(lo) and f <= 0.0:
        res = lo
    elif not math.isfinite(lo) and s_lo < bc and xq >= bc - 1e-12:
        res = from_b
    else:
        res = _INF
    return res if res < _INF else _INF  # noqa: FURB136 (NaN -> +inf)


@_jit
def value_interp(values, b, vb, x, cols, s0, h, n_points):
    """Cost-to-go look-up of :class:`emsbench.optimal.global_dp.ValueFunction` at flat queries.

    Same operations as its numpy form: ``pos = (x - s0) / h`` (0 where not >= 0),
    ``j = min(int(pos), n - 2)``, ``f = pos - j`` (:func:`grid_cell`), ``(hi - lo) f + lo`` on the grid, and
    where that is not below +inf the boundary rule (from the grid point, from the boundary point, or +inf;
    :func:`cell_value`, which global_dp's backward stage uses too).
    """
    n = x.size
    out = np.empty(n)
    for q in range(n):
        xq = x[q]
        c = cols[q]
        j, f = grid_cell((xq - s0) / h, n_points)
        out[q] = cell_value(values[j, c], values[j + 1, c], f, j, xq, (b[c], vb[c]), (s0, h))
    return out


_FLOAT_MAX = float(np.finfo(np.float64).max)


@_jit
def np_minimum(a, b):
    """``np.minimum`` of two floats: a NaN wins; of equal values the second, as numpy (0.0 and -0.0)."""
    if math.isnan(a):
        return a
    if math.isnan(b):
        return b
    return a if a < b else b  # noqa: FURB136 (numpy's tie rule: min() would keep the first)


@_jit
def np_maximum(a, b):
    """``np.maximum`` of two floats: a NaN wins; of equal values the second, as numpy (0.0 and -0.0)."""
    if math.isnan(a):
        return a
    if math.isnan(b):
        return b
    return a if a > b else b  # noqa: FURB136 (numpy's tie rule: max() would keep the first)


@_jit
def _nan_to_num_flat(x, nan, posinf, neginf):
    out = np.empty(x.size)
    for k in range(x.size):
        v = x[k]
        if math.isnan(v):
            v = nan
        elif v == np.inf:
            v = posinf
        elif v == -np.inf:
            v = neginf
        out[k] = v
    return out


def nan_to_num(x, nan: float = 0.0, posinf: float | None = None, neginf: float | None = None):
    """``np.nan_to_num`` of a float array or scalar (a copy), in one pass instead of numpy's several."""
    a = np.asarray(x, dtype=float)
    out = _nan_to_num_flat(a.ravel(), float(nan), _FLOAT_MAX if posinf is None else float(posinf),
                           -_FLOAT_MAX if neginf is None else float(neginf)).reshape(a.shape)
    return out if a.ndim else out[()]
