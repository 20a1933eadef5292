"""Powertrain physics shared by every planner and by the judge (thesis 4.2-4.3, 5.4-5.5).

:func:`operating_point` turns actuator torques in given intervals and modes
into every path's power, with the checks that do not depend on the SoC;
:func:`battery_trajectory` charges the transitions and integrates the
SoC-dependent battery forward; :func:`sync_stretch` is the ERAD
synchronisation at the battery's power limit.  The judge
(:mod:`emsbench.model.evaluator`) and the solvers of :mod:`emsbench.optimal` use
these same functions, so planned and evaluated figures agree.  Powers in
[W], speeds in [rad/s], torques in [Nm].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from emsbench.model import powertrain_kernels, rule_arrays, rules
from emsbench.model.thermal import key_off_soaks_s
from emsbench.problem import Problem
from emsbench.vehicle import components as comp


def abs_tolerance_w(p_w):
    """Tolerance [W] of a power balance: :func:`emsbench.model.rules.power_tolerance_w` element by element."""
    return rule_arrays.power_tolerance_array(p_w)


@dataclass
class OperatingPoint:
    """Actuator and path powers of given (interval, mode, torques), with constraint checks.

    Arrays have the shape of the inputs.  ``checks`` lists
    ``(mask, constraint, value, limit)`` for every constraint that does not
    depend on the SoC; battery limits are checked by the caller at its SoC.
    """

    mode: np.ndarray
    ice_on: np.ndarray
    erad_on: np.ndarray
    gear: np.ndarray
    t_ice_nm: np.ndarray
    t_isg_nm: np.ndarray
    t_erad_nm: np.ndarray
    omega_crank_radps: np.ndarray
    omega_gbin_radps: np.ndarray
    slip: np.ndarray
    p_req_w: np.ndarray
    fuel_rate_gps: np.ndarray
    p_ice_w: np.ndarray
    p_isg_w: np.ndarray
    p_erad_w: np.ndarray
    p_isg_el_w: np.ndarray
    p_erad_el_w: np.ndarray
    p_gbin_w: np.ndarray
    p_slip_w: np.ndarray
    p_front_w: np.ndarray
    p_rear_w: np.ndarray
    p_neutral_w: np.ndarray
    p_brake_raw_w: np.ndarray
    checks: list
    p_shaft_inertia_w: np.ndarray  # into the kinetic energy of the crankshaft, gearbox input and ERAD rotor
    p_inertia_erad_w: np.ndarray  # the ERAD rotor's part of it
    p_egb_in_w: np.ndarray  # into the rear reduction (EGB): the ERAD's shaft power less its rotor's inertia power

    @property
    def p_elec_w(self) -> np.ndarray:
        """Battery terminal power of machines and auxiliaries [W] (no transitions)."""
        return self.p_isg_el_w + self.p_erad_el_w

    def feasible(self) -> np.ndarray:
        """True where no SoC-independent constraint is violated."""
        bad = np.zeros(self.mode.shape, dtype=bool)
        for mask, *_ in self.checks:
            bad |= mask
        return ~bad


def _commanded(p: Problem, idx, mode, t_ice, t_isg, t_erad, flag):
    """The modes and torques as commanded, checked (mode in range and possible, no torque on a machine that is
    off or absent, finite), and the torques of machines that are off set to zero."""
    veh = p.vehicle
    bad_mode = (mode < 0) | (mode >= p.n_modes)
    flag(bad_mode, "mode index out of range", mode, p.n_modes - 1)
    mode = np.where(bad_mode, p.initial_mode, mode)
    t_ice, t_isg, t_erad = (np.array(t_ice, dtype=float), np.array(t_isg, dtype=float),
                            np.array(t_erad, dtype=float))
    ice_on, erad_on, gear = p.ice_on[mode], p.erad_on[mode], p.gear[mode]
    isg_on = p.isg_on[mode]  # the engine runs, or a P2 machine drives through a gear with K0 open
    flag(~p.allowed[idx, mode], "mode not possible at this speed or gear prescription", mode, -1)
    flag(~ice_on & (t_ice != 0), "engine torque while the engine is off", t_ice, 0)
    flag(~isg_on & (t_isg != 0), "ISG torque while the engine is off", t_isg, 0)
    flag(~erad_on & (t_erad != 0), "ERAD torque while the ERAD is disconnected", t_erad, 0)
    if veh.isg is None:
        flag(t_isg != 0, "ISG torque on a vehicle without ISG", t_isg, 0)
    if veh.rear is None:
        flag(t_erad != 0, "ERAD torque on a vehicle without ERAD", t_erad, 0)
    t_ice = np.where(ice_on, t_ice, 0.0)
    t_isg = np.where(isg_on & (veh.isg is not None), t_isg, 0.0)
    t_erad = np.where(erad_on & (veh.rear is not None), t_erad, 0.0)
    for name, arr in (("engine", t_ice), ("ISG", t_isg), ("ERAD", t_erad)):
        flag(~np.isfinite(arr), f"{name} torque not finite", arr, 0)
    t_ice, t_isg, t_erad = (np.nan_to_num(a) for a in (t_ice, t_isg, t_erad))
    return mode, t_ice, t_isg, t_erad, ice_on, erad_on, gear, isg_on


def _machines(veh, isg_on, erad_on, t_isg, t_erad, w_isg, w_erad, p_j_erad, flag):
    """The ISG's and the ERAD's torque limits checked, their electrical and shaft powers [W], the rear axle's
    power at the wheels [W] (eq. 5.14-5.15)."""
    shape = np.shape(t_isg)
    if veh.isg is not None:
        lo, hi = comp.machine_torque_limits_nm(veh.isg, w_isg)
        above, below = rule_arrays.torque_outside_array(t_isg, lo, hi)
        flag(isg_on & above, "ISG torque above its limit", t_isg, hi)
        flag(isg_on & below, "ISG torque below its limit", t_isg, lo)
        p_isg_el = np.where(isg_on, comp.machine_electrical_power_w(veh.isg, w_isg, t_isg), 0.0)
    else:
        p_isg_el = np.zeros(shape)
    p_isg = t_isg * w_isg
    if veh.rear is not None:
        lo, hi = comp.machine_torque_limits_nm(veh.rear.machine, w_erad)
        above, below = rule_arrays.torque_outside_array(t_erad, lo, hi)
        flag(erad_on & above, "ERAD torque above its limit", t_erad, hi)
        flag(erad_on & below, "ERAD torque below its limit", t_erad, lo)
        p_erad_el = np.where(erad_on, comp.machine_electrical_power_w(veh.rear.machine, w_erad, t_erad), 0.0)
        p_erad = t_erad * w_erad
        p_rear = np.where(erad_on, comp.reduction_output_power_w(veh.rear, p_erad - p_j_erad), 0.0)
    else:
        p_erad_el = np.zeros(shape)
        p_erad = np.zeros(shape)
        p_rear = np.zeros(shape)
    return p_isg_el, p_isg, p_erad_el, p_erad, p_rear


def operating_point(problem: Problem, idx, mode, t_ice, t_isg, t_erad, fuel: bool = True) -> OperatingPoint:
    """Evaluate actuator torques in given modes and intervals (vectorised).

    ``fuel=False`` leaves out the engine's fuel map (``fuel_rate_gps`` is
    then NaN), for a caller that needs only the powers and the checks.

    The front path is crank -> launch element (slips in 1st gear below idle)
    -> gearbox -> front wheels (eq. 5.12-5.13); the rear path ERAD -> EGB ->
    rear wheels (5.14-5.15); the brakes take what the actuators leave of a
    negative demand.  Each shaft's inertia torque acts on that shaft
    (eq. 4.11-4.20): the crankshaft's before the launch element, the gearbox
    input's before the gear mesh, the ERAD rotor's before the EGB.
    """
    p, veh = problem, problem.vehicle
    eng = veh.engine
    idx = np.asarray(idx, dtype=np.int64)
    mode = np.asarray(mode, dtype=np.int64)
    checks: list = []

    def flag(mask, name, value, limit):
        checks.append((np.asarray(mask, dtype=bool), name, value, limit))

    mode, t_ice, t_isg, t_erad, ice_on, erad_on, gear, isg_on = _commanded(p, idx, mode, t_ice, t_isg, t_erad, flag)
    if veh.lever is not None:
        return _lever_point(p, idx, mode, t_ice, t_isg, t_erad, ice_on, erad_on, gear, fuel, flag, checks)

    w_crank = p.omega_crank_radps[idx, mode]
    w_gbin = p.omega_gbin_radps[idx, mode]
    slip = p.slip[idx, mode]
    w_isg = p.omega_isg_radps[idx, mode]
    w_erad = np.where(erad_on, p.omega_erad_radps[idx], 0.0)
    p_req = p.p_req_w[idx, mode]
    # inertia power of the shafts upstream of the gear mesh and of the EGB (on their own shafts)
    tau_crank = p.tau_inertia_crank_nm[idx, mode]
    p_j_crank = p.p_inertia_crank_w[idx, mode]
    p_j_gbin = p.p_inertia_gbin_w[idx, mode]
    p_j_erad = np.where(erad_on, p.p_inertia_erad_w[idx], 0.0)

    t_min, t_max = comp.engine_torque_limits_nm(eng, w_crank)
    above, below = rule_arrays.torque_outside_array(t_ice, t_min, t_max)
    flag(ice_on & above, "engine torque above full load", t_ice, t_max)
    flag(ice_on & below, "engine torque below drag torque", t_ice, t_min)
    fuel_rate = (np.where(ice_on, comp.engine_fuel_rate_gps(eng, w_crank, t_ice), 0.0) if fuel
                 else np.full(mode.shape, np.nan))
    p_ice = t_ice * w_crank
    p_isg_el, p_isg, p_erad_el, p_erad, p_rear = _machines(veh, isg_on, erad_on, t_isg, t_erad, w_isg, w_erad,
                                                           p_j_erad, flag)

    # torque the crankshaft passes on (to the launch element and gearbox) after its own inertia torque
    t_clutch = t_ice + veh.isg_ratio * t_isg - tau_crank
    in_gear = isg_on & (gear > 0)  # the crank side (or a P2 machine alone) drives the gearbox input
    neutral_on = ice_on & (gear == 0)
    in_neutral, slip_back = rule_arrays.clutch_violations_array(t_clutch, neutral_on, slip)
    flag(in_neutral, "net crank torque in neutral (nothing takes it)", t_clutch, 0)
    flag(slip_back, "negative crank torque through a slipping launch element", t_clutch, 0)
    p_gbin = np.where(in_gear, t_clutch * w_gbin - p_j_gbin, 0.0)  # into the gear mesh
    p_slip = np.where(slip, t_clutch * (w_crank - w_gbin), 0.0)
    p_front = np.where(in_gear, comp.gearbox_output_power_w(veh.gearbox, p_gbin, w_gbin), 0.0)
    p_neutral = np.where(neutral_on, t_clutch * w_crank, 0.0)
    p_shaft_inertia = np.where(isg_on, p_j_crank, 0.0) + np.where(in_gear, p_j_gbin, 0.0) + p_j_erad

    p_brake = p_req - p_front - p_rear
    # the brakes take nothing of a positive demand, except what the decelerating shafts push to the
    # wheels beyond it (a launch element that slips passes no negative torque)
    not_met, brakes_more, propels = rule_arrays.demand_violations_array(p_req, p_brake, p_shaft_inertia)
    flag(not_met, "wheel demand not met", p_front + p_rear, p_req)
    flag(brakes_more, "actuators brake more than demanded", p_front + p_rear, p_req)
    flag(propels, "actuators propel while braking", p_front + p_rear, 0)
    return OperatingPoint(mode, ice_on, erad_on, gear, t_ice, t_isg, t_erad, w_crank, w_gbin, slip,
                          p_req, fuel_rate, p_ice, p_isg, p_erad, p_isg_el, p_erad_el, p_gbin, p_slip,
                          p_front, p_rear, p_neutral, p_brake, checks, p_shaft_inertia, p_j_erad,
                          np.where(erad_on, p_erad - p_j_erad, 0.0))


def _lever_point(p: Problem, idx, mode, t_ice, t_mg1, t_mg2, ice_on, erad_on, gear, fuel, flag, checks):
    """:func:`operating_point` of a power-split or series car (:mod:`emsbench.model.lever`).

    The engine at its mode's speed; MG1 (the generator) holds the engine's torque on the carrier and
    accelerates its rotor (the judge checks the torque balance); the ring receives the engine's share and
    MG2's torque and passes them through the ring-to-wheel gear (eq. 5.12-5.13 with no spin loss); the
    brakes take what the powertrain leaves of a negative demand, and the powertrain takes back at most the
    vehicle's ``regen_share`` of it.  In the timeseries the ISG is MG1, the ERAD MG2, the front wheels the
    driven axle and the gearbox input the ring.
    """
    from emsbench.model import lever as lv

    veh = p.vehicle
    lev = veh.lever
    w_e = p.omega_crank_radps[idx, mode]
    w_ring = p.omega_gbin_radps[idx, mode]
    w_mg1 = p.omega_isg_radps[idx, mode]
    w_mg2 = p.omega_erad_radps[idx]
    p_req = p.p_req_w[idx, mode]
    p_j_mg1 = p.p_inertia_crank_w[idx, mode]
    tau_mg1 = p.tau_inertia_crank_nm[idx, mode]
    p_j_mg2 = p.p_inertia_erad_w[idx]

    t_min, t_max = comp.engine_torque_limits_nm(veh.engine, w_e)
    above, below = rule_arrays.torque_outside_array(t_ice, t_min, t_max)
    flag(ice_on & above, "engine torque above full load", t_ice, t_max)
    flag(ice_on & below, "engine torque below drag torque", t_ice, t_min)
    fuel_rate = (np.where(ice_on, comp.engine_fuel_rate_gps(veh.engine, w_e, t_ice), 0.0) if fuel
                 else np.full(mode.shape, np.nan))
    held = lv.mg1_torque_nm(lev, t_ice, tau_mg1)
    flag(np.abs(t_mg1 - held) > rules.TORQUE_TOL_NM * (1.0 + np.abs(held)),
         "MG1 torque does not balance the engine's on the carrier", t_mg1, held)
    lo, hi, p_mg1_el = lv.machine_at_signed_speed(veh.isg, w_mg1, t_mg1)
    above, below = rule_arrays.torque_outside_array(t_mg1, lo, hi)
    flag(above, "MG1 torque above its limit", t_mg1, hi)
    flag(below, "MG1 torque below its limit", t_mg1, lo)
    lo, hi = comp.machine_torque_limits_nm(veh.rear.machine, w_mg2)
    above, below = rule_arrays.torque_outside_array(t_mg2, lo, hi)
    flag(above, "MG2 torque above its limit", t_mg2, hi)
    flag(below, "MG2 torque below its limit", t_mg2, lo)
    p_mg2_el = comp.machine_electrical_power_w(veh.rear.machine, w_mg2, t_mg2)
    p_ice = t_ice * w_e
    p_mg1 = t_mg1 * w_mg1
    p_mg2 = t_mg2 * w_mg2
    p_ring = lv.ring_power_w(lev, t_ice, w_ring, p_mg2 - p_j_mg2)
    p_wheel = comp.gearbox_output_power_w(veh.gearbox, p_ring, w_ring)
    p_shaft_inertia = p_j_mg1 + p_j_mg2
    p_brake = p_req - p_wheel
    not_met, brakes_more, propels = rule_arrays.demand_violations_array(p_req, p_brake, p_shaft_inertia)
    flag(not_met, "wheel demand not met", p_wheel, p_req)
    flag(brakes_more, "actuators brake more than demanded", p_wheel, p_req)
    flag(propels, "actuators propel while braking", p_wheel, 0)
    flag(lv.regen_exceeded(lev, p_req, p_wheel), "regenerates more than the regen share", p_wheel,
         lev.regen_share * p_req)
    zeros = np.zeros(mode.shape)
    return OperatingPoint(mode, ice_on, erad_on, gear, t_ice, t_mg1, t_mg2, w_e, w_ring, np.zeros(mode.shape, bool),
                          p_req, fuel_rate, p_ice, p_mg1, p_mg2, p_mg1_el, p_mg2_el, p_ring, zeros, p_wheel, zeros,
                          zeros, p_brake, checks, p_shaft_inertia, p_j_mg2, zeros)


@dataclass
class BatteryTrajectory:
    """Transitions and the SoC-dependent battery simulated forward (see :func:`battery_trajectory`)."""

    ice_start: np.ndarray
    erad_start: np.ndarray
    erad_stop: np.ndarray
    gear_shift: np.ndarray
    transition_fuel_g: np.ndarray
    e_ice_start_j: np.ndarray
    e_sync_j: np.ndarray
    t_sync_s: np.ndarray
    p_base_w: np.ndarray  # steady terminal power per interval (machines, aux, engine start)
    soc: np.ndarray  # (N+1,)
    i_eff_mean_a: np.ndarray
    p_batt_mean_w: np.ndarray
    chem_j: np.ndarray
    p_lo_w: np.ndarray
    p_hi_w: np.ndarray
    cap_fail: np.ndarray
    prev_mode: np.ndarray  # mode of the interval before each one (the initial mode first)
    shaft_fuel_g: np.ndarray  # the part of transition_fuel_g that pays for shaft kinetic energy
    #: the cells' temperature (battery.thermal with a soak; None: the table's resistances throughout)
    cells: powertrain_kernels.CellTemperatures | None = None


def transition_battery(p: Problem, prev, mode, interval):
    """Battery side of the mode changes ``prev`` -> ``mode`` at ``interval`` as the evaluator charges them
    (eq. 5.6-5.9; the arguments broadcast): the engine start's energy [J], spread over the interval; the ERAD
    synchronisation's energy [J] (> 0 start, < 0 shutdown) and time [s], ``min(t_sync, dt)``, both 0 where
    there is no speed to synchronise (:attr:`Problem.erad_sync_time_s` 0)."""
    erad_start, erad_stop = p.erad_start[prev, mode], p.erad_stop[prev, mode]
    e_ice = np.where(p.ice_start[prev, mode], p.vehicle.transitions.ice_start_energy_j, 0.0)
    e_sync = np.where(erad_start, p.erad_start_energy_j[interval], 0.0) + np.where(erad_stop,
                                                                                 p.erad_stop_energy_j[interval], 0.0)
    t_sync = np.where(erad_start | erad_stop, np.minimum(p.erad_sync_time_s[interval], p.dt_s), 0.0)
    return e_ice, np.where(t_sync > 0, e_sync, 0.0), t_sync


def sync_stretch(e_sync_j, t_sync_s, p_base_w, p_lo_w, p_hi_w, dt_s):
    """Synchronisation time [s] and battery peak power [W] of ERAD synchronisations (eq. 5.6, 5.9):
    :func:`emsbench.model.rules.sync_stretch` element by element.

    The rotor's energy ``e_sync_j`` (> 0 on a start, < 0 on a shutdown) is
    delivered in the ERAD's own synchronisation time ``t_sync_s`` on top of
    the interval's base power; where the battery's power limit cannot take
    that, the synchronisation takes as long as the limit needs, at most the
    interval.  Every argument broadcasts; each entry must have a
    synchronisation (``t_sync_s > 0``).
    """
    return rule_arrays.sync_stretch_array(e_sync_j, t_sync_s, p_base_w, p_lo_w, p_hi_w, dt_s)


def battery_trajectory(problem: Problem, mode, p_elec_w, soc_initial: float | None = None,
                       initial_mode: int | None = None, soc_guess=None) -> BatteryTrajectory:
    """Charge transition costs and integrate the SoC forward (thesis 4.27-4.30, 5.4).

    Transition fuel: the engine-start fuel, the downshift fuel per gear
    stepped down from the last engaged gear (:meth:`Problem.shift_sequence`)
    and the fuel for the front shafts' kinetic energy
    (:meth:`Problem.shaft_energy_charged_j`).

    Each interval's battery power is the machines' electrical power plus the
    auxiliary load plus the engine-start energy spread over the interval; an
    ERAD start or shutdown adds its synchronisation power (eq. 5.6) during the
    first ``min(dt_sync, dt)`` of the interval.  Current, OCV and resistance
    are taken at the SoC of the interval start (explicit Euler), the same
    discrete model everywhere: this function is the one integrator used by
    the evaluator and by strategies that match the evaluated SoC.

    The recursion soc[i+1] = soc[i] - q(soc[i]) is solved as a fixed point
    over the whole horizon, which converges to the sequential solution to
    round-off in a few sweeps (``soc_guess``, e.g. a planned trajectory,
    speeds it up); a sequential pass is the fallback.  The sweeps are
    compiled (:func:`emsbench.model.powertrain_kernels.soc_trajectory`, the numpy
    sweeps' operations in their order).
    """
    p, veh = problem, problem.vehicle
    bat = veh.battery
    n, dt = p.n_intervals, p.dt_s
    mode = np.asarray(mode, dtype=np.int64)
    init = p.initial_mode if initial_mode is None else initial_mode
    prev = np.concatenate(([init], mode[:-1]))
    ice_start = p.ice_start[prev, mode]
    erad_start = p.erad_start[prev, mode]
    erad_stop = p.erad_stop[prev, mode]
    downshift_gears, gear_shift = p.shift_sequence(mode, init)
    shaft_fuel_g = p.shaft_fuel_g[np.arange(n), prev, mode]
    trans_fuel_g = rule_arrays.transition_fuel_array(ice_start, downshift_gears, shaft_fuel_g, veh.transitions)
    e_ice_start, e_sync, t_sync = transition_battery(p, prev, mode, np.arange(n))
    has_sync = t_sync > 0
    p_sync = np.where(has_sync, e_sync / np.where(has_sync, t_sync, 1.0), 0.0)
    p_base = veh.aux_power_w + np.asarray(p_elec_w, dtype=float) + e_ice_start / dt
    p_peak = p_base + p_sync
    t_rest = dt - t_sync
    s0 = p.scenario.soc_initial if soc_initial is None else float(soc_initial)

    sync_idx = np.flatnonzero(has_sync)

    def sync_at(s, factor=None):
        """Synchronisation time and power at SoC ``s`` (the resistances times ``factor``, the cells'
        temperature's): where the battery cannot deliver (or take) the rotor's energy within the ERAD's own
        synchronisation time, the synchronisation takes as long as the battery's power limit needs, at most
        the interval."""
        if not sync_idx.size:
            return t_sync, p_peak, t_rest
        p_lo_s, p_hi_s = comp.battery_power_limits_w(bat, s[sync_idx],
                                                     None if factor is None else factor[sync_idx])
        ts = t_sync.copy()
        pk = p_peak.copy()
        ts[sync_idx], pk[sync_idx] = sync_stretch(e_sync[sync_idx], t_sync[sync_idx], p_base[sync_idx],
                                                  p_lo_s, p_hi_s, dt)
        return ts, pk, dt - ts

    # the fixed point over the whole horizon, its sequential fallback and the last sweep, compiled: each
    # sweep evaluates the battery (charge, current, sync stretch) on every interval at its start SoC
    soc = np.full(n + 1, s0) if soc_guess is None else np.array(soc_guess, dtype=float)
    load = powertrain_kernels.BatteryLoad(np.ascontiguousarray(p_base, dtype=float), has_sync,
                                          np.ascontiguousarray(t_sync, dtype=float),
                                          np.ascontiguousarray(e_sync, dtype=float), float(dt))
    soc, charge, fail, cells = _soc_and_cells(p, load, s0, soc, soc_initial is None)
    factor = None if cells is None else cells.factor
    t_sync, p_peak, _ = sync_at(soc[:-1], factor)
    p_sync = np.where(has_sync, p_peak - p_base, 0.0)
    chem = bat.ocv_v(soc[:-1]) * charge
    p_lo, p_hi = comp.battery_power_limits_w(bat, soc[:-1], factor)
    p_mean = p_base + p_sync * t_sync / dt
    return BatteryTrajectory(ice_start, erad_start, erad_stop, gear_shift, trans_fuel_g, e_ice_start, e_sync,
                             t_sync, p_base, soc, charge / dt, p_mean, chem, p_lo, p_hi, fail, prev, shaft_fuel_g,
                             cells)


def _soc_and_cells(problem: Problem, load, s0: float, soc_guess, from_start: bool):
    """SoC (N+1,), charge [A s] (N,), cap failures (N,) and the cells' temperatures (None without them) of
    :func:`battery_trajectory`: the fixed point over the horizon, or, where the cells warm (``battery.thermal``,
    a soak, the run from the scenario's start), interval by interval with the resistances at their temperature."""
    bat = problem.vehicle.battery
    start_c = problem.scenario.battery_start_c(problem.vehicle) if from_start else None
    if start_c is None:
        return (*powertrain_kernels.soc_trajectory(load, float(s0), soc_guess, rules.battery_model(bat)), None)
    return powertrain_kernels.soc_temperature_trajectory(
        load, float(s0), key_off_soaks_s(problem), (float(start_c), float(problem.scenario.ambient_c)),
        rules.battery_model(bat), bat.thermal.rule_parameters())


class ScalarBattery:
    """The battery of :mod:`emsbench.vehicle.components` at one SoC, in plain floats, for forward controllers.

    A controller that steps the SoC interval by interval calls the battery
    once per interval on a scalar; numpy's per-call overhead then dominates
    its run time.  The rules (the curves' look-up, eq. 4.27-4.30, the combined
    power limits) are the compiled functions of :mod:`emsbench.model.rules`, called on floats, so the
    results equal the vectorised functions' bit for bit.  Powers in [W],
    currents in [A].
    """

    def __init__(self, battery) -> None:
        self.battery = battery
        self.model = rules.battery_model(battery)
        self._curves = (self.model.xs, self.model.ys, self.model.slopes, self.model.lens, self.model.shared_axis)
        self.capacity_as = float(battery.capacity_as)
        self.coulombic_efficiency = float(battery.coulombic_efficiency)
        self._limits = rules.battery_limits(battery)

    def state(self, soc: float) -> tuple[float, float, float]:
        """Open-circuit voltage [V], discharge and charge resistance [ohm] at ``soc``
        (:func:`emsbench.model.rules.battery_state`)."""
        return rules.battery_state(*self._curves, soc)

    def power_limits_w(self, u: float, r_d: float, r_c: float) -> tuple[float, float]:
        """:func:`emsbench.model.rules.battery_power_limits` at the state ``(u, r_d, r_c)``."""
        return rules.battery_power_limits(u, r_d, r_c, self._limits)

    @staticmethod
    def current_a(p_batt_w: float, u: float, r_d: float, r_c: float) -> float:
        """:func:`emsbench.model.rules.battery_current_dir` (NaN beyond what the cells deliver)."""
        return rules.battery_current_dir(p_batt_w, u, r_d, r_c)

    def accept(self, p_batt_w: float, state: tuple[float, float, float], limits: tuple[float, float], soc: float,
               dt_s: float, window: tuple[float, float]) -> tuple[float, float] | None:
        """A forward controller's test of a candidate: None if the battery at ``state`` = (u, r_d, r_c) refuses
        ``p_batt_w`` (outside ``limits`` = (p_lo, p_hi), or beyond what the cells deliver); else the SoC after
        ``dt_s`` from ``soc`` and how far it ends outside ``window`` = (soc_min, soc_max) (0 inside)."""
        p_lo, p_hi = limits
        if not (p_lo <= p_batt_w <= p_hi):
            return None
        cur = self.current_a(p_batt_w, *state)
        if not math.isfinite(cur):
            return None
        soc_next = soc + self.soc_step(cur, dt_s)
        lo, hi = window
        return soc_next, max(lo - soc_next, 0.0) + max(soc_next - hi, 0.0)

    def soc_step(self, current_a: float, dt_s: float) -> float:
        """:func:`~emsbench.vehicle.components.soc_step`: SoC change over ``dt_s``."""
        return -rules.effective_current_a(current_a, self.coulombic_efficiency) * dt_s / self.capacity_as
