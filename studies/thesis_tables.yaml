# Thesis Tables 7.1-7.6: every strategy of the thesis against ddp_ecms, charge sustaining on
# NEDC and WLTC class 3b, and a full depletion (0.95 -> 0.15) over three WLTC class 3b in a row
# (an electric-range-exceeding route).  The thesis's second cycle (SHC) is not public; WLTC
# class 3b stands in for it.
#   emsbench run studies/thesis_tables.yaml
name: thesis_tables
description: >
  Tables 7.1-7.6 of the thesis: ERAD start logic, ERAD start and torque logic, ICE start logic,
  gear logic, pure ECMS and the extended Hamiltonian, each relative to the developed DDP/ECMS
  strategy, on the same model and the same SoC targets (matched in the shared evaluator).
vehicle: spa_t8
dt_s: 1.0
strategies:
  ddp_ecms:
  erad_start_logic:
  erad_start_torque_logic:
  ice_start_logic:
  gear_logic:
  ecms:
  ddp_ecms_extended:
reference: ddp_ecms
cycles:
  - nedc
  - wltc_class3b
  - wltc_class3b*3
scenarios:
  cs: {soc_initial: 0.5, soc_final: 0.5, cycles: [nedc, wltc_class3b]}
  full_depletion: {soc_initial: 0.95, soc_final: 0.15, cycles: ["wltc_class3b*3"]}
outputs:
  tables: true
  plots: true
  timeseries: true
  table_layout: ratios
