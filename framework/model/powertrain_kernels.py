"""Compiled kernel of the battery trajectory (thesis 4.27-4.30, 5.6): the fixed-point sweeps of the SoC.

:func:`emsbench.model.powertrain.battery_trajectory` solves soc[i+1] = soc[i] -
q(soc[i]) as a fixed point over the whole horizon: a few sweeps, each
evaluating the battery (U_oc and the resistances by ``np.interp``, in
:func:`emsbench.model.lookup.curve_value`, the power
limits, the ERAD synchronisation stretch) on every interval.  In numpy that
is some forty calls per sweep on arrays of one route; here a sweep is one
loop.  The operations are numpy's (its ``interp`` with its special cases,
``minimum``/``maximum`` with their NaN and tie rules, the cumulative sum in
order), in the same order on the same operands, so the SoC is bit for bit
the numpy code's.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from emsbench.compiled import _jit, _jit_inline, _jit_noalloc, np_maximum, np_minimum
from emsbench.model.heat_rules import battery_cells_step, resistance_temperature_factor
from emsbench.model.lookup import curve_cell_near, curve_value
from emsbench.model.rules import (
    battery_current_dir,
    battery_loss_j,
    battery_power_limits,
    current_at,
    discriminant,
    effective_current_a,
    sync_stretch,
)


class BatteryLoad(NamedTuple):
    """What the battery is asked for interval by interval (:func:`soc_trajectory`)."""

    p_base_w: np.ndarray  #: (N,) steady terminal power (machines, auxiliaries, engine start)
    has_sync: np.ndarray  #: (N,) whether the interval has an ERAD synchronisation
    t_sync_s: np.ndarray  #: (N,) its time, min(dt_sync, dt) (0: none)
    e_sync_j: np.ndarray  #: (N,) its energy (> 0 start, < 0 shutdown)
    dt_s: float  #: the interval's length


@_jit
def interval_charge(state, pb, sync, dt, cells):
    """Charge [A s] drawn over an interval with the battery at ``state`` = (U_oc, R_dis, R_chg), and whether the
    cells fell short: ``battery_trajectory``'s ``charge_at`` (with ``sync_at``) for one interval of base power
    ``pb`` [W] and ``sync`` = (has_sync, time [s], energy [J]) of its synchronisation; ``cells`` = (the
    coulombic efficiency, the six limits of :func:`~emsbench.model.rules.battery_power_limits`)."""
    u, r_d, r_c = state
    has_sync, ts, e = sync
    ce, limits = cells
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


@_jit_inline
def _rows(bat):
    """The three curves' rows of a :class:`~emsbench.model.rules.BatteryModel` (U_oc, R_dis, R_chg), taken once (a
    row view made per interval costs more than the interval's look-up)."""
    return ((bat.xs[0], bat.xs[1], bat.xs[2]), (bat.ys[0], bat.ys[1], bat.ys[2]),
            (bat.slopes[0], bat.slopes[1], bat.slopes[2]), (bat.lens[0], bat.lens[1], bat.lens[2]))


@_jit_inline
def _state_near(rows, s, g):
    """``((U_oc, R_dis, R_chg), cells)`` at SoC ``s``: ``np.interp`` of the three curves
    (:func:`emsbench.model.lookup.curve_value`), each in the cell walked from ``g``, the previous interval's
    (:func:`emsbench.model.lookup.curve_cell_near`: the SoC moves little); NaN at a NaN SoC, ``g`` kept."""
    (x0, x1, x2), (y0, y1, y2), (d0, d1, d2), (n0, n1, n2) = rows
    if math.isnan(s):
        return (s, s, s), g
    g0, g1, g2 = g
    g0 = curve_cell_near(x0, n0, s, g0)
    u = curve_value(x0, y0, d0, n0, g0, s)
    g1 = curve_cell_near(x1, n1, s, g1)
    r_d = curve_value(x1, y1, d1, n1, g1, s)
    g2 = curve_cell_near(x2, n2, s, g2)
    r_c = curve_value(x2, y2, d2, n2, g2, s)
    return (u, r_d, r_c), (max(g0, 0), max(g1, 0), max(g2, 0))


@_jit_noalloc
def _sweep(soc, out, sequential, load, bat):
    """Charge of every interval at its start SoC ``soc[i]`` (``charge_at``) into ``out`` = (charge, fail);
    ``sequential``: ``soc[i + 1] = soc[i] - charge[i] / q_as`` as it goes (the sequential pass).  The battery's
    state is :func:`_state_near`'s."""
    charge, fail = out
    p_base, has_sync, t_sync, e_sync, dt = load
    q_as = bat.capacity_as
    cells = (bat.coulombic_efficiency, bat.limits)
    rows = _rows(bat)
    g = (0, 0, 0)
    for i in range(p_base.size):
        s = soc[i]
        state, g = _state_near(rows, s, g)
        charge[i], fail[i] = interval_charge(state, p_base[i], (has_sync[i], t_sync[i], e_sync[i]), dt, cells)
        if sequential:
            soc[i + 1] = s - charge[i] / q_as


@_jit
def soc_trajectory(load, s0, soc_guess, bat):
    """SoC (N+1,), charge [A s] (N,) and cap failures (N,) of ``battery_trajectory``, from ``soc_guess``.

    The fixed point as numpy swept it: ``charge_at(soc[:-1])``, ``soc[1:] =
    s0 - cumsum(charge) / q_as``, until the largest change is at most 1e-14
    (at most 80 sweeps, then the sequential pass), and a last sweep.
    ``load``: the :class:`BatteryLoad` of the intervals; ``bat``: the
    :class:`~emsbench.model.rules.BatteryModel`.
    """
    q_as = bat.capacity_as
    n = load.p_base_w.size
    soc = soc_guess.copy()
    soc[0] = s0
    charge = np.empty(n)
    fail = np.zeros(n, dtype=np.bool_)
    out = (charge, fail)
    new = np.empty(n + 1)
    converged = False
    for _ in range(80):
        _sweep(soc, out, False, load, bat)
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
        _sweep(soc, out, True, load, bat)
    _sweep(soc, out, False, load, bat)
    cum = 0.0
    for i in range(n):
        cum = charge[i] if i == 0 else cum + charge[i]
        soc[i + 1] = s0 - cum / q_as
    return soc, charge, fail


class CellTemperatures(NamedTuple):
    """The cells' temperature over a run (:func:`soc_temperature_trajectory`, ``battery.thermal``)."""

    temp_c: np.ndarray  #: (N+1,) at the intervals' boundaries [degC] (after a key-off soak)
    factor: np.ndarray  #: (N,) the resistances over the table's, at each interval's start temperature
    heat_j: np.ndarray  #: (N,) the battery's loss in the cells [J] (:func:`~emsbench.model.rules.battery_loss_j`)
    lost_j: np.ndarray  #: (N,) heat to ambient [J], a soak after the interval included


@_jit
def soc_temperature_trajectory(load, s0, soak_s, start, bat, cell):
    """SoC (N+1,), charge [A s] (N,), cap failures (N,) and the :class:`CellTemperatures` of a run whose cells warm
    (``battery.thermal``): interval by interval, the battery's state at the interval-start SoC with both
    resistances times :func:`~emsbench.model.heat_rules.resistance_temperature_factor` at the interval-start
    temperature, the charge of :func:`interval_charge`, the loss (the chemical energy ``U_oc q`` less the terminal energy,
    the base power's and the synchronisation's) heating the cells over the interval
    (:func:`~emsbench.model.heat_rules.battery_interval`), then a key-off soak's cooling
    (:func:`~emsbench.model.heat_rules.battery_key_off`, ``soak_s`` after each interval).  ``start`` = (the cells'
    temperature, ambient [degC]); ``cell``: :meth:`BatteryThermal.rule_parameters`."""
    p_base, has_sync, t_sync, e_sync, dt = load
    t, ambient_c = start
    inv_t, ln_factor = cell[4], cell[5]
    q_as = bat.capacity_as
    cells = (bat.coulombic_efficiency, bat.limits)
    rows = _rows(bat)
    n = p_base.size
    soc = np.empty(n + 1)
    charge = np.empty(n)
    fail = np.zeros(n, dtype=np.bool_)
    temps = CellTemperatures(np.empty(n + 1), np.empty(n), np.empty(n), np.empty(n))
    soc[0] = s0
    temps.temp_c[0] = t
    g = (0, 0, 0)
    for i in range(n):
        s = soc[i]
        (u, r_d, r_c), g = _state_near(rows, s, g)
        f = resistance_temperature_factor(t, inv_t, ln_factor)
        charge[i], fail[i] = interval_charge((u, f * r_d, f * r_c), p_base[i], (has_sync[i], t_sync[i], e_sync[i]), dt,
                                     cells)
        soc[i + 1] = s - charge[i] / q_as
        terminal_j = p_base[i] * dt + (e_sync[i] if has_sync[i] else 0.0)
        t, heat_j, lost_j = battery_cells_step(t, u, charge[i], terminal_j, soak_s[i], (ambient_c, dt), cell)
        temps.factor[i], temps.heat_j[i], temps.lost_j[i], temps.temp_c[i + 1] = f, heat_j, lost_j, t
    return soc, charge, fail, temps
