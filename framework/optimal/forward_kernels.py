"""Compiled forward loop of the online ECMS (``aecms``, ``ddp_ecms_replay``, ``ddp_ecms_mpc``).

:func:`emsbench.optimal.extended.forward_ecms` steps the SoC interval by
interval: set the costate (given, or from the SoC error), evaluate the
battery at the SoC reached, take the best candidate of the interval
(:func:`~emsbench.optimal.split_kernels.ecms_step`), advance the SoC.  In
Python that cost some 20 us per interval around a 5 us kernel; here the
whole route is one loop.  The battery is
:class:`emsbench.powertrain.ScalarBattery`'s plain-float form (``np.interp``
of its curves with numpy's special cases, Python's ``min``/``max`` in the
power limits), so every number equals the Python loop's bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

from emsbench.kernels import _jit
from emsbench.optimal.split_kernels import ecms_step
from emsbench.rules import battery_power_limits


@_jit
def _py_min(a, b):
    """Python's ``min(a, b)`` of two floats: ``a`` unless ``b < a`` (a NaN ``b`` never wins)."""
    return b if b < a else a  # noqa: FURB136 (the rule spelled out: numba does not promise it)


@_jit
def _py_max(a, b):
    """Python's ``max(a, b)`` of two floats: ``a`` unless ``b > a``."""
    return b if b > a else a  # noqa: FURB136


@_jit
def _cell(xs, n, x):
    """``bisect_right(xp, x) - 1`` on the first ``n`` points of ``xs``: the last point at or below ``x``."""
    lo, hi = 0, n
    while lo < hi:
        mid = (lo + hi) // 2
        if x < xs[mid]:
            hi = mid
        else:
            lo = mid + 1
    return lo - 1


@_jit
def _curve(xs, ys, slopes, n, x):
    """``powertrain._Curve.__call__``: ``np.interp(x, xp, fp)`` of one float, numpy's special cases included."""
    if math.isnan(x):
        return x
    j = _cell(xs, n, x)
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


@_jit
def _state(xs, ys, slopes, lens, shared_axis, soc):
    """``ScalarBattery.state``: (U_oc [V], R_dis, R_chg [Ohm]) at ``soc``, one cell search for a shared axis."""
    if shared_axis and not math.isnan(soc):
        n = lens[0]
        j = _cell(xs[0], n, soc)
        if 0 <= j < n - 1 and xs[0, j] != soc:
            d = soc - xs[0, j]
            return (slopes[0, j] * d + ys[0, j], slopes[1, j] * d + ys[1, j], slopes[2, j] * d + ys[2, j])
    return (_curve(xs[0], ys[0], slopes[0], lens[0], soc), _curve(xs[1], ys[1], slopes[1], lens[1], soc),
            _curve(xs[2], ys[2], slopes[2], lens[2], soc))


@_jit
def ecms_forward(p_batt_w, feasible, p_fuel_w, allowed_idx, allowed_start, modes, kind, fuel_tr_j, lam_given,
                 feedback, soc_ref, gains, soc0, prev0, start_w, e_start_j, e_stop_j, t_sync_s, dt, q_as, ce,
                 soc_min, soc_max, xs, ys, slopes, lens, shared_axis, limits):
    """The forward ECMS over the whole route: ``extended.forward_ecms``'s loop.

    ``allowed_idx``/``allowed_start`` list each interval's allowed modes
    (``allowed_idx[allowed_start[i]:allowed_start[i + 1]]``); ``modes`` (N,)
    prescribes the mode per interval (empty: the mode is chosen with the
    transition fuel from the previous mode).  The costate is ``lam_given[i]``,
    or with ``feedback`` the SoC-feedback rule of ``aecms``: ``e = soc_ref[i] -
    soc``, ``lambda = lambda_0 + k_p e + k_i I``, ``I += e dt``, then
    ``min(max(lambda, lambda_min), lambda_max)`` (``gains`` = lambda_0, k_p,
    k_i, lambda_min, lambda_max).

    Returns (modes, candidate indices, costates, SoC (N+1,), overrides, the
    first interval without a feasible control or -1).
    """
    n = p_batt_w.shape[0]
    out_modes = np.empty(n, dtype=np.int64)
    ks = np.empty(n, dtype=np.int64)
    lam_used = np.empty(n)
    planned = np.empty(n + 1)
    prescribed = modes.size > 0
    soc = soc0
    prev = prev0
    planned[0] = soc
    overrides = 0
    integral = 0.0
    lam0, kp, ki, lam_lo, lam_hi = gains[0], gains[1], gains[2], gains[3], gains[4]
    for i in range(n):
        if feedback:
            err = soc_ref[i] - soc
            lam = lam0 + kp * err + ki * integral
            integral += err * dt
            lam = _py_min(_py_max(lam, lam_lo), lam_hi)
        else:
            lam = lam_given[i]
        lam_used[i] = lam
        u, r_d, r_c = _state(xs, ys, slopes, lens, shared_axis, soc)
        lo, hi = battery_power_limits(u, r_d, r_c, limits)
        hi = hi - start_w
        allowed = allowed_idx[allowed_start[i]:allowed_start[i + 1]]
        args = (lam, soc, u, r_d, r_c, lo, hi, start_w, e_start_j[i], e_stop_j[i], t_sync_s[i], dt, q_as, ce,
                soc_min, soc_max)
        if prescribed:
            h, m, k, charge = ecms_step(p_batt_w[i], feasible[i], p_fuel_w[i], modes[i:i + 1], kind[prev],
                                        fuel_tr_j[i, prev], False, *args)
            if not math.isfinite(h):
                h, m, k, charge = ecms_step(p_batt_w[i], feasible[i], p_fuel_w[i], allowed, kind[prev],
                                            fuel_tr_j[i, prev], False, *args)
                overrides += 1
        else:
            h, m, k, charge = ecms_step(p_batt_w[i], feasible[i], p_fuel_w[i], allowed, kind[prev],
                                        fuel_tr_j[i, prev], True, *args)
        if not math.isfinite(h):
            return out_modes, ks, lam_used, planned, overrides, i
        out_modes[i] = m
        ks[i] = k
        soc = soc - charge / q_as
        planned[i + 1] = soc
        prev = m
    return out_modes, ks, lam_used, planned, overrides, -1
