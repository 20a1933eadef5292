"""The rules of :mod:`emsbench.model.rules` over arrays, for numpy code: each a compiled loop of the same
scalar function (so a numpy caller and a kernel compute the same bits), reshaped to its inputs' broadcast shape.
"""

from __future__ import annotations

import numpy as np

from emsbench.compiled import _jit
from emsbench.model.rules import (
    battery_current_a,
    battery_current_dir,
    battery_loss_j,
    battery_power_limits,
    charge_drawn_as,
    chemical_power_w,
    clutch_violations,
    demand_violations,
    directional,
    effective_current_a,
    gearbox_output_w,
    interval_charge_as,
    interval_wear_at_pct,
    interval_wear_of_charge_pct,
    interval_wear_pct,
    power_tolerance_w,
    sync_stretch,
    table_electric_w,
    terminal_current_a,
    terminal_power_w,
    torque_outside_nm,
    transition_fuel_g,
)


@_jit
def _tolerance_flat(p_w, out):
    for k in range(out.size):
        out[k] = power_tolerance_w(p_w[k])


@_jit
def _current_flat(p_w, u_v, r_ohm, out):
    for k in range(out.size):
        out[k] = battery_current_a(p_w[k], u_v[k], r_ohm[k])


@_jit
def _effective_flat(i_a, coulombic_efficiency, out):
    for k in range(out.size):
        out[k] = effective_current_a(i_a[k], coulombic_efficiency)


@_jit
def _chemical_flat(i_a, u_v, coulombic_efficiency, out):
    for k in range(out.size):
        out[k] = chemical_power_w(i_a[k], u_v[k], coulombic_efficiency)


@_jit
def _loss_flat(chemical_j, terminal_j, out):
    for k in range(out.size):
        out[k] = battery_loss_j(chemical_j[k], terminal_j[k])


@_jit
def _transition_fuel_flat(ice_start, downshift_gears, shaft_fuel_g, ice_start_fuel_g, downshift_fuel_g_per_gear, out):
    for k in range(out.size):
        out[k] = transition_fuel_g(ice_start[k], downshift_gears[k], shaft_fuel_g[k], ice_start_fuel_g,
                                   downshift_fuel_g_per_gear)


@_jit
def _terminal_flat(i_a, u_v, r_ohm, out):
    for k in range(out.size):
        out[k] = terminal_power_w(i_a[k], u_v[k], r_ohm[k])


@_jit
def _charge_flat(p_w, u_v, r_dis, r_chg, dt_s, coulombic_efficiency, out):
    for k in range(out.size):
        out[k] = charge_drawn_as(p_w[k], u_v[k], r_dis[k], r_chg[k], dt_s[k], coulombic_efficiency)


@_jit
def _limits_flat(u_v, r_dis, r_chg, limits, lo, hi):
    for k in range(lo.size):
        lo[k], hi[k] = battery_power_limits(u_v[k], r_dis[k], r_chg[k], limits)


@_jit
def _sync_flat(e_sync_j, t_sync_s, p_base_w, p_lo_w, p_hi_w, dt_s, ts, peak):
    for k in range(ts.size):
        ts[k], peak[k] = sync_stretch(e_sync_j[k], t_sync_s[k], p_base_w[k], p_lo_w[k], p_hi_w[k], dt_s[k])


@_jit
def _interval_flat(p_base_w, e_sync_j, t_sync_s, dt_s, state, coulombic_efficiency, out):
    u, r_d, r_c, p_lo, p_hi = state
    for k in range(out.size):
        out[k] = interval_charge_as(p_base_w[k], e_sync_j[k], t_sync_s[k], dt_s[k],
                                    (u[k], r_d[k], r_c[k], p_lo[k], p_hi[k]), coulombic_efficiency)


@_jit
def _torque_flat(t_nm, lo_nm, hi_nm, above, below):
    for k in range(above.size):
        above[k], below[k] = torque_outside_nm(t_nm[k], lo_nm[k], hi_nm[k])


@_jit
def _clutch_flat(t_clutch_nm, neutral, slip, out):
    for k in range(t_clutch_nm.size):
        out[0, k], out[1, k] = clutch_violations(t_clutch_nm[k], neutral[k], slip[k])


@_jit
def _demand_flat(p_req_w, p_brake_w, p_shaft_inertia_w, out):
    for k in range(p_req_w.size):
        out[0, k], out[1, k], out[2, k] = demand_violations(p_req_w[k], p_brake_w[k], p_shaft_inertia_w[k])


@_jit
def _directional_flat(efficiency, x, forward, out):
    for k in range(out.size):
        out[k] = directional(efficiency[k], x[k], forward)


@_jit
def _gearbox_flat(p_in_w, spin_w, efficiency, out):
    for k in range(out.size):
        out[k] = gearbox_output_w(efficiency, p_in_w[k], spin_w[k])


@_jit
def _table_electric_flat(t_nm, w_radps, eta, out):
    for k in range(out.size):
        out[k] = table_electric_w(t_nm[k], w_radps[k], eta[k])


def _flat(*arrays):
    """The arguments as float arrays broadcast to one shape, raveled (contiguous), and that shape."""
    args = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in arrays))
    return [np.ascontiguousarray(a).ravel() for a in args], args[0].shape


def _shaped(out, shape):
    out = out.reshape(shape)
    return out if out.ndim else out[()]


def _apply(loop, arrays, *constants):
    """``loop(*flat arrays, *constants, out)`` over the arrays broadcast; ``out`` in their shape."""
    flat, shape = _flat(*arrays)
    out = np.empty(flat[0].size)
    loop(*flat, *constants, out)
    return _shaped(out, shape)


def power_tolerance_array(p_w):
    """:func:`power_tolerance_w` element by element (a float for a scalar)."""
    return _apply(_tolerance_flat, (p_w,))


def battery_current_array(p_w, u_v, r_ohm):
    """:func:`battery_current_a` element by element, every argument broadcast (a float for scalars)."""
    return _apply(_current_flat, (p_w, u_v, r_ohm))


def _flat_typed(*arrays):
    """The arguments broadcast to one shape, raveled (contiguous, their own dtypes), and that shape."""
    args = np.broadcast_arrays(*(np.asarray(a) for a in arrays))
    return [np.ascontiguousarray(a).ravel() for a in args], args[0].shape


def torque_outside_array(t_nm, lo_nm, hi_nm):
    """:func:`torque_outside_nm` element by element (the arguments broadcast): (above, below) masks."""
    (t, lo, hi), shape = _flat(t_nm, lo_nm, hi_nm)
    above, below = np.empty(t.size, dtype=bool), np.empty(t.size, dtype=bool)
    _torque_flat(t, lo, hi, above, below)
    return above.reshape(shape), below.reshape(shape)


def clutch_violations_array(t_clutch_nm, neutral, slip):
    """:func:`clutch_violations` element by element (the arguments broadcast): (neutral, slip) masks."""
    (t, nt, sl), shape = _flat_typed(np.asarray(t_clutch_nm, dtype=float), np.asarray(neutral, dtype=bool),
                                     np.asarray(slip, dtype=bool))
    out = np.empty((2, t.size), dtype=bool)
    _clutch_flat(t, nt, sl, out)
    return out[0].reshape(shape), out[1].reshape(shape)


def demand_violations_array(p_req_w, p_brake_w, p_shaft_inertia_w):
    """:func:`demand_violations` element by element (the arguments broadcast): (not met, brakes more, propels)
    masks."""
    (pr, pbk, psi), shape = _flat(p_req_w, p_brake_w, p_shaft_inertia_w)
    out = np.empty((3, pr.size), dtype=bool)
    _demand_flat(pr, pbk, psi, out)
    return out[0].reshape(shape), out[1].reshape(shape), out[2].reshape(shape)


def effective_current_array(i_a, coulombic_efficiency: float):
    """:func:`effective_current_a` element by element (a float for a scalar)."""
    return _apply(_effective_flat, (i_a,), float(coulombic_efficiency))


def chemical_power_array(i_a, u_v, coulombic_efficiency: float):
    """:func:`chemical_power_w` element by element (current and voltage broadcast)."""
    return _apply(_chemical_flat, (i_a, u_v), float(coulombic_efficiency))


def battery_loss_array(chemical_j, terminal_j):
    """:func:`battery_loss_j` element by element."""
    return _apply(_loss_flat, (chemical_j, terminal_j))


def terminal_power_array(i_a, u_v, r_ohm):
    """:func:`terminal_power_w` element by element, every argument broadcast."""
    return _apply(_terminal_flat, (i_a, u_v, r_ohm))


def transition_fuel_array(ice_start, downshift_gears, shaft_fuel_g, transitions):
    """:func:`transition_fuel_g` element by element, the first three arguments broadcast; ``transitions``: the
    vehicle's :class:`~emsbench.vehicle.params.Transitions` (the start's and the downshift's fuel)."""
    return _apply(_transition_fuel_flat, (ice_start, downshift_gears, shaft_fuel_g),
                  float(transitions.ice_start_fuel_g), float(transitions.downshift_fuel_g_per_gear))


def charge_drawn_array(p_w, u_v, r_dis_ohm, r_chg_ohm, dt_s, coulombic_efficiency: float):
    """:func:`charge_drawn_as` element by element, every argument but the efficiency broadcast."""
    return _apply(_charge_flat, (p_w, u_v, r_dis_ohm, r_chg_ohm, dt_s), float(coulombic_efficiency))


def sync_stretch_array(e_sync_j, t_sync_s, p_base_w, p_lo_w, p_hi_w, dt_s):
    """:func:`sync_stretch` element by element, every argument broadcast: (time [s], peak power [W])."""
    args, shape = _flat(e_sync_j, t_sync_s, p_base_w, p_lo_w, p_hi_w, dt_s)
    ts = np.empty(args[0].size)
    peak = np.empty(args[0].size)
    _sync_flat(*args, ts, peak)
    return _shaped(ts, shape), _shaped(peak, shape)


def interval_charge_array(p_base_w, e_sync_j, t_sync_s, dt_s, state, coulombic_efficiency: float):
    """:func:`interval_charge_as` element by element; ``state`` the five arrays (U_oc, R_dis, R_chg, p_lo,
    p_hi); every argument broadcast."""
    flat, shape = _flat(p_base_w, e_sync_j, t_sync_s, dt_s, *state)
    out = np.empty(flat[0].size)
    _interval_flat(*flat[:4], tuple(flat[4:]), float(coulombic_efficiency), out)
    return _shaped(out, shape)


def battery_power_limits_array(u_v, r_dis_ohm, r_chg_ohm, limits: np.ndarray):
    """:func:`battery_power_limits` element by element (the state broadcast): (minimum, maximum) [W]."""
    (u, r_d, r_c), shape = _flat(u_v, r_dis_ohm, r_chg_ohm)
    lo = np.empty(u.size)
    hi = np.empty(u.size)
    _limits_flat(u, r_d, r_c, limits, lo, hi)
    return _shaped(lo, shape), _shaped(hi, shape)


def directional_array(efficiency, x, forward: bool):
    """:func:`directional` element by element (efficiency and ``x`` broadcast; a float for scalars)."""
    return _apply(_directional_flat, (efficiency, x), bool(forward))


def gearbox_output_array(efficiency: float, p_in_w, spin_w):
    """:func:`gearbox_output_w` element by element (the powers broadcast; a float for scalars)."""
    return _apply(_gearbox_flat, (p_in_w, spin_w), float(efficiency))


def table_electric_array(t_nm, w_radps, eta):
    """:func:`table_electric_w` element by element, every argument broadcast."""
    return _apply(_table_electric_flat, (t_nm, w_radps, eta))


@_jit
def _wear_flat(i_a, dt_s, wear, out):
    for k in range(out.size):
        out[k] = interval_wear_pct(i_a[k], dt_s, wear)


def interval_wear_array(i_cell_a, dt_s: float, wear):
    """:func:`interval_wear_pct` element by element (``wear`` the rule's parameter tuple)."""
    return _apply(_wear_flat, (i_cell_a,), float(dt_s), wear)


@_jit
def _wear_of_charge_flat(i_eff_a, dt_s, coulombic_efficiency, n_parallel, wear, out):
    for k in range(out.size):
        out[k] = interval_wear_of_charge_pct(i_eff_a[k], dt_s, coulombic_efficiency, n_parallel, wear)


@_jit
def _terminal_current_flat(i_eff_a, coulombic_efficiency, out):
    for k in range(out.size):
        out[k] = terminal_current_a(i_eff_a[k], coulombic_efficiency)


def terminal_current_array(i_eff_a, coulombic_efficiency: float):
    """:func:`terminal_current_a` element by element."""
    return _apply(_terminal_current_flat, (i_eff_a,), float(coulombic_efficiency))


@_jit
def _wear_at_flat(i_eff_a, temp_k, dt_s, coulombic_efficiency, n_parallel, wear, out):
    for k in range(out.size):
        out[k] = interval_wear_at_pct(i_eff_a[k], temp_k[k], dt_s, coulombic_efficiency, n_parallel, wear)


def interval_wear_at_array(i_eff_a, temp_k, dt_s: float, coulombic_efficiency: float, n_parallel: float, wear):
    """:func:`interval_wear_at_pct` element by element: each interval's wear at its cells' temperature."""
    return _apply(_wear_at_flat, (i_eff_a, temp_k), float(dt_s), float(coulombic_efficiency), float(n_parallel),
                  wear)


def interval_wear_of_charge_array(i_eff_a, dt_s: float, coulombic_efficiency: float, n_parallel: float, wear):
    """:func:`interval_wear_of_charge_pct` element by element (``wear`` the rule's parameter tuple)."""
    return _apply(_wear_of_charge_flat, (i_eff_a,), float(dt_s), float(coulombic_efficiency), float(n_parallel),
                  wear)


@_jit
def _wear_of_power_flat(p_w, u_v, r_dis, r_chg, dt_s, n_parallel, wear, out):
    for k in range(out.size):
        i_a = battery_current_dir(p_w[k], u_v[k], r_dis[k], r_chg[k])
        out[k] = interval_wear_pct(i_a / n_parallel, dt_s, wear) if i_a == i_a else 0.0


def wear_of_power_array(p_batt_w, u_v, r_dis_ohm, r_chg_ohm, dt_s: float, n_parallel: float, wear):
    """Capacity loss [%] of an interval at battery power ``p_batt_w`` [W] with the battery at the state (U_oc,
    R_dis, R_chg): :func:`interval_wear_pct` at the cell's share of :func:`battery_current_dir` (0 where the
    cells cannot deliver the power)."""
    return _apply(_wear_of_power_flat, (p_batt_w, u_v, r_dis_ohm, r_chg_ohm), float(dt_s), float(n_parallel), wear)
