"""Compiled kernel of the battery trajectory (thesis 4.27-4.30, 5.6): the fixed-point sweeps of the SoC.

:func:`emsbench.powertrain.battery_trajectory` solves soc[i+1] = soc[i] -
q(soc[i]) as a fixed point over the whole horizon: a few sweeps, each
evaluating the battery (U_oc and the resistances by ``np.interp``, the power
limits, the ERAD synchronisation stretch) on every interval.  In numpy that
is some forty calls per sweep on arrays of one route; here a sweep is one
loop.  The operations are numpy's (its ``interp`` with its special cases,
``minimum``/``maximum`` with their NaN and tie rules, the cumulative sum in
order), in the same order on the same operands, so the SoC is bit for bit
the numpy code's.
"""

from __future__ import annotations

import math

import numpy as np

from emsbench.kernels import _jit, np_maximum, np_minimum
from emsbench.rules import (battery_current_dir, battery_power_limits, current_at, discriminant,
                            effective_current_a, sync_stretch)


@_jit
def _charge(u, r_d, r_c, pb, has_sync, ts, e, dt, ce, limits):
    """Charge [A s] drawn over an interval with the battery at (U_oc, R_dis, R_chg), and whether the cells fell
    short: ``battery_trajectory``'s ``charge_at`` (with ``sync_at``) for one interval of base power ``pb``
    [W], synchronisation time ``ts`` [s] and energy ``e`` [J]."""
    if has_sync:  # sync_stretch at the battery's limits
        p_lo, p_hi = battery_power_limits(u, r_d, r_c, limits)
        ts, pk = sync_stretch(e, ts, pb, p_lo, p_hi, dt)
    else:
        pk = pb
    r = r_d if pb >= 0.0 else r_c
    disc = discriminant(pb, u, r)
    fail = disc < 0
    if fail:  # at the cells' limit (the discriminant's rounding below zero taken as zero)
        pb = np_minimum(pb, battery_power_limits(u, r_d, r_c, limits)[1])
        disc = np_maximum(discriminant(pb, u, r), 0.0)
    q = effective_current_a(current_at(pb, u, disc), ce) * (dt - ts)
    if has_sync:
        i2 = battery_current_dir(pk, u, r_d, r_c)
        if not math.isfinite(i2):
            fail = True
            i2 = battery_current_dir(np_minimum(pk, battery_power_limits(u, r_d, r_c, limits)[1]), u, r_d, r_c)
        q += effective_current_a(i2, ce) * ts
    return q, fail


@_jit
def _sweep(soc, charge, fail, sequential, p_base, has_sync, t_sync, e_sync, dt, ce, q_as, xs, ys, slopes, lens, lim):
    """Charge of every interval at its start SoC ``soc[i]`` (``charge_at``); ``sequential``: ``soc[i + 1] =
    soc[i] - charge[i] / q_as`` as it goes (the sequential pass).

    U_oc, R_dis and R_chg are ``np.interp`` of their curves (rows of ``xs``,
    ``ys``, ``slopes``, of lengths ``lens``): the cell ``xp[j] <= s < xp[j + 1]``
    (walked from the previous interval's: the SoC moves little), numpy's
    slope ``(fp[j+1] - fp[j]) / (xp[j+1] - xp[j])`` (precomputed, as numpy
    does for short curves), ``slope (s - xp[j]) + fp[j]`` and numpy's special
    cases (below, at or above the axis, NaN).
    """
    n = p_base.size
    g0 = g1 = g2 = 0
    state = np.empty(3)
    for i in range(n):
        s = soc[i]
        for k in range(3):
            m = lens[k]
            g = g0 if k == 0 else (g1 if k == 1 else g2)
            if math.isnan(s):
                state[k] = s
                continue
            if xs[k, g] <= s:
                while g + 1 < m and xs[k, g + 1] <= s:
                    g += 1
            else:
                while g >= 0 and xs[k, g] > s:
                    g -= 1
            if g < 0:
                y = ys[k, 0]
                g = 0
            elif g >= m - 1 or xs[k, g] == s:
                y = ys[k, g]
            else:
                y = slopes[k, g] * (s - xs[k, g]) + ys[k, g]
                if math.isnan(y):  # NaN in one direction: the other, as numpy
                    y = slopes[k, g] * (s - xs[k, g + 1]) + ys[k, g + 1]
                    if math.isnan(y) and ys[k, g] == ys[k, g + 1]:
                        y = ys[k, g]
            state[k] = y
            if k == 0:
                g0 = g
            elif k == 1:
                g1 = g
            else:
                g2 = g
        charge[i], fail[i] = _charge(state[0], state[1], state[2], p_base[i], has_sync[i], t_sync[i], e_sync[i], dt,
                                     ce, lim)
        if sequential:
            soc[i + 1] = s - charge[i] / q_as


@_jit
def soc_trajectory(p_base, has_sync, t_sync, e_sync, dt, s0, soc_guess, q_as, ce, xs, ys, lens, limits):
    """SoC (N+1,), charge [A s] (N,) and cap failures (N,) of ``battery_trajectory``, from ``soc_guess``.

    The fixed point as numpy swept it: ``charge_at(soc[:-1])``, ``soc[1:] =
    s0 - cumsum(charge) / q_as``, until the largest change is at most 1e-14
    (at most 80 sweeps, then the sequential pass), and a last sweep.
    ``xs``, ``ys`` (3, L) hold the curves of U_oc, R_dis and R_chg over SoC
    (``lens`` points each), ``limits`` the battery's current, voltage and power limits.
    """
    slopes = np.zeros((3, xs.shape[1]))
    for k in range(3):
        for j in range(lens[k] - 1):
            slopes[k, j] = (ys[k, j + 1] - ys[k, j]) / (xs[k, j + 1] - xs[k, j])
    lim = (limits[0], limits[1], limits[2], limits[3], limits[4], limits[5])
    n = p_base.size
    soc = soc_guess.copy()
    soc[0] = s0
    charge = np.empty(n)
    fail = np.zeros(n, dtype=np.bool_)
    new = np.empty(n + 1)
    converged = False
    for _ in range(80):
        _sweep(soc, charge, fail, False, p_base, has_sync, t_sync, e_sync, dt, ce, q_as, xs, ys, slopes, lens, lim)
        new[0] = s0
        cum = 0.0
        delta = abs(new[0] - soc[0])
        for i in range(n):
            cum = charge[i] if i == 0 else cum + charge[i]
            new[i + 1] = s0 - cum / q_as
            d = abs(new[i + 1] - soc[i + 1])
            if math.isnan(d) or d > delta or math.isnan(delta):
                delta = d if not math.isnan(delta) else delta
        soc[:] = new
        if delta <= 1e-14:
            converged = True
            break
    if not converged:  # the sequential pass
        _sweep(soc, charge, fail, True, p_base, has_sync, t_sync, e_sync, dt, ce, q_as, xs, ys, slopes, lens, lim)
    _sweep(soc, charge, fail, False, p_base, has_sync, t_sync, e_sync, dt, ce, q_as, xs, ys, slopes, lens, lim)
    cum = 0.0
    for i in range(n):
        cum = charge[i] if i == 0 else cum + charge[i]
        soc[i + 1] = s0 - cum / q_as
    return soc, charge, fail
