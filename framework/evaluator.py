"""The shared forward evaluator: the single judge of every strategy.

:func:`evaluate` takes a strategy's :class:`~emsbench.strategy.Decisions`
(mode and actuator torques per interval), simulates forward in time from the
scenario's initial SoC with the SoC-dependent battery, checks every
constraint, charges the transition costs (thesis 5.4) and returns the
time series, the metrics and an energy ledger that closes.

Conventions per interval i (DESIGN.md, Results):
``p_req_w = p_wheel_front_w + p_wheel_rear_w + p_brake_w``;
``fuel_g = sum(fuel_rate_gps) * dt`` (transition fuel spread over its
interval); ``soc[i+1] = soc[i] - i_batt_a[i] * dt / capacity`` where
``i_batt_a`` is the interval-mean charge-effective current (coulombic
efficiency applied on charge).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from . import __version__
from .problem import Problem
from .strategy import Decisions
from .vehicle import components as comp

#: Units and long names of the time-series variables (DESIGN.md, Results).
TIMESERIES_VARIABLES: dict[str, tuple[str, str]] = {
    "speed_mps": ("m/s", "vehicle speed, interval mean"),
    "p_req_w": ("W", "wheel power demand of the engaged mode"),
    "mode": ("1", "operating mode number (thesis Table 5.1, 1-based)"),
    "gear": ("1", "engaged gear (0 = neutral)"),
    "ice_on": ("1", "engine running (1) or off (0)"),
    "erad_on": ("1", "rear drive engaged (1) or disconnected (0)"),
    "t_ice_nm": ("N m", "engine brake torque"),
    "t_isg_nm": ("N m", "ISG torque at its shaft"),
    "t_erad_nm": ("N m", "ERAD torque at its shaft"),
    "p_ice_w": ("W", "engine mechanical power"),
    "p_isg_w": ("W", "ISG mechanical power"),
    "p_erad_w": ("W", "ERAD mechanical power"),
    "p_wheel_front_w": ("W", "power delivered to the front wheels"),
    "p_wheel_rear_w": ("W", "power delivered to the rear wheels"),
    "p_brake_w": ("W", "friction brake power (<= 0)"),
    "p_shaft_inertia_w": ("W", "power into the kinetic energy of the crankshaft, gearbox input and ERAD rotor"),
    "p_batt_w": ("W", "battery terminal power, interval mean (discharge > 0)"),
    "i_batt_a": ("A", "battery current, interval mean, charge-effective (coulombic efficiency on charge)"),
    "soc": ("1", "state of charge at interval start"),
    "fuel_rate_gps": ("g/s", "fuel mass flow incl. transition fuel spread over its interval"),
}

LEDGER_TERMS = ("fuel_j", "battery_chemical_j", "loss_ice_j", "loss_isg_j", "loss_erad_j",
                "loss_slip_j", "loss_gearbox_j", "loss_egb_j", "loss_battery_j", "aux_j",
                "transition_j", "brake_j", "wheel_j", "road_load_j", "shaft_inertia_j", "inertial_j",
                "kinetic_transition_j", "kinetic_total_j", "loss_transition_j", "shaft_fuel_j")


@dataclass(frozen=True)
class Violation:
    """One broken constraint: where, what, by how much."""

    interval: int
    constraint: str
    value: float
    limit: float

    def __str__(self) -> str:
        return f"interval {self.interval}: {self.constraint} ({self.value:.6g} vs limit {self.limit:.6g})"


@dataclass
class Evaluation:
    """What the evaluator found: status, metrics, time series, ledger, violations."""

    status: str
    message: str
    metrics: dict[str, float]
    timeseries: xr.Dataset
    ledger: dict[str, float]
    violations: list[Violation] = field(default_factory=list)
    decisions: Decisions | None = None

    @property
    def ok(self) -> bool:
        return self.status in ("ok", "target_missed")


def _abs_tol(p_w):
    return 1e-3 + 1e-7 * np.abs(p_w)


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
    w_crank: np.ndarray
    w_gbin: np.ndarray
    slip: np.ndarray
    p_req: np.ndarray
    fuel_rate_gps: np.ndarray
    p_ice: np.ndarray
    p_isg: np.ndarray
    p_erad: np.ndarray
    p_isg_el: np.ndarray
    p_erad_el: np.ndarray
    p_gbin: np.ndarray
    p_slip: np.ndarray
    p_front: np.ndarray
    p_rear: np.ndarray
    p_neutral: np.ndarray
    p_brake_raw: np.ndarray
    checks: list
    p_shaft_inertia: np.ndarray  # into the kinetic energy of the crankshaft, gearbox input and ERAD rotor
    p_inertia_erad: np.ndarray  # the ERAD rotor's part of it

    @property
    def p_elec(self) -> np.ndarray:
        """Battery terminal power of machines and auxiliaries [W] (no transitions)."""
        return self.p_isg_el + self.p_erad_el

    def feasible(self) -> np.ndarray:
        """True where no SoC-independent constraint is violated."""
        bad = np.zeros(self.mode.shape, dtype=bool)
        for mask, *_ in self.checks:
            bad |= mask
        return ~bad


def operating_point(problem: Problem, idx, mode, t_ice, t_isg, t_erad) -> OperatingPoint:
    """Evaluate actuator torques in given modes and intervals (vectorised).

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

    bad_mode = (mode < 0) | (mode >= p.n_modes)
    flag(bad_mode, "mode index out of range", mode, p.n_modes - 1)
    mode = np.where(bad_mode, p.initial_mode, mode)
    t_ice, t_isg, t_erad = (np.array(t_ice, dtype=float), np.array(t_isg, dtype=float),
                            np.array(t_erad, dtype=float))
    ice_on, erad_on, gear = p.ice_on[mode], p.erad_on[mode], p.gear[mode]
    flag(~p.allowed[idx, mode], "mode not possible at this speed or gear prescription", mode, -1)
    flag(~ice_on & (t_ice != 0), "engine torque while the engine is off", t_ice, 0)
    flag(~ice_on & (t_isg != 0), "ISG torque while the engine is off", t_isg, 0)
    flag(~erad_on & (t_erad != 0), "ERAD torque while the ERAD is disconnected", t_erad, 0)
    if veh.isg is None:
        flag(t_isg != 0, "ISG torque on a vehicle without ISG", t_isg, 0)
    if veh.rear is None:
        flag(t_erad != 0, "ERAD torque on a vehicle without ERAD", t_erad, 0)
    t_ice = np.where(ice_on, t_ice, 0.0)
    t_isg = np.where(ice_on & (veh.isg is not None), t_isg, 0.0)
    t_erad = np.where(erad_on & (veh.rear is not None), t_erad, 0.0)
    for name, arr in (("engine", t_ice), ("ISG", t_isg), ("ERAD", t_erad)):
        flag(~np.isfinite(arr), f"{name} torque not finite", arr, 0)
    t_ice, t_isg, t_erad = (np.nan_to_num(a) for a in (t_ice, t_isg, t_erad))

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
    flag(ice_on & (t_ice > t_max + 1e-6), "engine torque above full load", t_ice, t_max)
    flag(ice_on & (t_ice < t_min - 1e-6), "engine torque below drag torque", t_ice, t_min)
    fuel_rate = np.where(ice_on, comp.engine_fuel_rate_gps(eng, w_crank, t_ice), 0.0)
    p_ice = t_ice * w_crank
    if veh.isg is not None:
        lo, hi = comp.machine_torque_limits_nm(veh.isg, w_isg)
        flag(ice_on & (t_isg > hi + 1e-6), "ISG torque above its limit", t_isg, hi)
        flag(ice_on & (t_isg < lo - 1e-6), "ISG torque below its limit", t_isg, lo)
        p_isg_el = np.where(ice_on, comp.machine_electrical_power_w(veh.isg, w_isg, t_isg), 0.0)
    else:
        p_isg_el = np.zeros(mode.shape)
    p_isg = t_isg * w_isg
    if veh.rear is not None:
        lo, hi = comp.machine_torque_limits_nm(veh.rear.machine, w_erad)
        flag(erad_on & (t_erad > hi + 1e-6), "ERAD torque above its limit", t_erad, hi)
        flag(erad_on & (t_erad < lo - 1e-6), "ERAD torque below its limit", t_erad, lo)
        p_erad_el = np.where(erad_on, comp.machine_electrical_power_w(veh.rear.machine, w_erad, t_erad), 0.0)
        p_erad = t_erad * w_erad
        p_rear = np.where(erad_on, comp.reduction_output_power_w(veh.rear, p_erad - p_j_erad), 0.0)
    else:
        p_erad_el = np.zeros(mode.shape)
        p_erad = np.zeros(mode.shape)
        p_rear = np.zeros(mode.shape)

    # torque the crankshaft passes on (to the launch element and gearbox) after its own inertia torque
    t_clutch = t_ice + veh.isg_ratio * t_isg - tau_crank
    in_gear = ice_on & (gear > 0)
    neutral_on = ice_on & (gear == 0)
    flag(neutral_on & (np.abs(t_clutch) > 1e-6), "net crank torque in neutral (nothing takes it)",
         t_clutch, 0)
    flag(slip & (t_clutch < -1e-6), "negative crank torque through a slipping launch element",
         t_clutch, 0)
    p_gbin = np.where(in_gear, t_clutch * w_gbin - p_j_gbin, 0.0)  # into the gear mesh
    p_slip = np.where(slip, t_clutch * (w_crank - w_gbin), 0.0)
    p_front = np.where(in_gear, comp.gearbox_output_power_w(veh.gearbox, p_gbin, w_gbin), 0.0)
    p_neutral = np.where(neutral_on, t_clutch * w_crank, 0.0)
    p_shaft_inertia = np.where(ice_on, p_j_crank, 0.0) + np.where(in_gear, p_j_gbin, 0.0) + p_j_erad

    p_brake = p_req - p_front - p_rear
    tol = _abs_tol(p_req)
    flag((p_req >= 0) & (np.abs(p_brake) > tol), "wheel demand not met", p_front + p_rear, p_req)
    flag((p_req < 0) & (p_brake > tol), "actuators brake more than demanded", p_front + p_rear, p_req)
    flag((p_req < 0) & (p_brake < p_req - tol), "actuators propel while braking", p_front + p_rear, 0)
    return OperatingPoint(mode, ice_on, erad_on, gear, t_ice, t_isg, t_erad, w_crank, w_gbin, slip,
                          p_req, fuel_rate, p_ice, p_isg, p_erad, p_isg_el, p_erad_el, p_gbin, p_slip,
                          p_front, p_rear, p_neutral, p_brake, checks, p_shaft_inertia, p_j_erad)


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


def sync_stretch(e_sync_j, t_sync_s, p_base_w, p_lo_w, p_hi_w, dt_s):
    """Synchronisation time [s] and battery peak power [W] of ERAD synchronisations (eq. 5.6, 5.9).

    The rotor's energy ``e_sync_j`` (> 0 on a start, < 0 on a shutdown) is
    delivered in the ERAD's own synchronisation time ``t_sync_s`` on top of
    the interval's base power; where the battery's power limit cannot take
    that, the synchronisation takes as long as the limit needs, at most the
    interval.  Every argument broadcasts; each entry must have a
    synchronisation (``t_sync_s > 0``).
    """
    room = np.where(e_sync_j > 0, p_hi_w - p_base_w, p_lo_w - p_base_w)  # > 0 on a start, < 0 on a shutdown
    big = np.abs(room) > 1e-9
    need = np.where(big, e_sync_j / np.where(big, room, 1.0), np.inf)
    ts = np.minimum(dt_s, np.maximum(t_sync_s, np.where(need > 0, need, dt_s)))
    return ts, p_base_w + e_sync_j / ts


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
    over the whole horizon (vectorised), which converges to the sequential
    solution to round-off in a few sweeps (``soc_guess``, e.g. a planned
    trajectory, speeds it up); a sequential pass is the fallback.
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
    trans_fuel_g = (ice_start * veh.transitions.ice_start_fuel_g
                    + downshift_gears * veh.transitions.downshift_fuel_g_per_gear + shaft_fuel_g)
    e_ice_start = np.where(ice_start, veh.transitions.ice_start_energy_j, 0.0)
    e_sync = (np.where(erad_start, p.erad_start_energy_j, 0.0)
              + np.where(erad_stop, p.erad_stop_energy_j, 0.0))
    t_sync = np.where(erad_start | erad_stop, np.minimum(p.erad_sync_time_s, dt), 0.0)
    has_sync = t_sync > 0
    p_sync = np.where(has_sync, e_sync / np.where(has_sync, t_sync, 1.0), 0.0)
    e_sync = np.where(has_sync, e_sync, 0.0)  # no speed, no energy
    p_base = veh.aux_power_w + np.asarray(p_elec_w, dtype=float) + e_ice_start / dt
    p_peak = p_base + p_sync
    t_rest = dt - t_sync
    s0 = p.scenario.soc_initial if soc_initial is None else float(soc_initial)
    q_as = bat.capacity_as

    sync_idx = np.flatnonzero(has_sync)

    def sync_at(s):
        """Synchronisation time and power at SoC ``s``: where the battery cannot deliver (or take)
        the rotor's energy within the ERAD's own synchronisation time, the synchronisation takes
        as long as the battery's power limit needs, at most the interval."""
        if not sync_idx.size:
            return t_sync, p_peak, t_rest
        p_lo_s, p_hi_s = comp.battery_power_limits_w(bat, s[sync_idx])
        ts = t_sync.copy()
        pk = p_peak.copy()
        ts[sync_idx], pk[sync_idx] = sync_stretch(e_sync[sync_idx], t_sync[sync_idx], p_base[sync_idx],
                                                  p_lo_s, p_hi_s, dt)
        return ts, pk, dt - ts

    def charge_at(s):
        """Charge drawn [A s] over each interval from interval-start SoC ``s`` (N,), and cap failures."""
        t_sync, p_peak, t_rest = sync_at(s)
        u, r = comp.battery_ocv_r(bat, s, p_base)
        disc = u * u - 4.0 * r * p_base
        fail = disc < 0
        if fail.any():
            _, p_hi = comp.battery_power_limits_w(bat, s)
            pb = np.where(fail, np.minimum(p_base, p_hi), p_base)
            disc = np.maximum(u * u - 4.0 * r * pb, 0.0)
        else:
            pb = p_base
        i1 = 2.0 * pb / (u + np.sqrt(disc))
        q = np.where(i1 >= 0.0, i1, bat.coulombic_efficiency * i1) * t_rest
        if sync_idx.size:
            ss = s[sync_idx]
            pk = p_peak[sync_idx]
            i2 = comp.battery_current_a(bat, pk, ss)
            bad = ~np.isfinite(i2)
            if bad.any():
                fail = fail.copy()
                fail[sync_idx[bad]] = True
                _, p_hi2 = comp.battery_power_limits_w(bat, ss)
                i2 = np.where(bad, comp.battery_current_a(bat, np.minimum(pk, p_hi2), ss), i2)
            q[sync_idx] += comp.battery_effective_current_a(bat, i2) * t_sync[sync_idx]
        return q, fail

    soc = np.full(n + 1, s0) if soc_guess is None else np.asarray(soc_guess, dtype=float).copy()
    soc[0] = s0
    converged = False
    for _ in range(80):
        charge, _fail = charge_at(soc[:-1])
        new = np.empty(n + 1)
        new[0] = s0
        new[1:] = s0 - np.cumsum(charge) / q_as
        delta = np.max(np.abs(new - soc))
        soc = new
        if delta <= 1e-14:
            converged = True
            break
    if not converged:  # pragma: no cover - sequential fallback
        for i in range(n):
            c, _fail = charge_at(np.full(n, soc[i]))
            soc[i + 1] = soc[i] - c[i] / q_as
    charge, fail = charge_at(soc[:-1])
    soc[1:] = s0 - np.cumsum(charge) / q_as
    t_sync, p_peak, _ = sync_at(soc[:-1])
    p_sync = np.where(has_sync, p_peak - p_base, 0.0)
    chem = bat.ocv_v(soc[:-1]) * charge
    p_lo, p_hi = comp.battery_power_limits_w(bat, soc[:-1])
    p_mean = p_base + p_sync * t_sync / dt
    return BatteryTrajectory(ice_start, erad_start, erad_stop, gear_shift, trans_fuel_g, e_ice_start, e_sync,
                             t_sync, p_base, soc, charge / dt, p_mean, chem, p_lo, p_hi, fail, prev, shaft_fuel_g)


def evaluate(problem: Problem, decisions: Decisions, *, equivalence_factor: float | None = None,
             soc_tolerance: float = 1e-9) -> Evaluation:
    """Simulate ``decisions`` forward on ``problem`` and judge them.

    Parameters
    ----------
    problem
        The discretised problem.
    decisions
        Mode index and actuator torques per interval.
    equivalence_factor
        Costate that prices the SoC deviation from the scenario target in
        ``equivalent_fuel_g``; defaults to the vehicle's documented value.
    soc_tolerance
        Allowed excursion beyond the SoC window before it counts as a violation.
    """
    p, veh = problem, problem.vehicle
    n, dt = p.n_intervals, p.dt_s
    bat, eng = veh.battery, veh.engine
    idx = np.arange(n)
    violations: list[Violation] = []

    def flag(mask, name, value, limit):
        for i in np.flatnonzero(mask):
            violations.append(Violation(int(i), name, float(np.broadcast_to(value, mask.shape)[i]),
                                        float(np.broadcast_to(limit, mask.shape)[i])))

    mode = np.asarray(decisions.mode, dtype=np.int64)
    if mode.shape != (n,):
        raise ValueError(f"decisions cover {mode.shape[0]} intervals, the problem has {n}")
    op = operating_point(p, idx, mode, decisions.t_ice_nm, decisions.t_isg_nm, decisions.t_erad_nm)
    for mask, name, value, limit in op.checks:
        flag(mask, name, value, limit)
    mode = op.mode
    ice_on, erad_on, gear = op.ice_on, op.erad_on, op.gear
    t_ice, t_isg, t_erad = op.t_ice_nm, op.t_isg_nm, op.t_erad_nm
    fuel_rate, p_ice, p_isg, p_erad = op.fuel_rate_gps, op.p_ice, op.p_isg, op.p_erad
    p_isg_el, p_erad_el = op.p_isg_el, op.p_erad_el
    p_gbin, p_slip, p_front, p_rear, p_neutral = op.p_gbin, op.p_slip, op.p_front, op.p_rear, op.p_neutral
    p_req = op.p_req
    p_brake = np.minimum(op.p_brake_raw, 0.0)

    # transitions (5.4) and the battery, forward in time on the actual SoC
    bt = battery_trajectory(p, mode, p_isg_el + p_erad_el)
    ice_start, erad_start, gear_shift = bt.ice_start, bt.erad_start, bt.gear_shift
    trans_fuel_g, e_ice_start, e_sync = bt.transition_fuel_g, bt.e_ice_start_j, bt.e_sync_j
    p_base, soc, i_eff_mean, p_batt_mean = bt.p_base_w, bt.soc, bt.i_eff_mean_a, bt.p_batt_mean_w
    p_chem_e, p_lo_arr, p_hi_arr, cap_fail = bt.chem_j, bt.p_lo_w, bt.p_hi_w, bt.cap_fail
    flag(cap_fail, "battery power beyond what the cells can deliver", p_base, p_hi_arr)
    flag(p_base > p_hi_arr + _abs_tol(p_hi_arr), "battery discharge power above its limit", p_base, p_hi_arr)
    flag(p_base < p_lo_arr - _abs_tol(p_lo_arr), "battery charge power above its limit", p_base, p_lo_arr)
    soc_lo, soc_hi = p.soc_min, p.soc_max
    soc_pts = soc[1:]
    flag(soc_pts < soc_lo - soc_tolerance, "SoC below its window", soc_pts, soc_lo)
    flag(soc_pts > soc_hi + soc_tolerance, "SoC above its window", soc_pts, soc_hi)

    # fuel and ledger
    lhv_jpg = eng.fuel_lhv_jpkg / 1000.0
    fuel_rate_total = fuel_rate + trans_fuel_g / dt
    fuel_g = float(np.sum(fuel_rate_total) * dt)
    # kinetic energy stored in the shafts at the mode changes (the engine start's rise to idle, the
    # ERAD synchronisation and every gear change included), from the boundary speeds
    prev = bt.prev_mode
    e_crank_jump, e_gbin_jump = p.shaft_energy_change_j(idx, prev, mode)
    e_erad_jump = np.zeros(n)
    if veh.rear is not None:
        j_sync = veh.rear.machine.inertia_kgm2 + veh.rear.reduction_inertia_kgm2 / veh.rear.reduction_ratio ** 2
        w_sync2 = p.omega_erad_boundary_radps[:-1] ** 2
        e_erad_jump = 0.5 * j_sync * w_sync2 * (bt.erad_start.astype(float) - bt.erad_stop)
    ledger = {
        "fuel_j": fuel_g * lhv_jpg,
        "battery_chemical_j": float(np.sum(p_chem_e)),
        "loss_ice_j": float(np.sum(fuel_rate * lhv_jpg - np.where(ice_on, p_ice, 0.0)) * dt),
        "loss_isg_j": float(np.sum(p_isg_el - np.where(ice_on, p_isg, 0.0)) * dt),
        "loss_erad_j": float(np.sum(p_erad_el - np.where(erad_on, p_erad, 0.0)) * dt),
        "loss_slip_j": float(np.sum(p_slip) * dt),
        "loss_gearbox_j": float(np.sum(p_gbin - p_front) * dt),
        "loss_egb_j": float(np.sum(np.where(erad_on, p_erad - op.p_inertia_erad, 0.0) - p_rear) * dt),
        "loss_battery_j": float(np.sum(p_chem_e - p_batt_mean * dt)),
        "aux_j": float(veh.aux_power_w * n * dt),
        "transition_j": float(np.sum(trans_fuel_g) * lhv_jpg + np.sum(e_ice_start) + np.sum(e_sync)),
        "brake_j": float(-np.sum(p_brake) * dt),
        "wheel_j": float(np.sum(p_req) * dt),
        "road_load_j": float(np.sum(p.road_load_w) * dt),
        "shaft_inertia_j": float(np.sum(op.p_shaft_inertia) * dt),
        "kinetic_transition_j": float(np.sum(e_crank_jump) + np.sum(e_gbin_jump) + np.sum(e_erad_jump)),
        "shaft_fuel_j": float(np.sum(bt.shaft_fuel_g) * lhv_jpg),
    }
    # kinetic energy of everything that turns: in the intervals (vehicle and wheels in the wheel
    # demand, the shafts on their own) and at the mode changes; from rest to rest it sums to zero
    ledger["inertial_j"] = ledger["wheel_j"] - ledger["road_load_j"] + ledger["shaft_inertia_j"]
    ledger["kinetic_total_j"] = ledger["inertial_j"] + ledger["kinetic_transition_j"]
    # what the transitions cost beyond the kinetic energy they store: >= 0 unless a change
    # creates energy (as it may with shaft_kinetic_energy: ignored)
    ledger["loss_transition_j"] = ledger["transition_j"] - ledger["kinetic_transition_j"]
    # crank power in neutral has nowhere to go; it is ~0 when feasible, keep it visible
    ledger["neutral_crank_j"] = float(np.sum(p_neutral) * dt)
    supplied = ledger["fuel_j"] + ledger["battery_chemical_j"]
    used = (sum(ledger[k] for k in ("loss_ice_j", "loss_isg_j", "loss_erad_j", "loss_slip_j",
                                    "loss_gearbox_j", "loss_egb_j", "loss_battery_j", "aux_j",
                                    "transition_j", "brake_j", "wheel_j", "shaft_inertia_j"))
            + ledger["neutral_crank_j"])
    ledger["residual_j"] = supplied - used

    # metrics
    distance_km = float(np.sum(p.speed_mps) * dt / 1000.0)
    lam_eq = veh.equivalence_factor if equivalence_factor is None else float(equivalence_factor)
    target = p.scenario.soc_final
    u_mean = float(bat.ocv_v(0.5 * (soc[-1] + target)))
    deficit_j = (target - soc[-1]) * bat.capacity_as * u_mean
    equivalent_fuel_g = fuel_g + lam_eq * deficit_j / lhv_jpg
    fuel_l = fuel_g / 1000.0 / eng.fuel_density_kgpl
    costate = decisions.costate
    metrics = {
        "fuel_g": fuel_g,
        "fuel_l_per_100km": fuel_l / distance_km * 100.0 if distance_km > 0 else float("nan"),
        "equivalent_fuel_g": float(equivalent_fuel_g),
        "soc_initial": float(soc[0]),
        "soc_final": float(soc[-1]),
        "soc_target": float(target),
        "electric_energy_kwh": ledger["battery_chemical_j"] / 3.6e6,
        "ice_starts": int(np.sum(ice_start)),
        "gear_shifts": int(np.sum(gear_shift)),
        "erad_starts": int(np.sum(erad_start)),
        "distance_km": distance_km,
        "costate": float(np.mean(costate)) if costate is not None and np.size(costate) else float("nan"),
        "equivalence_factor": lam_eq,
    }

    violations.sort(key=lambda v: v.interval)
    if violations:
        status = "infeasible"
        first = violations[0]
        message = f"{len(violations)} constraint violation(s); first: {first}"
    elif decisions.status == "target_missed":
        status, message = "target_missed", decisions.message
    else:
        status, message = "ok", decisions.message

    mode_number = mode + 1
    data = {
        "speed_mps": p.speed_mps, "p_req_w": p_req, "mode": mode_number, "gear": gear,
        "ice_on": ice_on.astype(np.int8), "erad_on": erad_on.astype(np.int8),
        "t_ice_nm": t_ice, "t_isg_nm": t_isg, "t_erad_nm": t_erad,
        "p_ice_w": p_ice, "p_isg_w": p_isg, "p_erad_w": p_erad,
        "p_wheel_front_w": p_front, "p_wheel_rear_w": p_rear, "p_brake_w": p_brake,
        "p_shaft_inertia_w": op.p_shaft_inertia,
        "p_batt_w": p_batt_mean, "i_batt_a": i_eff_mean * 1.0, "soc": soc[:-1],
        "fuel_rate_gps": fuel_rate_total,
    }
    ds = xr.Dataset(
        {k: ("time", np.asarray(v), {"units": TIMESERIES_VARIABLES[k][0],
                                     "long_name": TIMESERIES_VARIABLES[k][1]})
         for k, v in data.items()},
        coords={"time_s": ("time", np.asarray(p.grid.time_s, dtype=float),
                           {"units": "s", "long_name": "interval start time"})},
        attrs={"dt_s": dt, "battery_capacity_ah": bat.capacity_ah,
               "coulombic_efficiency": bat.coulombic_efficiency,
               "soc_final": float(soc[-1]), "emsbench_version": __version__},
    )
    if decisions.planned_soc is not None and decisions.planned_soc.shape == (n + 1,):
        ds["planned_soc"] = ("time", decisions.planned_soc[:-1],
                             {"units": "1", "long_name": "SoC the strategy planned with, at interval start"})
    return Evaluation(status=status, message=message, metrics=metrics, timeseries=ds,
                      ledger=ledger, violations=violations, decisions=decisions)
