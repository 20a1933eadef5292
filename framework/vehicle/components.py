"""Component physics shared by every strategy and by the evaluator.

All functions are vectorised over numpy arrays and pure: they read a
parameter dataclass from :mod:`emsbench.vehicle.params` and return arrays.
Sign conventions: torques and powers of actuators are positive when driving
the wheels; battery power and current are positive when discharging.
Thesis equation numbers are given where one applies.
"""

from __future__ import annotations

import numpy as np

from emsbench.model import rule_arrays, rules
from emsbench.vehicle.params import Battery, Chassis, ElectricMachine, Engine, Gearbox, RearDrive

# ---------------------------------------------------------------- chassis


def road_load_force_n(chassis: Chassis, speed_mps, grade_rad=0.0):
    """Air drag, rolling resistance and grade force [N], thesis eq. 4.6-4.8.

    Rolling resistance acts only while the vehicle moves (speed > 0); at
    standstill the brakes hold the car against the grade force.
    """
    v = np.asarray(speed_mps, dtype=float)
    a = np.asarray(grade_rad, dtype=float)
    c = chassis
    f_air = 0.5 * c.air_density_kgpm3 * c.drag_coefficient * c.frontal_area_m2 * v * v
    moving = v > 0.0
    f_roll = np.where(moving, c.mass_kg * c.gravity_mps2
                      * (c.rolling_resistance_cr0 + c.rolling_resistance_cr1_spm * v)
                      * np.cos(a), 0.0)
    f_grav = c.mass_kg * c.gravity_mps2 * np.sin(a)
    return f_air + f_roll + f_grav


def wheel_torque_demand_nm(chassis: Chassis, speed_mps, accel_mps2, grade_rad=0.0,
                           extra_inertia_kgm2=0.0):
    """Required wheel torque [Nm], thesis eq. 4.4-4.5.

    ``extra_inertia_kgm2`` is the powertrain inertia reflected to the wheels
    by the engaged paths (see :func:`reflected_inertia_kgm2`); the wheels'
    own inertia is always included.
    """
    r = chassis.wheel_radius_m
    j = chassis.wheel_inertia_kgm2 + np.asarray(extra_inertia_kgm2, dtype=float)
    return (np.asarray(accel_mps2, dtype=float) * (chassis.mass_kg * r + j / r)
            + r * road_load_force_n(chassis, speed_mps, grade_rad))


def rotor_inertia_power_w(inertia_kgm2: float, omega_boundary_radps, dt_s: float):
    """Power [W] into the kinetic energy of a shaft within each interval, ``1/2 J (w_end^2 - w_start^2) / dt``,
    from its speeds at the interval boundaries (N+1, ...) (thesis eq. 4.11-4.20)."""
    return (0.5 * inertia_kgm2 / dt_s) * np.diff(np.asarray(omega_boundary_radps) ** 2, axis=0)


# ---------------------------------------------------------------- engine


def engine_fuel_rate_gps(engine: Engine, omega_radps, torque_nm):
    """Fuel mass flow [g/s] at brake torque ``torque_nm`` and speed ``omega_radps``.

    For torque >= 0 the fuel map is interpolated.  Between the drag torque
    (fuel cut-off, zero fuel) and zero torque the fuel follows the Willans
    line from zero to the map's zero-torque value, so that fuel power
    P_f = max(0, P_ICE,mech + P_ICE,loss) (thesis eq. 5.17) is continuous.
    An engine given by its indicated efficiency over speed burns
    (T - T_drag(w)) w / (eta(w) LHV), zero at and below the drag torque.
    """
    w = np.asarray(omega_radps, dtype=float)
    t = np.asarray(torque_nm, dtype=float)
    if engine.indicated_efficiency is not None:
        # efficiency of the indicated work over speed (DPM's engine): the fuel makes the brake
        # torque plus the drag, at eta(w); none at or below the drag torque (fuel cut-off)
        t_ind = np.maximum(t - engine.drag_torque_nm(w), 0.0)
        return 1000.0 * t_ind * w / (engine.indicated_efficiency(w) * engine.fuel_lhv_jpkg)
    t_pos = np.maximum(t, 0.0)
    fuel = engine.fuel_rate_gps(w, t_pos)
    drag = engine.drag_torque_nm(w)
    zero_fuel = engine.fuel_rate_gps(w, np.zeros_like(t_pos))
    frac = np.clip((t - drag) / np.where(drag < 0, -drag, 1.0), 0.0, 1.0)
    return np.maximum(np.where(t >= 0.0, fuel, zero_fuel * frac), 0.0)


def engine_peak_efficiency(engine: Engine, n_points: int = 121) -> float:
    """Highest brake efficiency T omega / (fuel rate LHV) of the engine [-], over idle..max speed and 0..full load.

    The price of mechanical energy the engine adds outside its operating
    point (the kinetic energy of a shaft it speeds up at a mode change): the
    least fuel it can make that energy with.
    """
    w = np.linspace(engine.idle_speed_radps, engine.max_speed_radps, n_points)
    t_max = np.asarray(engine.max_torque_nm(w), dtype=float)
    t = t_max[:, None] * np.linspace(0.0, 1.0, n_points)[None, 1:]
    fuel_w = engine_fuel_rate_gps(engine, w[:, None], t) * engine.fuel_lhv_jpkg / 1000.0
    eta = np.where(fuel_w > 0.0, t * w[:, None] / np.where(fuel_w > 0.0, fuel_w, 1.0), 0.0)
    return float(np.max(eta))


def engine_torque_limits_nm(engine: Engine, omega_radps):
    """(minimum, maximum) brake torque [Nm]: drag torque and full-load torque."""
    w = np.asarray(omega_radps, dtype=float)
    return engine.drag_torque_nm(w), engine.max_torque_nm(w)


# ---------------------------------------------------------------- machines


def machine_electrical_power_w(machine: ElectricMachine, omega_radps, torque_nm):
    """DC power [W] drawn by a machine with its inverter (thesis eq. 5.20-5.24).

    Its loss is this minus ``torque * omega``; the loader rejects maps where
    that is negative anywhere, so no operating point creates energy.
    """
    return machine.electrical_power_w(np.asarray(omega_radps, dtype=float),
                                      np.asarray(torque_nm, dtype=float))


def machine_torque_limits_nm(machine: ElectricMachine, omega_radps):
    """(minimum, maximum) torque [Nm] at speed ``omega_radps``."""
    w = np.asarray(omega_radps, dtype=float)
    return machine.min_torque_nm(w), machine.max_torque_nm(w)


# ---------------------------------------------------------------- transmissions


def gearbox_output_power_w(gearbox: Gearbox, p_in_w, omega_in_radps):
    """Front-wheel power [W] from gearbox input power, eq. 5.12-5.13, direction-aware.

    The spin loss ``spin_loss_nm * omega_in`` is taken at the input first;
    then the efficiency applies in the direction the power flows.
    """
    return rule_arrays.gearbox_output_array(gearbox.efficiency, p_in_w,
                                            gearbox.spin_loss_nm * np.asarray(omega_in_radps, dtype=float))


def gearbox_input_power_w(gearbox: Gearbox, p_out_w, omega_in_radps):
    """Inverse of :func:`gearbox_output_power_w`: input power for a wheel power."""
    return (rule_arrays.directional_array(gearbox.efficiency, p_out_w, False)
            + gearbox.spin_loss_nm * np.asarray(omega_in_radps, dtype=float))


def front_wheel_power_w(gearbox: Gearbox, t_crank_nm, omega_gbin_radps, tau_inertia_crank_nm=0.0,
                        p_inertia_gbin_w=0.0):
    """Front-wheel power [W] of a net crank torque (engine plus ISG) in gear, eq. 4.11-4.17.

    The crankshaft's own inertia torque ``tau_inertia_crank_nm`` and the
    gearbox input's inertia power ``p_inertia_gbin_w`` are taken on their
    shafts, upstream of the gear mesh; what is left passes the launch element
    (torque) and the gearbox (efficiency in the direction of the flow).
    """
    w = np.asarray(omega_gbin_radps, dtype=float)
    t_clutch = np.asarray(t_crank_nm, dtype=float) - tau_inertia_crank_nm
    return gearbox_output_power_w(gearbox, t_clutch * w - p_inertia_gbin_w, w)


def crank_torque_for_front_power_nm(gearbox: Gearbox, p_front_w, omega_gbin_radps, tau_inertia_crank_nm=0.0,
                                    p_inertia_gbin_w=0.0):
    """Inverse of :func:`front_wheel_power_w`: net crank torque [Nm] for a front-wheel power (0 at standstill)."""
    w = np.asarray(omega_gbin_radps, dtype=float)
    safe = np.where(w > 0, w, 1.0)
    t = (gearbox_input_power_w(gearbox, p_front_w, w) + p_inertia_gbin_w) / safe + tau_inertia_crank_nm
    return np.where(w > 0, t, 0.0)


def rear_wheel_power_w(rear: RearDrive, t_erad_nm, omega_erad_radps, p_inertia_erad_w=0.0):
    """Rear-wheel power [W] of an ERAD torque: the rotor's inertia power first, then the EGB (eq. 4.18-4.20)."""
    return reduction_output_power_w(rear, np.asarray(t_erad_nm, dtype=float) * omega_erad_radps
                                    - p_inertia_erad_w)


def erad_torque_for_rear_power_nm(rear: RearDrive, p_rear_w, omega_erad_radps, p_inertia_erad_w=0.0):
    """Inverse of :func:`rear_wheel_power_w` [Nm] (0 at standstill)."""
    w = np.asarray(omega_erad_radps, dtype=float)
    safe = np.where(w > 0, w, 1.0)
    return np.where(w > 0, (reduction_input_power_w(rear, p_rear_w) + p_inertia_erad_w) / safe, 0.0)


def reduction_output_power_w(rear: RearDrive, p_in_w):
    """Rear-wheel power [W] from ERAD shaft power through the EGB, eq. 5.14-5.15."""
    return rule_arrays.directional_array(rear.reduction_efficiency, p_in_w, True)


def reduction_input_power_w(rear: RearDrive, p_out_w):
    """Inverse of :func:`reduction_output_power_w`."""
    return rule_arrays.directional_array(rear.reduction_efficiency, p_out_w, False)


# ---------------------------------------------------------------- battery


def battery_ocv_r(battery: Battery, soc, p_batt_w):
    """Open-circuit voltage [V] and the resistance [ohm] for the power's direction."""
    s = np.asarray(soc, dtype=float)
    u = battery.ocv_v(s)
    r = np.where(np.asarray(p_batt_w) >= 0.0, battery.r_discharge_ohm(s), battery.r_charge_ohm(s))
    return u, r


def battery_current_a(battery: Battery, p_batt_w, soc):
    """Battery current [A] for terminal power ``p_batt_w`` [W], thesis eq. 4.30
    (:func:`emsbench.model.rules.battery_current_a`).

    NaN where the power exceeds the maximum the cell chemistry can deliver
    (U_oc^2 < 4 R_i P).
    """
    p = np.asarray(p_batt_w, dtype=float)
    u, r = battery_ocv_r(battery, soc, p)
    return rule_arrays.battery_current_array(p, u, r)


def battery_terminal_power_w(battery: Battery, current_a, soc):
    """Terminal power [W] for a current [A], thesis eq. 4.29 (:func:`emsbench.model.rules.terminal_power_w`)."""
    i = np.asarray(current_a, dtype=float)
    s = np.asarray(soc, dtype=float)
    r = np.where(i >= 0.0, battery.r_discharge_ohm(s), battery.r_charge_ohm(s))
    return rule_arrays.terminal_power_array(i, battery.ocv_v(s), r)


def battery_effective_current_a(battery: Battery, current_a):
    """Current [A] that changes the stored charge: coulombic efficiency on charge
    (:func:`emsbench.model.rules.effective_current_a`)."""
    return rule_arrays.effective_current_array(current_a, battery.coulombic_efficiency)


def battery_chemical_power_w(battery: Battery, current_a, soc):
    """Electrochemical power P_ech = U_oc I [W], thesis eq. 3.6 and 5.18
    (:func:`emsbench.model.rules.chemical_power_w`).

    With a coulombic efficiency below one the charging current is weighted by
    it, so that P_ech = -dSoC/dt U_oc Q_0 holds in both directions.
    """
    return rule_arrays.chemical_power_array(current_a, battery.ocv_v(np.asarray(soc, dtype=float)),
                                      battery.coulombic_efficiency)


def battery_power_limits_w(battery: Battery, soc, resistance_factor=None):
    """(minimum, maximum) terminal power [W] at ``soc``, all limits combined
    (:func:`emsbench.model.rules.battery_power_limits`).

    Combines the power limits, the current limits, the terminal-voltage window
    and the maximum-power point U_oc / (2 R_i) beyond which eq. 4.30 has no
    solution.  ``resistance_factor`` (broadcast with ``soc``) scales both
    resistances: the cells' temperature's (``battery.thermal``).
    """
    return battery_state_at(battery, soc, resistance_factor)[3:]


def battery_state_at(battery: Battery, soc, resistance_factor=None) -> tuple:
    """(U_oc, R_dis, R_chg, the power limits of :func:`battery_power_limits_w`) at ``soc``, both resistances times
    ``resistance_factor`` (the cells' temperature's) where given: the battery's state as
    :func:`emsbench.model.rules.interval_charge_as` takes it."""
    s = np.asarray(soc, dtype=float)
    u, r_d, r_c = battery.ocv_v(s), battery.r_discharge_ohm(s), battery.r_charge_ohm(s)
    if resistance_factor is not None:
        r_d, r_c = resistance_factor * r_d, resistance_factor * r_c
    lo, hi = rule_arrays.battery_power_limits_array(u, r_d, r_c, rules.battery_limits(battery))
    return u, r_d, r_c, lo, hi


def battery_pack_energy_kwh(battery: Battery) -> float:
    """The pack's energy [kWh]: its capacity times its mean open-circuit voltage over SoC 0..1 (what a price per
    kWh of pack counts)."""
    soc = np.linspace(0.0, 1.0, 1001)
    return float(battery.capacity_ah * np.trapezoid(battery.ocv_v(soc), soc) / 1000.0)


def soc_step(battery: Battery, current_a, dt_s):
    """SoC change over ``dt_s`` at constant current, thesis eq. 4.27."""
    return -battery_effective_current_a(battery, current_a) * dt_s / battery.capacity_as
