"""The map and curve look-ups, each written once, as compiled scalar functions (numba).

Every look-up of the package is one of these: the compiled kernels call them (numba inlines them), numpy
code calls them through the compiled loops at the bottom of this module (:func:`map_points`, behind
:meth:`emsbench.vehicle.maps.Map2D.__call__`), and plain-float code (:meth:`~emsbench.vehicle.maps.Map2D.at`,
:class:`emsbench.model.powertrain.ScalarBattery`) calls the compiled function itself.  Where numpy code
interpolates a 1-D curve it calls ``np.interp`` (:class:`~emsbench.vehicle.maps.Map1D`), whose algorithm
:func:`curve_at` performs, special cases included.

- :func:`clip_query`, :func:`axis_cell`: a query clipped to an axis and its grid cell;
- :func:`map_row`, :func:`map_at_row`, :func:`map_at`: the bilinear look-up of a
  :class:`~emsbench.vehicle.maps.Map2D` (``u = (x - x0) / (x1 - x0)``, ``a = z00 + u (z10 - z00)``,
  ``b = z01 + u (z11 - z01)``, ``a + w (b - a)``), split into its first-axis part (one per speed, shared
  by a row of torques) and the rest;
- :func:`curve_cell`, :func:`curve_cell_near`, :func:`curve_value`, :func:`curve_at`: ``np.interp`` of one
  float on a curve with its slopes precomputed (numpy's slope formula, :func:`curve_slopes`), numpy's
  special cases included (below, at or above the axis, NaN, a NaN from an infinite slope).

Each performs the floating-point operations of the numpy expression it names, in that order (float64, no
fast-math), so that every caller agrees bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

from emsbench.compiled import _jit, _jit_inline


@_jit_inline
def clip_query(v, lo, hi):
    """``np.clip`` of a scalar query to an axis's ends ``lo``, ``hi`` (NaN stays NaN; the query itself at a tie)."""
    if v < lo:
        return lo
    if v > hi:
        return hi
    return v


@_jit
def axis_cell(axis, v):
    """``clip(searchsorted(axis, v, side="right") - 1, 0, axis.size - 2)`` for a clipped query ``v`` (NaN: the
    last cell)."""
    n = axis.size
    if math.isnan(v):
        return n - 2
    lo = 0
    hi = n
    while lo < hi:
        mid = (lo + hi) // 2
        if axis[mid] <= v:
            lo = mid + 1
        else:
            hi = mid
    i = lo - 1
    if i < 0:
        return 0
    if i > n - 2:
        return n - 2
    return i


@_jit
def map_row(ax_x, xq):
    """First-axis cell ``i`` and fraction ``u = (x - x0) / (x1 - x0)`` of a bilinear query ``xq`` (clipped)."""
    x = clip_query(xq, ax_x[0], ax_x[ax_x.size - 1])
    i = axis_cell(ax_x, x)
    x0 = ax_x[i]
    return i, (x - x0) / (ax_x[i + 1] - x0)


@_jit
def map_at_row(ax_y, z, i, u, yq):
    """The bilinear look-up at ``yq`` (clipped) in the first-axis cell ``i`` at fraction ``u`` (:func:`map_row`):
    ``w = (y - y0) / (y1 - y0)``, ``a = z00 + u (z10 - z00)``, ``b = z01 + u (z11 - z01)``, ``a + w (b - a)``."""
    y = clip_query(yq, ax_y[0], ax_y[ax_y.size - 1])
    j = axis_cell(ax_y, y)
    y0 = ax_y[j]
    w = (y - y0) / (ax_y[j + 1] - y0)
    z00 = z[i, j]
    z01 = z[i, j + 1]
    a = z00 + u * (z[i + 1, j] - z00)
    b = z01 + u * (z[i + 1, j + 1] - z01)
    return a + w * (b - a)


@_jit
def map_at(ax_x, ax_y, z, xq, yq):
    """A :class:`~emsbench.vehicle.maps.Map2D` ``(ax_x, ax_y, z)`` at one point (both queries clipped):
    :func:`map_at_row` at :func:`map_row`."""
    i, u = map_row(ax_x, xq)
    return map_at_row(ax_y, z, i, u, yq)


@_jit_inline
def curve_cell(xs, n, x):
    """``bisect_right(xp, x) - 1`` on the first ``n`` points of ``xs``: the last point at or below ``x`` (-1:
    none)."""
    lo, hi = 0, n
    while lo < hi:
        mid = (lo + hi) // 2
        if x < xs[mid]:
            hi = mid
        else:
            lo = mid + 1
    return lo - 1


@_jit_inline
def curve_cell_near(xs, n, x, j):
    """:func:`curve_cell` found by walking from the cell ``j`` (0 <= j < n) of a nearby query (a SoC that moves
    little from one interval to the next): the same cell."""
    if xs[j] <= x:
        while j + 1 < n and xs[j + 1] <= x:
            j += 1
    else:
        while j >= 0 and xs[j] > x:
            j -= 1
    return j


@_jit_inline
def curve_value(xs, ys, slopes, n, j, x):
    """``np.interp(x, xs[:n], ys[:n])`` of a float ``x`` (not NaN) in its cell ``j`` (:func:`curve_cell`), with
    numpy's slopes ``slopes`` (:func:`curve_slopes`): ``ys[0]`` below the axis, ``ys[j]`` at a point or above,
    else ``slope (x - xp[j]) + fp[j]``, and where that is NaN numpy's other direction."""
    if j < 0:
        return ys[0]
    if j >= n - 1 or xs[j] == x:
        return ys[j]
    y = slopes[j] * (x - xs[j]) + ys[j]
    if math.isnan(y):  # NaN in one direction: try the other, as numpy does
        y = slopes[j] * (x - xs[j + 1]) + ys[j + 1]
        if math.isnan(y) and ys[j] == ys[j + 1]:
            y = ys[j]
    return y


@_jit_inline
def curve_at(xs, ys, slopes, n, x):
    """``np.interp(x, xs[:n], ys[:n])`` of one float, numpy's special cases included (NaN gives NaN)."""
    if math.isnan(x):
        return x
    return curve_value(xs, ys, slopes, n, curve_cell(xs, n, x), x)


def curve_slopes(xs, ys) -> np.ndarray:
    """numpy's slopes of ``np.interp`` on a curve: ``(fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])`` (n - 1,)."""
    xs, ys = np.asarray(xs, dtype=float), np.asarray(ys, dtype=float)
    with np.errstate(all="ignore"):
        return (ys[1:] - ys[:-1]) / (xs[1:] - xs[:-1])


# ---------------------------------------------------------------- the look-ups over arrays, for numpy code


@_jit
def map_points(ax_x, ax_y, z, xq, yq):
    """:func:`map_at` at flat queries ``xq``, ``yq`` (N,): the look-up of :meth:`Map2D.__call__
    <emsbench.vehicle.maps.Map2D.__call__>`."""
    n = xq.size
    out = np.empty(n)
    for q in range(n):
        out[q] = map_at(ax_x, ax_y, z, xq[q], yq[q])
    return out


@_jit
def map_rows(ax_x, ax_y, z, xq, yq):
    """A :class:`~emsbench.vehicle.maps.Map2D` at ``(xq[r], yq[r, c])``: ``xq`` (R,) one speed per row, ``yq``
    (R, C); the first axis's cell and fraction, the same for the whole row, found once per row."""
    n_rows, n_c = yq.shape
    out = np.empty((n_rows, n_c))
    for r in range(n_rows):
        i, u = map_row(ax_x, xq[r])
        for c in range(n_c):
            out[r, c] = map_at_row(ax_y, z, i, u, yq[r, c])
    return out
