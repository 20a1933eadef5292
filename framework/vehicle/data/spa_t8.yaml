# Vehicle parameter set: Volvo SPA "T8 Twin Engine"-like parallel plug-in hybrid (XC90 T8, 2016-2020, 9.2 kWh).
# Values from shared parameter table vehicle_T8like_default_parameters.csv; status and source key on every line
# (VERIFIED = stated by a cited source, DERIVED = computed from cited data, ESTIMATE = typical value, not published).
# Source keys and map derivations: PROVENANCE.md in this folder. Speeds in rpm, everything else SI.
name: spa_t8
description: >-
  Volvo SPA T8 Twin Engine-like parallel PHEV (XC90 T8 2016-2020): 2.0 L turbo + supercharged petrol engine
  with crank-integrated starter generator and 8-speed automatic on the front axle, electric rear axle drive
  with disconnect clutch, 9.2 kWh 96s battery. Maps are derived (scaled ADVISOR data), not measured Volvo data.
chassis:
  mass_kg: 2400                     # ESTIMATE GCC2015: curb mass 2295 kg + ~100 kg driver/payload
  wheel_radius_m: 0.365             # DERIVED EPA22;WIKI_AWF8F35: from N/V 26.2 rpm/mph, axle 3.33, 8th gear 0.673
  drag_coefficient: 0.37            # DERIVED EPA22: CdA_effective 1.061 m2 / frontal area 2.85 m2
  frontal_area_m2: 2.85             # ESTIMATE NST2016: 0.80 x width 2.008 m x height 1.776 m
  air_density_kgpm3: 1.2            # ESTIMATE: standard air
  rolling_resistance_cr0: 0.0082    # DERIVED EPA22: F0/(ETW g)
  rolling_resistance_cr1_spm: 0.0   # ESTIMATE EPA22: EPA F1 slightly negative (fit artefact), set 0
  wheel_inertia_kgm2: 5.48          # ESTIMATE ADVISOR_WH_SUV: 4 x 1.37 kg m2 (wheels as solid cylinders)
engine:
  fuel_map: {file: maps/engine_T8like_VEP4_2p0L_235kW_fuel_map_DERIVED.csv, speed_rpm: speed_rpm, torque_nm: torque_Nm, fuel_rate_gps: fuel_rate_g_s}  # DERIVED ADVISOR_FC_SI95: Saturn 1.9 L map transferred to 1.969 L boosted
  full_load: {file: maps/engine_T8like_VEP4_2p0L_235kW_full_load_curve.csv, speed_rpm: speed_rpm, max_torque_nm: max_torque_Nm, drag_torque_nm: closed_throttle_torque_Nm}  # VERIFIED NST2016 (400 Nm 2200-5400 rpm, 235 kW 5700 rpm), other points and drag ESTIMATE
  idle_speed_rpm: 750               # ESTIMATE: typical
  max_speed_rpm: 6500               # ESTIMATE: typical redline
  inertia_kgm2: 0.25                # ESTIMATE ADVISOR_FC_SI95: 0.1 kg m2 x power scale 235/95
  fuel_lhv_mjpkg: 42.6              # VERIFIED ADVISOR_FC_SI95: gasoline
  fuel_density_kgpl: 0.749          # VERIFIED ADVISOR_FC_SI95: gasoline
isg:
  efficiency_map: {file: maps/motor_CISG_34kW_150Nm_scaled_from_MC_PM49_eff_map_DERIVED.csv, speed_rpm: speed_rpm, torque_nm: torque_Nm, electrical_power_w: electrical_power_W}  # DERIVED ADVISOR_MC_PM49 scaled to 34 kW / 150 Nm (VERIFIED CARSCOOPS2014;NEWATLAS2014)
  torque_limits: {file: maps/motor_CISG_34kW_150Nm_scaled_from_MC_PM49_torque_limits_DERIVED.csv, speed_rpm: speed_rpm, max_torque_nm: max_motoring_torque_Nm, min_torque_nm: max_generating_torque_scaled_Nm}  # DERIVED ADVISOR_MC_PM49: scaled asymmetric generating limit (inside the loss map)
  max_speed_rpm: 6500               # ESTIMATE: limited by the engine on the crankshaft (machine itself 10794 rpm, DERIVED ADVISOR_MC_PM49)
  inertia_kgm2: 0.06                # ESTIMATE ADVISOR_MC_PM49: large-diameter crank rotor (PM49 0.0507 kg m2)
  ratio: 1.0                        # VERIFIED CARSCOOPS2014: crankshaft-mounted
gearbox:
  ratios: [5.250, 3.029, 1.950, 1.457, 1.221, 1.000, 0.809, 0.673]  # VERIFIED WIKI_AWF8F35: Aisin AWF8F45 set (use by Volvo ASSUMED, consistent with EPA N/V)
  final_drive_ratio: 3.33           # VERIFIED EPA22: axle ratio XC90 T8
  efficiency: 0.95                  # ESTIMATE: typical 8AT + differential, converter locked
  spin_loss_nm: 0.0                 # ESTIMATE: drag losses lumped into the efficiency
  inertia_kgm2: 0.05                # ESTIMATE: turbine + input shaft
  launch_slip: true                 # DERIVED VOLVO_TG81SC: converter lock-up only in gears 2-8, so 1st gear may slip
rear:
  efficiency_map: {file: maps/motor_ERAD_65kW_240Nm_scaled_from_MC_PM49_eff_map_DERIVED.csv, speed_rpm: speed_rpm, torque_nm: torque_Nm, electrical_power_w: electrical_power_W}  # DERIVED ADVISOR_MC_PM49 scaled to 65 kW / 240 Nm (VERIFIED IEVS2015)
  torque_limits: {file: maps/motor_ERAD_65kW_240Nm_scaled_from_MC_PM49_torque_limits_DERIVED.csv, speed_rpm: speed_rpm, max_torque_nm: max_motoring_torque_Nm, min_torque_nm: max_generating_torque_scaled_Nm}  # DERIVED ADVISOR_MC_PM49: scaled (asymmetric) limit, the only one inside the loss map
  max_speed_rpm: 12897.6            # DERIVED ADVISOR_MC_PM49: PM49 8500 rpm x speed scale 1.51737 (~177 km/h at the wheels)
  inertia_kgm2: 0.035               # ESTIMATE ADVISOR_MC_PM49: high-speed 240 Nm rotor
  reduction_ratio: 10.0             # VERIFIED IEVS2015;GKN2015: "10 gear ratio", eAxle output 2400 Nm = 240 Nm x 10
  reduction_efficiency: 0.97        # ESTIMATE: single-stage reduction + differential
  reduction_inertia_kgm2: 0.0       # ESTIMATE: reduction gears neglected (rotor inertia dominates, x ratio^2)
  sync_efficiency: 0.9              # ESTIMATE: share of rotor kinetic energy recovered/charged when synchronising the clutch
battery:
  table: {file: maps/battery_T8like_96s_9p2kWh_pack_25C_DERIVED.csv, soc: soc, ocv_v: ocv_pack_V, r_discharge_ohm: r_discharge_pack_ohm, r_charge_ohm: r_charge_pack_ohm}  # DERIVED ADVISOR_ESS_LI7: Saft cell at 25 C scaled to 96s 9.2 kWh
  capacity_ah: 26.82                # DERIVED ADVISOR_ESS_LI7: 9.2 kWh (VERIFIED CHARGED2014;IEVS2015) / (96 x mean OCV)
  coulombic_efficiency: 0.99        # VERIFIED ADVISOR_ESS_LI7: Saft cell at 25 C
  discharge_power_max_w: 65000      # VERIFIED CHARGED2014;NEWATLAS2014: "capable of delivering 65 kW"
  charge_power_max_w: 50000         # ESTIMATE: typical regen/charging limit of a ~9 kWh PHEV pack
  discharge_current_max_a: 250      # ESTIMATE: 65 kW at the 270 V minimum voltage is 241 A
  charge_current_max_a: 200         # ESTIMATE: above 50 kW / 300 V = 167 A, so the power limit governs
  voltage_min_v: 270                # VERIFIED CHARGED2014;NEWATLAS2014: published 270-400 V window
  voltage_max_v: 400                # VERIFIED CHARGED2014;NEWATLAS2014
  soc_min: 0.15                     # ESTIMATE: usable window not published (~80 % of gross typical)
  soc_max: 0.95                     # ESTIMATE: as soc_min
auxiliary:
  power_w: 700                      # ESTIMATE ADVISOR_ACC: ACC_HYBRID "700-W constant electric load" (DC/DC from HV bus)
transitions:
  ice_start_fuel_g: 0.15            # ESTIMATE: ~1 s of idle fuel for start enrichment
  ice_start_energy_j: 2000          # ESTIMATE: CISG spins 0.25 kg m2 to ~900 rpm (1.1 kJ kinetic) + compression/friction + losses
  downshift_fuel_g_per_gear: 0.0    # DERIVED: 0 with shaft_kinetic_energy: charged, which charges the engine's speed-up from the shaft speeds; the thesis's fixed fuel stood for that energy (0.2 g per gear, PROVENANCE.md): use it with `ignored`
  shaft_kinetic_energy: charged     # a mode change that speeds up a front shaft pays its kinetic energy (docs/theory/model.md)
strategy_defaults:
  equivalence_factor: 2.8           # ESTIMATE: default costate for the SoC correction of single solves
