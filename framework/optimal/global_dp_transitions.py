"""Compiled backward stage of :mod:`emsbench.optimal.global_dp` with a mode change (numba): the options of a
transition kind at every grid SoC (its battery power inside the interval's current) and its boundary.

Each kernel performs per element exactly the floating-point operations of the numpy code it replaced (as
:mod:`emsbench.optimal.global_dp_kernels`), so results are bit-identical; the wear's stage cost, where priced,
is the judge's rule at each option's charge.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from emsbench.compiled import _jit, np_minimum
from emsbench.model.rules import charge_drawn_as, interval_charge_as
from emsbench.optimal.global_dp_kernels import _INF, admissible_at, invert, wear_g
from emsbench.optimal.value_kernels import cell_value, grid_cell


class TransitionBattery(NamedTuple):
    """The battery side of one transition kind (``powertrain.transition_battery``)."""

    extra_w: float  #: the engine start's power spread over the interval
    e_sync_j: float  #: the ERAD synchronisation's energy
    t_sync_s: float  #: its time (0: none)


class TransitionSearch(NamedTuple):
    """Where :func:`transition_values` looks: the modes, G0's arg-min and each mode's candidate segment."""

    cols: np.ndarray  #: the modes of the transition kind
    kstar: np.ndarray  #: (S, M) G0's first arg-min candidate (-1: none)
    seg_start: np.ndarray  #: (M,) each mode's candidates: mi[seg_start:seg_end]
    seg_end: np.ndarray
    kind_b: np.ndarray  #: (len(cols),) the transition's boundary SoC per column
    offsets: np.ndarray  #: the neighbours of G0's candidate to evaluate
    exhaustive: bool  #: every candidate everywhere


@_jit
def transition_boundary(cols, cb, cands, nxt, trans, batt, grid, out):
    """One transition kind's boundary SoC and value per mode of ``cols`` (into ``out`` = (kind_b, kind_vb) by
    column).

    The no-transition boundary candidate ``cb`` of the mode inverted with the transition's battery power
    (``trans``, a :class:`TransitionBattery`): ``s = invert(b_next, pb[cb])`` where ``cb >= 0``,
    ``admissible_at(s)`` and ``b_next`` finite, then ``fuel[cb] + vb_next``; +inf elsewhere.
    """
    _, pb, fuel, vcol = cands
    _, b_next, vb_next = nxt
    kind_b, kind_vb = out
    bat, e_ice_dt, dt = batt.model, batt.e_ice_dt, grid.dt_s
    for j in range(cols.size):
        col = cols[j]
        c = cb[col]
        ci = c if c >= 0 else 0
        b_end = b_next[vcol[ci]]
        s_b = invert(b_end, pb[ci], trans, bat, dt)
        ok = (c >= 0 and admissible_at(s_b, pb[ci], bat, e_ice_dt, grid) and math.isfinite(b_end))
        kind_b[j] = s_b if ok else _INF
        kind_vb[j] = fuel[ci] + vb_next[vcol[ci]] if ok else _INF
        if ok and batt.wear.weight_g_per_pct > 0.0:  # the charge from the boundary to the next one
            kind_vb[j] += wear_g((s_b - b_end) * bat.capacity_as, dt, batt.wear)


@_jit
def option_next_soc(n, p, at, trans, bat, grid, out):
    """Next SoC ``sn[k]`` (NaN: not an option), its grid position ``pos[k]`` and the charge drawn ``charge[k]``
    [A s] of candidates ``k < n`` with the transition ``trans`` (:class:`TransitionBattery`), into ``out`` = (sn,
    pos, charge): ``_with_transition``'s ``option`` before its look-up.

    ``p`` the candidates' battery power [W], ``at`` = (soc, u, r_d, r_c, lo_w, hi_w, hi_start_w) the battery
    quantities per candidate, ``bat`` the :class:`~emsbench.model.rules.BatteryModel`, ``grid`` the :class:`DpGrid`.
    ``soc - charge / q_as`` with the charge of :func:`interval_charge_as`, NaN unless the charge is finite, the
    power within the battery limits (engine-start room kept) and the next SoC in the window;
    ``pos = (sn - s0) / h``.  One loop per case of the synchronisation, without branches: vectorised.
    """
    soc, u, r_d, r_c, lo_w, hi_w, hi_start_w = at
    extra_w, e_sync_j, t_sync_s = trans
    q_as, coulombic_efficiency = bat.capacity_as, bat.coulombic_efficiency
    window = (grid.soc_min, grid.soc_max, grid.eps, grid.s0, grid.h)
    dt = grid.dt_s
    sn, pos, charge = out
    if t_sync_s > 0:  # one loop per case of the synchronisation, without branches: vectorised
        for k in range(n):
            q = interval_charge_as(p[k] + extra_w, e_sync_j, t_sync_s, dt, (u[k], r_d[k], r_c[k], lo_w[k], hi_w[k]),
                                   coulombic_efficiency)
            charge[k] = q
            sn[k], pos[k] = _option(q, soc[k], p[k], (lo_w[k], hi_start_w[k]), window, q_as)
    else:
        for k in range(n):
            q = charge_drawn_as(p[k] + extra_w, u[k], r_d[k], r_c[k], dt, coulombic_efficiency)
            charge[k] = q
            sn[k], pos[k] = _option(q, soc[k], p[k], (lo_w[k], hi_start_w[k]), window, q_as)


@_jit
def _option(q, soc, p, limits, window, q_as):
    """Next SoC (NaN: not an option) and its grid position of one candidate with charge ``q`` [A s]; ``limits`` =
    (lo_w, hi_start_w), ``window`` = (soc_min, soc_max, eps, s0, h)."""
    lo_w, hi_start_w = limits
    soc_min, soc_max, eps, s0, h = window
    s_nx = soc - np.true_divide(q, q_as)
    ok = math.isfinite(q) and p >= lo_w and p <= hi_start_w and s_nx >= soc_min - eps and s_nx <= soc_max + eps
    return (s_nx if ok else np.nan), np.true_divide(s_nx - s0, h)


@_jit
def transition_values(search, cands, nxt, trans, batt, grid):
    """G_kind[s, j] (S, len(cols)) of one transition kind: the best of G0's candidate and its neighbours.

    ``search``: the :class:`TransitionSearch` (``cols``, ``kstar``, the modes' candidate segments, ``kind_b``,
    ``offsets``, ``exhaustive``); ``cands``, ``nxt``, ``trans``, ``batt``, ``grid``: the :class:`Candidates`,
    :class:`NextValue`, :class:`TransitionBattery`, :class:`GridBattery` and :class:`DpGrid`.
    At every grid SoC of mode ``cols[j]``: the minimum of the options (:func:`option_next_soc`, then
    ``V(next SoC) + fuel``) at ``kstar[s, col]`` and at ``clip(kstar + d, first, last)`` of the mode for
    ``d`` in ``offsets`` (none where ``kstar`` is -1; a candidate already evaluated for the row is not
    evaluated again); where that is +inf, or everywhere if ``exhaustive``, on the rows at or above
    ``kind_b[j] - h`` (``kind_b``: the transition's boundary SoC of the column), the minimum over every
    candidate of the mode.  The options of one offset are evaluated for all rows at once (vectorised).
    """
    cols, kstar, seg_start, seg_end, kind_b, offsets, exhaustive = search
    _, pb, fuel, vcol = cands
    v_next, b_next, vb_next = nxt
    u, r_d, r_c, lo_w, hi_w, hi_start_w = batt.u, batt.r_d, batt.r_c, batt.lo_w, batt.hi_w, batt.hi_start_w
    bat = batt.model
    h, n_points, axis = grid.h, grid.n_points, (grid.s0, grid.h)
    soc_grid = grid.grid
    at_grid = (soc_grid, u, r_d, r_c, lo_w, hi_w, hi_start_w)
    n_s, n_off = soc_grid.size, offsets.size
    out = np.empty((n_s, cols.size))
    cand = np.empty((n_off + 1, n_s), dtype=np.int64)
    k_max = 1
    for col in cols:
        k_max = max(k_max, seg_end[col] - seg_start[col])
    p = np.empty(n_s)
    sn, pos, charge = np.empty(max(n_s, k_max)), np.empty(max(n_s, k_max)), np.empty(max(n_s, k_max))
    opt = (sn, pos, charge)
    wear, dt = batt.wear, grid.dt_s
    priced = wear.weight_g_per_pct > 0.0
    row = np.empty((8, k_max))  # the fallback's candidates: power and the row's battery quantities
    for j in range(cols.size):
        col = cols[j]
        first, last = seg_start[col], seg_end[col] - 1
        for o in range(n_off + 1):
            for s in range(n_s):
                ks = kstar[s, col]
                c = ks if (o == 0 or ks < 0) else min(max(ks + offsets[o - 1], first), last)
                for e in range(o):  # an earlier option of the row: the minimum has it
                    if cand[e, s] == c:
                        c = -1
                cand[o, s] = c
                p[s] = pb[c] if c >= 0 else 0.0
            option_next_soc(n_s, p, at_grid, trans, bat, grid, opt)
            for s in range(n_s):
                c = cand[o, s]
                v = _INF
                if c >= 0 and not math.isnan(sn[s]):
                    jj, f = grid_cell(pos[s], n_points)
                    vc = vcol[c]
                    v = cell_value(v_next[jj, vc], v_next[jj + 1, vc], f, jj, sn[s], (b_next[vc], vb_next[vc]), axis) \
                        + fuel[c]
                    if priced:
                        v += wear_g(charge[s], dt, wear)
                if o == 0:
                    out[s, j] = v
                elif c >= 0:
                    out[s, j] = np_minimum(out[s, j], v)
        # every candidate of the mode where none of those is feasible (or everywhere if exhaustive)
        _every_candidate((j, col, first, last, kind_b[j] - h, exhaustive), cands, nxt, trans, batt, grid,
                         (out, row, opt))
    return out


@_jit
def _every_candidate(where, cands, nxt, trans, batt, grid, work):
    """:func:`transition_values`'s fallback: on the rows at or above ``above`` whose value is +inf (every row if
    ``exhaustive``), the minimum over every candidate of the mode; ``where`` = (column index, mode, first and last
    candidate, above, exhaustive), ``work`` = (the values, the candidates' row buffer, the options' buffers)."""
    j, _, first, last, above, exhaustive = where
    out, row, opt = work
    sn, pos, charge = opt
    pb, fuel, vcol = cands.pb, cands.fuel, cands.vcol
    v_next, b_next, vb_next = nxt
    u, r_d, r_c, lo_w, hi_w, hi_start_w = batt.u, batt.r_d, batt.r_c, batt.lo_w, batt.hi_w, batt.hi_start_w
    soc_grid, n_points, axis, dt = grid.grid, grid.n_points, (grid.s0, grid.h), grid.dt_s
    wear = batt.wear
    priced = wear.weight_g_per_pct > 0.0
    at_row = (row[1], row[2], row[3], row[4], row[5], row[6], row[7])
    n_k = last - first + 1
    for s in range(soc_grid.size):
        g = out[s, j]
        if (exhaustive or not g < _INF) and n_k > 0 and soc_grid[s] >= above:
            for k in range(n_k):
                row[0, k] = pb[first + k]
                row[1, k] = soc_grid[s]
                row[2, k] = u[s]
                row[3, k] = r_d[s]
                row[4, k] = r_c[s]
                row[5, k] = lo_w[s]
                row[6, k] = hi_w[s]
                row[7, k] = hi_start_w[s]
            option_next_soc(n_k, row[0], at_row, trans, batt.model, grid, opt)
            for k in range(n_k):
                if not math.isnan(sn[k]):
                    jj, f = grid_cell(pos[k], n_points)
                    vc = vcol[first + k]
                    v = cell_value(v_next[jj, vc], v_next[jj + 1, vc], f, jj, sn[k], (b_next[vc], vb_next[vc]), axis) \
                        + fuel[first + k]
                    if priced:
                        v += wear_g(charge[k], dt, wear)
                    g = np_minimum(g, v)
            out[s, j] = g
