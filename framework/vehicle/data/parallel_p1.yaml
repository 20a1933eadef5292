# ILLUSTRATIVE EXAMPLE SET - not a real vehicle. It shows the range of the vehicle file format:
# a lighter front-drive P1 parallel hybrid with one electric machine on the crankshaft (no rear axle drive),
# a 6-speed gearbox, an engine given by a brake-efficiency curve instead of a fuel map, and a battery with
# equal charge and discharge resistance. All values are plausible round numbers chosen by hand; the CISG maps
# are those of spa_t8 (DERIVED, see PROVENANCE.md), the other map CSVs are illustrative hand-written curves.
name: parallel_p1
description: >-
  Illustrative P1 parallel plug-in hybrid (not a real vehicle): 1600 kg, 1.5 L turbo petrol engine described
  by a generic efficiency curve, 34 kW crankshaft starter generator, 6-speed gearbox, 8.4 kWh battery.
chassis:
  mass_kg: 1600                     # ILLUSTRATIVE: compact/mid-size car with driver
  wheel_radius_m: 0.32              # ILLUSTRATIVE: e.g. 225/45 R18
  drag_coefficient: 0.30            # ILLUSTRATIVE
  frontal_area_m2: 2.3              # ILLUSTRATIVE
  air_density_kgpm3: 1.2            # standard air
  rolling_resistance_cr0: 0.009     # ILLUSTRATIVE
  rolling_resistance_cr1_spm: 0.0   # ILLUSTRATIVE
  wheel_inertia_kgm2: 3.2           # ILLUSTRATIVE: 4 x 0.8 kg m2
engine:
  efficiency_curve: {file: maps/engine_generic_efficiency_curve.csv, torque_nm: torque_Nm, efficiency: brake_efficiency}  # ILLUSTRATIVE generic SI curve
  idle_fuel_rate_gps: 0.15          # ILLUSTRATIVE: zero-torque fuel rate (Willans intercept)
  full_load: {file: maps/engine_generic_full_load_curve.csv, speed_rpm: speed_rpm, max_torque_nm: max_torque_Nm, drag_torque_nm: closed_throttle_torque_Nm}  # ILLUSTRATIVE 250 Nm turbo plateau
  idle_speed_rpm: 800               # ILLUSTRATIVE
  max_speed_rpm: 6000               # ILLUSTRATIVE
  inertia_kgm2: 0.18                # ILLUSTRATIVE
  fuel_lhv_mjpkg: 42.6              # gasoline (as spa_t8)
  fuel_density_kgpl: 0.749          # gasoline (as spa_t8)
isg:
  efficiency_map: {file: maps/motor_CISG_34kW_150Nm_scaled_from_MC_PM49_eff_map_DERIVED.csv, speed_rpm: speed_rpm, torque_nm: torque_Nm, electrical_power_w: electrical_power_W}  # DERIVED (spa_t8 CISG map)
  torque_limits: {file: maps/motor_CISG_34kW_150Nm_scaled_from_MC_PM49_torque_limits_DERIVED.csv, speed_rpm: speed_rpm, max_torque_nm: max_motoring_torque_Nm, min_torque_nm: max_generating_torque_scaled_Nm}  # DERIVED (spa_t8 CISG limits)
  max_speed_rpm: 6000               # limited by the engine on the crankshaft
  inertia_kgm2: 0.05                # ILLUSTRATIVE
  ratio: 1.0                        # on the crankshaft
gearbox:
  ratios: [4.044, 2.371, 1.556, 1.159, 0.852, 0.672]  # ILLUSTRATIVE: spread 6.0, of the order of common 6-speed automatics
  final_drive_ratio: 3.7            # ILLUSTRATIVE: 6th gear at 120 km/h = ~2470 rpm
  efficiency: 0.95                  # ILLUSTRATIVE
  spin_loss_nm: 0.0                 # ILLUSTRATIVE: lumped into the efficiency
  inertia_kgm2: 0.04                # ILLUSTRATIVE
  launch_slip: true                 # ILLUSTRATIVE: launch clutch / converter slips in 1st gear
battery:
  table: {file: maps/battery_generic_84s_8p4kWh_pack.csv, soc: soc, ocv_v: ocv_V, r_discharge_ohm: r_ohm, r_charge_ohm: r_ohm}  # ILLUSTRATIVE: one resistance column for both directions
  capacity_ah: 24.7                 # ILLUSTRATIVE: 8.4 kWh / mean OCV 340 V
  coulombic_efficiency: 1.0         # ILLUSTRATIVE: ideal charge counting
  discharge_power_max_w: 50000      # ILLUSTRATIVE
  charge_power_max_w: 35000         # ILLUSTRATIVE
  discharge_current_max_a: 200      # ILLUSTRATIVE
  charge_current_max_a: 150         # ILLUSTRATIVE
  voltage_min_v: 280                # ILLUSTRATIVE
  voltage_max_v: 390                # ILLUSTRATIVE
  soc_min: 0.15                     # ILLUSTRATIVE
  soc_max: 0.95                     # ILLUSTRATIVE
auxiliary:
  power_w: 500                      # ILLUSTRATIVE
transitions:
  ice_start_fuel_g: 0.12            # ILLUSTRATIVE
  ice_start_energy_j: 1500          # ILLUSTRATIVE
  downshift_fuel_g_per_gear: 0.0    # DERIVED: 0 with shaft_kinetic_energy: charged, which charges the engine's speed-up from the shaft speeds; the thesis's fixed fuel stood for that energy (0.08 g per gear, PROVENANCE.md): use it with `ignored`
  shaft_kinetic_energy: charged     # a mode change that speeds up a front shaft pays its kinetic energy (docs/theory/model.md)
strategy_defaults:
  equivalence_factor: 2.8           # ILLUSTRATIVE: as spa_t8
