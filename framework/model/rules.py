"""The physics rules of the battery and of the drivetrain's losses, each written once, as compiled scalar
functions (numba).

Every loop of the package that needs one of these rules calls the function here: the compiled kernels
call it directly (numba inlines it), numpy code calls it through the compiled loops at the bottom of this
module (one element at a time, the same machine code), and the plain-float code of
:class:`emsbench.model.powertrain.ScalarBattery` calls the compiled function itself.  A numpy form of a rule may
exist in the tests, as their oracle, and nowhere else.

Each function performs the floating-point operations of the numpy expression named in its docstring, in
that order, with numpy's division (no ``ZeroDivisionError``) and numpy's ``minimum``/``maximum`` NaN and
tie rules (:func:`emsbench.compiled.np_minimum`), so that compiled and numpy callers agree bit for bit.

Rules here (thesis equation numbers):

- :func:`power_tolerance_w`, the tolerance of a power balance in the operating point's checks, and those
  checks: :func:`torque_outside_nm` (the torque limits), :func:`clutch_violations` (neutral, the slipping
  launch element), :func:`demand_violations` (the wheel demand), and :func:`crank_side_violated`, all of
  them for one engine-mode control;
- :func:`battery_current_a`, eq. 4.30: ``i = 2 p / (u + sqrt(u^2 - 4 r p))``, NaN beyond the cells; its
  parts :func:`discriminant` and :func:`current_denominator`, and :func:`battery_current_dir` with the
  resistance chosen by the power's direction;
- :func:`effective_current_a`, the coulombic efficiency on charge (eq. 4.27);
- :func:`charge_drawn_as`, the charge drawn at a constant power over a time (4.27, 4.30);
- :func:`chemical_power_w`, the electrochemical power ``U_oc i_eff`` (3.6, 5.18), and
  :func:`terminal_power_w`, ``i (u - i r)`` (4.29);
- :func:`battery_state`, the open-circuit voltage and the resistances at a SoC (``np.interp`` of their
  curves, :mod:`emsbench.model.lookup`), and :func:`battery_at`, the state with its power limits, of a
  :class:`BatteryModel` (the battery as compiled loops take it, made by :func:`battery_model`);
- :func:`battery_power_limits`, the terminal power limits at a battery state (current, voltage, power and
  the maximum-power point);
- :func:`transition_energy_j`, the battery energy of a mode change (5.6-5.9);
- :func:`sync_stretch`, an ERAD synchronisation's time and peak power at the battery's limits (5.6, 5.9),
  and :func:`interval_charge_as`, the charge drawn over an interval with it (4.27-4.30);
- the drivetrain's losses: :func:`directional`, an efficiency applied in the direction the power flows (a
  gear mesh, the rear reduction, a belt; 5.12-5.15), :func:`gearbox_output_w`, the gearbox with its spin
  loss (5.12-5.13), and :func:`table_electric_w`, a machine's electrical power from an efficiency table;
- the cells' wear: :func:`wang_loss_pct`, the capacity loss of Wang et al. (2011) after an Ah throughput at
  a constant C-rate, :func:`life_ah`, the throughput to end of life it implies, and :func:`interval_wear_pct`,
  one interval's capacity loss (the severity-factor form of the EMS literature).
"""

from __future__ import annotations

import math
import weakref
from typing import NamedTuple

import numpy as np

from emsbench.compiled import _jit, _jit_inline, _jit_noalloc, np_maximum, np_minimum
from emsbench.model.lookup import curve_at, curve_cell, curve_slopes, curve_value


#: a power balance's tolerance: this absolute part [W] ...
POWER_TOL_ABS_W = 1e-3
#: ... plus this fraction of the power
POWER_TOL_REL = 1e-7


@_jit_inline
def power_tolerance_w(p_w):
    """Tolerance [W] of a power balance (the operating point's feasibility): 1 mW plus 1e-7 of the power."""
    return POWER_TOL_ABS_W + POWER_TOL_REL * abs(p_w)


@_jit_inline
def transition_fuel_g(ice_start, downshift_gears, shaft_fuel_g, ice_start_fuel_g, downshift_fuel_g_per_gear):
    """The fuel [g] of a mode change (thesis 5.4): the engine start's fixed fuel where it starts (``ice_start``
    1, else 0), the downshift fuel per gear stepped down from the last engaged gear, and the fuel for the
    front shafts' kinetic energy ``shaft_fuel_g`` (:meth:`emsbench.problem.Problem.shaft_energy_charged_j`)."""
    return ice_start * ice_start_fuel_g + downshift_gears * downshift_fuel_g_per_gear + shaft_fuel_g


#: a torque's tolerance [Nm] in the operating point's checks (limits, the clutch)
TORQUE_TOL_NM = 1e-6


@_jit_inline
def torque_outside_nm(t_nm, lo_nm, hi_nm):
    """(above, below): whether a torque [Nm] lies above ``hi_nm`` or below ``lo_nm`` by more than
    :data:`TORQUE_TOL_NM` (the operating point's limit checks; NaN is neither)."""
    return t_nm > hi_nm + TORQUE_TOL_NM, t_nm < lo_nm - TORQUE_TOL_NM


@_jit_inline
def clutch_violations(t_clutch_nm, neutral, slip):
    """(neutral, slip): a net crank torque [Nm] in neutral that nothing takes, and a negative crank torque
    through a slipping launch element, beyond :data:`TORQUE_TOL_NM` (the operating point's clutch checks)."""
    return (neutral and abs(t_clutch_nm) > TORQUE_TOL_NM), (slip and t_clutch_nm < -TORQUE_TOL_NM)


@_jit_inline
def demand_violations(p_req_w, p_brake_w, p_shaft_inertia_w):
    """(not met, brakes more, propels): the operating point's wheel-demand checks of the brakes' share
    ``p_brake_w = p_req - p_front - p_rear`` [W] within :func:`power_tolerance_w` of the demand.

    A positive demand: the brakes take nothing, except what the decelerating shafts (their inertia power
    ``p_shaft_inertia_w`` < 0) push to the wheels beyond it, ``release = max(-p_shaft_inertia, 0)``; a
    negative demand: the actuators brake at most the demand and do not propel.
    """
    tol = power_tolerance_w(p_req_w)
    release = np_maximum(-p_shaft_inertia_w, 0.0)
    return ((p_req_w >= 0) and (p_brake_w > tol or p_brake_w < -release - tol), (p_req_w < 0) and p_brake_w > tol,
            (p_req_w < 0) and p_brake_w < p_req_w - tol)


@_jit_inline
def crank_side_violated(engine, isg, clutch, wheel):
    """Whether an engine mode's crank-side control violates a check of the operating point: ``engine`` =
    (torque, drag torque, full-load torque), ``isg`` = (torque, lower, upper limit) [Nm] (:func:`torque_outside_nm`,
    both torques finite), ``clutch`` = (the net crank torque [Nm], in neutral, slipping)
    (:func:`clutch_violations`), ``wheel`` = (demand, the brakes' share, the shafts' inertia power) [W]
    (:func:`demand_violations`)."""
    t_ice, t_min, t_max = engine
    t_isg, lo, hi = isg
    ice_hi, ice_lo = torque_outside_nm(t_ice, t_min, t_max)
    isg_hi, isg_lo = torque_outside_nm(t_isg, lo, hi)
    neutral, slip = clutch_violations(clutch[0], clutch[1], clutch[2])
    not_met, brakes, propels = demand_violations(wheel[0], wheel[1], wheel[2])
    return (ice_hi or ice_lo or isg_hi or isg_lo or not (math.isfinite(t_ice) and math.isfinite(t_isg)) or neutral
            or slip or not_met or brakes or propels)


@_jit_inline
def discriminant(p_w, u_v, r_ohm):
    """``u^2 - 4 r p`` of eq. 4.30 for terminal power ``p_w`` [W], open-circuit voltage ``u_v`` [V] and
    internal resistance ``r_ohm`` [Ohm]; negative beyond what the cells can deliver."""
    return u_v * u_v - 4.0 * r_ohm * p_w


@_jit_inline
def current_denominator(u_v, disc):
    """``u + sqrt(disc)`` of eq. 4.30 (NaN where ``disc`` is negative or NaN): the battery current is
    ``2 p`` over it."""
    return u_v + (math.sqrt(disc) if disc >= 0.0 else math.nan)


@_jit_inline
def current_at(p_w, u_v, disc):
    """Battery current [A] of eq. 4.30 with its discriminant ``disc`` known: ``2 p / (u + sqrt(disc))``, the
    numerically stable form of ``(u - sqrt(u^2 - 4 r p)) / (2 r)``."""
    return np.true_divide(2.0 * p_w, current_denominator(u_v, disc))


@_jit_inline
def battery_current_a(p_w, u_v, r_ohm):
    """Battery current [A] for terminal power ``p_w`` [W] (positive: discharge), thesis eq. 4.30; NaN where
    the power exceeds what the cells can deliver (``u^2 < 4 r p``)."""
    return current_at(p_w, u_v, discriminant(p_w, u_v, r_ohm))


@_jit_inline
def battery_current_dir(p_w, u_v, r_dis_ohm, r_chg_ohm):
    """:func:`battery_current_a` with the discharge resistance for ``p_w >= 0``, else the charge
    resistance."""
    return battery_current_a(p_w, u_v, r_dis_ohm if p_w >= 0.0 else r_chg_ohm)


@_jit_inline
def effective_current_a(i_a, coulombic_efficiency):
    """Current [A] that changes the stored charge: ``i`` on discharge, ``eta_c i`` on charge (eq. 4.27)."""
    return i_a if i_a >= 0.0 else coulombic_efficiency * i_a


@_jit_inline
def charge_drawn_as(p_w, u_v, r_dis_ohm, r_chg_ohm, dt_s, coulombic_efficiency):
    """Charge [A s] drawn at terminal power ``p_w`` [W] over ``dt_s`` [s]: the effective current of eq. 4.30
    times the time (NaN beyond the cells)."""
    return effective_current_a(battery_current_dir(p_w, u_v, r_dis_ohm, r_chg_ohm), coulombic_efficiency) * dt_s


@_jit_inline
def chemical_power_w(i_a, u_v, coulombic_efficiency):
    """Electrochemical power ``P_ech = U_oc i_eff`` [W] at battery current ``i_a`` [A], eq. 3.6 and 5.18."""
    return u_v * effective_current_a(i_a, coulombic_efficiency)


@_jit_inline
def battery_loss_j(chemical_j, terminal_j):
    """The battery's loss [J] over an interval, the heat in its cells: the electrochemical energy drawn
    (``U_oc`` times the charge, eq. 4.27 and 5.18) less the terminal energy (negative on charge: the charge
    stored is less than the energy put in)."""
    return chemical_j - terminal_j


@_jit_inline
def terminal_power_w(i_a, u_v, r_ohm):
    """Terminal power [W] at current ``i_a`` [A]: ``i (u - i r)``, eq. 4.29."""
    return i_a * (u_v - i_a * r_ohm)


@_jit_inline
def battery_power_limits(u, r_d, r_c, limits):
    """(minimum, maximum) terminal power [W] at the battery state (U_oc [V], R_dis, R_chg [Ohm]).

    ``limits``: the discharge current [A], minimum voltage [V], charge current [A], maximum voltage [V],
    discharge and charge power [W] limits.  ``i_max = min(I_dis, (u - V_min) / r_d, u / (2 r_d))`` (the last:
    the maximum-power point beyond which eq. 4.30 has no solution), ``i_min = max(-I_chg, (u - V_max) / r_c)``,
    ``p_max = min(P_dis, i_max (u - i_max r_d))``, ``p_min = max(-P_chg, i_min (u - i_min r_c))``, with
    numpy's minimum and maximum (a NaN state gives NaN limits).
    """
    i_dis, v_min, i_chg, v_max, p_dis, p_chg = limits
    i_max = np_minimum(np_minimum(i_dis, (u - v_min) / r_d), u / (2.0 * r_d))
    i_min = np_maximum(-i_chg, (u - v_max) / r_c)
    return np_maximum(-p_chg, terminal_power_w(i_min, u, r_c)), np_minimum(p_dis, terminal_power_w(i_max, u, r_d))


class BatteryModel(NamedTuple):
    """The battery as the compiled loops take it (:func:`battery_model`): its curves over SoC, its limits,
    its capacity and its coulombic efficiency."""

    xs: np.ndarray  #: (3, L) the SoC points of the U_oc [V], R_dis and R_chg [Ohm] curves (zero-padded)
    ys: np.ndarray  #: (3, L) their values
    slopes: np.ndarray  #: (3, L) numpy's interpolation slopes of each curve (:func:`emsbench.model.lookup.curve_slopes`)
    lens: np.ndarray  #: (3,) the number of points of each curve
    shared_axis: bool  #: whether the three curves share one SoC axis (one cell search for all three)
    limits: tuple  #: the six limits of :func:`battery_power_limits` (:func:`battery_limits`)
    capacity_as: float  #: [A s]
    coulombic_efficiency: float


def battery_limits(battery) -> np.ndarray:
    """A battery's six limits in the order :func:`battery_power_limits` takes them: discharge current [A],
    minimum voltage [V], charge current [A], maximum voltage [V], discharge and charge power [W]."""
    return np.array([battery.discharge_current_max_a, battery.voltage_min_v, battery.charge_current_max_a,
                     battery.voltage_max_v, battery.discharge_power_max_w, battery.charge_power_max_w], dtype=float)


_MODELS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def battery_model(battery) -> BatteryModel:
    """A :class:`emsbench.vehicle.params.Battery` as a :class:`BatteryModel` (made once per battery: a battery
    is immutable)."""
    model = _MODELS.get(battery)
    if model is None:
        model = _MODELS[battery] = _battery_model(battery)
    return model


def _battery_model(battery) -> BatteryModel:
    curves = (battery.ocv_v, battery.r_discharge_ohm, battery.r_charge_ohm)
    lens = np.array([c.x.size for c in curves], dtype=np.int64)
    xs, ys, slopes = (np.zeros((3, int(lens.max()))) for _ in range(3))
    for k, c in enumerate(curves):
        xs[k, :c.x.size], ys[k, :c.x.size] = c.x, c.y
        slopes[k, :c.x.size - 1] = curve_slopes(c.x, c.y)
    shared = all(c.x.size == curves[0].x.size and np.array_equal(c.x, curves[0].x) for c in curves)
    return BatteryModel(xs, ys, slopes, lens, bool(shared), tuple(float(v) for v in battery_limits(battery)),
                        float(battery.capacity_as), float(battery.coulombic_efficiency))


@_jit_noalloc
def battery_state(xs, ys, slopes, lens, shared_axis, soc):
    """(U_oc [V], R_dis, R_chg [Ohm]) at ``soc``: ``np.interp`` of the three curves (rows of ``xs``, ``ys``,
    ``slopes``, ``lens`` points each; :func:`emsbench.model.lookup.curve_at`), one cell search for a shared axis."""
    if shared_axis and not math.isnan(soc):
        n = lens[0]
        j = curve_cell(xs[0], n, soc)
        return (curve_value(xs[0], ys[0], slopes[0], n, j, soc), curve_value(xs[1], ys[1], slopes[1], n, j, soc),
                curve_value(xs[2], ys[2], slopes[2], n, j, soc))
    return (curve_at(xs[0], ys[0], slopes[0], lens[0], soc), curve_at(xs[1], ys[1], slopes[1], lens[1], soc),
            curve_at(xs[2], ys[2], slopes[2], lens[2], soc))


@_jit_noalloc
def battery_at(bat, soc):
    """(U_oc [V], R_dis, R_chg [Ohm], minimum and maximum terminal power [W]) of the :class:`BatteryModel`
    ``bat`` at ``soc``: :func:`battery_state` and :func:`battery_power_limits`."""
    u, r_d, r_c = battery_state(bat.xs, bat.ys, bat.slopes, bat.lens, bat.shared_axis, soc)
    p_min, p_max = battery_power_limits(u, r_d, r_c, bat.limits)
    return u, r_d, r_c, p_min, p_max


@_jit
def chemical_power(p_batt_w, feasible, u_v, r_dis_ohm, r_chg_ohm, coulombic_efficiency):
    """P_ech [W] of split candidates (N, M, K) with the battery's U_oc and resistances per interval (N,):
    :func:`chemical_power_w` at the current of ``feasible ? p_batt : 0`` where feasible and the current finite,
    else +inf (eq. 5.18)."""
    n, m, k = p_batt_w.shape
    out = np.empty((n, m, k))
    for i in range(n):
        u = u_v[i]
        r_d = r_dis_ohm[i]
        r_c = r_chg_ohm[i]
        for j in range(m):
            for c in range(k):
                ok = feasible[i, j, c]
                cur = battery_current_dir(p_batt_w[i, j, c] if ok else 0.0, u, r_d, r_c)
                out[i, j, c] = chemical_power_w(cur, u, coulombic_efficiency) if ok and math.isfinite(cur) else np.inf
    return out


@_jit_inline
def sync_stretch(e_sync_j, t_sync_s, p_base_w, p_lo_w, p_hi_w, dt_s):
    """(time [s], battery peak power [W]) of an ERAD synchronisation (eq. 5.6, 5.9).

    The rotor's energy ``e_sync_j`` (> 0 on a start, < 0 on a shutdown) is delivered in the ERAD's own
    synchronisation time ``t_sync_s`` on top of the base power; where the battery's power limit
    ``p_lo_w``/``p_hi_w`` cannot take that, the synchronisation takes as long as the limit needs, at most the
    interval ``dt_s``: ``room = (e > 0 ? hi : lo) - base``, ``need = e / room`` (inf where ``|room| <= 1e-9``),
    ``ts = min(dt, max(t_sync, need > 0 ? need : dt))``, peak ``base + e / ts``.
    """
    room = p_hi_w - p_base_w if e_sync_j > 0 else p_lo_w - p_base_w
    need = np.true_divide(e_sync_j, room) if abs(room) > 1e-9 else np.inf
    a = need if need > 0 else dt_s
    # numpy's maximum and minimum (a NaN wins) as selects, so that loops over it stay branch-free: ties
    # cannot differ here (the times are positive)
    ts = t_sync_s if (t_sync_s >= a or t_sync_s != t_sync_s) else a
    ts = dt_s if (dt_s <= ts or dt_s != dt_s) else ts
    return ts, p_base_w + np.true_divide(e_sync_j, ts)


@_jit_inline
def interval_charge_as(p_base_w, e_sync_j, t_sync_s, dt_s, state, coulombic_efficiency):
    """Charge [A s] drawn over an interval at base power ``p_base_w`` [W] (the machines, the auxiliaries and
    an engine start's energy spread over the interval) with an ERAD synchronisation of ``e_sync_j`` [J] in
    ``t_sync_s`` [s] (none where ``t_sync_s`` is not positive), eq. 4.27-4.30 and 5.6; NaN where the cells
    cannot deliver it.

    ``state``: the battery's ``(U_oc, R_dis, R_chg, p_lo, p_hi)`` at the interval-start SoC.  Without a
    synchronisation ``charge(base, dt)``, else ``charge(base, dt - ts) + charge(peak, ts)`` with
    :func:`sync_stretch`'s time and peak.
    """
    u, r_d, r_c, p_lo, p_hi = state
    if not t_sync_s > 0:
        return charge_drawn_as(p_base_w, u, r_d, r_c, dt_s, coulombic_efficiency)
    ts, peak = sync_stretch(e_sync_j, t_sync_s, p_base_w, p_lo, p_hi, dt_s)
    return (charge_drawn_as(p_base_w, u, r_d, r_c, dt_s - ts, coulombic_efficiency)
            + charge_drawn_as(peak, u, r_d, r_c, ts, coulombic_efficiency))


@_jit_inline
def transition_energy_j(ice_start, erad_start, erad_stop, e_ice_start_j, e_erad_start_j, e_erad_stop_j):
    """Battery terminal energy [J] of a mode change, eq. 5.6-5.9: the engine start's energy and the ERAD's
    synchronisation energy on a start or a shutdown; the flags ``ice_start``, ``erad_start``, ``erad_stop``
    as 1.0/0.0: ``(ice e_ice + start e_start) + stop e_stop`` (``0.0 x`` kept: -0.0 for negative x)."""
    return (ice_start * e_ice_start_j + erad_start * e_erad_start_j) + erad_stop * e_erad_stop_j


@_jit
def transition_energy_table(ice_start, erad_start, erad_stop, e_ice_start_j, e_start_j, e_stop_j):
    """:func:`transition_energy_j` of every mode change (M, M) at every interval: (K, M, M) [J].

    ``ice_start``, ``erad_start``, ``erad_stop``: (M, M) flags as 1.0/0.0 (numpy's cast of the booleans);
    ``e_ice_start_j`` [J] the engine start's energy; ``e_start_j``/``e_stop_j`` (K,) [J] the synchronisation
    energies of the intervals.
    """
    k_n = e_start_j.size
    m = ice_start.shape[0]
    out = np.empty((k_n, m, m))
    for k in range(k_n):
        es = e_start_j[k]
        et = e_stop_j[k]
        for a in range(m):
            for b in range(m):
                out[k, a, b] = transition_energy_j(ice_start[a, b], erad_start[a, b], erad_stop[a, b],
                                                   e_ice_start_j, es, et)
    return out


# ---------------------------------------------------------------- the drivetrain's losses


@_jit_inline
def directional(efficiency, x, forward):
    """``x`` through a stage of ``efficiency`` in the direction it flows (eq. 5.12-5.15).

    ``forward``: what comes out for ``x`` put in, ``efficiency x`` when ``x >= 0`` and ``x / efficiency``
    when it flows back (numpy: ``np.where(x >= 0, efficiency * x, x / efficiency)``); else what must go in
    for ``x`` out (``np.where(x >= 0, x / efficiency, efficiency * x)``).  ``x`` is a power [W] or, for a
    belt, a torque [Nm].
    """
    if x >= 0.0:
        return efficiency * x if forward else np.true_divide(x, efficiency)
    return np.true_divide(x, efficiency) if forward else efficiency * x


@_jit_inline
def gearbox_output_w(efficiency, p_in_w, spin_w):
    """Wheel-side power [W] of the gearbox for input power ``p_in_w``, eq. 5.12-5.13: the spin loss ``spin_w``
    (``spin_loss_nm * omega_in``) taken at the input first, then :func:`directional`."""
    return directional(efficiency, p_in_w - spin_w, True)


@_jit_inline
def table_electric_w(t_nm, w_radps, eta):
    """A machine's electrical power [W] at torque ``t_nm`` and speed ``w_radps`` with efficiency ``eta``
    (DPM's machine model): ``T w / eta`` motoring (``T >= 0``, the torque's sign: at standstill the power is
    zero either way), ``T w eta`` generating."""
    p_mech_w = t_nm * w_radps
    return np.true_divide(p_mech_w, eta) if t_nm >= 0.0 else p_mech_w * eta


#: the gas constant [J/(mol K)] of Wang et al.'s Arrhenius term
GAS_CONSTANT_JPMOLK = 8.314


@_jit_inline
def wang_loss_pct(ah, c_rate, temp_k, factor, ea_jpmol, alpha_jpmol, z):
    """Capacity loss [%] of a cell after ``ah`` [Ah] of throughput at a constant C-rate (Wang et al., J. Power
    Sources 196 (2011) 3942, graphite/LiFePO4): ``B exp(-(E_a - alpha C) / (R T)) Ah^z``, ``factor`` = B at that
    C-rate."""
    return factor * math.exp(-(ea_jpmol - alpha_jpmol * c_rate) / (GAS_CONSTANT_JPMOLK * temp_k)) * ah ** z


@_jit_inline
def life_ah(c_rate, temp_k, factor, ea_jpmol, alpha_jpmol, z, end_of_life_pct):
    """Throughput [Ah] of a cell to its end of life (a capacity loss of ``end_of_life_pct``) at a constant C-rate:
    :func:`wang_loss_pct` solved for Ah."""
    return (end_of_life_pct / (factor * math.exp(-(ea_jpmol - alpha_jpmol * c_rate)
                                                 / (GAS_CONSTANT_JPMOLK * temp_k)))) ** (1.0 / z)


@_jit_inline
def interval_wear_pct(i_cell_a, dt_s, wear):
    """Capacity loss [%] of one interval at cell current ``i_cell_a`` [A] for ``dt_s``: the interval's share of the
    throughput to end of life at its C-rate, times the end-of-life loss (the severity-factor form of the EMS
    literature; Ebbesen, Elbert and Guzzella 2012: a step wears |I| dt / (2 N Q) of the life, N = life / Q).

    Wang et al.'s Ah counts the charge of the discharges (cycle number x depth of discharge x capacity), so
    half of the current's throughput in both directions counts; their cells' capacity is taken as 2 Ah (the
    paper's basis for the C-rate and the Ah of its Table 3), and a cell of another capacity is scaled to it.

    ``wear`` = (model, cell capacity [Ah], reference cell capacity [Ah], temperature [K], end-of-life loss [%],
    E_a, alpha, z [Wang], constant life [Ah] (model 2), the C-rates and factors B of the pre-exponential curve
    and its slopes, their number); model 0 is none, 1 Wang et al., 2 a constant throughput to end of life (of
    discharges, as Wang's Ah).
    """
    model, q_ah, q_ref_ah, temp_k, eol_pct, ea, alpha, z, life_const_ah, xs, ys, slopes, n = wear
    if model == 0:
        return 0.0
    ah = 0.5 * abs(i_cell_a) * dt_s / 3600.0
    if model == 2:
        return eol_pct * ah / life_const_ah
    c_rate = abs(i_cell_a) / q_ah
    factor = curve_at(xs, ys, slopes, n, c_rate)
    return eol_pct * (ah * q_ref_ah / q_ah) / life_ah(c_rate, temp_k, factor, ea, alpha, z, eol_pct)


@_jit_inline
def interval_wear_of_charge_pct(i_eff_a, dt_s, coulombic_efficiency, n_parallel, wear):
    """Capacity loss [%] of one interval whose mean effective current (the charge drawn over ``dt_s``, eq. 4.27:
    the coulombic efficiency inside it on charge) is ``i_eff_a`` [A]: :func:`interval_wear_pct` at the cell's
    share of the terminal current (``i_eff / eta`` on charge, over ``n_parallel`` strings).  The judge's wear of
    an interval and the global optimum's wear stage cost."""
    return interval_wear_pct(terminal_current_a(i_eff_a, coulombic_efficiency) / n_parallel, dt_s, wear)


@_jit_inline
def interval_wear_at_pct(i_eff_a, temp_k, dt_s, coulombic_efficiency, n_parallel, wear):
    """:func:`interval_wear_of_charge_pct` with the cells at ``temp_k`` [K] (``battery.thermal``) instead of the
    wear model's constant temperature: the judge's wear of an interval at its start temperature."""
    at = (wear[0], wear[1], wear[2], temp_k, wear[4], wear[5], wear[6], wear[7], wear[8], wear[9], wear[10],
          wear[11], wear[12])
    return interval_wear_of_charge_pct(i_eff_a, dt_s, coulombic_efficiency, n_parallel, at)


@_jit_inline
def terminal_current_a(i_eff_a, coulombic_efficiency):
    """The battery's terminal current [A] of an effective current ``i_eff_a`` [A] (eq. 4.27: the SoC moves by
    ``eta i`` on charge): ``i_eff / eta`` on charge, ``i_eff`` on discharge."""
    return i_eff_a / coulombic_efficiency if i_eff_a < 0 else i_eff_a
