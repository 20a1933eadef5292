"""The heat rules: the engine's warm-up (``engine.thermal``) and the lumped heat capacity of the engine block and
the catalyst, each written once, as compiled scalar functions (numba) that the judge's loops
(:mod:`emsbench.model.thermal`) and ``global_dp``'s temperature state
(:mod:`emsbench.optimal.global_dp_thermal`) call, as :mod:`emsbench.model.rules` for the battery and the
drivetrain.

Rules here: :func:`thermostat_open_share` and :func:`engine_conductance_wpk`, the block's loss to ambient;
:func:`temperature_efficiency` and :func:`cold_fuel_factor`, a cold engine's fuel over its warm map's;
:func:`engine_heat_w`, the heat of combustion that is not brake work; :func:`lumped_step`, one interval of a
lumped heat capacity solved exactly; :func:`engine_interval` and :func:`engine_key_off`, one interval of the
block and a key-off soak; for the battery's cells (``battery.thermal``) :func:`resistance_temperature_factor`,
:func:`battery_conductance_wpk`, :func:`battery_interval`, :func:`battery_key_off` and :func:`battery_cells_step`;
for the catalyst (``engine.emissions``) :func:`catalyst_interval`.
"""

from __future__ import annotations

import math

from emsbench.compiled import _jit_inline
from emsbench.model.rules import battery_loss_j


@_jit_inline
def thermostat_open_share(temp_c, opens_c, span_c):
    """How far the thermostat is open (0 to 1) at coolant temperature ``temp_c`` [degC]: closed up to ``opens_c``,
    fully open from ``opens_c + span_c``, linear between (FASTSim 3.1's ``tstat_interp``)."""
    x = (temp_c - opens_c) / span_c
    return 0.0 if x <= 0.0 else (min(1.0, x))


@_jit_inline
def temperature_efficiency(temp_c, offset_c, lag_c, minimum):
    """The engine's efficiency coefficient at block temperature ``temp_c`` [degC]: ``max(minimum, 1 - exp(-(T -
    offset) / lag))`` (FASTSim 3.1's ``FCTempEffModelExponential``, its temperatures in kelvin: the offset here
    in degC)."""
    return max(minimum, 1.0 - math.exp(-(temp_c - offset_c) / lag_c))


@_jit_inline
def cold_fuel_factor(temp_c, thermal):
    """The fuel of a cold engine over its warm fuel map's at block temperature ``temp_c`` [degC]: the efficiency
    coefficient when warm (the thermostat fully open) over the coefficient at ``temp_c``, at least 1 (the map is
    the warm engine's).  ``thermal``: :meth:`EngineThermal.rule_parameters`."""
    _, _, _, _, _, opens_c, span_c, offset_c, lag_c, minimum = thermal
    warm = temperature_efficiency(opens_c + span_c, offset_c, lag_c, minimum)
    return max(1.0, warm / temperature_efficiency(temp_c, offset_c, lag_c, minimum))


@_jit_inline
def engine_heat_w(p_fuel_w, p_brake_w, share):
    """Heat [W] into the engine's block and coolant: ``share`` of the fuel power that is not brake work (FASTSim
    3.1's ``max_frac_from_comb``; the rest leaves with the exhaust)."""
    return share * max(p_fuel_w - p_brake_w, 0.0)


@_jit_inline
def engine_conductance_wpk(temp_c, thermal):
    """The block's heat conductance to ambient [W/K] at ``temp_c``: ``h (pi L^2 / 4) (1 + f eps)`` with ``f`` the
    thermostat's opening and ``eps`` the radiator's effectiveness (FASTSim 3.1's stopped-vehicle convection at any
    speed)."""
    _, length_m, htc_wpm2k, radiator, _, opens_c, span_c, _, _, _ = thermal
    area_m2 = math.pi * length_m * length_m / 4.0
    return htc_wpm2k * area_m2 * (1.0 + thermostat_open_share(temp_c, opens_c, span_c) * radiator)


@_jit_inline
def lumped_step(temp_c, heat_w, ambient_c, conductance_wpk, capacity_jpk, dt_s):
    """One interval of a lumped heat capacity ``C dT/dt = Q - G (T - T_amb)`` with ``Q`` and ``G`` constant over
    it, solved exactly: ``(T_end, heat lost [J])``, ``T_end = T_inf + (T - T_inf) exp(-G dt / C)`` with ``T_inf =
    T_amb + Q / G``, the loss ``G`` times the integral of ``T - T_amb`` (no loss where ``G`` is 0)."""
    if not conductance_wpk > 0.0:
        return temp_c + heat_w * dt_s / capacity_jpk, 0.0
    t_inf = ambient_c + heat_w / conductance_wpk
    decay = math.exp(-conductance_wpk * dt_s / capacity_jpk)
    t_end = t_inf + (temp_c - t_inf) * decay
    lost_j = heat_w * dt_s + (temp_c - t_inf) * (1.0 - decay) * capacity_jpk
    return t_end, lost_j


@_jit_inline
def engine_interval(temp_c, fuel_warm_gps, p_brake_w, warm_up, thermal):
    """One interval of the engine's warm-up from block temperature ``temp_c`` [degC]: ``(T_end, fuel factor, heat
    into the block [W], heat lost [J])``.  The factor (:func:`cold_fuel_factor`) and the conductance are those of
    the interval's start; the heat is the cold engine's fuel (``fuel_warm_gps`` [g/s] of the warm map times the
    factor) less the brake power ``p_brake_w`` [W] (:func:`engine_heat_w`), solved by :func:`lumped_step`.
    ``warm_up`` = (ambient [degC], dt [s], LHV [J/g], heat capacity [J/K]); ``thermal``:
    :meth:`EngineThermal.rule_parameters`."""
    ambient_c, dt_s, lhv_jpg, capacity_jpk = warm_up
    factor = cold_fuel_factor(temp_c, thermal)
    q_w = engine_heat_w(fuel_warm_gps * factor * lhv_jpg, p_brake_w, thermal[4])
    t_end, lost_j = lumped_step(temp_c, q_w, ambient_c, engine_conductance_wpk(temp_c, thermal), capacity_jpk, dt_s)
    return t_end, factor, q_w, lost_j


@_jit_inline
def engine_key_off(temp_c, soak_s, lost_j, warm_up, thermal):
    """A key-off soak of ``soak_s`` [s] after an interval: the block cools with no heat, a :func:`lumped_step` of
    ``dt`` per step with the conductance of the step's start; ``(T_end, lost_j + the heat lost [J])``; ``warm_up``
    as :func:`engine_interval`'s."""
    ambient_c, dt_s, _, capacity_jpk = warm_up
    for _ in range(int(round(soak_s / dt_s))):
        temp_c, cooled = lumped_step(temp_c, 0.0, ambient_c, engine_conductance_wpk(temp_c, thermal), capacity_jpk,
                                     dt_s)
        lost_j += cooled
    return temp_c, lost_j


@_jit_inline
def resistance_temperature_factor(temp_c, inv_t, ln_factor):
    """The cells' resistance at ``temp_c`` [degC] over the battery table's (``battery.thermal.resistance_factor``):
    Arrhenius between the given points, ``ln f`` linear in ``1 / T`` [1/K] (``inv_t`` decreasing, ``ln_factor``
    the factors' logarithms), and the end segments' law beyond them (an activation energy per segment, as a
    cell's ohmic and charge-transfer resistances follow)."""
    x = 1.0 / (temp_c + 273.15)
    n = inv_t.size
    k = 0
    while k < n - 2 and x < inv_t[k + 1]:
        k += 1
    w = (x - inv_t[k]) / (inv_t[k + 1] - inv_t[k])
    return math.exp(ln_factor[k] + w * (ln_factor[k + 1] - ln_factor[k]))


@_jit_inline
def battery_conductance_wpk(temp_c, key_on, cell):
    """The cells' conductance to ambient [W/K] at ``temp_c``: the fan's above ``fan_on_c`` while driving
    (``key_on``), else still air's (ADVISOR 2003's ``ess_th_res_on`` and ``ess_th_res_off``).  ``cell``:
    :meth:`BatteryThermal.rule_parameters`."""
    _, still_wpk, fan_wpk, fan_on_c, _, _ = cell
    return fan_wpk if key_on and temp_c > fan_on_c else still_wpk


@_jit_inline
def battery_interval(temp_c, heat_w, ambient_c, dt_s, cell):
    """One interval of the cells from ``temp_c`` [degC] with the battery's loss ``heat_w`` [W] in them:
    :func:`lumped_step` with the conductance of the interval's start (:func:`battery_conductance_wpk`, key on);
    ``(T_end, heat lost [J])``."""
    capacity_jpk = cell[0]
    return lumped_step(temp_c, heat_w, ambient_c, battery_conductance_wpk(temp_c, True, cell), capacity_jpk, dt_s)


@_jit_inline
def battery_key_off(temp_c, soak_s, lost_j, ambient_c, dt_s, cell):
    """A key-off soak of ``soak_s`` [s] after an interval: the cells cool in still air with no heat, a
    :func:`lumped_step` of ``dt_s`` per step; ``(T_end, lost_j + the heat lost [J])``."""
    for _ in range(int(round(soak_s / dt_s))):
        temp_c, cooled = lumped_step(temp_c, 0.0, ambient_c, battery_conductance_wpk(temp_c, False, cell), cell[0],
                                     dt_s)
        lost_j += cooled
    return temp_c, lost_j


@_jit_inline
def battery_cells_step(temp_c, u_v, charge_as, terminal_j, soak_s, warm_up, cell):
    """One interval of the cells (``battery.thermal``) that drew ``charge_as`` [A s] at open-circuit voltage
    ``u_v`` and terminal energy ``terminal_j`` [J]: the battery's loss (:func:`~emsbench.model.rules.battery_loss_j`)
    heats them over the interval (:func:`battery_interval`), then a key-off soak of ``soak_s`` [s] cools them
    (:func:`battery_key_off`); ``(T_end, heat [J], heat lost [J])``.  ``warm_up`` = (ambient [degC], dt [s]).  The
    judge's step (:func:`~emsbench.model.powertrain_kernels.soc_temperature_trajectory`) and ``global_dp``'s
    read-out's."""
    ambient_c, dt_s = warm_up
    heat_j = battery_loss_j(u_v * charge_as, terminal_j)
    t, lost_j = battery_interval(temp_c, heat_j / dt_s, ambient_c, dt_s, cell)
    t, lost_j = battery_key_off(t, soak_s, lost_j, ambient_c, dt_s, cell)
    return t, heat_j, lost_j


@_jit_inline
def catalyst_interval(temp_c, exhaust, soak_s, cat):
    """One interval of the catalyst from ``temp_c`` [degC], then a key-off soak of ``soak_s`` [s]: its end
    temperature.  ``exhaust`` = (fuel power, brake power [W], the exhaust's heat share, its heat flow per kelvin
    [W/K]): the exhaust's heat (:func:`engine_heat_w`) heats the catalyst and the gas leaves at its temperature,
    cooled through its conductance (:func:`lumped_step`); in the soak, no exhaust.  ``cat`` = (ambient [degC], dt
    [s], conductance [W/K], heat capacity [J/K])."""
    p_fuel_w, p_brake_w, share, exhaust_wpk = exhaust
    ambient_c, dt_s, g_wpk, capacity_jpk = cat
    t, _ = lumped_step(temp_c, engine_heat_w(p_fuel_w, p_brake_w, share), ambient_c, g_wpk + exhaust_wpk,
                       capacity_jpk, dt_s)
    for _ in range(int(round(soak_s / dt_s))):
        t, _ = lumped_step(t, 0.0, ambient_c, g_wpk, capacity_jpk, dt_s)
    return t
