"""The numpy forms of the battery's rules, as the tests' oracles.

The package computes each rule once, in :mod:`emsbench.model.rules` (compiled scalar functions); these are the
numpy expressions those functions reproduce bit for bit, written independently, so a test that compares
a kernel with them can fail.  They live here and nowhere in the package.
"""

from __future__ import annotations

import numpy as np


def battery_ocv_r(battery, soc, p_batt_w):
    """Open-circuit voltage [V] and the resistance [ohm] for the power's direction."""
    s = np.asarray(soc, dtype=float)
    u = battery.ocv_v(s)
    r = np.where(np.asarray(p_batt_w) >= 0.0, battery.r_discharge_ohm(s), battery.r_charge_ohm(s))
    return u, r


def battery_current_from_ocv_a(p_batt_w, u_ocv_v, r_ohm):
    """Eq. 4.30: ``2 p / (u + sqrt(u^2 - 4 r p))``, NaN beyond the cells."""
    p = np.asarray(p_batt_w, dtype=float)
    disc = u_ocv_v * u_ocv_v - 4.0 * r_ohm * p
    root = np.sqrt(np.where(disc >= 0.0, disc, np.nan))
    return 2.0 * p / (u_ocv_v + root)


def battery_current_a(battery, p_batt_w, soc):
    """Eq. 4.30 at ``soc``."""
    p = np.asarray(p_batt_w, dtype=float)
    u, r = battery_ocv_r(battery, soc, p)
    return battery_current_from_ocv_a(p, u, r)


def battery_effective_current_a(battery, current_a):
    """The coulombic efficiency on charge."""
    i = np.asarray(current_a, dtype=float)
    return np.where(i >= 0.0, i, battery.coulombic_efficiency * i)


def battery_chemical_power_w(battery, current_a, soc):
    """``U_oc i_eff``, eq. 3.6 and 5.18."""
    return battery.ocv_v(np.asarray(soc, dtype=float)) * battery_effective_current_a(battery, current_a)


def battery_terminal_power_w(battery, current_a, soc):
    """``i (u - i r)``, eq. 4.29."""
    i = np.asarray(current_a, dtype=float)
    s = np.asarray(soc, dtype=float)
    r = np.where(i >= 0.0, battery.r_discharge_ohm(s), battery.r_charge_ohm(s))
    return i * (battery.ocv_v(s) - i * r)


def battery_power_limits_w(battery, soc):
    """(minimum, maximum) terminal power [W] at ``soc``: current, voltage and power limits and the
    maximum-power point."""
    s = np.asarray(soc, dtype=float)
    u = battery.ocv_v(s)
    r_d = battery.r_discharge_ohm(s)
    r_c = battery.r_charge_ohm(s)
    i_max = np.minimum.reduce([np.full_like(u, battery.discharge_current_max_a),
                               (u - battery.voltage_min_v) / r_d, u / (2.0 * r_d)])
    i_min = np.maximum(-battery.charge_current_max_a, (u - battery.voltage_max_v) / r_c)
    p_max = np.minimum(battery.discharge_power_max_w, i_max * (u - i_max * r_d))
    p_min = np.maximum(-battery.charge_power_max_w, i_min * (u - i_min * r_c))
    return p_min, p_max


def charge_as(p_w, u_v, r_dis_ohm, r_chg_ohm, dt_s, coulombic_efficiency):
    """Charge drawn [A s]: the effective current of eq. 4.30 times ``dt_s``."""
    p = np.asarray(p_w, dtype=float)
    cur = battery_current_from_ocv_a(p, u_v, np.where(p >= 0.0, r_dis_ohm, r_chg_ohm))
    return np.where(cur >= 0.0, cur, coulombic_efficiency * cur) * dt_s


def sync_stretch(e_sync_j, t_sync_s, p_base_w, p_lo_w, p_hi_w, dt_s):
    """An ERAD synchronisation's time [s] and peak power [W], stretched to the battery's limit (eq. 5.6, 5.9)."""
    room = np.where(e_sync_j > 0, p_hi_w - p_base_w, p_lo_w - p_base_w)
    big = np.abs(room) > 1e-9
    need = np.where(big, e_sync_j / np.where(big, room, 1.0), np.inf)
    ts = np.minimum(dt_s, np.maximum(t_sync_s, np.where(need > 0, need, dt_s)))
    return ts, p_base_w + e_sync_j / ts


def interval_charge_as(battery, p_base_w, e_sync_j, t_sync_s, dt, state):
    """Charge [A s] over an interval with a synchronisation (none where ``t_sync_s`` is not positive), NaN
    beyond the cells; ``state``: (U_oc, R_dis, R_chg, p_lo, p_hi)."""
    u, r_d, r_c, lo, hi = state
    ce = battery.coulombic_efficiency
    t_sync = np.asarray(t_sync_s, dtype=float)
    has = t_sync > 0
    if not np.any(has):
        return charge_as(p_base_w, u, r_d, r_c, dt, ce)
    ts, peak = sync_stretch(np.where(has, e_sync_j, 0.0), np.where(has, t_sync, dt), p_base_w, lo, hi, dt)
    ts = np.where(has, ts, 0.0)
    return charge_as(p_base_w, u, r_d, r_c, dt - ts, ce) + np.where(has, charge_as(peak, u, r_d, r_c, ts, ce), 0.0)
