"""The cost-to-go on global_dp's SoC grid, compiled: the grid cell of a SoC, the value in a cell (linear, or
the boundary line where the grid's lowest feasible point moves), and the interpolation of the read-out
(:class:`emsbench.optimal.global_dp.ValueFunction`).
"""

from __future__ import annotations

import math

import numpy as np

from emsbench.compiled import _INF, _jit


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
