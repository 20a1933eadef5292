"""Component models against hand-computed values (thesis chapter 4 and 5.4-5.5)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from emsbench.vehicle import components as comp
from emsbench.vehicle.maps import Map1D, Map2D
from emsbench.vehicle.modes import erad_sync_curve, erad_sync_energy_j, erad_sync_time_s, operating_modes
from emsbench.vehicle.params import Battery, Chassis, ElectricMachine, Gearbox, RearDrive


def const(value, lo=0.0, hi=1.0):
    return Map1D(np.array([lo, hi]), np.array([value, value]))


CHASSIS = Chassis(mass_kg=2400, wheel_radius_m=0.365, drag_coefficient=0.37, frontal_area_m2=2.85,
                  air_density_kgpm3=1.2, rolling_resistance_cr0=0.0082,
                  rolling_resistance_cr1_spm=0.0, wheel_inertia_kgm2=5.48)


def battery(r_dis=0.125, r_chg=0.125, eta_c=1.0, ocv=340.0):
    return Battery(ocv_v=const(ocv), r_discharge_ohm=const(r_dis), r_charge_ohm=const(r_chg),
                   capacity_ah=26.82, coulombic_efficiency=eta_c, discharge_power_max_w=65e3,
                   charge_power_max_w=50e3, discharge_current_max_a=250, charge_current_max_a=200,
                   voltage_min_v=270, voltage_max_v=400, soc_min=0.15, soc_max=0.95)


def test_road_load_hand_values():
    # F_air = 0.5*1.2*0.37*2.85*20^2 = 253.08 N; F_roll = 2400*9.81*0.0082 = 193.0608 N
    assert comp.road_load_force_n(CHASSIS, 20.0) == pytest.approx(253.08 + 193.0608, rel=1e-12)
    # at standstill only the grade acts: 2400*9.81*sin(0.1)
    assert comp.road_load_force_n(CHASSIS, 0.0, 0.1) == pytest.approx(2400 * 9.81 * math.sin(0.1))


def test_wheel_demand_hand_value():
    # T = a (m r + J/r) + r F: a = 1, v = 10 -> F = 63.27 + 193.0608
    t = comp.wheel_torque_demand_nm(CHASSIS, 10.0, 1.0, 0.0, extra_inertia_kgm2=3.5)
    expected = (2400 * 0.365 + (5.48 + 3.5) / 0.365) + 0.365 * (63.27 + 193.0608)
    assert t == pytest.approx(expected, rel=1e-12)


def test_battery_current_hand_value():
    bat = battery()
    # I = (340 - sqrt(340^2 - 4*0.125*20000)) / (2*0.125) = (340 - 324.9615) / 0.25
    assert comp.battery_current_a(bat, 20e3, 0.5) == pytest.approx((340 - math.sqrt(105600)) / 0.25)
    assert np.isnan(comp.battery_current_a(bat, 340 ** 2 / (4 * 0.125) * 1.01, 0.5))


def test_battery_directional_resistance_and_coulombic_efficiency():
    bat = battery(r_dis=0.2, r_chg=0.1, eta_c=0.98)
    i_chg = comp.battery_current_a(bat, -10e3, 0.5)
    assert i_chg == pytest.approx((340 - math.sqrt(340 ** 2 + 4 * 0.1 * 10e3)) / 0.2)
    assert comp.battery_chemical_power_w(bat, i_chg, 0.5) == pytest.approx(340 * 0.98 * i_chg)
    assert comp.soc_step(bat, -10.0, 1.0) == pytest.approx(0.98 * 10.0 / (26.82 * 3600))


def test_battery_power_limits_combine_current_and_voltage():
    bat = battery(r_dis=0.5)
    lo, hi = comp.battery_power_limits_w(bat, 0.5)
    # current limit by the voltage window: (340 - 270)/0.5 = 140 A -> P = 140*(340 - 70) = 37.8 kW
    assert hi == pytest.approx(140 * 270)
    assert lo == pytest.approx(-50e3)


def test_gearbox_direction_aware():
    gb = Gearbox(ratios=(3.0, 1.0), final_drive_ratio=3.0, efficiency=0.95, spin_loss_nm=0.0,
                 inertia_kgm2=0.05)
    assert comp.gearbox_output_power_w(gb, 10e3, 100.0) == pytest.approx(9500.0)
    assert comp.gearbox_output_power_w(gb, -9500.0, 100.0) == pytest.approx(-10e3)
    assert comp.gearbox_input_power_w(gb, 9500.0, 100.0) == pytest.approx(10e3)
    gb_spin = Gearbox(ratios=(1.0,), final_drive_ratio=1.0, efficiency=1.0, spin_loss_nm=2.0,
                      inertia_kgm2=0.0)
    assert comp.gearbox_output_power_w(gb_spin, 1000.0, 100.0) == pytest.approx(800.0)


def test_engine_willans_below_zero_torque(spa_t8):
    eng = spa_t8.engine
    w = 2000 * math.pi / 30
    drag = float(eng.drag_torque_nm(w))
    f0 = float(eng.fuel_rate_gps(w, 0.0))
    assert comp.engine_fuel_rate_gps(eng, w, drag) == 0.0
    assert comp.engine_fuel_rate_gps(eng, w, drag / 2) == pytest.approx(f0 / 2)
    assert comp.engine_fuel_rate_gps(eng, w, 100.0) == pytest.approx(float(eng.fuel_rate_gps(w, 100.0)))


def _machine(t_max=240.0, j=0.035, w_max=1000.0):
    grid = Map2D(np.array([0.0, w_max]), np.array([-t_max, t_max]), np.full((2, 2), 0.0) + 100.0)
    return ElectricMachine("erad", const(t_max, 0, w_max), const(-t_max, 0, w_max), w_max, j, grid)


def test_erad_sync_time_constant_torque_is_exact():
    rear = RearDrive(_machine(), reduction_ratio=10.0, reduction_efficiency=0.97,
                     reduction_inertia_kgm2=0.0, sync_efficiency=0.9, sync_step_s=1e-4)
    # J w' = T  ->  t(w) = J w / T
    assert erad_sync_time_s(rear, 500.0) == pytest.approx(0.035 * 500 / 240, abs=2e-4)
    omega, time = erad_sync_curve(rear)
    assert omega[0] == 0.0 and time[0] == 0.0 and np.all(np.diff(omega) > 0)
    assert erad_sync_energy_j(rear, 500.0, True) == pytest.approx(0.5 * 0.035 * 500 ** 2 / 0.9)
    assert erad_sync_energy_j(rear, 500.0, False) == pytest.approx(-0.5 * 0.035 * 500 ** 2 * 0.9)


def test_modes_table_5_1(spa_t8):
    modes = operating_modes(spa_t8)
    table = [(m.erad_on, m.ice_on, m.gear) for m in modes]
    expected = ([(False, True, g) for g in range(9)] + [(True, True, g) for g in range(9)]
                + [(True, False, 0), (False, False, 0)])
    assert table == expected
    assert [m.number for m in modes] == list(range(1, 21))


def test_modes_follow_components(p1_vehicle):
    modes = operating_modes(p1_vehicle)
    n = p1_vehicle.gearbox.n_gears
    assert len(modes) == n + 2
    assert not any(m.erad_on for m in modes)
