# ILLUSTRATIVE EXAMPLE SET - not a real vehicle. A P2 plug-in hybrid of the kind most PHEVs on the road are (VW, BMW,
# Mercedes, Hyundai and Kia): engine - clutch K0 - electric machine on the gearbox input - 6-speed dual-clutch
# gearbox - front wheels, no rear machine. Values are plausible round numbers chosen by hand (ILLUSTRATIVE); the
# engine curves are parallel_p1's generic ones, the machine maps those of spa_t8's ERAD (DERIVED, see PROVENANCE.md).
name: p2_phev
description: >-
  Illustrative P2 plug-in hybrid (not a real vehicle): 1650 kg compact, 1.5 L turbo petrol engine, clutch K0,
  65 kW / 240 Nm machine on the input of a 6-speed dual-clutch gearbox, 8.4 kWh battery.
chassis:
  mass_kg: 1650                     # ILLUSTRATIVE: compact PHEV with driver
  wheel_radius_m: 0.316             # ILLUSTRATIVE: e.g. 225/45 R17
  drag_coefficient: 0.30            # ILLUSTRATIVE
  frontal_area_m2: 2.2              # ILLUSTRATIVE
  air_density_kgpm3: 1.2            # standard air
  rolling_resistance_cr0: 0.009     # ILLUSTRATIVE
  rolling_resistance_cr1_spm: 0.0   # ILLUSTRATIVE
  wheel_inertia_kgm2: 3.0           # ILLUSTRATIVE: 4 x 0.75 kg m2
engine:
  efficiency_curve: {file: maps/engine_generic_efficiency_curve.csv, torque_nm: torque_Nm, efficiency: brake_efficiency}  # ILLUSTRATIVE generic SI curve (as parallel_p1)
  idle_fuel_rate_gps: 0.15          # ILLUSTRATIVE: zero-torque fuel rate (Willans intercept)
  full_load: {file: maps/engine_generic_full_load_curve.csv, speed_rpm: speed_rpm, max_torque_nm: max_torque_Nm, drag_torque_nm: closed_throttle_torque_Nm}  # ILLUSTRATIVE 250 Nm turbo plateau (as parallel_p1)
  idle_speed_rpm: 800               # ILLUSTRATIVE
  max_speed_rpm: 6000               # ILLUSTRATIVE
  inertia_kgm2: 0.18                # ILLUSTRATIVE: counted only with K0 closed
  fuel_lhv_mjpkg: 42.6              # gasoline (as spa_t8)
  fuel_density_kgpl: 0.749          # gasoline (as spa_t8)
p2:
  efficiency_map: {file: maps/motor_ERAD_65kW_240Nm_scaled_from_MC_PM49_eff_map_DERIVED.csv, speed_rpm: speed_rpm, torque_nm: torque_Nm, electrical_power_w: electrical_power_W}  # DERIVED (spa_t8 ERAD map)
  torque_limits: {file: maps/motor_ERAD_65kW_240Nm_scaled_from_MC_PM49_torque_limits_DERIVED.csv, speed_rpm: speed_rpm, max_torque_nm: max_motoring_torque_Nm, min_torque_nm: max_generating_torque_scaled_Nm}  # DERIVED (spa_t8 ERAD limits)
  max_speed_rpm: 6000               # ILLUSTRATIVE: limited with the engine on the same shaft when K0 is closed
  inertia_kgm2: 0.04                # ILLUSTRATIVE: disc-shaped P2 rotor
  ratio: 1.0                        # ILLUSTRATIVE: coaxial on the gearbox input
k0_clutch: true                     # ILLUSTRATIVE: the engine decouples, the machine drives through every gear
gearbox:
  ratios: [3.46, 2.05, 1.30, 0.98, 0.78, 0.64]  # ILLUSTRATIVE: spread 5.4, of the order of 6-speed dual-clutch gearboxes
  final_drive_ratio: 4.1            # ILLUSTRATIVE
  efficiency: 0.95                  # ILLUSTRATIVE
  spin_loss_nm: 0.0                 # ILLUSTRATIVE: lumped into the efficiency
  inertia_kgm2: 0.04                # ILLUSTRATIVE
  launch_slip: true                 # ILLUSTRATIVE: the dual clutch slips in 1st gear below engine idle
battery:
  table: {file: maps/battery_generic_84s_8p4kWh_pack.csv, soc: soc, ocv_v: ocv_V, r_discharge_ohm: r_ohm, r_charge_ohm: r_ohm}  # ILLUSTRATIVE (as parallel_p1)
  capacity_ah: 24.7                 # ILLUSTRATIVE: 8.4 kWh / mean OCV 340 V
  coulombic_efficiency: 1.0         # ILLUSTRATIVE
  discharge_power_max_w: 70000      # ILLUSTRATIVE: above the machine's 65 kW plus auxiliaries
  charge_power_max_w: 40000         # ILLUSTRATIVE
  discharge_current_max_a: 250      # ILLUSTRATIVE
  charge_current_max_a: 150         # ILLUSTRATIVE
  voltage_min_v: 280                # ILLUSTRATIVE
  voltage_max_v: 390                # ILLUSTRATIVE
  soc_min: 0.15                     # ILLUSTRATIVE
  soc_max: 0.95                     # ILLUSTRATIVE
auxiliary:
  power_w: 500                      # ILLUSTRATIVE
transitions:
  ice_start_fuel_g: 0.12            # ILLUSTRATIVE
  ice_start_energy_j: 1500          # ILLUSTRATIVE: K0 slips the engine up to idle, driven by the P2 machine
  downshift_fuel_g_per_gear: 0.0    # 0 with shaft_kinetic_energy: charged (as spa_t8)
  shaft_kinetic_energy: charged     # a mode change that speeds up a shaft pays its kinetic energy (docs/theory/model.md)
strategy_defaults:
  equivalence_factor: 2.8           # ILLUSTRATIVE: as spa_t8
