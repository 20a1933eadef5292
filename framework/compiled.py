"""How emsbench compiles its kernels (numba), and the numpy operations the kernels share.

A kernel is a loop that numpy cannot vectorise without large temporary arrays or thousands of calls per
solve; it lives beside the code it serves (:mod:`emsbench.optimal.ddp_kernels`, ``split_kernels``,
``table_kernels``, ``forward_kernels``, ``global_dp_kernels``, :mod:`emsbench.model.powertrain_kernels`, the
rules of :mod:`emsbench.model.rules` and the look-ups of :mod:`emsbench.model.lookup`) and is declared
with :func:`_jit` (or :func:`_jit_inline` for a small rule compiled into its callers).  Each kernel
performs exactly the floating-point operations of the numpy expression it replaces, in the same order and
on the same operands (no fast-math, no fused multiply-add, float64 where numpy used float64), so its
results are bit-identical; the docstrings name the expression.  The primitives here (:func:`argmin_first`,
:func:`np_minimum`, :func:`np_maximum`, :func:`nan_to_num`) are numpy's own semantics, compiled: arg-min
follows numpy (the first minimum, or the first NaN if there is one).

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
    calls an inlined look-up with array arguments in every step (:mod:`emsbench.model.lookup`), where numba
    would otherwise count a reference to each of those arrays at every call (an atomic operation each,
    several times the look-up's cost).  Such a function must not create an array."""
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
