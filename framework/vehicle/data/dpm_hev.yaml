# Vehicle parameter set: the parallel-HEV example of ETH's DPM function (Sundstrom & Guzzella, dpm_1_1_2/hev.m and
# hev_main.m; header states MPL-2.0), written from its model facts: numbers and semantics, no code. A textbook
# model, not a real car. Every value below is DPM's (SOURCE DPM) unless marked otherwise; where emsbench's physics
# differ from DPM's (gear 0 while moving, friction brakes with the clutch open, interval-mean discretisation) the
# difference is listed in PROVENANCE.md, section dpm_hev. Speeds in rpm (DPM's rad/s x 30/pi), everything else SI.
name: dpm_hev
description: >-
  DPM's parallel-HEV example (ETH Zurich): P2 hybrid, engine - clutch K0 - 130 Nm machine (ADVISOR PM25) -
  5-speed gearbox - front wheels, 1800 kg, 6 Ah battery; engine by efficiency over speed with drag and inertia
  counted only with K0 closed. A textbook benchmark model, not a real car.
chassis:
  mass_kg: 1800                     # DPM
  wheel_radius_m: 0.3               # DPM
  drag_coefficient: 0.4             # DPM: aero force 0.48 v^2 N = 0.5 x 1.2 x 0.4 x 2.0
  frontal_area_m2: 2.0              # DPM
  air_density_kgpm3: 1.2            # DPM
  rolling_resistance_cr0: 0.008     # DPM: 144 N = 0.008 x 1800 kg x 10 m/s^2, while moving
  rolling_resistance_cr1_spm: 0.0   # DPM
  wheel_inertia_kgm2: 0.0           # DPM: no wheel inertia
  gravity_mps2: 10.0                # DPM (its 144 N rolling force uses 10 m/s^2; no grade in its cycles)
engine:
  efficiency_over_speed: {file: maps/engine_dpm_hev_indicated_efficiency.csv, speed_rpm: speed_rpm, efficiency: efficiency}  # DPM eta(w): fuel = (brake + drag + inertia torque) w / eta / LHV, none at or below the drag
  full_load: {file: maps/engine_dpm_hev_full_load.csv, speed_rpm: speed_rpm, max_torque_nm: max_indicated_torque_Nm, drag_torque_nm: drag_torque_Nm}  # DPM Tmax (indicated) and Te0 (drag)
  full_load_torque: indicated       # DPM: Tmax limits brake torque + drag + inertia torque
  idle_speed_rpm: 954.9296585514    # DPM: 100 rad/s, no positive engine torque below it
  max_speed_rpm: 5729.5779513082    # DPM: 600 rad/s, the machine's top speed (it turns with the gearbox input)
  inertia_kgm2: 0.14                # DPM: counted only with the clutch closed
  fuel_lhv_mjpkg: 42.5              # DPM
  fuel_density_kgpl: 0.745          # ESTIMATE: gasoline (DPM gives fuel mass only; the density only converts to litres)
p2:
  efficiency_table: {file: maps/motor_dpm_hev_PM25_efficiency.csv, speed_rpm: speed_rpm, torque_nm: torque_Nm, efficiency: efficiency}  # DPM (ADVISOR PM25): eta over speed and |torque|, bilinear
  torque_limits: {file: maps/motor_dpm_hev_PM25_torque_limits.csv, speed_rpm: speed_rpm, max_torque_nm: max_torque_Nm, min_torque_nm: min_torque_Nm}  # DPM: symmetric
  max_speed_rpm: 5729.5779513082    # DPM: 600 rad/s (its efficiency table ends there)
  inertia_kgm2: 0.03                # DPM: always turning with the gearbox input
  ratio: 1.0                        # DPM: on the gearbox input shaft
k0_clutch: true                     # DPM: with the clutch open the engine stands still (no drag, no fuel, no inertia)
gearbox:
  ratios: [17.0, 9.6, 6.3, 4.6, 3.7]  # DPM: total ratios, final drive included (DPM lists a 6th of 3.5 its cycles never use)
  final_drive_ratio: 1.0            # DPM: in the ratios
  efficiency: 0.95                  # DPM: T_in = T_out / (i 0.95) driving, T_out 0.95 / i braking
  spin_loss_nm: 0.0                 # DPM
  inertia_kgm2: 0.0                 # DPM: none besides the engine and the machine
  launch_slip: false                # DPM: the engine turns with the gearbox input (it gives no torque below 100 rad/s)
battery:
  table: {file: maps/battery_dpm_hev.csv, soc: soc, ocv_v: ocv_V, r_discharge_ohm: r_discharge_ohm, r_charge_ohm: r_charge_ohm}  # DPM
  capacity_ah: 6.0                  # DPM
  coulombic_efficiency: 0.9         # DPM: on charge
  discharge_power_max_w: 1.0e9      # DPM: no power limit (only the cells' maximum-power point); a bound far above it
  charge_power_max_w: 1.0e9         # DPM: as discharge
  discharge_current_max_a: 100      # DPM
  charge_current_max_a: 138.88888888888889  # DPM: 125 A on 0.9 x the current (its limit applies after the coulombic efficiency)
  voltage_min_v: 0.0                # DPM: no voltage limit
  voltage_max_v: 1.0e6              # DPM: no voltage limit
  soc_min: 0.0                      # DPM: the problem's window (0.4..0.7 in DPM's example) is set per scenario
  soc_max: 1.0                      # DPM: as soc_min
auxiliary:
  power_w: 0.0                      # DPM: no auxiliary load
transitions:
  ice_start_fuel_g: 0.0             # DPM: no start cost
  ice_start_energy_j: 0.0           # DPM: no start cost
  downshift_fuel_g_per_gear: 0.0    # DPM: no shift cost
  shaft_kinetic_energy: ignored     # DPM's convention: shaft kinetic energy at mode changes is free (docs/theory/model.md)
strategy_defaults:
  equivalence_factor: 2.5           # ESTIMATE: default costate for the SoC correction of single solves
