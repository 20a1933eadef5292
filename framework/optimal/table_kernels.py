"""Compiled kernels that write whole modes of the split table (thesis 5.5): the three-actuator envelope
(scenario 4) and the engine in gear with the ISG closing the demand (scenario 2).

For every interval of an ERAD-on in-gear mode and every engine torque, the
envelope chooses the ISG torque with the least battery power (the ERAD
closing the demand).  The numpy form (``split_candidates.three_actuator_envelope``
before this module) made some thirty (rows, crank-torque lattice)
temporaries per mode, the in-gear candidates some forty (rows, candidates)
ones; here one row is done at a time in small buffers, and the results go
straight into the table's (N, M, K) arrays.  The per-point arithmetic is
that of the kernels in :mod:`emsbench.optimal.split_kernels` (the demand
closed by ``_close_row``, the ERAD curve ``_curve_row``, the ISG map
``emsbench.model.lookup.map_row``/``map_at_row``, the single-precision arg-min ``_argmin_row``), which
their property tests hold equal to the numpy expressions; the rest follows
the numpy code in order and operands, with numpy's rules for ``clip``,
``maximum`` and ``minimum``.
"""

from __future__ import annotations

import math

import numpy as np

from emsbench.compiled import _jit, np_minimum
from emsbench.model.lookup import map_at_row, map_row
from emsbench.model.rules import gearbox_output_w, power_tolerance_w
from emsbench.optimal.split_kernels import (
    _argmin_row,
    _clip,
    _clip_fixed,
    _close_row,
    _curve_row,
)


@_jit
def _isg_grid_torque(k, d_isg, lo, hi, fixed):
    """ISG grid torque ``k d_isg`` [Nm] clipped to the ISG's limits (numpy's clip of (R, K) against (R, 1))."""
    t = float(k) * d_isg
    return _clip_fixed(t, lo, hi) if fixed else _clip(t, lo, hi)


@_jit
def isg_grid(k_min, d_isg, k_cnt, i_lo, i_hi, k_w):
    """The envelope's ISG torque grid (R, k_w) [Nm]: ``where(kk < k_cnt, clip((k_min + kk) d_isg, lo, hi), 0)``.

    For ISG models other than a power map, whose power is then looked up in numpy.
    """
    n_rows = k_min.size
    fixed = k_w > 1 and n_rows <= 2
    out = np.zeros((n_rows, k_w))
    for r in range(n_rows):
        for kk in range(min(max(k_cnt[r], 0), k_w)):
            out[r, kk] = _isg_grid_torque(k_min[r] + kk, d_isg[r], i_lo[r], i_hi[r], fixed)
    return out


@_jit
def envelope(out, target, lattice, shafts, consts, erad, isg, given):
    """Scenario 4 of every interval ``rows`` (R,) of mode ``m``, written into the table's arrays.

    ``out`` = (p_batt, t_ice, t_isg, t_erad, feasible), each (N, M, n_ice + 1); ``target`` = (rows, m, aux_w,
    f_ice): the intervals, the mode, the auxiliary power [W] and the engine torques' fractions (n_ice,).  Per row, as the numpy code:
    engine torques ``t_drag + (t_max - t_drag) f_ice``; the crank-torque lattice ``base + l step`` for the
    ``(n_ice - 1) q + k_w`` points the engine/ISG pairs reach, the ERAD closing the demand at each
    (:func:`_close_row`) and its electrical power (:func:`_curve_row`, +inf where it cannot close it);
    the ISG grid ``clip((k_min + kk) d_isg)`` and its power (the map, or +inf beyond ``k_cnt``); the
    single-precision arg-min over the ISG grid per engine torque (:func:`_argmin_row`, the charge limit
    ``lim32``), the pick in double precision; then the two ISG limit points (off the lattice), taken where
    their power is lower and not below ``p_elec_min_w``.  The last column repeats the last engine torque,
    infeasible; ``p_batt = aux + p`` where feasible, else ``aux + 0``.

    ``lattice`` = (t_drag, t_max, i_lo, i_hi, q, d_isg, k_min, k_cnt, base, step) (R,), and the width
    ``n_lat`` and ``k_w`` numpy's arrays had (numpy's clip loop depends on them); ``shafts`` the closing's
    (R,) inputs (:class:`~emsbench.optimal.split_kernels.Shafts`); ``consts`` = (ratio, gb_eff, spin_nm, red_eff, tol_w, lim32, p_elec_min_w, n_lat, k_w);
    ``erad`` = the curve (lo, step, values) per interval, ``isg`` = (has_isg, is_map, x, y, z, w_isg,
    p_grid, p_limits) with ``p_grid`` (R, k_w), ``p_limits`` (R, 2) where the ISG is no map; ``given`` =
    (use, lat_p, lat_t, lim_p, lim_t): the ERAD's torque and power on the lattice (R, n_lat) and at the limit
    points (R, 2, n_ice), computed outside (exact machine losses).
    """
    pb, ti, ts, te, ok = out
    rows, m, aux_w, f_ice = target
    t_drag, t_max, i_lo, i_hi, q, d_isg, k_min, k_cnt, base, step = lattice
    lim32, n_lat, k_w = consts[5], consts[7], consts[8]
    has_isg, is_map, ix, iy, iz, w_isg, p_grid, p_limits = isg
    use_given, lat_p_in, lat_t_in = given[0], given[1], given[2]
    n_rows, n_ice = rows.size, f_ice.size
    fixed_lat, fixed_isg = n_lat > 1 and n_rows <= 2, k_w > 1 and n_rows <= 2
    lat_tc, lat_p, lat_t = np.empty(n_lat), np.empty(n_lat), np.empty(n_lat)
    lat_good, lat32 = np.empty(n_lat, dtype=np.bool_), np.empty(n_lat, dtype=np.float32)
    p_isg, t_isg, isg32 = np.empty(k_w), np.empty(k_w), np.empty(k_w, dtype=np.float32)
    t_ice, p_best, ts_best, te_best = np.empty(n_ice), np.empty(n_ice), np.empty(n_ice), np.empty(n_ice)
    base_j, best = np.empty(n_ice, dtype=np.int64), np.empty(n_ice, dtype=np.int64)
    for r in range(n_rows):
        row = rows[r]
        for j in range(n_ice):
            t_ice[j] = t_drag[r] + (t_max[r] - t_drag[r]) * f_ice[j]
            base_j[j] = j * q[r]
        cell, frac = map_row(ix, w_isg[r]) if is_map else (0, 0.0)
        for kk in range(k_w):
            valid = kk < k_cnt[r]
            t_isg[kk] = _isg_grid_torque(k_min[r] + kk, d_isg[r], i_lo[r], i_hi[r], fixed_isg) if valid else 0.0
            if not has_isg:
                p_isg[kk] = 0.0 if valid else np.inf
            elif is_map:
                p_isg[kk] = map_at_row(iy, iz, cell, frac, t_isg[kk]) if valid else np.inf
            else:
                p_isg[kk] = p_grid[r, kk]
            isg32[kk] = np.float32(p_isg[kk])
        n_pts = (n_ice - 1) * q[r] + k_w  # the lattice points the engine/ISG pairs reach
        if use_given:
            lp, lt = lat_p_in[r], lat_t_in[r]
        else:
            lp, lt = lat_p, lat_t
            for c in range(n_pts):
                lat_tc[c] = base[r] + float(c) * step[r]
            _close_erad((r, row), lat_tc, n_pts, fixed_lat, shafts, consts, erad, (lat_t, lat_good, lat_p))
        for c in range(n_pts):
            lat32[c] = np.float32(lp[c])
        _argmin_row(lat32, n_pts, isg32, k_cnt[r], base_j, lim32, best)
        for j in range(n_ice):
            b = best[j]
            p_best[j] = lp[base_j[j] + b] + p_isg[b]
            ts_best[j] = t_isg[b]
            te_best[j] = lt[base_j[j] + b]
        if has_isg:
            p_lims = (map_at_row(iy, iz, cell, frac, i_lo[r]) if is_map else p_limits[r, 0],
                      map_at_row(iy, iz, cell, frac, i_hi[r]) if is_map else p_limits[r, 1])
            _limit_points((r, row, n_rows <= 2), (i_lo[r], i_hi[r], p_lims), t_ice, shafts, consts, erad, given,
                          (p_best, ts_best, te_best))
        for j in range(n_ice + 1):
            jj = min(j, n_ice - 1)
            good = j < n_ice and math.isfinite(p_best[j])
            pb[row, m, j] = aux_w + (p_best[j] if good else 0.0)
            ti[row, m, j] = t_ice[jj]
            ts[row, m, j] = ts_best[jj]
            te[row, m, j] = te_best[jj]
            ok[row, m, j] = good


@_jit
def _close_erad(at, t_crank, n, fixed, shafts, consts, erad, out):
    """The ERAD closing the demand at ``at`` = (r, interval)'s first ``n`` crank torques, and its power (+inf
    where it cannot), into ``out`` = (t_e, good, p_e)."""
    r, row = at
    t_e, good, p_e = out
    _close_row(t_crank, n, shafts, r, (consts[1], consts[2], consts[3], consts[4]), fixed, t_e, good)
    _curve_row(erad[0], erad[1], erad[2], row, t_e, good, n, p_e)


@_jit
def _limit_points(at, isg_limits, t_ice, shafts, consts, erad, given, best):
    """The ISG at its limits ``isg_limits`` = (lo, hi, their powers) for every engine torque, taken where the
    battery power is lower than ``best`` = (p_best, ts_best, te_best), updated; ``at`` = (r, interval, whether
    there are at most two rows).

    As numpy: crank torque ``t_ice + ratio t_lim``, the ERAD closing the demand and its power plus the ISG's,
    +inf below ``p_elec_min_w``; ``p < p_best`` replaces the pick (the lower limit first).
    """
    r, row, few_rows = at
    lo, hi, p_lims = isg_limits
    p_best, ts_best, te_best = best
    ratio, p_elec_min_w = consts[0], consts[6]
    use_given, lim_p_in, lim_t_in = given[0], given[3], given[4]
    n_ice = t_ice.size
    fixed = n_ice > 1 and few_rows
    tc, t_e, good, p_e = np.empty(n_ice), np.empty(n_ice), np.empty(n_ice, dtype=np.bool_), np.empty(n_ice)
    for s in range(2):
        t_lim = lo if s == 0 else hi
        if use_given:
            t_e[:] = lim_t_in[r, s]
            p_e[:] = lim_p_in[r, s]
        else:
            rt = ratio * t_lim
            for j in range(n_ice):
                tc[j] = t_ice[j] + rt
            _close_erad((r, row), tc, n_ice, fixed, shafts, consts, erad, (t_e, good, p_e))
        for j in range(n_ice):
            pe = p_e[j] + p_lims[s]
            if pe < p_elec_min_w:
                pe = np.inf
            if pe < p_best[j]:
                p_best[j] = pe
                ts_best[j] = t_lim
                te_best[j] = t_e[j]


@_jit
def in_gear(out, target, front, consts, isg, rear_e):
    """Scenario 2 of every interval ``rows`` (R,) of mode ``m`` (or 4 with the ERAD set by logic), written into
    the table's arrays ``out`` = (p_batt, t_ice, t_isg, t_erad, feasible), (N, M, n_ice + 1); ``target`` =
    (rows, m, aux_w, f_ice) as :func:`envelope`'s.

    ``split_candidates.engine_in_gear_candidates``'s (rows, candidates) part, per candidate as numpy: engine torques
    ``t_drag + (t_max - t_drag) f_ice`` and the engine alone ``t_alone``; the ISG torque meeting the front
    demand ``(t_crank_req - t_ice) / ratio``, braking clipped to ``[i_lo, min((t_crank_zero - t_ice) / ratio,
    i_hi)]``, the slipping element's ``(tau_c - t_ice) / ratio``; feasible inside the ISG's limits (1e-9), the
    slipping element passing no negative torque, the front-wheel power of ``t_ice + ratio t_isg`` meeting the
    demand (braking: between it and zero; a surplus: up to the release power; else within
    :func:`emsbench.model.rules.power_tolerance_w`); the ISG's power at its torque clipped to its limits (numpy's
    loop with the bounds fixed for at most two rows); where the ERAD is set by logic, its feasibility, power
    and torque ``rear_e`` = (use, ok, p, t) (R,).  ``p_batt = aux + p`` where feasible, else ``aux + 0``;
    written only where ``isg`` gives the ISG's map or no ISG (another model's power is looked up afterwards
    from the torques written).

    ``front`` = (t_drag, t_max, i_lo, i_hi, t_crank_req, t_crank_zero, t_alone, p_front_req, p_release,
    tau_c, w_gb, pj_gb, braking, slip, surplus) (R,); ``consts`` = (ratio, gb_eff, spin_nm, tol_w);
    ``isg`` = (has_isg, is_map, x, y, z, w_isg).
    """
    pb, ti, ts, te, ok = out
    rows, m, aux_w, f_ice = target
    t_drag, t_max, i_lo, i_hi, t_req, t_zero, t_alone, pfr, p_rel, tau_c, w_gb, pj_gb, brk, slip, surplus = front
    ratio, gb_eff, spin_nm, tol_w = consts
    has_isg, is_map, ix, iy, iz, w_isg = isg
    use_e, ok_e, p_e, t_e = rear_e
    n_rows, n_ice = rows.size, f_ice.size
    fixed = n_ice + 1 > 1 and n_rows <= 2
    for r in range(n_rows):
        row = rows[r]
        lo, hi, tc, wg, pf_r = i_lo[r], i_hi[r], tau_c[r], w_gb[r], pfr[r]
        spin = spin_nm * wg
        cell, frac = map_row(ix, w_isg[r]) if is_map else (0, 0.0)
        for k in range(n_ice + 1):
            t_ice = t_drag[r] + (t_max[r] - t_drag[r]) * f_ice[k] if k < n_ice else t_alone[r]
            t_isg = 0.0
            if has_isg:
                t_isg = (t_req[r] - t_ice) / ratio
                if brk[r]:
                    t_isg = _clip(t_isg, lo, np_minimum((t_zero[r] - t_ice) / ratio, hi))
                if slip[r] and (brk[r] or surplus[r]):
                    t_isg = (tc - t_ice) / ratio
            t_crank = t_ice + ratio * t_isg
            good = (t_isg >= lo - 1e-9) and (t_isg <= hi + 1e-9) and (not slip[r] or t_crank - tc >= -1e-9)
            pfw = gearbox_output_w(gb_eff, (t_crank - tc) * wg - pj_gb[r], spin)
            if brk[r]:
                good = good and (pfw >= pf_r - tol_w) and (pfw <= tol_w)
            elif surplus[r]:
                good = good and (pfw >= pf_r - tol_w) and (pfw <= pf_r + p_rel[r] + tol_w)
            else:
                good = good and abs(pfw - pf_r) <= power_tolerance_w(pf_r)
            p = 0.0
            if is_map:
                p = map_at_row(iy, iz, cell, frac, _clip_fixed(t_isg, lo, hi) if fixed else _clip(t_isg, lo, hi))
            if use_e:
                good = good and ok_e[r]
                p = p + p_e[r]
                te[row, m, k] = t_e[r]
            if is_map or not has_isg:
                pb[row, m, k] = aux_w + (p if good else 0.0)
            ti[row, m, k] = t_ice
            ts[row, m, k] = t_isg
            ok[row, m, k] = good
