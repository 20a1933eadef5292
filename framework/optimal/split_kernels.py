"""Compiled kernels of the power-split table (thesis 5.5): the three-actuator envelope and the machine curves.

The envelope of scenario 4 closes the demand with the ERAD for every crank
torque of a lattice (intervals x about 200 lattice points per mode) and then
takes, for every engine torque, the ISG torque with the least battery power.
In numpy that is some thirty passes over (rows, lattice) temporaries; here
each point is computed once, in a loop.  Every kernel performs the
floating-point operations of the numpy code it replaced
(:mod:`emsbench.optimal.split` and :mod:`emsbench.vehicle.components`,
named in each docstring) in the same order on the same operands (float64,
float32 where numpy used float32, no fast-math), with numpy's NaN rules for
``maximum``, ``minimum`` and ``clip``, so the table is bit for bit what the
numpy code gave.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from emsbench.compiled import _jit, np_maximum, np_minimum
from emsbench.model.lookup import map_at_row, map_row
from emsbench.model.rules import directional, gearbox_output_w


@_jit
def _clip(v, lo, hi):
    """``np.clip`` of a float with bounds given per element: ``minimum(maximum(v, lo), hi)`` (the bound at a tie)."""
    return np_minimum(np_maximum(v, lo), hi)


@_jit
def _clip_fixed(v, lo, hi):
    """``np.clip`` of a float with bounds fixed along numpy's inner loop (scalar bounds, for one).

    numpy's loop for that case returns ``v`` itself at a tie (0.0 against a
    bound -0.0 stays 0.0) and NaN if ``v`` or a bound is NaN (numpy 2.4).
    """
    if math.isnan(v) or math.isnan(lo) or math.isnan(hi):
        return math.nan
    if v < lo:  # noqa: PLR1730 (the value itself at a tie, as numpy's loop)
        v = lo
    return hi if v > hi else v  # noqa: FURB136


class Shafts(NamedTuple):
    """The per-interval (R,) inputs of closing the demand with the ERAD (:func:`close_demand`)."""

    w_e: np.ndarray  #: the ERAD's speed [rad/s]
    e_lo: np.ndarray  #: its torque limits [Nm]
    e_hi: np.ndarray
    pj_e: np.ndarray  #: its rotor's inertia power [W]
    tau_c: np.ndarray  #: the crankshaft's inertia torque [Nm]
    p_req: np.ndarray  #: the wheel demand [W]
    braking: np.ndarray  #: whether the demand brakes
    slip: np.ndarray  #: whether the launch element slips
    w_gb: np.ndarray  #: the gearbox input's speed [rad/s]
    pj_gb: np.ndarray  #: its inertia power [W]


class Losses(NamedTuple):
    """The constants of closing the demand: the gearbox's efficiency and spin loss, the EGB's efficiency and the
    power balance's tolerance."""

    gb_eff: float
    spin_nm: float  #: the gearbox's spin loss per rad/s [Nm]
    red_eff: float
    tol_w: float


@_jit
def close_demand(t_crank, shafts, losses):
    """ERAD torque [Nm] closing the demand, and feasibility, for crank torques ``t_crank`` (R, C) [Nm].

    ``split_candidates.three_actuator_envelope``'s ``close`` before its power look-up, per row of the :class:`Shafts`
    ``shafts`` with the :class:`Losses` ``losses``:
    ``pfw = components.front_wheel_power_w`` (``t_clutch = t - tau_c``, ``t_clutch w_gb - pj_gb``, minus the
    spin loss ``spin w_gb``, the efficiency by direction), ``p_rear = p_req - pfw``, ``t_e =
    erad_torque_for_rear_power_nm`` (``(input power + pj_e) / w_e``, 0 at standstill), raised to the regen
    limit while braking; feasible inside the limits (1e-9), moving or without rear power, a slipping element
    passing no negative torque, and while braking ``pfw + rear_wheel_power_w(clip(t_e))`` between the demand
    and zero (``tol_w``).  Returns (``clip(t_e, lo, hi)``, feasible), (R, C).
    """
    n_rows, n_c = t_crank.shape
    t_out = np.empty((n_rows, n_c))
    good_out = np.empty((n_rows, n_c), dtype=np.bool_)
    # numpy's clip of (R, C) against (R, 1) bounds: with at most two rows (and C > 1) its loop runs along a row
    # with the bounds fixed, else element by element; the two differ only at a tie of 0.0 with -0.0
    fixed = n_c > 1 and n_rows <= 2
    for r in range(n_rows):
        _close_row(t_crank[r], n_c, shafts, r, losses, fixed, t_out[r], good_out[r])
    return t_out, good_out


@_jit
def _close_row(t_crank, n, shafts, r, losses, fixed, t_out, good_out):
    """:func:`close_demand` of row ``r``'s first ``n`` crank torques ``t_crank`` [Nm], into ``t_out``, ``good_out``.

    ``fixed``: numpy's clip with the bounds fixed along its loop (:func:`_clip_fixed`), else element by element.
    """
    w, lo, hi, pje, tc = shafts.w_e[r], shafts.e_lo[r], shafts.e_hi[r], shafts.pj_e[r], shafts.tau_c[r]
    pr, brk, sl, wg, pjg = shafts.p_req[r], shafts.braking[r], shafts.slip[r], shafts.w_gb[r], shafts.pj_gb[r]
    gb_eff, gb_spin_nm, red_eff, tol_w = losses
    spin = gb_spin_nm * wg
    safe = w if w > 0 else 1.0
    for c in range(n):
        t = t_crank[c]
        pfw = gearbox_output_w(gb_eff, (t - tc) * wg - pjg, spin)
        p_rear = pr - pfw
        t_e = (directional(red_eff, p_rear, False) + pje) / safe if w > 0 else 0.0
        if brk:
            t_e = np_maximum(t_e, lo)
        good = (t_e <= hi + 1e-9) and (t_e >= lo - 1e-9) and ((w > 0) or (abs(p_rear) <= tol_w))
        if sl and not (t - tc >= -1e-9):
            good = False
        t_e = _clip_fixed(t_e, lo, hi) if fixed else _clip(t_e, lo, hi)
        if brk:
            p_tot = pfw + directional(red_eff, t_e * w - pje, True)
            good = good and (p_tot >= pr - tol_w) and (p_tot <= tol_w)
        t_out[c] = t_e
        good_out[c] = good


@_jit
def curve_power(lo, step, values, rows, torque, good):
    """``split_candidates._MachineCurves.__call__`` at ``torque`` (R, C) in intervals ``rows`` (R,); +inf where not ``good``.

    Same as ``x = (t - lo) / step``, ``j = clip(floor(x).astype(int64), 0, n - 2)``, ``f = clip(x - j, 0, 1)``
    (scalar bounds: numpy's fixed-bound loop), ``v0 + f (v1 - v0)``, then ``where(good, p, inf)``.  A NaN or out-of-range ``floor(x)`` converts to the
    smallest int64, as numpy's cast does on this platform, and is clipped to 0.
    """
    n_rows, n_c = torque.shape
    out = np.empty((n_rows, n_c))
    for r in range(n_rows):  # per point (_MachineCurves.__call__ passes (R C, 1) torques: no row views)
        row = rows[r]
        lo_r, st_r = lo[row], step[row]
        for c in range(n_c):
            out[r, c] = _curve_point(lo_r, st_r, values, row, torque[r, c]) if good[r, c] else np.inf
    return out


@_jit
def _curve_row(lo, step, values, row, torque, good, n, out):
    """:func:`curve_power` of one row's first ``n`` torques in interval ``row``, into ``out``."""
    lo_r, st_r = lo[row], step[row]
    for c in range(n):
        out[c] = _curve_point(lo_r, st_r, values, row, torque[c]) if good[c] else np.inf


@_jit
def _curve_point(lo_r, st_r, values, row, t):
    """:func:`curve_power` at one torque ``t`` [Nm] in interval ``row``, whose curve starts at ``lo_r`` with step
    ``st_r``."""
    n = values.shape[1]
    x = (t - lo_r) / st_r
    if 0.0 <= x < n - 1:  # inside the grid: floor is the truncation, the fraction in [0, 1), no clip acts
        j = int(x)
        v0 = values[row, j]
        return v0 + (x - j) * (values[row, j + 1] - v0)
    fl = math.floor(x) if not math.isnan(x) else 0.0
    j = int(fl) if -9.2e18 < fl < 9.2e18 else 0
    if j < 0:
        j = 0
    elif j > n - 2:
        j = n - 2
    f = _clip_fixed(x - j, 0.0, 1.0)
    v0 = values[row, j]
    return v0 + f * (values[row, j + 1] - v0)


@_jit
def envelope_argmin(lat_p, p_isg, lat_best_base, k_cnt, p_elec_min_w):
    """Arg-min over the ISG grid of the three-actuator envelope, in single precision (it only selects), over
    the first ``k_cnt[r]`` ISG grid points of each row.

    Same as::

        flat = (lat_best_base + (arange(R) * n_lat)[:, None])[:, :, None] + kk[None, None, :]
        p_el = lat_p.astype(float32).ravel().take(flat)
        p_el += p_isg.astype(float32)[:, None, :]
        p_el[p_el < p_elec_min_w] = inf
        best = p_el.argmin(axis=2)

    with ``lat_p`` (R, n_lat), ``p_isg`` (R, K), ``lat_best_base`` (R, J); ``p_elec_min_w`` [W] is given as
    the float64 value of the limit in the type numpy compares it in (float32 for a Python float), so the
    float32 sums are compared exactly as numpy does.  Returns best (R, J).

    The ISG grid's padding (``kk >= k_cnt[r]``) must hold +inf: a padded
    sum is then +inf, which never becomes the minimum after a point of the
    row (``t < bv`` fails), or NaN where the lattice value is -inf or NaN in
    single precision, the one case in which the padding is searched too.  Each
    lattice value is converted to single precision once per row instead of
    once per pair.  Where no sum of a row can be NaN, only the lattice points
    between the row's first and last value below +inf are searched (a +inf
    sum never becomes the minimum; where every sum is +inf the first point is
    kept, as numpy's arg-min does): the closing of the demand is feasible on
    a third to all of the lattice.  The charge limit is tested only in rows
    where the sum of the smallest lattice and ISG values falls below it.
    """
    n_rows, n_j = lat_best_base.shape
    k_w = p_isg.shape[1]
    n_lat = lat_p.shape[1]
    best = np.empty((n_rows, n_j), dtype=np.int64)
    isg32 = np.empty(k_w, dtype=np.float32)
    lat32 = np.empty(n_lat, dtype=np.float32)
    for r in range(n_rows):
        for kk in range(k_w):
            isg32[kk] = np.float32(p_isg[r, kk])
        for c in range(n_lat):
            lat32[c] = np.float32(lat_p[r, c])
        _argmin_row(lat32, n_lat, isg32, k_cnt[r], lat_best_base[r], p_elec_min_w, best[r])
    return best


@_jit
def _argmin_row(lat32, n_pts, isg32, k_cnt_r, base_j, lim, out):
    """One row of :func:`envelope_argmin`: the lattice's first ``n_pts`` values and the ISG grid's in single
    precision, ``base_j`` the lattice index of ISG point 0 per engine torque; fills ``out`` (n_j,).

    Every ``base_j + kk`` (kk < len(isg32)) must lie below ``n_pts``.
    """
    k_w = isg32.size
    inf32 = np.float32(np.inf)
    k_r = min(max(k_cnt_r, 1), k_w)
    clean = True  # no sum of the row can be NaN: the values are finite or +inf
    for kk in range(k_r):
        clean = clean and not (math.isnan(isg32[kk]) or isg32[kk] == -inf32)
    special = False
    first, last = n_pts, -1  # the lattice points whose value is not +inf
    for c in range(n_pts):
        v = lat32[c]
        special = special or not v > -inf32  # -inf or NaN: a padded sum may be NaN
        if v < inf32:
            first = min(first, c)
            last = c
    if special:
        k_r = k_w
    # below the charge limit at all? float32 addition is monotonic: no sum is below the sum of the minima
    low = inf32
    for c in range(first, last + 1):
        low = min(low, lat32[c])
    low_isg = inf32
    for kk in range(k_r):
        low_isg = min(low_isg, isg32[kk])
    check_lim = not (low + low_isg >= lim)
    if clean and not special:
        _argmin_row_clean(lat32, isg32, base_j, (first, last), k_r, lim, check_lim, out)
        return
    for j in range(base_j.size):
        base = base_j[j]
        b = 0
        bv = inf32
        for kk in range(k_r):
            t = lat32[base + kk] + isg32[kk]
            if t < lim:
                t = inf32
            if math.isnan(t):
                b = kk
                break
            if kk == 0 or t < bv:
                b = kk
                bv = t
        out[j] = b


@_jit
def _argmin_row_clean(lat32, isg32, base_j, span, k_r, lim, check_lim, out):
    """One row of :func:`envelope_argmin` where no sum can be NaN: the first minimum per engine torque.

    A +inf lattice value gives a +inf sum, which never wins, so only the
    points ``span`` = (first, last) are searched; where every sum is +inf the first
    point (0) is kept.  Below the charge limit (where ``check_lim``) a sum is
    +inf.  Without a NaN the first minimum of ``t < bv`` is the first index
    whose sum equals the least sum, a zero of either sign equal to both; the
    sums are written with -0.0 made 0.0 (``t + 0.0``, which changes no other
    float) and compared as order-preserving integers (:func:`_order_key`),
    two passes that the compiler vectorises, unlike the scalar ``t < bv``
    (no fast-math needed).
    """
    first, last = span
    inf32 = np.float32(np.inf)
    zero32 = np.float32(0.0)
    sums = np.empty(isg32.size, dtype=np.float32)
    keys = sums.view(np.int32)
    inf_key = np.int32(0x7F800000)  # +inf's bits: the greatest key below NaN
    for j in range(base_j.size):
        base = base_j[j]
        k0, k1 = max(first - base, 0), min(last - base + 1, k_r)
        n = k1 - k0
        for i in range(n):
            t = lat32[base + k0 + i] + isg32[k0 + i]
            sums[i] = inf32 if check_lim and t < lim else t + zero32
        least = inf_key
        for i in range(n):
            least = min(least, _order_key(keys[i]))
        b = 0
        if least != inf_key:
            for i in range(n):
                if _order_key(keys[i]) == least:
                    b = k0 + i
                    break
        out[j] = b


@_jit
def _order_key(bits):
    """An int32 that orders as the float32 whose bits are ``bits`` (no NaN): negative floats' magnitude flipped."""
    return bits ^ ((bits >> np.int32(31)) & np.int32(0x7FFFFFFF))


@_jit
def engine_fuel_power(fuel_map, w, drag, lhv_jpg, target, t, out):
    """Fuel power [W] of the engine torques ``t[rows[r], m, :]`` at speeds ``w`` (R,), into ``out[rows[r], m, :]``:
    ``engine_fuel_rate_gps(w, t) * lhv_jpg``, with ``t`` and ``out`` the split table's (N, M, K) arrays and
    ``target`` = (rows, m).

    ``components.engine_fuel_rate_gps`` of a fuel map ``fuel_map`` = (x, y, z)
    with the drag torque ``drag`` (R,): the map at ``maximum(t, 0)`` for
    ``t >= 0``, else the map at zero torque times ``clip((t - drag) / d, 0, 1)``
    (``d = -drag`` where ``drag < 0``, else 1; numpy's fixed-bound clip),
    ``maximum(., 0)``; then times ``lhv_jpg`` [J/g].
    """
    ax_x, ax_y, z = fuel_map
    rows, m = target
    for r in range(rows.size):
        row = rows[r]
        i, u = map_row(ax_x, w[r])
        zero_fuel = map_at_row(ax_y, z, i, u, 0.0)
        dr = drag[r]
        d = -dr if dr < 0 else 1.0
        for c in range(t.shape[2]):
            tc = t[row, m, c]
            if tc >= 0.0:
                f = map_at_row(ax_y, z, i, u, np_maximum(tc, 0.0))
            else:
                f = zero_fuel * _clip_fixed((tc - dr) / d, 0.0, 1.0)
            out[row, m, c] = np_maximum(f, 0.0) * lhv_jpg


