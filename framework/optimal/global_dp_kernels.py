"""Compiled backward stage of :mod:`emsbench.optimal.global_dp` (numba).

One interval of the backward pass evaluates every kept candidate at every
grid SoC (the optimum without a transition), a few candidates per grid SoC
and transition kind (the optimum with one), and the minimum over the mode of
the interval per previous mode.  In numpy each of those materialised
(grid points x candidates) temporaries; here they are loops over grid points
and candidates that keep only the running minimum.

Each kernel performs per element exactly the floating-point operations of
the numpy code it replaced, in the same order and on the same operands (no
fast-math, no fused multiply-add); minima propagate NaN as ``np.min`` does
and arg-minima keep the first minimum, so results are bit-identical.  The
docstrings name the numpy expression.

The wear's stage cost (a study's battery price, :class:`WearCost`) has no
numpy form: it is the judge's rule at the charge each option draws, added
to the value; without a price it is not evaluated and nothing changes.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from emsbench.compiled import _jit
from emsbench.model import rule_arrays
from emsbench.model.rules import (
    BatteryModel,
    battery_at,
    current_denominator,
    discriminant,
    effective_current_a,
    interval_charge_as,
    interval_wear_of_charge_pct,
)
from emsbench.optimal.value_kernels import cell_value, grid_cell

_INF = np.inf


class DpGrid(NamedTuple):
    """The DP's SoC grid, its window and the interval's length."""

    grid: np.ndarray  #: (S,) the grid SoC, ``s0 + h arange(S)``
    s0: float  #: the grid's first point
    h: float  #: its step
    n_points: int  #: S
    soc_min: float  #: the SoC window
    soc_max: float
    eps: float  #: the window's tolerance
    dt_s: float  #: the interval's length


class GridBattery(NamedTuple):
    """The battery of the DP: its model and its state and power limits at every grid SoC."""

    model: BatteryModel  #: the battery's curves, limits, capacity and efficiency (:func:`~emsbench.model.rules.battery_model`)
    u: np.ndarray  #: (S,) U_oc [V]
    r_d: np.ndarray  #: (S,) R_dis [Ohm]
    r_c: np.ndarray  #: (S,) R_chg [Ohm]
    lo_w: np.ndarray  #: (S,) the least terminal power [W]
    hi_w: np.ndarray  #: (S,) the greatest terminal power [W]
    hi_start_w: np.ndarray  #: (S,) that less the engine start's power (room for an engine start)
    lo_max: float  #: max(lo_w)
    hi_start_min: float  #: min(hi_start_w)
    e_ice_dt: float  #: the engine start's energy spread over the interval [W]
    wear: WearCost  #: the wear's stage cost


class WearCost(NamedTuple):
    """The battery's wear as a stage cost: its fuel weight and the rule's parameters."""

    weight_g_per_pct: float  #: fuel [g] per percent of capacity loss (0: wear not priced, not evaluated)
    coulombic_efficiency: float
    n_parallel: float  #: the pack's strings of cells
    params: tuple  #: :func:`~emsbench.model.rules.interval_wear_pct`'s parameters
    monotone: bool  #: the wear grows with the current (checked on the rule): a candidate's least wear over
    #: the grid is its wear at its least current


@_jit
def wear_g(q_as, dt, wear):
    """The wear of an interval that draws the charge ``q_as`` [A s] in ``dt`` [s], in fuel [g]: the judge's
    :func:`~emsbench.model.rules.interval_wear_of_charge_pct` at the mean effective current ``q / dt`` times the
    weight (``wear``, a :class:`WearCost`); 0 without a price or where the charge is not finite."""
    if not wear.weight_g_per_pct > 0.0 or not math.isfinite(q_as):
        return 0.0
    return wear.weight_g_per_pct * interval_wear_of_charge_pct(q_as / dt, dt, wear.coulombic_efficiency,
                                                               wear.n_parallel, wear.params)


def wear_fuel_g(wear: WearCost, charge_as, dt_s: float) -> np.ndarray:
    """The wear of intervals of ``dt_s`` [s] that draw ``charge_as`` [A s], in fuel [g]: the rule of the compiled
    stage (:func:`wear_g`) element by element, for numpy callers (the read-outs)."""
    loss = rule_arrays.interval_wear_of_charge_array(np.asarray(charge_as, dtype=float) / dt_s, dt_s,
                                                     wear.coulombic_efficiency, wear.n_parallel, wear.params)
    return wear.weight_g_per_pct * np.asarray(loss, dtype=float)


class Candidates(NamedTuple):
    """One interval's kept candidates, sorted by mode."""

    mi: np.ndarray  #: the mode of each
    pb: np.ndarray  #: its battery power [W]
    fuel: np.ndarray  #: its fuel [g]
    vcol: np.ndarray  #: the column of its cost-to-go in the :class:`NextValue`: its mode (with the engine's
    #: temperature as a state, its own column: the next value at the temperature it leads to)


class NextValue(NamedTuple):
    """The cost-to-go of the next interval: on the grid (S, M) and at each mode's boundary (M,)."""

    v_next: np.ndarray
    b_next: np.ndarray  #: the boundary SoC
    vb_next: np.ndarray  #: the value there


_FLOAT_MAX = float(np.finfo(np.float64).max)


@_jit
def finite_or(x, nan, posinf, neginf):
    """``np.nan_to_num`` of a scalar."""
    if math.isnan(x):
        return nan
    if x == _INF:
        return posinf
    if x == -_INF:
        return neginf
    return x


@_jit
def invert(s_end, p, trans, bat, dt):
    """Start SoC whose interval ends at ``s_end``: ``_GlobalDP._invert`` before, for one candidate of battery
    power ``p`` with the transition ``trans`` (:class:`TransitionBattery`) and the battery ``bat``
    (:class:`~emsbench.model.rules.BatteryModel`).

    Three fixed-point passes ``s = s_end + charge(s) / q_as`` with the charge of
    ``global_dp.interval_charge_as`` (NaN -> 0) at ``clip(s, 0, 1)`` (NaN and +inf -> 1), then NaN -> +inf.
    """
    extra_w, e_sync_j, t_sync_s = trans
    q_as, coulombic_efficiency = bat.capacity_as, bat.coulombic_efficiency
    s_st = s_end
    for _ in range(3):
        x = min(max(finite_or(s_st, 1.0, 1.0, -_FLOAT_MAX), 0.0), 1.0)
        q = interval_charge_as(p + extra_w, e_sync_j, t_sync_s, dt, battery_at(bat, x), coulombic_efficiency)
        s_st = s_end + finite_or(q, 0.0, _FLOAT_MAX, -_FLOAT_MAX) / q_as
    return finite_or(s_st, _INF, _FLOAT_MAX, -_FLOAT_MAX)


@_jit
def admissible_at(s_st, p, bat, e_ice_dt, grid):
    """``_GlobalDP._admissible_at`` before: the battery limits at ``clip(s_st, 0, 1)`` (NaN -> 0, +inf -> 1),
    the engine-start room ``e_ice_dt`` [W] kept, and the window's top (``grid``: the :class:`DpGrid`)."""
    x = min(max(finite_or(s_st, 0.0, 1.0, -_FLOAT_MAX), 0.0), 1.0)
    _, _, _, lo, hi = battery_at(bat, x)
    return math.isfinite(s_st) and p >= lo and p <= hi - e_ice_dt and s_st <= grid.soc_max + grid.eps


@_jit
def no_transition_boundary(cands, nxt, batt, grid, out):
    """Each mode's most-charging candidate at the next boundary: ``out`` = (b0, vb0, cb), filled per mode.

    The numpy form: ``s = invert(b_next[mode], pb)`` where ``admissible_at(s, pb)`` and ``b_next`` finite,
    else +inf; per mode the first candidate in ``np.lexsort((fuel, s, mode))``; ``b0 = s``, ``vb0 = fuel +
    vb_next`` and ``cb`` its index where ``s`` is finite, else +inf and -1.  ``cands``: the
    :class:`Candidates`; ``nxt``: the :class:`NextValue`; ``batt``: the :class:`GridBattery`.
    """
    mi, pb, fuel, vcol = cands
    _, b_next, vb_next = nxt
    b0, vb0, cb = out
    bat, e_ice_dt, dt = batt.model, batt.e_ice_dt, grid.dt_s
    none = (0.0, 0.0, 0.0)
    best_c = -1
    best_s = _INF
    for c in range(mi.size + 1):
        if c == mi.size or (c > 0 and mi[c] != mi[c - 1]):  # the previous mode's candidates are done
            col = mi[c - 1]
            fin = math.isfinite(best_s)
            b0[col] = best_s
            vb0[col] = fuel[best_c] + vb_next[vcol[best_c]] if fin else _INF
            if fin and batt.wear.weight_g_per_pct > 0.0:  # the charge from the boundary to the next one
                vb0[col] += wear_g((best_s - b_next[vcol[best_c]]) * bat.capacity_as, dt, batt.wear)
            cb[col] = best_c if fin else -1
            best_c = -1
        if c == mi.size:
            break
        bt = b_next[vcol[c]]
        s_st = invert(bt, pb[c], none, bat, dt)
        ok = admissible_at(s_st, pb[c], bat, e_ice_dt, grid) and math.isfinite(bt)
        s_key = s_st if ok else _INF
        if best_c < 0 or s_key < best_s or (s_key == best_s and fuel[c] < fuel[best_c]):
            best_c = c
            best_s = s_key


#: rows of the grid over which the second round of :func:`no_transition_values` bounds a candidate's wear
_BLOCK = 128


@_jit
def no_transition_values(cands, nxt, batt, grid, out):
    """G0[s, mode] and its first arg-min candidate (-1: none) over the kept candidates, into ``out`` = (g0, kstar).

    ``cands`` (:class:`Candidates`): each candidate's mode, battery power [W] and fuel [g], sorted by mode;
    ``nxt``: the :class:`NextValue`; ``batt``: the :class:`GridBattery`; ``grid``: the :class:`DpGrid`.  The
    numpy form, per grid SoC ``s`` and candidate ``c``: ``den`` the denominator of eq. 4.30
    (:func:`emsbench.model.rules.current_denominator`, the resistance by the power's direction ``dis``), and the
    current ``2 pb / den`` with its factor taken out of the grid loop: ``s_next = grid - (2 dt / q_as) (dis ? 1 :
    eta_c) pb / den``,
    ``val = V(s_next) + fuel`` (plus the wear's cost :func:`wear_g` at the charge of the grid SoC where wear is
    priced), +inf where ``s_next`` is NaN, outside the window in the rows within
    ``reach = 1.5 max |s_next - grid| (first and last row) + step`` of an edge, and beyond the battery
    limits at the grid SoC for candidates beyond ``lo_max`` or ``hi_start_min``; then the minimum per mode
    and its first candidate among those below +inf.

    With the wear priced a second round adds it: G0's candidate's value with its wear bounds the optimum from
    above, and another candidate's wear is evaluated only where its value without wear plus the least wear it
    can have in a block of ``_BLOCK`` rows (its wear at its least current there, where the wear grows with the
    current) is not above that bound; ties keep the first candidate.
    """
    pb = cands.pb
    g0, kstar = out
    n_s, n_c = grid.grid.size, pb.size
    k = 2.0 * grid.dt_s / batt.model.capacity_as
    dis = np.empty(n_c, dtype=np.bool_)
    coef = np.empty(n_c)
    for c in range(n_c):
        dis[c] = pb[c] >= 0.0
        coef[c] = k * (1.0 if dis[c] else batt.model.coulombic_efficiency) * pb[c]
    edge = _edge_rows(pb, dis, coef, batt, grid)
    g0[:, :] = _INF
    kstar[:, :] = -1
    work = (np.empty(n_s), np.empty(n_s), np.empty(n_s), np.zeros((n_s + _BLOCK - 1) // _BLOCK), edge)
    for c in range(n_c):
        _candidate_rows((c, dis[c], coef[c]), cands, nxt, batt, grid, work, out, 0)
    if not batt.wear.weight_g_per_pct > 0.0:
        return
    # the wear (>= 0) priced: G0's candidate with its wear bounds the optimum from above, and a candidate whose
    # value without wear is above that bound cannot win, so its wear is evaluated only where it is not
    u, r_d, r_c = batt.u, batt.r_d, batt.r_c
    eta, dt = batt.model.coulombic_efficiency, grid.dt_s
    for col in range(g0.shape[1]):
        for s in range(n_s):
            c = kstar[s, col]
            if c >= 0:
                g0[s, col] += _candidate_wear_g(pb[c], dis[c], u[s], r_d[s], r_c[s], eta, dt, batt.wear)
    for c in range(n_c):
        _candidate_rows((c, dis[c], coef[c]), cands, nxt, batt, grid, work, out, 1)


@_jit
def _edge_rows(pb, dis, coef, batt, grid):
    """The rows within ``reach = 1.5 max |s_next - grid| (first and last row) + step`` of the window's edges
    (:func:`no_transition_values`)."""
    u, r_d, r_c, soc_grid = batt.u, batt.r_d, batt.r_c, grid.grid
    n_s = soc_grid.size
    reach = 0.0
    for c in range(pb.size):
        for s in (0, n_s - 1):
            rd, rc = r_d[s], r_c[s]  # both loaded, then chosen: the loop stays branch-free
            den = current_denominator(u[s], discriminant(pb[c], u[s], rd if dis[c] else rc))
            dist = abs((soc_grid[s] - np.true_divide(coef[c], den)) - soc_grid[s])
            if dist > reach:  # nanmax with initial 0: a NaN never wins
                reach = dist
    reach = 1.5 * reach + grid.h  # h: the grid step
    edge = np.empty(n_s, dtype=np.bool_)
    for s in range(n_s):
        edge[s] = soc_grid[s] < grid.soc_min + reach or soc_grid[s] > grid.soc_max - reach
    return edge


@_jit
def _candidate_rows(cand, cands, nxt, batt, grid, work, out, rnd):
    """Candidate ``c``'s value at every grid SoC into G0 and its arg-min (:func:`no_transition_values`): round 0
    without wear; round 1 with its wear where its value and its least wear in the row's block are not above
    G0's (the least wear per block of ``_BLOCK`` rows: at its least current there, where the wear grows with the
    current).  ``cand`` = (its index, discharging, its SoC coefficient), ``work`` = (next SoC, grid position,
    the current's denominator per row, the least wear per block, the rows near the window's edges)."""
    mi, pb, fuel, vcol = cands
    v_next, b_next, vb_next = nxt
    g0, kstar = out
    c, dis_c, cc = cand
    sn_s, pos_s, den_s, least_g, edge = work
    u, r_d, r_c, lo_w, hi_start_w = batt.u, batt.r_d, batt.r_c, batt.lo_w, batt.hi_start_w
    soc_grid, s0, h, n_points, eps, dt = grid.grid, grid.s0, grid.h, grid.n_points, grid.eps, grid.dt_s
    wear, eta = batt.wear, batt.model.coulombic_efficiency
    n_s = soc_grid.size
    col = mi[c]
    p = pb[c]
    near = p < batt.lo_max or p > batt.hi_start_min
    for s in range(n_s):  # no branch: vectorised (np.true_divide: numpy's division, no ZeroDivisionError)
        rd, rc = r_d[s], r_c[s]  # both loaded, then chosen: the loop stays branch-free (vectorised)
        den = current_denominator(u[s], discriminant(p, u[s], rd if dis_c else rc))
        sn = soc_grid[s] - np.true_divide(cc, den)
        den_s[s] = den
        sn_s[s] = sn
        pos_s[s] = np.true_divide(sn - s0, h)
    if rnd == 1:
        for blk in range(least_g.size):
            least_g[blk] = 0.0
            if wear.monotone:  # |2 p / den| is least where den is largest
                den_max = -_INF
                for s in range(blk * _BLOCK, min((blk + 1) * _BLOCK, n_s)):
                    den_max = max(den_max, den_s[s])
                if den_max > 0.0:
                    least_g[blk] = wear_g(effective_current_a(np.true_divide(2.0 * p, den_max), eta) * dt, dt, wear)
    vc = vcol[c]
    fc, bnd = fuel[c], (b_next[vc], vb_next[vc])
    for s in range(n_s):
        sn = sn_s[s]
        if math.isnan(sn):
            continue
        if near and not (p >= lo_w[s] and p <= hi_start_w[s]):
            continue
        if edge[s] and not (sn >= grid.soc_min - eps and sn <= grid.soc_max + eps):
            continue
        if rnd == 1 and c == kstar[s, col]:
            continue
        jj, f = grid_cell(pos_s[s], n_points)
        val = cell_value(v_next[jj, vc], v_next[jj + 1, vc], f, jj, sn, bnd, (s0, h)) + fc
        if rnd == 0:
            if val < g0[s, col]:
                g0[s, col] = val
                kstar[s, col] = c
        elif val + least_g[s // _BLOCK] <= g0[s, col]:  # charge_drawn_as's charge: eq. 4.30, 4.27
            val += wear_g(effective_current_a(np.true_divide(2.0 * p, den_s[s]), eta) * dt, dt, wear)
            if val < g0[s, col] or (val == g0[s, col] and c < kstar[s, col]):  # the first minimum
                g0[s, col] = val
                kstar[s, col] = c


@_jit
def _candidate_wear_g(p, dis_c, u, r_d, r_c, coulombic_efficiency, dt, wear):
    """A candidate's wear [g] from a grid SoC of battery state (``u``, ``r_d``, ``r_c``): :func:`wear_g` at
    :func:`~emsbench.model.rules.charge_drawn_as`'s charge (eq. 4.30's current ``2 p / den``, eq. 4.27)."""
    den = current_denominator(u, discriminant(p, u, r_d if dis_c else r_c))
    return wear_g(effective_current_a(np.true_divide(2.0 * p, den), coulombic_efficiency) * dt, dt, wear)


@_jit
def better_boundary(b_new, v_new, b_best, v_best):
    """Whether (``b_new``, ``v_new``) sorts before (``b_best``, ``v_best``) in ``np.lexsort((v, b))`` (NaN last)."""
    if math.isnan(b_new) != math.isnan(b_best):
        return math.isnan(b_best)
    if not math.isnan(b_new) and b_new != b_best:
        return b_new < b_best
    if math.isnan(v_new) or math.isnan(v_best):
        return math.isnan(v_best) and not math.isnan(v_new)
    return v_new < v_best


@_jit
def combine_modes(stage, kind, fuel_tr_g, window, out):
    """The cost-to-go of one interval per previous mode from its values per transition kind, into ``out`` =
    (values, bnd, bnd_v); ``stage`` = (g_kind, kind_b, kind_vb), ``window`` = (soc_min, eps).

    The numpy form: ``values[s, prev] = min over mode of g_kind[kind[prev, mode], s, mode] +
    fuel_tr_g[prev, mode]`` (a NaN wins); the boundary per previous mode is the lexicographic first (SoC,
    then value, then mode) of ``kind_b[kind, mode]`` with value ``kind_vb[kind, mode] + fuel_tr_g`` (+inf
    where the SoC is not finite), set to (``soc_min``, ``values[0, prev]``) where below ``soc_min + eps``.
    """
    g_kind, kind_b, kind_vb = stage
    soc_min, eps = window
    values, bnd, bnd_v = out
    n_s = g_kind.shape[1]
    m = kind.shape[0]
    best = np.empty(n_s)
    for a in range(m):
        k = kind[a, 0]
        ft = fuel_tr_g[a, 0]
        for s in range(n_s):
            best[s] = g_kind[k, s, 0] + ft
        for b in range(1, m):
            k = kind[a, b]
            ft = fuel_tr_g[a, b]
            for s in range(n_s):  # np.min: a NaN stays
                t = g_kind[k, s, b] + ft
                best[s] = t if (t < best[s] or t != t) else best[s]
        for s in range(n_s):
            values[s, a] = best[s]
    for a in range(m):
        b_i = _INF
        vb_i = _INF
        for b in range(m):
            bb = kind_b[kind[a, b], b]
            bv = kind_vb[kind[a, b], b] + fuel_tr_g[a, b] if math.isfinite(bb) else _INF
            if b == 0 or better_boundary(bb, bv, b_i, vb_i):
                b_i = bb
                vb_i = bv
        low = b_i < soc_min + eps
        bnd[a] = soc_min if low else b_i
        bnd_v[a] = values[0, a] if low else vb_i


