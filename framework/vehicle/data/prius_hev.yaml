# Vehicle parameter set: a first-generation Toyota Prius-like power-split hybrid (THS: one planetary set).
# Component data from NREL's ADVISOR 2003 files of the Japanese 1998 Prius (NHW10): FC_PRIUS_JPN, MC_PRIUS_JPN,
# GC_PRIUS_JPN, VEH_PRIUS_JPN, WH_PRIUS_JPN, TX_PRIUS_CVT_JPN, and the NiMH module ESS_NIMH6 that ADVISOR's Prius uses
# (ORIGINAL = the source's number, DERIVED = computed from it, ESTIMATE = a typical value it does not give).
# PROVENANCE.md in this folder. Speeds in rpm, else SI.
name: prius_hev
description: >-
  First-generation Toyota Prius-like power-split hybrid (ADVISOR 2003's Japanese 1998 Prius): 1.5 L Atkinson
  engine on the carrier, 15 kW MG1 on the sun, 30 kW MG2 on the ring (78/30 teeth), final drive 3.93,
  40-module 6 Ah NiMH pack (1.7 kWh). Maps from ADVISOR, not measured Toyota data.
topology: power_split
chassis:
  mass_kg: 1398                     # ORIGINAL ADVISOR_PRIUS: recommended test mass (2783 lb curb + 300 lb) / 2.205
  wheel_radius_m: 0.287             # ORIGINAL ADVISOR_PRIUS WH_PRIUS_JPN: rolling radius, 165/65R15 measured
  drag_coefficient: 0.30            # ORIGINAL ADVISOR_PRIUS VEH_PRIUS_JPN: "from toyota press release"
  frontal_area_m2: 1.746            # ORIGINAL ADVISOR_PRIUS VEH_PRIUS_JPN (0.69 x width x height: low, see PROVENANCE.md)
  air_density_kgpm3: 1.2            # ORIGINAL ADVISOR_PRIUS
  rolling_resistance_cr0: 0.009     # ORIGINAL ADVISOR_PRIUS WH_PRIUS_JPN
  rolling_resistance_cr1_spm: 0.0   # ORIGINAL ADVISOR_PRIUS
  wheel_inertia_kgm2: 3.38          # DERIVED ADVISOR_PRIUS: the WH file's own estimate formula
engine:
  fuel_map: {file: maps/engine_prius_FC_PRIUS_JPN_fuel_map_DERIVED.csv, speed_rpm: speed_rpm, torque_nm: torque_Nm, fuel_rate_gps: fuel_rate_g_s}  # DERIVED ADVISOR_PRIUS FC_PRIUS_JPN: 0 Nm column and cells above full load extrapolated
  full_load: {file: maps/engine_prius_FC_PRIUS_JPN_full_load_ORIGINAL.csv, speed_rpm: speed_rpm, max_torque_nm: max_torque_Nm, drag_torque_nm: closed_throttle_torque_Nm}  # ORIGINAL ADVISOR_PRIUS fc_max_trq, fc_ct_trq -40 Nm (a cranking torque)
  idle_speed_rpm: 1200              # ORIGINAL ADVISOR_PRIUS PTC_PRIUS_JPN vc_idle_spd (the engine stops rather than idles)
  max_speed_rpm: 4000               # ORIGINAL ADVISOR_PRIUS PTC_PRIUS_JPN cs_max_fc_spd
  inertia_kgm2: 0.18                # ORIGINAL ADVISOR_PRIUS fc_inertia ("unknown": the source's estimate)
  fuel_lhv_mjpkg: 42.6              # ORIGINAL ADVISOR_PRIUS fc_fuel_lhv
  fuel_density_kgpl: 0.749          # ORIGINAL ADVISOR_PRIUS fc_fuel_den
  thermal:                          # the block's warm-up (a scenario's soak); FASTSim 3.1's lumped model
    heat_capacity_jpk: 55523        # DERIVED ADVISOR_PRIUS (fc_base_mass 1.8 + fc_acc_mass 0.8 kg/kW) x 42.71 kW x fc_cp 500 J/kgK
    convection_length_m: 0.5427     # ORIGINAL FASTSIM31_SONATA length_for_convection
    htc_wpm2k: 60.78                # ORIGINAL FASTSIM31_SONATA htc_to_amb_stop
    radiator_effectiveness: 168.06  # ORIGINAL FASTSIM31_SONATA radiator_effectiveness
    heat_share_to_block: 0.5        # ORIGINAL FASTSIM31_SONATA max_frac_from_comb (it binds: conductance_from_comb x (T_ad - T) is about 6 MW)
    thermostat_opens_c: 85          # ORIGINAL FASTSIM31_SONATA tstat_te_sto 358.15 K
    thermostat_span_c: 5            # ORIGINAL FASTSIM31_SONATA tstat_te_delta
    efficiency_offset_c: 4.037      # ORIGINAL FASTSIM2_FUSION fc_temp_eff_model Exponential offset (the Sonata's curve: docs/validation/cold-start.md)
    efficiency_lag_c: 53.02         # ORIGINAL FASTSIM2_FUSION lag
    efficiency_minimum: 0.3809      # ORIGINAL FASTSIM2_FUSION minimum
  emissions:                        # engine-out maps and the catalyst (a scenario's soak); ADVISOR's engine and exhaust files
    engine_out: {file: maps/engine_prius_FC_PRIUS_JPN_emissions_ORIGINAL.csv, speed_rpm: speed_rpm, torque_nm: torque_Nm, hc_gps: hc_g_s, co_gps: co_g_s, nox_gps: nox_g_s}  # ORIGINAL ADVISOR_PRIUS fc_hc_map, fc_co_map, fc_nox_map (the warm engine's)
    exhaust_heat_share: [0.40, 0.30]  # ORIGINAL ADVISOR_PRIUS fc_ex_pwr_frac: of the waste heat, at idle and at full speed
    air_fuel_ratio: 14.5            # ORIGINAL ADVISOR_PRIUS fc_air_fuel_ratio
    exhaust_cp_jpgk: 1.089          # ORIGINAL ADVISOR_EX_SI ex_gas_cp 1089 J/kgK
    catalyst:
      conversion: {file: maps/catalyst_EX_SI_conversion_ORIGINAL.csv, temperature_c: temperature_C, hc: hc, co: co, nox: nox}  # ORIGINAL ADVISOR_EX_SI ex_cat_*_frac
      heat_capacity_jpk: 1548       # DERIVED ADVISOR_EX_SI monolith 0.880 kg x 1070 + shell 1.319 kg x 460 J/kgK (0.26 kg/kW x 42.71 kW exhaust, 36 % catalyst)
      conductance_wpk: 2.0          # ESTIMATE from ADVISOR_EX_SI's conductances (interior to exterior 1 W/K) and the shield's radiation near light-off
      warm_c: 550                   # ORIGINAL ADVISOR_EX_SI ex_cat_max_tmp (full conversion from 550 degC)
mg1:
  efficiency_map: {file: maps/generator_prius_MG1_GC_PRIUS_JPN_power_map_DERIVED.csv, speed_rpm: speed_rpm, torque_nm: torque_Nm, electrical_power_w: electrical_power_W}  # DERIVED ADVISOR_PRIUS gc_eff_map
  torque_limits: {file: maps/generator_prius_MG1_GC_PRIUS_JPN_torque_limits_ORIGINAL.csv, speed_rpm: speed_rpm, max_torque_nm: max_torque_Nm, min_torque_nm: min_torque_Nm}  # ORIGINAL ADVISOR_PRIUS gc_max_trq ("a guess")
  max_speed_rpm: 5500               # ORIGINAL ADVISOR_PRIUS PTC_PRIUS_JPN cs_max_gc_spd (both directions)
  inertia_kgm2: 0.0226              # ORIGINAL ADVISOR_PRIUS gc_inertia
mg2:
  efficiency_map: {file: maps/motor_prius_MG2_MC_PRIUS_JPN_power_map_DERIVED.csv, speed_rpm: speed_rpm, torque_nm: torque_Nm, electrical_power_w: electrical_power_W}  # DERIVED ADVISOR_PRIUS mc_eff_map (the source's mc_inpwr_map)
  torque_limits: {file: maps/motor_prius_MG2_MC_PRIUS_JPN_torque_limits_ORIGINAL.csv, speed_rpm: speed_rpm, max_torque_nm: max_motoring_torque_Nm, min_torque_nm: max_generating_torque_Nm}  # ORIGINAL ADVISOR_PRIUS mc_max_trq; generating = -motoring (the source's estimate)
  max_speed_rpm: 6000               # ORIGINAL ADVISOR_PRIUS MC_PRIUS_JPN map top
  inertia_kgm2: 0.0226              # ORIGINAL ADVISOR_PRIUS mc_inertia
power_split:
  ring_teeth: 78                    # ORIGINAL ADVISOR_PRIUS TX_PRIUS_CVT_JPN (the THS planetary, 78/30, 4 x 23-tooth pinions)
  sun_teeth: 30                     # ORIGINAL ADVISOR_PRIUS
  final_drive_ratio: 3.93           # ORIGINAL ADVISOR_PRIUS TX_PRIUS_CVT_JPN
  final_drive_efficiency: 0.97      # ESTIMATE: chain, counter gear and differential (the source's is lossless)
  mg2_ratio: 1.0                    # ORIGINAL ADVISOR_PRIUS: MG2 directly on the ring
  engine_speeds_rpm: [1200, 1400, 1600, 1800, 2000, 2250, 2500, 2750, 3000, 3250, 3500, 4000]  # the engine's running speeds, idle to maximum (the decision grid; the source's speed axis from 1200 rpm)
  regen_share: 1.0                  # ESTIMATE: MG2 may take the whole braking demand (its torque limit permitting)
battery:
  table: {file: maps/battery_prius_NIMH6_40s_DERIVED.csv, soc: soc, ocv_v: ocv_pack_V, r_discharge_ohm: r_discharge_pack_ohm, r_charge_ohm: r_charge_pack_ohm}  # DERIVED ADVISOR_NIMH6: 40 modules in series
  capacity_ah: 6.0                  # ORIGINAL ADVISOR_NIMH6 ess_max_ah_cap
  coulombic_efficiency: 0.905       # ORIGINAL ADVISOR_NIMH6 ess_coulombic_eff
  discharge_power_max_w: 21000      # ESTIMATE: about 20 kW of a first-generation Prius pack (25 kW quoted for NHW11)
  charge_power_max_w: 21000         # ESTIMATE: as discharge
  discharge_current_max_a: 120      # ORIGINAL ADVISOR_PRIUS mc_max_crrnt (the source's estimate)
  charge_current_max_a: 120         # ESTIMATE: as discharge
  voltage_min_v: 240                # ORIGINAL ADVISOR_NIMH6 ess_min_volts 6 V x 40
  voltage_max_v: 360                # ORIGINAL ADVISOR_NIMH6 ess_max_volts 9 V x 40
  soc_min: 0.4                      # ESTIMATE: a hybrid's narrow window around ADVISOR's 0.45-0.75 (PTC_PRIUS_JPN)
  soc_max: 0.8                      # ESTIMATE
  thermal:                          # the cells' temperature (a scenario's soak); ADVISOR 2003's lumped ess model, 40 modules
    heat_capacity_jpk: 31933        # DERIVED ADVISOR_NIMH6 40 x ess_module_mass 0.998 kg x ess_mod_cp 800 J/kgK
    conductance_wpk: 6.041          # DERIVED ADVISOR_NIMH6 40 / ess_th_res_off 6.621 K/W (still air, 4 W/m2K)
    fan_conductance_wpk: 34.78      # DERIVED ADVISOR_NIMH6 40 / ess_th_res_on 1.150 K/W (0.01 kg/s of air a module)
    fan_on_c: 35                    # ORIGINAL ADVISOR_NIMH6 ess_set_tmp
    resistance_factor:              # DERIVED ADVISOR_NIMH7_RC NREL HPPC tests, mean Rt over SoC 0.4-0.8, over its value at 25 degC
      temperature_c: [1, 26, 40]
      factor: [1.9918, 0.9740, 0.7617]
    min_temperature_c: -10          # ESTIMATE: the Arrhenius law extrapolated 11 K below the coldest test
    max_temperature_c: 50           # ESTIMATE: 10 K above the warmest test
auxiliary:
  power_w: 300                      # ESTIMATE: without air conditioning, as on the EPA test (ADVISOR's 700 W includes A/C)
transitions:
  ice_start_fuel_g: 0.1             # ESTIMATE: start enrichment of a 1.5 L engine
  ice_start_energy_j: 1500          # ESTIMATE: MG1 cranks the engine (0.18 kg m2) to 1200 rpm (1.4 kJ kinetic) and compression
  downshift_fuel_g_per_gear: 0.0    # no gears
  shaft_kinetic_energy: charged     # a change of the engine's speed pays its kinetic energy (docs/theory/model.md)
strategy_defaults:
  equivalence_factor: 2.5           # ESTIMATE: default costate for the SoC correction of single solves
